// The planner pipeline: planes (§6.1, §6.3) -> slices (§4.1, §4.4) -> candidates scored by area and
// distance to the surface (§5, Fig. 10) -> beam search over insertion orders (§5, planner_search.cpp)
// -> the refill pass (§4.2) -> the Design. plan() runs it once; PlanSession (plan_session.cpp) runs
// it with caches that survive between plans.
#include "crdbrd/planner/planner.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <sstream>

#include "crdbrd/planner/error.hpp"
#include "crdbrd/planner/slicer.hpp"
#include "parallel.hpp"
#include "planner_internal.hpp"

namespace crdbrd {
namespace detail {
namespace {

/// The identity of a plane's slice: the plane's bits and what slicing depends on (the mesh is
/// fixed for a session and for a plan).
std::uint64_t slice_key(const Plane& plane, double gather_mm) {
  return Hasher().mix_u(plane_bits_key(plane)).mix_bits(gather_mm).h;
}

std::shared_ptr<SliceEntry> slice_plane(const Mesh& mesh, const Plane& plane, Vec3 center, const PlanOptions& o) {
  auto e = std::make_shared<SliceEntry>();
  e->frame = make_frame(plane, center);
  e->key = slice_key(plane, o.gather_mm);
  // Slices carry every mesh edge crossing; 0.02 mm is far below any cutter's kerf and removes
  // most of those vertices, which every later boolean pays for.
  const Region region = simplify(slice_mesh(mesh, e->frame, o.gather_mm, o.budget), kSliceTolerance_mm);
  o.budget.check(kSlicing);
  for (const auto& poly : region) {
    SliceEntry::Component c;
    c.region = {poly};
    c.area = area(c.region);
    e->components.push_back(std::move(c));
  }
  return e;
}

/// §5, Fig. 10: score = area weighted by the distance to the surface along the plane normal
/// (mean over samples of the nearer of front and back), so outer planes come first.
void score_component(SliceEntry::Component& c, const PlaneFrame& frame, const SurfaceDistance& dist, double diag,
                     const Budget& budget) {
  budget.check(kSlicing);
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
      const Vec3 p3 = frame.to_3d(p);
      const double f = dist.along(p3, frame.normal, diag), k = dist.along(p3, -frame.normal, diag);
      sum += std::min(f, k);
      ++n;
    }
  c.surface_distance = n ? sum / n : 0;
  c.score = c.area / (1 + c.surface_distance / (0.05 * diag));
  c.scored = true;
}

/// The slices of `planes` (from the session's cache where it has them) and the candidates: every
/// component of at least `min_area`, scored.
std::vector<Candidate> make_candidates(const Mesh& mesh, const std::vector<SamplePlane>& planes, const PlanOptions& o,
                                       double min_area, SessionCaches* caches,
                                       std::vector<std::shared_ptr<const SliceEntry>>& slices_out) {
  const BBox3 box = mesh.bounds();
  const Vec3 center = box.center();
  const double diag = norm(box.size());
  std::vector<std::shared_ptr<SliceEntry>> slices(planes.size());
  std::vector<std::size_t> missing;
  for (std::size_t i = 0; i < planes.size(); ++i) {
    if (caches)
      if (auto it = caches->slices.find(slice_key(planes[i].plane, o.gather_mm)); it != caches->slices.end()) {
        slices[i] = it->second;
        continue;
      }
    missing.push_back(i);
  }
  parallel_for(missing.size(), [&](std::size_t k) {
    slices[missing[k]] = slice_plane(mesh, planes[missing[k]].plane, center, o);
  });
  if (caches)
    for (std::size_t i : missing) caches->slices.emplace(slices[i]->key, slices[i]);

  std::vector<Candidate> out;
  std::vector<SliceEntry::Component*> comps;
  for (std::size_t i = 0; i < planes.size(); ++i)
    for (std::size_t k = 0; k < slices[i]->components.size(); ++k) {
      SliceEntry::Component& comp = slices[i]->components[k];
      if (comp.area < min_area) continue;
      Candidate c;
      c.index = static_cast<int>(out.size());
      c.plane_index = static_cast<int>(i);
      c.key = Hasher().mix_u(slices[i]->key).mix(static_cast<std::int64_t>(k)).h;
      c.plane_key = slices[i]->key;
      c.frame = slices[i]->frame;
      c.region = comp.region;
      c.area = comp.area;
      out.push_back(std::move(c));
      comps.push_back(&comp);
    }
  o.budget.check(kSlicing);
  std::vector<std::size_t> unscored;
  for (std::size_t i = 0; i < comps.size(); ++i)
    if (!comps[i]->scored) unscored.push_back(i);
  if (!unscored.empty()) {
    std::unique_ptr<SurfaceDistance> local;
    if (caches && !caches->distance) caches->distance = std::make_unique<SurfaceDistance>(mesh);
    if (!caches) local = std::make_unique<SurfaceDistance>(mesh);
    const SurfaceDistance& dist = caches ? *caches->distance : *local;
    parallel_for(unscored.size(), [&](std::size_t k) {
      const std::size_t i = unscored[k];
      score_component(*comps[i], out[i].frame, dist, diag, o.budget);
    });
  }
  for (std::size_t i = 0; i < comps.size(); ++i) {
    out[i].surface_distance = comps[i]->surface_distance;
    out[i].score = comps[i]->score;
  }
  slices_out.assign(slices.begin(), slices.end());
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
  if (o.first_plane >= 0) s << " --first-plane " << o.first_plane + 1;
  s << " --thickness " << o.thickness_mm << " --clearance " << o.clearance_mm << " --beam " << o.beam
    << " --clip " << (o.clip == ClipMode::exact ? "exact" : "half-space");
  if (o.gather_mm > 0) s << " --gather " << o.gather_mm;
  if (!o.refill) s << " --no-refill";
  return s.str();
}

/// A plane within a board thickness of an earlier one at nearly the same angle would only collide
/// with it (a grid plane next to a skeleton plane): the earlier one it duplicates, or -1.
int twin_among(const Plane& p, const std::vector<SamplePlane>& sampled, const std::vector<int>& kept, double t) {
  for (int qi : kept) {
    const Plane& q = sampled[qi].plane;
    const double c = dot(p.normal, q.normal);
    if (std::fabs(c) > std::cos(3.0 * 3.14159265358979323846 / 180) &&
        std::fabs(p.offset - (c > 0 ? 1 : -1) * q.offset) < t)
      return qi;
  }
  return -1;
}

std::vector<const Trajectory*> previous(const SessionCaches* caches, std::vector<Trajectory> SessionCaches::*which) {
  std::vector<const Trajectory*> out;
  if (caches)
    for (const auto& t : caches->*which) out.push_back(&t);
  return out;
}

}  // namespace

PlanRun run_plan(const Mesh& mesh, const PlanOptions& o, SessionCaches* caches) {
  if (!(o.thickness_mm > 0)) throw Error(ExitCode::usage, "--thickness must be > 0 mm");
  if (o.beam < 1) throw Error(ExitCode::usage, "--beam must be at least 1");
  if (o.clearance_mm <= -o.thickness_mm) throw Error(ExitCode::usage, "--clearance must be greater than -thickness");
  if (o.first_plane < -1 || o.first_plane >= static_cast<int>(o.manual_planes.size()))
    throw Error(ExitCode::usage, "--first-plane " + std::to_string(o.first_plane + 1) + ": there are " +
                                     std::to_string(o.manual_planes.size()) +
                                     " manual planes (--plane, then --planes-file); give 1.." +
                                     std::to_string(o.manual_planes.size()));
  const auto t0 = Clock::now();
  PlanRun run;
  PlanResult& result = run.result;
  Settings& s = run.settings;
  s.t = o.thickness_mm;
  s.gap = std::max(0.0, o.clearance_mm) * 0.5;
  s.min_feature = std::max(1.0, 0.5 * o.thickness_mm);
  s.min_area = o.min_piece_area_mm2 > 0 ? o.min_piece_area_mm2 : 4 * o.thickness_mm * o.thickness_mm;
  s.jp = {o.thickness_mm, o.clearance_mm, o.min_connection_mm > 0 ? o.min_connection_mm : 2 * o.thickness_mm};
  s.mode = o.clip;
  s.budget = o.budget;

  std::vector<SamplePlane>& sampled = run.sampled;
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
  if (caches && o.grid.any()) {
    const auto key = std::make_tuple(o.grid.x, o.grid.y, o.grid.z);
    auto it = caches->grids.find(key);
    if (it == caches->grids.end()) it = caches->grids.emplace(key, grid_planes(mesh, o.grid, kGridPhaseSamples, o.budget)).first;
    for (const auto& p : it->second) sampled.push_back(p);
  } else {
    for (auto& p : grid_planes(mesh, o.grid, kGridPhaseSamples, o.budget)) sampled.push_back(std::move(p));
  }
  const int first_manual = static_cast<int>(sampled.size());
  for (const auto& p : o.manual_planes) sampled.push_back({p, "manual"});
  std::vector<SamplePlane> planes;
  std::vector<int> kept;
  for (std::size_t i = 0; i < sampled.size(); ++i) {
    const int twin = twin_among(sampled[i].plane, sampled, kept, o.thickness_mm);
    run.twin_of.push_back(twin);
    if (twin >= 0) continue;
    kept.push_back(static_cast<int>(i));
    planes.push_back(sampled[i]);
  }
  run.sampled_of_kept = kept;
  if (planes.empty()) throw Error(ExitCode::usage, "no planes: give --grid N, --planes quality:N and/or --plane nx,ny,nz,d");
  int first_kept = -1;
  if (o.first_plane >= 0) {
    const int si = first_manual + o.first_plane;
    if (run.twin_of[si] >= 0)
      throw Error(ExitCode::usage, "--first-plane " + std::to_string(o.first_plane + 1) +
                                       ": that plane lies within a board thickness of an earlier plane at nearly the "
                                       "same angle and is not planned; choose another plane or move it");
    first_kept = static_cast<int>(std::find(kept.begin(), kept.end(), si) - kept.begin());
  }
  result.planes = planes.size();
  const auto t1 = Clock::now();
  result.timings.sampling_s = std::chrono::duration<double>(t1 - t0).count();

  std::vector<Candidate>& cands = run.cands;
  cands = make_candidates(mesh, planes, o, s.min_area, caches, run.slices);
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
  bool forced_first = false;
  if (first_kept >= 0) {
    // The first plane's largest candidate goes first, and every model starts with it.
    int largest = -1;
    for (const auto& c : cands)
      if (c.plane_index == first_kept && (largest < 0 || c.area > cands[largest].area)) largest = c.index;
    if (largest < 0)
      throw Error(ExitCode::usage, "--first-plane " + std::to_string(o.first_plane + 1) +
                                       ": that plane cuts the mesh in no piece of at least " +
                                       std::to_string(static_cast<long>(std::ceil(s.min_area))) +
                                       " mm²; choose a plane through the mesh");
    order.erase(std::remove(order.begin(), order.end(), largest), order.end());
    order.insert(order.begin(), largest);
    forced_first = true;
  }

  ShadowCache local_cache;
  ShadowCache* shadow_cache = &local_cache;
  if (caches) {
    // Footprints depend on the thickness and the clearance: a session drops them when those
    // change, and when they take too much memory (entries in use are never dropped mid-plan).
    const std::uint64_t tag = Hasher().mix_bits(s.t).mix_bits(s.gap).h;
    if (caches->shadow_settings != tag || caches->shadows.bytes() > (std::size_t{512} << 20)) caches->shadows.clear();
    caches->shadow_settings = tag;
    shadow_cache = &caches->shadows;
  }
  double lower_bound = 0;
  // Reuse figures: what the searches took over (depth-first, beam, refill).
  auto count = [&](const SearchResult& r) {
    run.reused_steps += r.reused_steps;
    run.total_steps += r.total_steps;
  };
  if (beam > 1) {  // the depth-first solution bounds the beam search
    SearchResult df = search(cands, order, 1, *shadow_cache, 0, s, o, nullptr, 2, forced_first,
                             previous(caches, &SessionCaches::depth_first));
    lower_bound = df.best->area;
    count(df);
    run.depth_first = std::move(df.trajectory);
  }
  SearchResult sr = search(cands, order, beam, *shadow_cache, lower_bound, s, o, nullptr, 2, forced_first,
                           previous(caches, &SessionCaches::beam));
  count(sr);
  run.beam = sr.trajectory;
  ModelPtr best = sr.best;
  run.slice_candidates = cands.size();
  if (o.refill) {
    // §4.2: "we split p in parts and insert the parts separately". What a piece lost to clipping
    // can still go in as pieces of their own, with their own pivots and directions: its
    // leftover parts become candidates of a last, greedy pass (largest first).
    std::unordered_map<std::uint64_t, int> by_key;
    for (const auto& c : cands) by_key.emplace(c.key, c.index);
    std::vector<int> parts;
    for (std::size_t bi = 0; bi < best->boards.size(); ++bi) {
      s.budget.check(kConstruction);
      const Board& b = *best->boards[bi];
      const Candidate base = cands[by_key.at(best->keys[bi])];
      const Region left = difference(base.region, b.material);
      for (std::size_t k = 0; k < left.size(); ++k) {
        Candidate part = base;
        part.region = {left[k]};
        part.area = area(part.region);
        // Not the strips the piece's own slits left (a partner sits there) nor other slivers.
        if (part.area < 4 * s.min_area) continue;
        if (offset(part.region, -0.5 * (std::max(s.t, s.min_feature) + std::max(0.0, s.jp.clearance_mm)) - 0.05).empty())
          continue;
        part.index = static_cast<int>(cands.size());
        part.key = Hasher().mix_u(base.key).mix_u(b.version).mix(static_cast<std::int64_t>(k)).h;
        parts.push_back(part.index);
        cands.push_back(std::move(part));
      }
    }
    std::stable_sort(parts.begin(), parts.end(), [&](int a, int b) { return cands[a].area > cands[b].area; });
    if (!parts.empty()) {
      SearchResult filled = search(cands, parts, 1, *shadow_cache, 0, s, o, best, 1, false,
                                   previous(caches, &SessionCaches::refill));
      count(filled);
      run.refill = filled.trajectory;
      if (filled.best->area > best->area) best = filled.best;
    }
  }
  run.best = best;
  result.timings.construction_s = seconds_since(t2);

  std::unordered_map<std::uint64_t, int> by_key;
  for (const auto& c : cands) by_key.emplace(c.key, c.index);
  Design& d = result.design;
  d.thickness_mm = o.thickness_mm;
  d.clearance_mm = o.clearance_mm;
  d.min_connection_mm = s.jp.min_connection_mm;
  d.gather_mm = o.gather_mm;
  d.options_summary = options_summary(o);
  for (const auto& p : planes) d.planes.push_back(p.plane);
  d.first_plane = first_kept;
  for (std::size_t i = 0; i < run.slice_candidates; ++i) d.candidate_area_mm2 += cands[i].area;
  int step = 0;
  for (std::size_t bi = 0; bi < best->boards.size(); ++bi) {
    const Board& b = *best->boards[bi];
    const Candidate& c = cands[by_key.at(best->keys[bi])];
    Piece p;
    p.id = b.id;
    p.step = ++step;
    p.pivot = b.pivot;
    p.frame = b.frame;
    p.direction = b.direction;
    p.outline = b.material.at(0).outer;
    p.holes = b.material.at(0).holes;
    p.slits = b.slits;
    p.plane_index = c.plane_index;
    p.area_mm2 = area(b.material);
    p.candidate_area_mm2 = c.area;
    d.inserted_area_mm2 += p.area_mm2;
    d.pieces.push_back(std::move(p));
  }
  if (d.pieces.empty()) throw Error(ExitCode::plan_failed, "no piece could be inserted");
  result.timings.total_s = seconds_since(t0);
  return run;
}

}  // namespace detail

PlanResult plan(const Mesh& mesh, const PlanOptions& o) { return std::move(detail::run_plan(mesh, o, nullptr).result); }

}  // namespace crdbrd
