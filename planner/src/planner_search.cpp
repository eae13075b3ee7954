// §5 the insertion-order search: every insertion goes through the castability tests (§4.3, the
// sweep shadows of the earlier boards), the slit rules (§4.5) and, with half-space clipping, the
// extended BSP tree (§4.2). The search records its course so an edited plan can take over the
// steps that would come out the same.
#include <algorithm>
#include <array>
#include <bit>
#include <cmath>
#include <unordered_map>

#include "crdbrd/planner/castability.hpp"
#include "crdbrd/planner/error.hpp"
#include "parallel.hpp"
#include "planner_internal.hpp"

namespace crdbrd::detail {
namespace {

double model_area(const Model& m) {
  double a = 0;
  for (const auto& b : m.boards) a += area(b->material);
  return a;
}

std::size_t board_index(const Model& m, int id) {
  for (std::size_t i = 0; i < m.boards.size(); ++i)
    if (m.boards[i]->id == id) return i;
  return m.boards.size();
}

Region slit_rect(const Slit& s) {
  const Vec2 d = s.end - s.mouth;
  const double len = norm(d);
  if (len <= 0) return {};
  const Vec2 u = d / len, n = perp(u) * (0.5 * s.width_mm);
  return convex_region({s.mouth - n, s.end - n, s.end + n, s.mouth + n});
}

/// Cuts a partner's slit; false when it would sever the board, leave a sliver, run into one of
/// the board's existing slits (severs_board) or loosen one of its joints (loosens_joint).
bool cut_partner(Board& b, std::uint64_t key, const Joint& j, int new_id, double min_feature, Refusal* why,
                 ShadowCache* memo) {
  for (const auto& s : b.slits)
    if (!intersection(slit_rect(s), j.cut_q).empty()) {
      if (why) *why = Refusal::severs_board;
      return false;
    }
  Region cut;
  WordKey cut_key;
  std::optional<std::shared_ptr<const Region>> hit;
  if (memo) {
    cut_key = {b.version, Hasher().mix_region(j.cut_q).h, std::bit_cast<std::uint64_t>(min_feature)};
    hit = memo->find_cut(cut_key);
  }
  if (hit) {
    if (!*hit) {
      if (why) *why = Refusal::severs_board;
      return false;
    }
    cut = **hit;
  } else {
    cut = b.material;
    const bool ok = cut_slit(cut, j.cut_q, min_feature);
    if (memo) memo->store_cut(std::move(cut_key), ok ? std::make_shared<const Region>(cut) : nullptr);
    if (!ok) {
      if (why) *why = Refusal::severs_board;
      return false;
    }
  }
  if (!sides_intact(cut, b.joint_sides)) {  // a later slit must not loosen a joint
    if (why) *why = Refusal::loosens_joint;
    return false;
  }
  b.material = std::move(cut);
  Slit s = j.slit_q;
  s.partner = new_id;
  b.slits.push_back(s);
  JointSide side = j.side_q;
  side.partner = new_id;
  b.joint_sides.push_back(side);
  b.version = version_of(b, key);
  return true;
}

bool line_parallel_to(const CrossingLine& L, Vec2 d2) { return !L.parallel && std::fabs(cross(L.dir, d2)) < 1e-6; }

void insert_used(std::vector<std::uint64_t>& used, std::uint64_t key) {
  used.insert(std::lower_bound(used.begin(), used.end(), key), key);
}

}  // namespace

bool Model::uses(std::uint64_t key) const { return std::binary_search(used.begin(), used.end(), key); }

std::uint64_t Settings::hash() const {
  Hasher h;
  h.mix_bits(t).mix_bits(gap).mix_bits(min_feature).mix_bits(min_area);
  h.mix_bits(jp.thickness_mm).mix_bits(jp.clearance_mm).mix_bits(jp.min_connection_mm);
  h.mix(static_cast<int>(mode));
  return h.h;
}

std::uint64_t version_of(const Board& b, std::uint64_t cand_key) {
  return Hasher().mix_u(cand_key).mix_region(b.material).h;
}

// ------------------------------------------------------------------------------------------------
// ShadowCache

template <class F>
const Region& ShadowCache::get(Map& map, const Key& key, F&& make) {
  {
    std::lock_guard<std::mutex> lock(mu_);
    if (auto it = map.find(key); it != map.end()) return *it->second;
  }
  auto value = std::make_unique<Region>(make());
  std::size_t size = sizeof(Region) + 96;
  for (const auto& p : *value) {
    size += sizeof(PolygonWithHoles) + p.outer.size() * sizeof(Vec2);
    for (const auto& h : p.holes) size += sizeof(Ring) + h.size() * sizeof(Vec2);
  }
  size += 64;
  std::lock_guard<std::mutex> lock(mu_);
  auto [it, inserted] = map.emplace(key, std::move(value));
  if (inserted) bytes_ += size;
  return *it->second;
}

const Region& ShadowCache::footprint_of(const Candidate& c, const Board& b, const Settings& s) {
  return get(fps_, {c.plane_key, b.version, 0}, [&] { return footprint(b, c.frame, s.t, s.gap); });
}

const Region& ShadowCache::shadow_of(const Candidate& c, const Board& b, Vec2 d2, const Settings& s) {
  const std::int64_t dq = std::llround(std::atan2(d2.y, d2.x) * 1e6) + 10000000;
  return get(shadows_, {c.key, b.version, dq}, [&] {
    const Region& fp = footprint_of(c, b, s);
    return sweep_shadow(fp, d2, reach(c, fp));
  });
}

double ShadowCache::reach(const Candidate& c, const Region& fp) {
  if (fp.empty()) return 0;
  const Vec2 at = fp[0].outer[0];
  return 2 * region_radius(c.region, at) + region_radius(fp, at) + 1;
}

void ShadowCache::clear() {
  std::lock_guard<std::mutex> lock(mu_);
  fps_.clear();
  shadows_.clear();
  unions_.clear();
  attempts_.clear();
  cuts_.clear();
  bytes_ = 0;
}

namespace {
std::size_t region_bytes(const Region& r) {
  std::size_t size = sizeof(Region) + 96;
  for (const auto& p : r) {
    size += sizeof(PolygonWithHoles) + p.outer.size() * sizeof(Vec2);
    for (const auto& h : p.holes) size += sizeof(Ring) + h.size() * sizeof(Vec2);
  }
  return size;
}
}  // namespace

std::shared_ptr<const Region> ShadowCache::find_union(const WordKey& key) {
  std::lock_guard<std::mutex> lock(mu_);
  auto it = unions_.find(key);
  return it == unions_.end() ? nullptr : it->second;
}

void ShadowCache::store_union(WordKey key, std::shared_ptr<const Region> value) {
  const std::size_t size = region_bytes(*value) + key.size() * 8 + 64;
  std::lock_guard<std::mutex> lock(mu_);
  if (unions_.emplace(std::move(key), std::move(value)).second) bytes_ += size;
}

std::optional<std::shared_ptr<const Region>> ShadowCache::find_cut(const WordKey& key) {
  std::lock_guard<std::mutex> lock(mu_);
  auto it = cuts_.find(key);
  if (it == cuts_.end()) return std::nullopt;
  return it->second;
}

void ShadowCache::store_cut(WordKey key, std::shared_ptr<const Region> value) {
  const std::size_t size = (value ? region_bytes(*value) : 0) + key.size() * 8 + 64;
  std::lock_guard<std::mutex> lock(mu_);
  if (cuts_.emplace(std::move(key), std::move(value)).second) bytes_ += size;
}

std::shared_ptr<const std::pair<std::shared_ptr<const Insertion>, Refusal>> ShadowCache::find_attempt(const WordKey& key) {
  std::lock_guard<std::mutex> lock(mu_);
  auto it = attempts_.find(key);
  return it == attempts_.end() ? nullptr : it->second;
}

void ShadowCache::store_attempt(WordKey key, std::shared_ptr<const Insertion> ins, Refusal why) {
  std::size_t size = key.size() * 8 + 96;
  if (ins) {
    size += region_bytes(ins->piece.material) + region_bytes(ins->joint.cut_p) + region_bytes(ins->joint.cut_q) + 512;
    for (const auto& e : ins->extra) size += region_bytes(e.second.cut_p) + region_bytes(e.second.cut_q) + 256;
  }
  auto value = std::make_shared<const std::pair<std::shared_ptr<const Insertion>, Refusal>>(std::move(ins), why);
  std::lock_guard<std::mutex> lock(mu_);
  if (attempts_.emplace(std::move(key), std::move(value)).second) bytes_ += size;
}

// ------------------------------------------------------------------------------------------------
// One insertion attempt

int AttemptCache::direction_of(Vec2 d) const {
  for (std::size_t i = 0; i < directions.size(); ++i)
    if (std::fabs(cross(directions[i], d)) < 1e-6 && dot(directions[i], d) > 0) return static_cast<int>(i);
  return -1;
}

AttemptCache make_cache(const Model& m, const Candidate& cand, const Settings& s, ShadowCache& sc) {
  AttemptCache cache;
  const PlaneFrame& pf = cand.frame;
  const std::size_t n = m.boards.size();
  cache.footprints.resize(n);
  parallel_for(n, [&](std::size_t i) {
    s.budget.check(kConstruction);
    cache.footprints[i] = sc.footprint_of(cand, *m.boards[i], s);
  });
  for (const auto& q : m.boards) {
    const CrossingLine L = crossing_line(pf, q->frame.plane());
    if (L.parallel || L.sin_angle < kMinJointSin) continue;
    for (double sigma : {1.0, -1.0})
      if (cache.direction_of(sigma * L.dir) < 0) cache.directions.push_back(sigma * L.dir);
  }
  cache.shadows.resize(cache.directions.size());
  cache.board_shadows.assign(cache.directions.size(), std::vector<const Region*>(n, nullptr));
  parallel_for(cache.directions.size() * n, [&](std::size_t k) {
    const std::size_t di = k / n, i = k % n;
    s.budget.check(kConstruction);
    if (!cache.footprints[i].empty()) cache.board_shadows[di][i] = &sc.shadow_of(cand, *m.boards[i], cache.directions[di], s);
  });
  parallel_for(cache.directions.size(), [&](std::size_t k) {
    s.budget.check(kConstruction);
    const Vec2 d2 = cache.directions[k];
    std::vector<std::size_t> in;
    for (std::size_t i = 0; i < n; ++i) {
      if (!cache.board_shadows[k][i]) continue;
      if (line_parallel_to(crossing_line(pf, m.boards[i]->frame.plane()), d2)) continue;
      in.push_back(i);
    }
    // The union depends on the candidate, d and the boards' versions, in order.
    WordKey key{cand.key, std::bit_cast<std::uint64_t>(d2.x), std::bit_cast<std::uint64_t>(d2.y)};
    for (std::size_t i : in) key.push_back(m.boards[i]->version);
    if (auto hit = sc.find_union(key)) {
      cache.shadows[k] = *hit;
      return;
    }
    std::vector<Region> parts;
    for (std::size_t i : in) parts.push_back(*cache.board_shadows[k][i]);
    cache.shadows[k] = unite_all(parts);
    sc.store_union(std::move(key), std::make_shared<const Region>(cache.shadows[k]));
  });
  if (s.mode == ClipMode::exact) {
    cache.memo = &sc;
    cache.attempt_key = {cand.key, s.hash()};
    for (std::size_t i = 0; i < n; ++i)
      if (!cache.footprints[i].empty()) {
        cache.attempt_key.push_back(static_cast<std::uint64_t>(m.boards[i]->id));
        cache.attempt_key.push_back(m.boards[i]->version);
      }
  }
  return cache;
}

namespace {

/// Area of `part` in `shadows` as sweep_overlap_mm2 gives it, without the booleans when their
/// bounding boxes are apart (the intersection is then empty: the same 0).
double overlap_mm2(const Region& part, const Region& shadows) {
  if (part.empty() || shadows.empty()) return 0;
  auto box = [](const Region& r) {
    double b[4] = {1e300, 1e300, -1e300, -1e300};
    for (const auto& p : r)
      for (Vec2 v : p.outer) b[0] = std::min(b[0], v.x), b[1] = std::min(b[1], v.y), b[2] = std::max(b[2], v.x), b[3] = std::max(b[3], v.y);
    return std::array<double, 4>{b[0], b[1], b[2], b[3]};
  };
  const auto a = box(part), b = box(shadows);
  if (a[2] < b[0] || b[2] < a[0] || a[3] < b[1] || b[3] < a[1]) return 0;
  return sweep_overlap_mm2(part, shadows);
}

std::optional<Insertion> rest_of_attempt(const Model& m, const Candidate& cand, const Board& q, const Settings& s,
                                         const AttemptCache& cache, Vec3 d3, Vec2 d2, const Joint& j0, int dk,
                                         Refusal* why, const Region* clipped = nullptr);

}  // namespace

namespace {

std::optional<AttemptStart> start_attempt(const Candidate& cand, const Board& q, double sigma, const Settings& s,
                                          const AttemptCache& cache) {
  const PlaneFrame& pf = cand.frame;
  const CrossingLine lp = crossing_line(pf, q.frame.plane());
  if (lp.parallel || lp.sin_angle < kMinJointSin) return std::nullopt;
  AttemptStart a;
  a.d3 = sigma * lp.dir3;
  a.d2 = normalized(pf.direction_to_2d(a.d3));
  a.j0 = plan_joint(pf, cand.region, q, a.d3, s.jp);
  if (!a.j0.ok) return std::nullopt;
  a.dk = cache.direction_of(a.d2);
  if (a.dk < 0) return std::nullopt;
  // Exact clipping: the rest reads the candidate, q, d (and the direction the shadows were swept
  // along) and the boards with footprints — the memo's key.
  if (cache.memo) {
    a.key = cache.attempt_key;
    a.key.insert(a.key.end(), {std::bit_cast<std::uint64_t>(sigma), static_cast<std::uint64_t>(q.id), q.version,
                               std::bit_cast<std::uint64_t>(cache.directions[a.dk].x),
                               std::bit_cast<std::uint64_t>(cache.directions[a.dk].y)});
  }
  return a;
}

}  // namespace

std::optional<Insertion> try_insert(const Model& m, const Candidate& cand, const Board& q, double sigma,
                                    const Settings& s, const AttemptCache& cache, Refusal* why,
                                    const AttemptProbe* probe) {
  auto refuse = [&](Refusal r) -> std::optional<Insertion> {
    if (why) *why = r;
    return std::nullopt;
  };
  s.budget.check(kConstruction);
  // A bounded probe has made the start and found nothing in the memo for it.
  const bool probed = probe && probe->kind == AttemptProbe::bounded && probe->start;
  std::optional<AttemptStart> own;
  if (!probed) {
    own = start_attempt(cand, q, sigma, s, cache);
    if (!own) return refuse(Refusal::no_pivot);
    if (cache.memo)
      if (auto hit = cache.memo->find_attempt(own->key)) {
        if (!hit->first) return refuse(hit->second);
        return *hit->first;
      }
  }
  const AttemptStart& a = probed ? *probe->start : *own;
  Refusal reason = Refusal::none;
  const Region* clipped = probed && s.mode == ClipMode::exact ? &probe->part : nullptr;
  std::optional<Insertion> out = rest_of_attempt(m, cand, q, s, cache, a.d3, a.d2, a.j0, a.dk, &reason, clipped);
  if (cache.memo) cache.memo->store_attempt(a.key, out ? std::make_shared<const Insertion>(*out) : nullptr, reason);
  if (!out && why) *why = reason;
  return out;
}

AttemptProbe probe_insert(const Candidate& cand, const Board& q, double sigma, const Settings& s,
                          const AttemptCache& cache) {
  s.budget.check(kConstruction);
  AttemptProbe out;
  std::optional<AttemptStart> a = start_attempt(cand, q, sigma, s, cache);
  if (!a) return out;
  if (cache.memo)
    if (auto hit = cache.memo->find_attempt(a->key)) {
      out.kind = AttemptProbe::known;
      if (hit->first) out.insertion = *hit->first;
      return out;
    }
  if (s.mode == ClipMode::exact) {
    const Vec2 keep = cand.frame.to_2d(a->j0.meet3) - (0.25 * a->j0.overlap_mm) * a->d2;
    out.part = component_containing(difference(cand.region, cache.shadows[a->dk]), keep);
    if (out.part.empty()) return out;
    out.bound_mm2 = area(out.part);
  } else {
    out.bound_mm2 = cand.area;
  }
  out.kind = AttemptProbe::bounded;
  out.start = std::move(a);
  return out;
}

namespace {

std::optional<Insertion> rest_of_attempt(const Model& m, const Candidate& cand, const Board& q, const Settings& s,
                                         const AttemptCache& cache, Vec3 d3, Vec2 d2, const Joint& j0, int dk,
                                         Refusal* why, const Region* clipped) {
  auto refuse = [&](Refusal r) -> std::optional<Insertion> {
    if (why) *why = r;
    return std::nullopt;
  };
  const PlaneFrame& pf = cand.frame;
  const Vec3 c = j0.meet3;
  const Vec2 keep = pf.to_2d(c) - (0.25 * j0.overlap_mm) * d2;
  const Region& shadows = cache.shadows[dk];

  // §4.3: castability is global — every earlier board whose crossing line is not parallel to d
  // must stay out of the sliding path (the cached shadows); parallel ones get slits instead.
  Region part;
  if (s.mode == ClipMode::exact) {
    // Exact clipping removes exactly the shadows: a superset of what the BSP's third rule would
    // remove cell by cell, so the tree is not consulted for clipping here.
    part = clipped ? *clipped : component_containing(difference(cand.region, shadows), keep);
    if (part.empty()) return refuse(Refusal::blocked);
  } else {
    // §4.2: the extended BSP tree applies the three rules, keeping the half-spaces containing c.
    BspQuery query{pf, cand.region, q.id, c, d3, s.t, s.gap, s.mode};
    const BspFilterResult fr = m.bsp->filter(query);
    part = component_containing(fr.kept, keep);
    if (part.empty()) return refuse(Refusal::blocked);
    if (!clip_path_monotone(part, fr.clip_lines, d2)) return refuse(Refusal::blocked);
    if (overlap_mm2(part, shadows) > 1e-6) return refuse(Refusal::blocked);
  }
  s.budget.check(kConstruction);
  std::vector<std::size_t> parallels;
  for (std::size_t i = 0; i < m.boards.size(); ++i)
    if (m.boards[i]->id != q.id && !cache.footprints[i].empty() &&
        line_parallel_to(crossing_line(pf, m.boards[i]->frame.plane()), d2))
      parallels.push_back(i);

  // §4.5: the pivot joint on what is left, then joints with the other boards met along d.
  Joint j = plan_joint(pf, part, q, d3, s.jp);
  if (!j.ok) return refuse(Refusal::blocked);
  locate_mouths(j, part, q.material);
  part = difference(part, j.cut_p);
  std::vector<std::pair<int, Joint>> extra;
  JointParams side = s.jp;
  side.min_connection_mm = s.t;
  for (std::size_t i : parallels) {
    s.budget.check(kConstruction);
    const Board* r = m.boards[i].get();
    const Region& sh = *cache.board_shadows[dk][i];
    if (overlap_mm2(part, sh) <= 1e-6) continue;
    Joint jr = plan_joint(pf, part, *r, d3, side);
    if (jr.ok) {
      locate_mouths(jr, part, r->material);
      part = difference(part, jr.cut_p);
      extra.push_back({r->id, std::move(jr)});
    } else if (s.mode == ClipMode::exact) {
      part = difference(part, sh);
    } else {
      return refuse(Refusal::blocked);
    }
  }
  s.budget.check(kConstruction);
  part = clean_part(part, keep, s.min_feature);
  if (part.empty()) return refuse(Refusal::sliver);
  if (area(part) < s.min_area) return refuse(Refusal::too_small);
  // Every joint must have survived the clipping and the clean-up.
  std::vector<JointSide> sides{j.side_p};
  for (const auto& [rid, jr] : extra) sides.push_back(jr.side_p);
  if (!sides_intact(part, sides)) return refuse(Refusal::loosens_joint);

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

}  // namespace

ModelPtr commit(const Model& m, const Insertion& ins, std::uint64_t cand_key, const Settings& s, Refusal* why,
                ShadowCache* memo) {
  auto out = std::make_shared<Model>(m);
  const int id = out->next_id++;
  auto cut = [&](int partner, const Joint& joint) {
    const std::size_t i = board_index(*out, partner);
    auto b = std::make_shared<Board>(*out->boards[i]);
    if (!cut_partner(*b, out->keys[i], joint, id, s.min_feature, why, memo)) return false;
    out->boards[i] = std::move(b);
    return true;
  };
  if (!cut(ins.pivot_id, ins.joint)) return nullptr;
  for (const auto& [rid, jr] : ins.extra)
    if (!cut(rid, jr)) return nullptr;
  auto p = std::make_shared<Board>(ins.piece);
  p->id = id;
  p->version = version_of(*p, cand_key);
  if (s.mode == ClipMode::half_space) {  // only half-space clipping consults the tree
    auto tree = std::make_shared<BspTree>(*m.bsp);
    tree->cut(ins.pivot_id, ins.joint.cut_q);
    for (const auto& [rid, jr] : ins.extra) tree->cut(rid, jr.cut_q);
    tree->insert(*p);
    out->bsp = std::move(tree);
  }
  insert_used(out->used, cand_key);
  out->keys.push_back(cand_key);
  out->boards.push_back(std::move(p));
  out->area = model_area(*out);
  return out;
}

ModelPtr with_first_board(const Model& m, const Candidate& c, const Settings& s) {
  auto out = std::make_shared<Model>(m);
  auto b = std::make_shared<Board>();
  b->id = out->next_id++;
  b->candidate = c.index;
  b->plane_index = c.plane_index;
  b->frame = c.frame;
  b->material = c.region;
  b->version = version_of(*b, c.key);
  // The first board slides onto nothing: no rule ever tests its own c.
  b->pivot_point = c.frame.origin;
  if (s.mode == ClipMode::half_space) {
    auto tree = m.bsp ? std::make_shared<BspTree>(*m.bsp) : std::make_shared<BspTree>();
    tree->insert(*b);
    out->bsp = std::move(tree);
  }
  insert_used(out->used, c.key);
  out->keys.push_back(c.key);
  out->boards.push_back(std::move(b));
  out->area = model_area(*out);
  return out;
}

// ------------------------------------------------------------------------------------------------
// The search

namespace {

std::uint64_t model_signature(const Model& m) {
  Hasher h;
  h.mix(m.next_id).mix_bits(m.area);
  for (std::size_t i = 0; i < m.boards.size(); ++i) h.mix_u(m.keys[i]).mix_u(m.boards[i]->version);
  return h.h;
}

/// The model's area plus the area of every candidate it does not use that comes again after
/// `step` (an upper bound of what its descendants can reach).
double bound_of(double model_area, const std::vector<std::uint64_t>& used, std::size_t step,
                const std::vector<Candidate>& cands, const std::vector<std::size_t>& last_pos) {
  double rest = 0;
  for (const auto& c : cands)
    if (!std::binary_search(used.begin(), used.end(), c.key) && last_pos[c.index] > step) rest += c.area;
  return model_area + rest;
}

}  // namespace

SearchResult search(const std::vector<Candidate>& cands, const std::vector<int>& order, int beam, ShadowCache& shadow_cache,
                    double lower_bound, const Settings& s, const PlanOptions& o, const ModelPtr& start, int passes,
                    bool forced_first, const std::vector<const Trajectory*>& previous_list) {
  std::vector<int> seq;
  for (int pass = 0; pass < passes; ++pass) seq.insert(seq.end(), order.begin(), order.end());
  std::vector<std::size_t> last_pos(cands.size(), 0);
  for (std::size_t i = 0; i < seq.size(); ++i) last_pos[seq[i]] = i;

  ModelPtr empty = start ? start : std::make_shared<Model>();
  SearchResult res;
  Trajectory& tr = res.trajectory;
  {
    Hasher h;
    h.mix_u(s.hash()).mix(beam).mix(passes).mix(forced_first ? 1 : 0).mix_u(model_signature(*empty));
    tr.context = h.h;
  }
  for (int i : seq) tr.seq.push_back(cands[i].key);
  res.total_steps = seq.size();

  // Take over the previous search's steps before the first one whose candidate differs or whose
  // lower-bound tests would now decide differently (the bound depends on every candidate's area
  // and the lower bound on the depth-first search; both may have changed).
  std::size_t from = 0;
  const Trajectory* previous = nullptr;
  std::size_t valid_steps = 0;
  for (const Trajectory* p : previous_list) {
    if (!p || p->context != tr.context || p->states.empty()) continue;
    std::size_t same = 0;
    while (same < seq.size() && same < p->seq.size() && p->seq[same] == tr.seq[same]) ++same;
    if (previous && same <= valid_steps) continue;  // cannot give more steps
    std::size_t k = 0;
    for (; k < same && k < p->checks.size(); ++k) {
      bool valid = true;
      for (const auto& ch : p->checks[k])
        if ((bound_of(ch.area, ch.used, k, cands, last_pos) < lower_bound - 1e-6) != ch.pruned) valid = false;
      if (!valid) break;
    }
    if (!previous || k > valid_steps) previous = p, valid_steps = k;
  }
  if (previous) {
    const std::size_t k = valid_steps;
    if (previous->ended && k == previous->checks.size()) {
      // The previous search emptied its beam at its last step and would again: its answer stands.
      tr.states = previous->states;
      tr.checks = previous->checks;
      tr.ended = true;
      res.best = tr.states.back().best;
      res.reused_steps = tr.checks.size();
      return res;
    }
    from = std::min(k, previous->states.size() - 1);
    tr.states.assign(previous->states.begin(), previous->states.begin() + static_cast<std::ptrdiff_t>(from) + 1);
    tr.checks.assign(previous->checks.begin(), previous->checks.begin() + static_cast<std::ptrdiff_t>(from));
  } else {
    tr.states.push_back({{empty}, empty});
  }
  res.reused_steps = from;
  std::vector<ModelPtr> models = tr.states.back().models;
  res.best = tr.states.back().best;

  for (std::size_t step = from; step < seq.size(); ++step) {
    s.budget.check(kConstruction);
    const Candidate& cand = cands[seq[step]];
    struct Task {
      std::size_t model;
      int pivot;  // board index
      double sigma;
    };
    std::vector<Task> tasks;
    std::vector<std::size_t> need;  // the models the candidate is tried on (their caches: one per core at once)
    for (std::size_t mi = 0; mi < models.size(); ++mi) {
      const Model& m = *models[mi];
      if (m.uses(cand.key)) continue;
      if (m.boards.empty()) continue;  // the first board needs no attempt
      need.push_back(mi);
      for (std::size_t b = 0; b < m.boards.size(); ++b)
        for (double sigma : {1.0, -1.0}) tasks.push_back({mi, static_cast<int>(b), sigma});
    }
    std::vector<AttemptCache> caches(models.size());
    parallel_for(need.size(), [&](std::size_t k) { caches[need[k]] = make_cache(*models[need[k]], cand, s, shadow_cache); });
    // Children: every parent unchanged (the candidate skipped) and every successful insertion,
    // taken in the order of their estimate (the parent's area plus the new piece's: an upper
    // bound of the child's area, since partner slits only remove material; ties in the order
    // listed: skips and first boards by parent, then the attempts) until the beam is full and no
    // remaining estimate can beat the beam's worst. Attempts are evaluated lazily, best-first on
    // their probe's bound: an attempt is planned in full only while its bound could still put it
    // ahead of the best child known, so the result is the same as evaluating every attempt.
    struct Item {
      double estimate;  // exact, or (unevaluated) the bound
      std::size_t index;
      std::size_t model;
      int insertion;  // task index, -1 = skip, -2 = first board
    };
    auto ahead = [](const Item& a, const Item& b) {
      return a.estimate > b.estimate || (a.estimate == b.estimate && a.index < b.index);
    };
    const bool must_take = forced_first && step == 0;  // the forced first board: no model skips it
    std::vector<Item> known, pending;  // known: exact estimates; pending: bounds, to evaluate
    std::size_t index = 0;
    for (std::size_t mi = 0; mi < models.size(); ++mi) {
      if (!must_take) known.push_back({models[mi]->area, index, mi, -1});
      ++index;
      if (!models[mi]->uses(cand.key) && models[mi]->boards.empty()) known.push_back({cand.area, index, mi, -2});
      ++index;
    }
    std::vector<AttemptProbe> probes(tasks.size());
    parallel_for(tasks.size(), [&](std::size_t i) {
      const Task& t = tasks[i];
      const Model& m = *models[t.model];
      probes[i] = probe_insert(cand, *m.boards[t.pivot], t.sigma, s, caches[t.model]);
    });
    std::vector<std::optional<Insertion>> results(tasks.size());
    for (std::size_t i = 0; i < tasks.size(); ++i) {
      const double parent = models[tasks[i].model]->area;
      if (probes[i].kind == AttemptProbe::known && probes[i].insertion) {
        results[i] = std::move(probes[i].insertion);
        known.push_back({parent + results[i]->area, index + i, tasks[i].model, static_cast<int>(i)});
      } else if (probes[i].kind == AttemptProbe::bounded) {
        pending.push_back({parent + probes[i].bound_mm2, index + i, tasks[i].model, static_cast<int>(i)});
      }
    }
    std::sort(pending.begin(), pending.end(), ahead);
    std::size_t next_pending = 0;
    auto known_order = [&](const Item& a, const Item& b) { return ahead(b, a); };  // a heap: best on top
    std::make_heap(known.begin(), known.end(), known_order);
    // Evaluates the best pending attempts (a few at once, on every core; how many does not
    // change the result) and moves the successful ones to `known`.
    auto evaluate_pending = [&] {
      const std::size_t n = std::min<std::size_t>(4, pending.size() - next_pending);
      parallel_for(n, [&](std::size_t k) {
        const Task& t = tasks[pending[next_pending + k].insertion];
        const Model& m = *models[t.model];
        const int ti = pending[next_pending + k].insertion;
        results[ti] = try_insert(m, cand, *m.boards[t.pivot], t.sigma, s, caches[t.model], nullptr, &probes[ti]);
        probes[ti].part.clear();
        probes[ti].start.reset();
      });
      for (std::size_t k = 0; k < n; ++k) {
        Item it = pending[next_pending + k];
        if (!results[it.insertion]) continue;
        it.estimate = models[it.model]->area + results[it.insertion]->area;
        known.push_back(it);
        std::push_heap(known.begin(), known.end(), known_order);
      }
      next_pending += n;
    };
    std::vector<ModelPtr> next;
    std::vector<Trajectory::Check> checks;
    std::unordered_map<int, ModelPtr> committed;  // made ahead, by task index
    auto worst = [&] {
      double w = 1e300;
      for (const auto& n : next) w = std::min(w, n->area);
      return w;
    };
    for (;;) {
      s.budget.check(kConstruction);
      const bool full = static_cast<int>(next.size()) >= beam;
      const bool have_pending = next_pending < pending.size();
      if (known.empty() && !have_pending) break;
      if (have_pending && (known.empty() || !ahead(known.front(), pending[next_pending]))) {
        // Every child left is at most its bound: with the beam full and no bound above its worst,
        // the next child in order would end the step.
        if (full && pending[next_pending].estimate <= worst() + 1e-9 &&
            (known.empty() || known.front().estimate <= worst() + 1e-9))
          break;
        evaluate_pending();
        continue;
      }
      std::pop_heap(known.begin(), known.end(), known_order);
      const Item k = known.back();
      known.pop_back();
      if (full && k.estimate <= worst() + 1e-9) break;
      ModelPtr child;
      if (k.insertion == -1) child = models[k.model];
      else if (k.insertion == -2) child = with_first_board(*models[k.model], cand, s);
      else if (committed.count(k.insertion)) child = std::move(committed[k.insertion]);
      else {
        // Commits are pure: the child after this one, when it is sure to come next (ahead of
        // every pending bound), is committed beside it on the other core.
        const bool pair = !known.empty() && known.front().insertion >= 0 &&
                          (next_pending == pending.size() || ahead(known.front(), pending[next_pending]));
        const Item second = pair ? known.front() : k;
        ModelPtr other;
        parallel_for(pair ? 2 : 1, [&](std::size_t i) {
          const Item& it = i == 0 ? k : second;
          ModelPtr c = commit(*models[it.model], *results[it.insertion], cand.key, s, nullptr, &shadow_cache);
          (i == 0 ? child : other) = std::move(c);
        });
        if (pair) committed[second.insertion] = std::move(other);
      }
      if (!child) continue;
      const bool pruned = bound_of(child->area, child->used, step, cands, last_pos) < lower_bound - 1e-6;
      checks.push_back({child->area, child->used, pruned});
      if (pruned) continue;  // cannot beat the depth-first solution
      bool dup = false;
      for (const auto& n : next) dup = dup || (n->used == child->used && std::fabs(n->area - child->area) < 1e-6);
      if (dup) continue;
      next.push_back(std::move(child));
      std::stable_sort(next.begin(), next.end(), [](const ModelPtr& a, const ModelPtr& b) { return a->area > b->area + 1e-9; });
      if (static_cast<int>(next.size()) > beam) next.pop_back();
    }
    tr.checks.push_back(std::move(checks));
    if (next.empty()) {  // everything pruned: the lower bound's solution stands
      tr.ended = true;
      break;
    }
    models = std::move(next);
    if (models.front()->area > res.best->area) res.best = models.front();
    tr.states.push_back({models, res.best});
    if (o.progress && !o.progress("construction", double(step + 1) / seq.size()))
      throw Error(ExitCode::plan_failed, "planning cancelled");
  }
  return res;
}

}  // namespace crdbrd::detail
