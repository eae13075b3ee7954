// The planner pipeline: planes (§6.1, §6.3) -> slices (§4.1, §4.4) -> candidates scored by area and
// distance to the surface (§5, Fig. 10) -> beam search over insertion orders (§5) in which every
// insertion goes through the extended BSP tree (§4.2), the castability tests (§4.3) and the slit
// rules (§4.5).
#include "crdbrd/planner/planner.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <atomic>
#include <future>
#include <mutex>
#include <unordered_map>
#include <numeric>
#include <sstream>
#include <thread>

#include "crdbrd/planner/board.hpp"
#include "crdbrd/planner/bsp_tree.hpp"
#include "crdbrd/planner/castability.hpp"
#include "crdbrd/planner/error.hpp"
#include "crdbrd/planner/joints.hpp"
#include "crdbrd/planner/slicer.hpp"
#include "parallel.hpp"
#include "surface_distance.hpp"

namespace crdbrd {
namespace {

using Clock = std::chrono::steady_clock;
double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

/// Joints between boards meeting at less than this |sin| (30 degrees) are not attempted: the slit
/// would be too wide and the boards would not hold.
constexpr double kMinJointSin = 0.5;

/// Slice outlines are simplified (Douglas–Peucker) to this tolerance.
constexpr double kSliceTolerance_mm = 0.02;

/// The budget's stage names, as the time-limit message gives them.
constexpr const char* kSlicing = "slicing";
constexpr const char* kConstruction = "construction";

struct Candidate {
  int index = 0;
  int plane_index = 0;
  PlaneFrame frame;
  Region region;  // one connected component
  double area = 0;
  double surface_distance = 0;
  double score = 0;
};

struct Model {
  std::vector<Board> boards;
  BspTree bsp;
  double area = 0;
  std::vector<char> used;
  int next_id = 1;
};

struct Settings {
  double t, gap, min_feature, min_area;
  JointParams jp;
  ClipMode mode;
  Budget budget;
};

/// A board's version: a hash of its plane and material (exact on Clipper's integer grid), so
/// boards that came out the same in different models or searches share their cache entries.
std::uint64_t version_of(const Board& b) {
  std::uint64_t h = 1469598103934665603ull;  // FNV-1a
  auto mix = [&](std::int64_t v) {
    for (int i = 0; i < 8; ++i) {
      h ^= static_cast<std::uint64_t>(v >> (8 * i)) & 0xffu;
      h *= 1099511628211ull;
    }
  };
  mix(b.plane_index);
  mix(b.candidate);
  for (const auto& poly : b.material) {
    for (Vec2 v : poly.outer) mix(std::llround(v.x / kPolygonResolution_mm)), mix(std::llround(v.y / kPolygonResolution_mm));
    for (const auto& hole : poly.holes) {
      mix(-1);
      for (Vec2 v : hole) mix(std::llround(v.x / kPolygonResolution_mm)), mix(std::llround(v.y / kPolygonResolution_mm));
    }
  }
  return h;
}

using detail::parallel_for;

double model_area(const Model& m) {
  double a = 0;
  for (const auto& b : m.boards) a += area(b.material);
  return a;
}

Board* find_board(Model& m, int id) {
  for (auto& b : m.boards)
    if (b.id == id) return &b;
  return nullptr;
}

Region slit_rect(const Slit& s) {
  const Vec2 d = s.end - s.mouth;
  const double len = norm(d);
  if (len <= 0) return {};
  const Vec2 u = d / len, n = perp(u) * (0.5 * s.width_mm);
  return convex_region({s.mouth - n, s.end - n, s.end + n, s.mouth + n});
}

/// Cuts a partner's slit; false when it would sever the board, leave a sliver, or run into one
/// of the board's existing slits.
bool cut_partner(Board& b, const Joint& j, int new_id, double min_feature) {
  for (const auto& s : b.slits)
    if (!intersection(slit_rect(s), j.cut_q).empty()) return false;
  Region cut = b.material;
  if (!cut_slit(cut, j.cut_q, min_feature)) return false;
  if (!sides_intact(cut, b.joint_sides)) return false;  // a later slit must not loosen a joint
  b.material = std::move(cut);
  Slit s = j.slit_q;
  s.partner = new_id;
  b.slits.push_back(s);
  JointSide side = j.side_q;
  side.partner = new_id;
  b.joint_sides.push_back(side);
  b.version = version_of(b);
  return true;
}

Board first_board(const Candidate& c, int id) {
  Board b;
  b.id = id;
  b.candidate = c.index;
  b.plane_index = c.plane_index;
  b.frame = c.frame;
  b.material = c.region;
  b.version = version_of(b);
  // The first board slides onto nothing: no rule ever tests its own c.
  b.pivot_point = c.frame.origin;
  return b;
}

/// What every insertion attempt of one candidate into one model shares: the earlier boards'
/// footprints in the candidate's plane, and per insertion direction the union of the sweep
/// shadows of the boards whose crossing line is not parallel to it (those get slits instead).
struct AttemptCache {
  std::vector<Region> footprints;  // per board index
  std::vector<Vec2> directions;    // distinct unit d (s,t)
  std::vector<Region> shadows;     // per direction: union over the non-parallel boards
  std::vector<std::vector<const Region*>> board_shadows;  // per direction, per board
  int direction_of(Vec2 d) const {
    for (std::size_t i = 0; i < directions.size(); ++i)
      if (std::fabs(cross(directions[i], d)) < 1e-6 && dot(directions[i], d) > 0) return static_cast<int>(i);
    return -1;
  }
};

bool line_parallel_to(const CrossingLine& L, Vec2 d2) { return !L.parallel && std::fabs(cross(L.dir, d2)) < 1e-6; }

/// Footprints and sweep shadows of boards in candidates' planes, shared by every model, step and
/// pass: they depend only on the candidate, the board's material (its version) and d.
class ShadowCache {
 public:
  const Region& footprint_of(const Candidate& c, const Board& b, const Settings& s) {
    return get(fps_, {c.index, b.version, 0}, [&] { return footprint(b, c.frame, s.t, s.gap); });
  }
  const Region& shadow_of(const Candidate& c, const Board& b, Vec2 d2, const Settings& s) {
    const std::int64_t dq = std::llround(std::atan2(d2.y, d2.x) * 1e6) + 10000000;
    return get(shadows_, {c.index, b.version, dq}, [&] {
      const Region& fp = footprint_of(c, b, s);
      return sweep_shadow(fp, d2, reach(c, fp));
    });
  }
  static double reach(const Candidate& c, const Region& fp) {
    if (fp.empty()) return 0;
    const Vec2 at = fp[0].outer[0];
    return 2 * region_radius(c.region, at) + region_radius(fp, at) + 1;
  }

 private:
  struct Key {
    int cand;
    std::uint64_t version;
    std::int64_t dir;
    bool operator==(const Key&) const = default;
  };
  struct Hash {
    std::size_t operator()(const Key& k) const {
      return std::hash<std::uint64_t>()(k.version * 1000003u + static_cast<std::uint64_t>(k.cand) * 7919u +
                                        static_cast<std::uint64_t>(k.dir));
    }
  };
  using Map = std::unordered_map<Key, std::unique_ptr<Region>, Hash>;
  template <class F>
  const Region& get(Map& map, const Key& key, F&& make) {
    {
      std::lock_guard<std::mutex> lock(mu_);
      if (auto it = map.find(key); it != map.end()) return *it->second;
    }
    auto value = std::make_unique<Region>(make());
    std::lock_guard<std::mutex> lock(mu_);
    auto [it, inserted] = map.emplace(key, std::move(value));
    return *it->second;
  }
  std::mutex mu_;
  Map fps_, shadows_;
};

AttemptCache make_cache(const Model& m, const Candidate& cand, const Settings& s, ShadowCache& sc) {
  AttemptCache cache;
  const PlaneFrame& pf = cand.frame;
  cache.footprints.resize(m.boards.size());
  parallel_for(m.boards.size(), [&](std::size_t i) {
    s.budget.check(kConstruction);
    cache.footprints[i] = sc.footprint_of(cand, m.boards[i], s);
  });
  for (const Board& q : m.boards) {
    const CrossingLine L = crossing_line(pf, q.frame.plane());
    if (L.parallel || L.sin_angle < kMinJointSin) continue;
    for (double sigma : {1.0, -1.0})
      if (cache.direction_of(sigma * L.dir) < 0) cache.directions.push_back(sigma * L.dir);
  }
  cache.shadows.resize(cache.directions.size());
  cache.board_shadows.assign(cache.directions.size(), std::vector<const Region*>(m.boards.size(), nullptr));
  parallel_for(cache.directions.size() * m.boards.size(), [&](std::size_t k) {
    const std::size_t di = k / m.boards.size(), i = k % m.boards.size();
    s.budget.check(kConstruction);
    if (!cache.footprints[i].empty()) cache.board_shadows[di][i] = &sc.shadow_of(cand, m.boards[i], cache.directions[di], s);
  });
  parallel_for(cache.directions.size(), [&](std::size_t k) {
    s.budget.check(kConstruction);
    const Vec2 d2 = cache.directions[k];
    std::vector<Region> parts;
    for (std::size_t i = 0; i < m.boards.size(); ++i) {
      if (!cache.board_shadows[k][i]) continue;
      if (line_parallel_to(crossing_line(pf, m.boards[i].frame.plane()), d2)) continue;
      parts.push_back(*cache.board_shadows[k][i]);
    }
    cache.shadows[k] = unite_all(parts);
  });
  return cache;
}

/// A successful insertion attempt, not yet applied to its model.
struct Insertion {
  Board piece;  // id not yet assigned
  int pivot_id = 0;
  Joint joint;
  std::vector<std::pair<int, Joint>> extra;  // joints with other boards met along d
  double area = 0;                           // the new piece's area
};

/// One insertion attempt of candidate `cand` onto pivot board `q`, sliding along sigma * line.
std::optional<Insertion> try_insert(const Model& m, const Candidate& cand, const Board& q, double sigma,
                                const Settings& s, const AttemptCache& cache) {
  s.budget.check(kConstruction);
  const PlaneFrame& pf = cand.frame;
  const CrossingLine lp = crossing_line(pf, q.frame.plane());
  if (lp.parallel || lp.sin_angle < kMinJointSin) return std::nullopt;
  const Vec3 d3 = sigma * lp.dir3;
  const Vec2 d2 = normalized(pf.direction_to_2d(d3));
  const Joint j0 = plan_joint(pf, cand.region, q, d3, s.jp);
  if (!j0.ok) return std::nullopt;
  const Vec3 c = j0.meet3;
  const Vec2 keep = pf.to_2d(c) - (0.25 * j0.overlap_mm) * d2;
  const int dk = cache.direction_of(d2);
  if (dk < 0) return std::nullopt;
  const Region& shadows = cache.shadows[dk];

  // §4.3: castability is global — every earlier board whose crossing line is not parallel to d
  // must stay out of the sliding path (the cached shadows); parallel ones get slits instead.
  Region part;
  if (s.mode == ClipMode::exact) {
    // Exact clipping removes exactly the shadows: a superset of what the BSP's third rule would
    // remove cell by cell, so the tree is not consulted for clipping here.
    part = component_containing(difference(cand.region, shadows), keep);
    if (part.empty()) return std::nullopt;
  } else {
    // §4.2: the extended BSP tree applies the three rules, keeping the half-spaces containing c.
    BspQuery query{pf, cand.region, q.id, c, d3, s.t, s.gap, s.mode};
    const BspFilterResult fr = m.bsp.filter(query);
    part = component_containing(fr.kept, keep);
    if (part.empty()) return std::nullopt;
    if (!clip_path_monotone(part, fr.clip_lines, d2)) return std::nullopt;
    if (sweep_overlap_mm2(part, shadows) > 1e-6) return std::nullopt;
  }
  s.budget.check(kConstruction);
  std::vector<std::size_t> parallels;
  for (std::size_t i = 0; i < m.boards.size(); ++i)
    if (m.boards[i].id != q.id && !cache.footprints[i].empty() &&
        line_parallel_to(crossing_line(pf, m.boards[i].frame.plane()), d2))
      parallels.push_back(i);

  // §4.5: the pivot joint on what is left, then joints with the other boards met along d.
  Joint j = plan_joint(pf, part, q, d3, s.jp);
  if (!j.ok) return std::nullopt;
  locate_mouths(j, part, q.material);
  part = difference(part, j.cut_p);
  std::vector<std::pair<int, Joint>> extra;
  JointParams side = s.jp;
  side.min_connection_mm = s.t;
  for (std::size_t i : parallels) {
    s.budget.check(kConstruction);
    const Board* r = &m.boards[i];
    const Region& sh = *cache.board_shadows[dk][i];
    if (sweep_overlap_mm2(part, sh) <= 1e-6) continue;
    Joint jr = plan_joint(pf, part, *r, d3, side);
    if (jr.ok) {
      locate_mouths(jr, part, r->material);
      part = difference(part, jr.cut_p);
      extra.push_back({r->id, std::move(jr)});
    } else if (s.mode == ClipMode::exact) {
      part = difference(part, sh);
    } else {
      return std::nullopt;
    }
  }
  s.budget.check(kConstruction);
  part = clean_part(part, keep, s.min_feature);
  if (part.empty() || area(part) < s.min_area) return std::nullopt;
  // Every joint must have survived the clipping and the clean-up.
  std::vector<JointSide> sides{j.side_p};
  for (const auto& [rid, jr] : extra) sides.push_back(jr.side_p);
  if (!sides_intact(part, sides)) return std::nullopt;

  Insertion ins;
  ins.pivot_id = q.id;
  ins.area = area(part);
  Board& p = ins.piece;
  p.candidate = cand.index;
  p.plane_index = cand.plane_index;
  p.frame = pf;
  p.material = std::move(part);
  p.pivot = q.id;
  p.direction = d2;
  p.pivot_point = j.meet3;
  p.slits.push_back(j.slit_p);
  for (const auto& [rid, jr] : extra) p.slits.push_back(jr.slit_p);
  p.joint_sides = std::move(sides);
  ins.joint = j;
  ins.extra = std::move(extra);
  return ins;
}

/// Applies an insertion to a copy of its model: the partners get their slits (which may still
/// fail: a slit that would sever a partner), the new board enters the BSP tree.
std::optional<Model> commit(const Model& m, const Insertion& ins, const Settings& s) {
  Model out = m;
  const int id = out.next_id++;
  if (!cut_partner(*find_board(out, ins.pivot_id), ins.joint, id, s.min_feature)) return std::nullopt;
  for (const auto& [rid, jr] : ins.extra)
    if (!cut_partner(*find_board(out, rid), jr, id, s.min_feature)) return std::nullopt;
  Board p = ins.piece;
  p.id = id;
  p.version = version_of(p);
  out.bsp.cut(ins.pivot_id, ins.joint.cut_q);
  for (const auto& [rid, jr] : ins.extra) out.bsp.cut(rid, jr.cut_q);
  out.bsp.insert(p);
  out.used[p.candidate] = 1;
  out.boards.push_back(std::move(p));
  out.area = model_area(out);
  return out;
}

struct SearchResult {
  Model best;
  std::size_t attempts = 0;
};

/// §5 branch and bound over the construction tree: candidates in `order` (twice, so one that
/// found no pivot the first time can attach later), every pivot and both directions for each,
/// the `beam` best intermediate models kept, children whose bound cannot beat `lower_bound`
/// pruned.
SearchResult search(const std::vector<Candidate>& cands, const std::vector<int>& order, int beam, ShadowCache& shadow_cache,
                    double lower_bound, const Settings& s, const PlanOptions& o, const Model* start = nullptr,
                    int passes = 2) {
  std::vector<int> seq;
  for (int pass = 0; pass < passes; ++pass) seq.insert(seq.end(), order.begin(), order.end());
  std::vector<std::size_t> last_pos(cands.size(), 0);
  for (std::size_t i = 0; i < seq.size(); ++i) last_pos[seq[i]] = i;

  Model empty;
  if (start) empty = *start;
  empty.used.resize(cands.size(), 0);
  std::vector<Model> models{empty};
  SearchResult res;
  res.best = empty;
  for (std::size_t step = 0; step < seq.size(); ++step) {
    s.budget.check(kConstruction);
    const Candidate& cand = cands[seq[step]];
    struct Task {
      std::size_t model;
      int pivot;  // board index, -1 = first board
      double sigma;
    };
    std::vector<Task> tasks;
    for (std::size_t mi = 0; mi < models.size(); ++mi) {
      const Model& m = models[mi];
      if (m.used[cand.index]) continue;
      if (m.boards.empty()) continue;  // the first board needs no attempt
      for (std::size_t b = 0; b < m.boards.size(); ++b)
        for (double sigma : {1.0, -1.0}) tasks.push_back({mi, static_cast<int>(b), sigma});
    }
    std::vector<AttemptCache> caches(models.size());
    for (std::size_t mi = 0; mi < models.size(); ++mi)
      if (!models[mi].used[cand.index] && !models[mi].boards.empty()) caches[mi] = make_cache(models[mi], cand, s, shadow_cache);
    std::vector<std::optional<Insertion>> results(tasks.size());
    parallel_for(tasks.size(), [&](std::size_t i) {
      const Task& t = tasks[i];
      const Model& m = models[t.model];
      results[i] = try_insert(m, cand, m.boards[t.pivot], t.sigma, s, caches[t.model]);
    });
    res.attempts += tasks.size();

    // Children: every parent unchanged (the candidate skipped) and every successful insertion.
    // An insertion's area before commit is an upper bound of its model's area (partner slits only
    // remove material), so children are materialized best-first until the beam is full and no
    // remaining estimate can beat the beam's worst.
    struct Child {
      std::size_t model;
      int insertion;  // index into results, -1 = skip, -2 = first board
      double estimate;
    };
    std::vector<Child> kids;
    for (std::size_t mi = 0; mi < models.size(); ++mi) {
      kids.push_back({mi, -1, models[mi].area});
      if (!models[mi].used[cand.index] && models[mi].boards.empty()) kids.push_back({mi, -2, cand.area});
    }
    for (std::size_t i = 0; i < results.size(); ++i)
      if (results[i]) kids.push_back({tasks[i].model, static_cast<int>(i), models[tasks[i].model].area + results[i]->area});
    std::stable_sort(kids.begin(), kids.end(), [](const Child& a, const Child& b) { return a.estimate > b.estimate + 1e-9; });
    auto bound_of = [&](const Model& m) {
      double rest = 0;
      for (const auto& c : cands)
        if (!m.used[c.index] && last_pos[c.index] > step) rest += c.area;
      return m.area + rest;
    };
    std::vector<Model> next;
    auto worst = [&] {
      double w = 1e300;
      for (const auto& n : next) w = std::min(w, n.area);
      return w;
    };
    for (const Child& k : kids) {
      s.budget.check(kConstruction);
      if (static_cast<int>(next.size()) >= beam && k.estimate <= worst() + 1e-9) break;
      std::optional<Model> child;
      if (k.insertion == -1) {
        child = models[k.model];
      } else if (k.insertion == -2) {
        Model out = models[k.model];
        Board b = first_board(cand, out.next_id++);
        out.bsp.insert(b);
        out.boards.push_back(std::move(b));
        out.used[cand.index] = 1;
        out.area = model_area(out);
        child = std::move(out);
      } else {
        child = commit(models[k.model], *results[k.insertion], s);
      }
      if (!child) continue;
      if (bound_of(*child) < lower_bound - 1e-6) continue;  // cannot beat the depth-first solution
      bool dup = false;
      for (const auto& n : next) dup = dup || (n.used == child->used && std::fabs(n.area - child->area) < 1e-6);
      if (dup) continue;
      next.push_back(std::move(*child));
      std::stable_sort(next.begin(), next.end(), [](const Model& a, const Model& b) { return a.area > b.area + 1e-9; });
      if (static_cast<int>(next.size()) > beam) next.pop_back();
    }
    if (next.empty()) break;  // everything pruned: the lower bound's solution stands
    models = std::move(next);
    if (models.front().area > res.best.area) res.best = models.front();
    if (o.progress && !o.progress("construction", double(step + 1) / seq.size()))
      throw Error(ExitCode::plan_failed, "planning cancelled");
  }
  return res;
}

std::vector<Candidate> make_candidates(const Mesh& mesh, const std::vector<SamplePlane>& planes,
                                       const PlanOptions& o, double min_area) {
  const BBox3 box = mesh.bounds();
  const Vec3 center = box.center();
  const double diag = norm(box.size());
  std::vector<std::vector<Candidate>> per_plane(planes.size());
  parallel_for(planes.size(), [&](std::size_t i) {
    const PlaneFrame frame = make_frame(planes[i].plane, center);
    // Slices carry every mesh edge crossing; 0.02 mm is far below any cutter's kerf and removes
    // most of those vertices, which every later boolean pays for.
    const Region region = simplify(slice_mesh(mesh, frame, o.gather_mm, o.budget), kSliceTolerance_mm);
    o.budget.check(kSlicing);
    for (const auto& poly : region) {
      Candidate c;
      c.plane_index = static_cast<int>(i);
      c.frame = frame;
      c.region = {poly};
      c.area = area(c.region);
      if (c.area >= min_area) per_plane[i].push_back(std::move(c));
    }
  });
  std::vector<Candidate> out;
  for (auto& v : per_plane)
    for (auto& c : v) {
      c.index = static_cast<int>(out.size());
      out.push_back(std::move(c));
    }
  // §5, Fig. 10: score = area weighted by the distance to the surface along the plane normal
  // (mean over samples of the nearer of front and back), so outer planes come first.
  o.budget.check(kSlicing);
  detail::SurfaceDistance dist(mesh);
  parallel_for(out.size(), [&](std::size_t i) {
    o.budget.check(kSlicing);
    Candidate& c = out[i];
    double lo_s = 1e300, hi_s = -1e300, lo_t = 1e300, hi_t = -1e300;
    for (Vec2 v : c.region[0].outer) {
      lo_s = std::min(lo_s, v.x), hi_s = std::max(hi_s, v.x);
      lo_t = std::min(lo_t, v.y), hi_t = std::max(hi_t, v.y);
    }
    double sum = 0;
    int n = 0;
    const int grid = 7;
    for (int a = 0; a < grid; ++a)
      for (int b = 0; b < grid; ++b) {
        const Vec2 p{lo_s + (a + 0.5) / grid * (hi_s - lo_s), lo_t + (b + 0.5) / grid * (hi_t - lo_t)};
        if (!contains(c.region, p)) continue;
        const Vec3 p3 = c.frame.to_3d(p);
        const double f = dist.along(p3, c.frame.normal, diag), k = dist.along(p3, -c.frame.normal, diag);
        sum += std::min(f, k);
        ++n;
      }
    c.surface_distance = n ? sum / n : 0;
    c.score = c.area / (1 + c.surface_distance / (0.05 * diag));
  });
  return out;
}

std::string options_summary(const PlanOptions& o) {
  std::ostringstream s;
  if (o.quality_planes > 0)
    s << "--planes quality:" << o.quality_planes << "+grid:" << o.grid.x << "x" << o.grid.y << "x" << o.grid.z;
  else
    s << "--grid " << o.grid.x << "x" << o.grid.y << "x" << o.grid.z;
  for (const auto& p : o.manual_planes)
    s << " --plane " << p.normal.x << "," << p.normal.y << "," << p.normal.z << "," << p.offset;
  s << " --thickness " << o.thickness_mm << " --clearance " << o.clearance_mm << " --beam " << o.beam
    << " --clip " << (o.clip == ClipMode::exact ? "exact" : "half-space");
  if (o.gather_mm > 0) s << " --gather " << o.gather_mm;
  if (!o.refill) s << " --no-refill";
  return s.str();
}

}  // namespace

PlanResult plan(const Mesh& mesh, const PlanOptions& o) {
  if (!(o.thickness_mm > 0)) throw Error(ExitCode::usage, "--thickness must be > 0 mm");
  if (o.beam < 1) throw Error(ExitCode::usage, "--beam must be at least 1");
  if (o.clearance_mm <= -o.thickness_mm) throw Error(ExitCode::usage, "--clearance must be greater than -thickness");
  const auto t0 = Clock::now();
  PlanResult result;
  Settings s;
  s.t = o.thickness_mm;
  s.gap = std::max(0.0, o.clearance_mm) * 0.5;
  s.min_feature = std::max(1.0, 0.5 * o.thickness_mm);
  s.min_area = o.min_piece_area_mm2 > 0 ? o.min_piece_area_mm2 : 4 * o.thickness_mm * o.thickness_mm;
  s.jp = {o.thickness_mm, o.clearance_mm, o.min_connection_mm > 0 ? o.min_connection_mm : 2 * o.thickness_mm};
  s.mode = o.clip;
  s.budget = o.budget;

  std::vector<SamplePlane> sampled;
  if (o.quality_planes > 0) {
    QualityOptions q = o.quality;
    q.max_planes = o.quality_planes;
    q.min_crossing_mm = s.jp.min_connection_mm;
    if (!q.budget.limited()) q.budget = o.budget;
    if (o.progress && !q.progress)
      q.progress = [&](double f) { return o.progress("plane quality", f); };
    result.quality = quality_planes(mesh, q);
    for (const auto& p : result.quality.planes) sampled.push_back({p.plane, "quality"});
  }
  for (auto& p : grid_planes(mesh, o.grid, kGridPhaseSamples, o.budget)) sampled.push_back(std::move(p));
  for (const auto& p : o.manual_planes) sampled.push_back({p, "manual"});
  // A plane within a board thickness of an earlier one at nearly the same angle would only
  // collide with it (a grid plane next to a skeleton plane): keep the first.
  std::vector<SamplePlane> planes;
  for (const auto& p : sampled) {
    bool twin = false;
    for (const auto& q : planes) {
      const double c = dot(p.plane.normal, q.plane.normal);
      if (std::fabs(c) > std::cos(3.0 * 3.14159265358979323846 / 180) &&
          std::fabs(p.plane.offset - (c > 0 ? 1 : -1) * q.plane.offset) < o.thickness_mm)
        twin = true;
    }
    if (!twin) planes.push_back(p);
  }
  if (planes.empty()) throw Error(ExitCode::usage, "no planes: give --grid N, --planes quality:N and/or --plane nx,ny,nz,d");
  result.planes = planes.size();
  const auto t1 = Clock::now();
  result.timings.sampling_s = std::chrono::duration<double>(t1 - t0).count();

  std::vector<Candidate> cands = make_candidates(mesh, planes, o, s.min_area);
  result.candidates = cands.size();
  const auto t2 = Clock::now();
  result.timings.slicing_s = std::chrono::duration<double>(t2 - t1).count();
  if (cands.empty())
    throw Error(ExitCode::plan_failed, "no plane cuts the mesh in a piece of at least " +
                                           std::to_string(static_cast<long>(std::ceil(s.min_area))) +
                                           " mm²; use more planes or a larger --size");

  std::vector<int> order(cands.size());
  std::iota(order.begin(), order.end(), 0);
  int beam = o.beam;
  if (!o.forced_order.empty()) {
    order = o.forced_order;
    for (int i : order)
      if (i < 0 || i >= static_cast<int>(cands.size())) throw Error(ExitCode::usage, "forced order index out of range");
    beam = 1;
  } else {
    std::stable_sort(order.begin(), order.end(), [&](int a, int b) { return cands[a].score > cands[b].score; });
  }
  double lower_bound = 0;
  ShadowCache shadow_cache;  // shared: the beam search meets many of the depth-first run's boards
  if (beam > 1) lower_bound = search(cands, order, 1, shadow_cache, 0, s, o).best.area;  // depth-first bound
  SearchResult sr = search(cands, order, beam, shadow_cache, lower_bound, s, o);
  const std::size_t slice_candidates = cands.size();
  if (o.refill) {
    // §4.2: "we split p in parts and insert the parts separately". What a piece lost to clipping
    // can still go in as pieces of their own, with their own pivots and directions: its
    // leftover parts become candidates of a last, greedy pass (largest first).
    std::vector<int> parts;
    for (const Board& b : sr.best.boards) {
      s.budget.check(kConstruction);
      const Candidate base = cands[b.candidate];
      for (const auto& poly : difference(base.region, b.material)) {
        Candidate part = base;
        part.region = {poly};
        part.area = area(part.region);
        // Not the strips the piece's own slits left (a partner sits there) nor other slivers.
        if (part.area < 4 * s.min_area) continue;
        if (offset(part.region, -0.5 * (std::max(s.t, s.min_feature) + std::max(0.0, s.jp.clearance_mm)) - 0.05).empty())
          continue;
        part.index = static_cast<int>(cands.size());
        parts.push_back(part.index);
        cands.push_back(std::move(part));
      }
    }
    std::stable_sort(parts.begin(), parts.end(), [&](int a, int b) { return cands[a].area > cands[b].area; });
    if (!parts.empty()) {
      SearchResult filled = search(cands, parts, 1, shadow_cache, 0, s, o, &sr.best, 1);
      if (filled.best.area > sr.best.area) sr.best = std::move(filled.best);
    }
  }
  result.timings.construction_s = seconds_since(t2);

  Design& d = result.design;
  d.thickness_mm = o.thickness_mm;
  d.clearance_mm = o.clearance_mm;
  d.min_connection_mm = s.jp.min_connection_mm;
  d.gather_mm = o.gather_mm;
  d.options_summary = options_summary(o);
  for (std::size_t i = 0; i < slice_candidates; ++i) d.candidate_area_mm2 += cands[i].area;
  int step = 0;
  for (const Board& b : sr.best.boards) {
    Piece p;
    p.id = b.id;
    p.step = ++step;
    p.pivot = b.pivot;
    p.frame = b.frame;
    p.direction = b.direction;
    p.outline = b.material.at(0).outer;
    p.holes = b.material.at(0).holes;
    p.slits = b.slits;
    p.plane_index = b.plane_index;
    p.area_mm2 = area(b.material);
    p.candidate_area_mm2 = cands[b.candidate].area;
    d.inserted_area_mm2 += p.area_mm2;
    d.pieces.push_back(std::move(p));
  }
  if (d.pieces.empty()) throw Error(ExitCode::plan_failed, "no piece could be inserted");
  result.timings.total_s = seconds_since(t0);
  return result;
}

}  // namespace crdbrd
