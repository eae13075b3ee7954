// PlanSession (issue 19): the planner pipeline of planner.cpp run with caches that survive between
// plans, the per-plane report, and the explanation of what a plane lost.
#include "crdbrd/planner/plan_session.hpp"

#include <algorithm>
#include <unordered_map>
#include <unordered_set>

#include "crdbrd/planner/error.hpp"
#include "planner_internal.hpp"

namespace crdbrd {

const char* refusal_name(Refusal r) {
  switch (r) {
    case Refusal::none: return "none";
    case Refusal::no_slice: return "no_slice";
    case Refusal::too_small: return "too_small";
    case Refusal::twin: return "twin";
    case Refusal::no_pivot: return "no_pivot";
    case Refusal::blocked: return "blocked";
    case Refusal::severs_board: return "severs_board";
    case Refusal::sliver: return "sliver";
    case Refusal::loosens_joint: return "loosens_joint";
  }
  return "none";
}

std::string refusal_text(Refusal r) {
  switch (r) {
    case Refusal::none: return "This slice is in the design.";
    case Refusal::no_slice: return "The plane does not cut the mesh: move it through the model.";
    case Refusal::too_small:
      return "What would be left of this slice is smaller than the minimal piece area: move the plane to where the "
             "model is wider, or use thinner boards.";
    case Refusal::twin:
      return "The plane lies within a board thickness of an earlier plane at nearly the same angle, so only the "
             "earlier one is planned: move or rotate it.";
    case Refusal::no_pivot:
      return "No placed board crosses this slice at 30 degrees or more with enough overlap for a joint: add a "
             "crossing plane through it or rotate this one.";
    case Refusal::blocked:
      return "Earlier boards fill every sliding path into this slice: move the plane, or make it the first plane.";
    case Refusal::severs_board:
      return "The slit this piece needs in the board it joins would cut that board apart or leave a thin neck: move "
             "the plane away from the narrow part.";
    case Refusal::sliver:
      return "After clipping, only slivers thinner than the minimal feature would be left of this slice.";
    case Refusal::loosens_joint:
      return "A slit would cut away the material that holds an existing joint: move the plane a few millimetres.";
  }
  return "";
}

namespace {

using detail::Candidate;
using detail::Model;
using detail::ModelPtr;

/// How far an attempt got: the refusal reached last in try_insert/commit is the most telling.
int rank(Refusal r) {
  switch (r) {
    case Refusal::no_pivot: return 1;
    case Refusal::blocked: return 2;
    case Refusal::sliver: return 3;
    case Refusal::too_small: return 4;
    case Refusal::loosens_joint: return 5;
    case Refusal::severs_board: return 6;
    default: return 0;
  }
}

}  // namespace

struct PlanSession::Impl {
  Mesh mesh;
  detail::SessionCaches caches;
  std::optional<detail::PlanRun> last;
  SessionPlan last_plan;

  /// Replays every insertion attempt of `cand` into `m`: Refusal::none when one would succeed,
  /// else the most telling reason.
  Refusal replay(const Candidate& cand, const Model& m, const detail::Settings& s) {
    if (m.boards.empty()) return Refusal::none;
    const detail::AttemptCache cache = detail::make_cache(m, cand, s, caches.shadows);
    Refusal best = Refusal::no_pivot;
    for (const auto& q : m.boards)
      for (double sigma : {1.0, -1.0}) {
        Refusal why = Refusal::none;
        auto ins = detail::try_insert(m, cand, *q, sigma, s, cache, &why);
        if (ins && detail::commit(m, *ins, cand.key, s, &why)) return Refusal::none;
        if (rank(why) > rank(best)) best = why;
      }
    return best;
  }
};

PlanSession::PlanSession(Mesh mesh) : impl_(std::make_unique<Impl>()) { impl_->mesh = std::move(mesh); }
PlanSession::~PlanSession() = default;
const Mesh& PlanSession::mesh() const { return impl_->mesh; }

SessionPlan PlanSession::plan(const PlanOptions& options) {
  const auto t0 = detail::Clock::now();
  detail::PlanRun run = detail::run_plan(impl_->mesh, options, &impl_->caches);
  detail::SessionCaches& caches = impl_->caches;

  SessionPlan out;
  out.result = run.result;
  out.reused_steps = run.reused_steps;
  out.total_steps = run.total_steps;
  const Design& d = out.result.design;
  const Model& best = *run.best;
  std::unordered_map<std::uint64_t, int> by_key;
  for (const auto& c : run.cands) by_key.emplace(c.key, c.index);

  out.planes.resize(run.sampled.size());
  std::vector<int> kept_of_sampled(run.sampled.size(), -1);
  for (std::size_t k = 0; k < run.sampled_of_kept.size(); ++k) kept_of_sampled[run.sampled_of_kept[k]] = static_cast<int>(k);
  for (std::size_t i = 0; i < run.sampled.size(); ++i) out.planes[i].twin_of = run.twin_of[i];
  for (std::size_t i = 0; i < run.slice_candidates; ++i) {
    PlaneReport& r = out.planes[run.sampled_of_kept[run.cands[i].plane_index]];
    ++r.candidates;
    r.candidate_area_mm2 += run.cands[i].area;
  }
  for (std::size_t j = 0; j < d.pieces.size(); ++j) {
    const Piece& p = d.pieces[j];
    const int sampled = run.sampled_of_kept[p.plane_index];
    out.piece_plane.push_back(sampled);
    ++out.planes[sampled].pieces;
    out.planes[sampled].kept_area_mm2 += p.area_mm2;
    const Candidate& c = run.cands[by_key.at(best.keys[j])];
    out.clipped.push_back(difference(c.region, best.boards[j]->material));
  }
  for (std::size_t i = 0; i < run.slice_candidates; ++i) {
    const Candidate& c = run.cands[i];
    if (best.uses(c.key)) continue;
    out.unplaced.push_back({run.sampled_of_kept[c.plane_index], c.frame, c.region, c.area});
  }

  // The new course of the searches replaces the old; slices of planes long gone are dropped.
  auto keep = [](std::vector<detail::Trajectory>& list, detail::Trajectory t) {
    list.insert(list.begin(), std::move(t));
    if (list.size() > detail::SessionCaches::kKeptTrajectories) list.pop_back();
  };
  keep(caches.depth_first, std::move(run.depth_first));
  keep(caches.beam, std::move(run.beam));
  keep(caches.refill, std::move(run.refill));
  if (caches.slices.size() > 512) {
    std::unordered_set<std::uint64_t> live;
    for (const auto& s : run.slices) live.insert(s->key);
    for (auto it = caches.slices.begin(); it != caches.slices.end();)
      it = live.count(it->first) ? std::next(it) : caches.slices.erase(it);
  }
  out.seconds = detail::seconds_since(t0);
  impl_->last = std::move(run);
  impl_->last_plan = out;
  return out;
}

Explanation PlanSession::explain(int plane) const {
  Explanation ex;
  Impl& im = *impl_;
  if (!im.last || plane < 0 || plane >= static_cast<int>(im.last->sampled.size())) return ex;
  const detail::PlanRun& run = *im.last;
  detail::Settings s = run.settings;
  s.budget = Budget();  // the plan's time limit does not apply to its explanation
  if (run.twin_of[plane] >= 0) {
    ex.refused.push_back({0, Refusal::twin, refusal_text(Refusal::twin)});
    return ex;
  }
  const int kept = static_cast<int>(std::find(run.sampled_of_kept.begin(), run.sampled_of_kept.end(), plane) -
                                    run.sampled_of_kept.begin());
  const detail::SliceEntry& slice = *run.slices[kept];
  if (slice.components.empty()) {
    ex.refused.push_back({0, Refusal::no_slice, refusal_text(Refusal::no_slice)});
    return ex;
  }
  const Model& best = *run.best;
  const Design& d = im.last_plan.result.design;

  // Pieces that lost area, and the earlier pieces whose sliding paths took it.
  for (std::size_t j = 0; j < d.pieces.size(); ++j) {
    if (d.pieces[j].plane_index != kept) continue;
    const Region& lost = im.last_plan.clipped[j];
    const double lost_area = area(lost);
    if (lost_area < 0.01) continue;
    Explanation::Clip clip{d.pieces[j].id, lost_area, {}};
    const Board& b = *best.boards[j];
    if (b.direction) {
      for (std::size_t e = 0; e < j; ++e) {
        const Region fp = footprint(*best.boards[e], b.frame, s.t, s.gap);
        if (fp.empty()) continue;
        const Vec2 at = fp[0].outer[0];
        const double reach = 2 * region_radius(lost, at) + region_radius(fp, at) + 1;
        if (area(intersection(lost, sweep_shadow(fp, *b.direction, reach))) > 0.01)
          clip.blocked_by.push_back(best.boards[e]->id);
      }
    }
    ex.pieces.push_back(std::move(clip));
  }

  // Candidates not in the design: replay their insertion where the search last tried it (the
  // final model's ancestor at that step), then into the final model.
  const detail::Trajectory& tr = im.caches.beam.front();
  auto ancestor_at_last_try = [&](std::uint64_t key) -> ModelPtr {
    for (std::size_t k = std::min(tr.seq.size(), tr.states.size()); k-- > 0;) {
      if (tr.seq[k] != key) continue;
      for (const auto& m : tr.states[k].models)
        if (m->keys.size() <= best.keys.size() && std::equal(m->keys.begin(), m->keys.end(), best.keys.begin()))
          return m;
    }
    return nullptr;
  };
  for (std::size_t i = 0; i < run.slice_candidates; ++i) {
    const Candidate& c = run.cands[i];
    if (c.plane_index != kept || best.uses(c.key)) continue;
    Refusal reason = Refusal::none;
    if (ModelPtr m = ancestor_at_last_try(c.key)) reason = im.replay(c, *m, s);
    if (reason == Refusal::none) reason = im.replay(c, best, s);
    if (reason == Refusal::none)
      ex.refused.push_back({c.area, Refusal::blocked,
                            "It would fit, but the search kept designs without it: they hold more area than it adds "
                            "(it would clip or block larger pieces); make it the first plane to force it in."});
    else
      ex.refused.push_back({c.area, reason, refusal_text(reason)});
  }
  for (const auto& comp : slice.components)
    if (comp.area < s.min_area) ex.refused.push_back({comp.area, Refusal::too_small, refusal_text(Refusal::too_small)});
  return ex;
}

}  // namespace crdbrd
