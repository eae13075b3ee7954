/// \file nest_overlap.cpp
/// Overlap minimisation on a strip: the strip shortened slice by slice, the parts separated again
/// each time (the separation itself: nest_separate.hpp).
#include <algorithm>
#include <limits>

#include "nest_separate.hpp"

namespace crdbrd::layout::nest_detail {

// Overlap minimisation on a strip of fixed length (the scheme of Egeblad, Imamichi and, most
// directly, Gardeyn & Wauters' sparrow): the strip is shortened by removing a thin vertical slice
// at a random x (parts right of it move left), then the overlap is driven back to zero by moving
// one overlapping part at a time to the position of least weighted loss (sampled over the strip
// and around the part, the best few refined by coordinate descent, over its allowed rotations);
// pairs that stay overlapping weigh more and more (guided local search).
//  - Loss of an overlapping pair: (penetration depth + 1 % of the larger diameter) times the
//    geometric mean of the two parts' sizes (sqrt of area): a tiny overlap is never free, and an
//    overlap with a large part costs more than one with a small part that can move away.
//  - Exploration (the first kExploreShare of the budget): after a success the strip shrinks by
//    kExploreStep; a failed separation is kept in a pool of infeasible layouts of that length, and
//    the search goes on from one of them (biased to the least loss), disrupted by two large parts
//    of different shapes trading places (the parts lying on them move along). It never gives the
//    length back.
//  - Compression (the rest): from the shortest feasible layout, slices from kCompressFrom down to
//    kCompressTo of the length over the remaining budget; a failure goes back to that layout.
// Only a layout with no overlap at all (exact test on the NFPs) is ever returned.
Layout Nester::compress(const Layout& start, long budget, Clock::time_point deadline,
                        std::uint64_t seed, int workers, int threads, long& used) {
  used = 0;
  const std::size_t n = items_.size();
  State cur(n);
  std::vector<char> have(n, 0);
  for (const auto* list : {&start.placed, &start.deferred})
    for (const Placed& p : *list)
      if (p.sheet >= 0) cur[std::size_t(p.item)] = {p.orient, 0, p.x, p.y}, have[std::size_t(p.item)] = 1;
  for (std::size_t i = 0; i < n; ++i)
    if (!have[i]) return start;
  const auto t_start = Clock::now();
  std::vector<Slot> slots(n);
  for (std::size_t i = 0; i < n; ++i) slots[i] = {int(i), item_orients_[i], item_area_[i], false, -1};
  auto strip_bin = [&](cInt len) { return Rect{margin_, len, margin_, H_ - margin_}; };
  Separator sep(*this, std::move(slots), {strip_bin(0)}, seed, workers, threads);
  auto set_len = [&](cInt len) { sep.bins()[0] = strip_bin(len); };
  auto right = [&](const State& s) { return sep.right(s); };
  std::mt19937_64& rng = sep.rng();
  // s shortened from length L to len: a slice [cut, cut + L - len) removed at a random x.
  auto shrink = [&](const State& from, cInt L, cInt len) {
    State s = from;
    const cInt cut = rint(rng, 0, len);
    set_len(len);
    for (Spot& p : s) {
      const Orient& ori = orients_[std::size_t(p.o)];
      if (p.x + (ori.box.minx + ori.box.maxx) / 2 > cut) p.x -= L - len;
      sep.clamp_in(p);
    }
    return s;
  };
  auto spent = [&] { return used + sep.used(); };

  cInt L = right(cur);
  State best_state = cur;
  cInt best_L = L;
  const long explore_budget = long(double(budget) * kExploreShare);
  const Clock::time_point explore_until = t_start + std::chrono::duration_cast<Clock::duration>((deadline - t_start) * kExploreShare);
  auto out_of_budget = [&](long limit, Clock::time_point until) { return spent() >= limit || Clock::now() > until; };
  // Exploration.
  {
    struct Failed {
      State s;
      double loss;
    };
    std::vector<Failed> pool;
    cInt len = cInt(double(L) * (1 - kExploreStep));
    Work m;
    State& s = m.s;
    s = shrink(cur, L, len);
    sep.reset_weights();
    while (!out_of_budget(explore_budget, explore_until)) {
      const bool ok = sep.separate(m, kExploreNoImprove, kExploreStrikes, explore_budget, explore_until);
      if (ok) {
        cur = s;
        L = right(cur);
        best_state = cur, best_L = L;
        pool.clear();
        len = cInt(double(L) * (1 - kExploreStep));
        s = shrink(cur, L, len);
        sep.reset_weights();
        continue;
      }
      sep.recompute_all(m);
      const double l = sep.total(m);
      auto at = std::find_if(pool.begin(), pool.end(), [&](const Failed& f) { return l < f.loss; });
      pool.insert(at, {s, l});
      if (pool.size() > kPool) pool.pop_back();
      std::normal_distribution<double> spread(0.0, kPoolSpread);
      const double u = std::min(0.999, std::abs(spread(rng)));
      s = pool[std::size_t(u * double(pool.size()))].s;
      sep.disrupt(s);
    }
  }
  // Compression.
  {
    const auto t0 = Clock::now();
    const long used0 = spent();
    while (!out_of_budget(budget, deadline)) {
      const double tf = std::chrono::duration<double>(Clock::now() - t0).count() /
                        std::max(1e-9, std::chrono::duration<double>(deadline - t0).count());
      const double ef = double(spent() - used0) / std::max(1.0, double(budget - used0));
      const double r = kCompressFrom + (kCompressTo - kCompressFrom) * std::clamp(std::max(tf, ef), 0.0, 1.0);
      const cInt len = cInt(double(best_L) * (1 - r));
      if (len >= best_L) break;
      Work m;
      m.s = shrink(best_state, best_L, len);
      sep.reset_weights();
      if (sep.separate(m, kCompressNoImprove, kCompressStrikes, budget, deadline)) {
        best_state = m.s;
        best_L = right(m.s);
      }
    }
  }
  used = spent();
  // Exact check before handing it out.
  set_len(best_L);
  if (!sep.feasible(best_state)) return start;
  Layout out = start;
  out.placed.clear();
  out.deferred.clear();
  for (std::size_t i = 0; i < n; ++i)
    out.placed.push_back({int(i), best_state[i].o, 0, best_state[i].x, best_state[i].y});
  out.score.sheets = 1;
  out.score.a = 0;
  out.score.b = double(right(best_state));
  out.valid = true;
  return out;
}

}  // namespace crdbrd::layout::nest_detail
