/// \file nest_bins.cpp
/// Sheet packing by overlap minimisation and the compaction of a sheet (see nest_bins.hpp).
#include "nest_bins.hpp"

#include <algorithm>
#include <limits>
#include <numeric>
#include <cstdio>
#include <cstdlib>

#include "nest_separate.hpp"

namespace crdbrd::layout::nest_detail {

namespace {

constexpr double kCompactStep0 = 0.02, kCompactStepMin = 0.0005;  // slices, share of the extent
// pack_onto's strip: first slice (share of the sheet's usable width), growth after a success,
// failed separations before the slice halves, and its least size.
constexpr double kStripStep0 = 0.01, kStripGrow = 1.0, kStripStepMin = 0.001;
constexpr int kStripFailures = 6;

// The widest nesting box of any orient: the gap between sheets laid side by side.
cInt widest_orient(const Nester& nester) {
  cInt w = 0;
  for (std::size_t i = 0; i < nester.items(); ++i)
    for (int o : nester.item_orients(int(i))) w = std::max(w, nester.orient(o).nbox.maxx - nester.orient(o).nbox.minx);
  return w;
}

double box_area(const Box& b) { return double(b.maxx - b.minx) * double(b.maxy - b.miny); }

}  // namespace

// Drives the overlap of m to zero and, with a strip bin sb, its right edge down to `target`
// slice by slice (see pack_onto); false if the budget runs out first.
bool squeeze(Nester& nester, Separator& sep, Work& m, int sb, cInt target, Budget& budget, bool may_disrupt) {
  cInt L = sb >= 0 ? sep.bins()[std::size_t(sb)].x1 : 0;
  struct Failed {
    State s;
    double loss;
  };
  std::vector<Failed> pool;
  sep.reset_weights();
  bool ok = false;
  const long base = budget.used;
  const long limit = budget.limit - base;
  long tries = 0;  // every try counts, moves or not
  // The strip's shrink: a slice of the strip bin removed at a random x (the parts right of it
  // move left), from `L` to `len`; the step adapts (grows on success, halves after failures).
  const cInt W = sb >= 0 ? target - sep.bins()[std::size_t(sb)].x0 : 0;
  cInt step = std::max<cInt>(1, cInt(double(W) * kStripStep0));
  State feasible_s = m.s;
  cInt feasible_L = L;
  int failures = 0;
  auto shrink_to = [&](State& st, cInt from_len, cInt len) {
    Rect& bin = sep.bins()[std::size_t(sb)];
    bin.x1 = len;
    const cInt cut = rint(sep.rng(), bin.x0, len);
    for (Spot& q : st) {
      if (q.b != sb || sep.slot(std::size_t(&q - st.data())).fixed) continue;
      const Orient& o = nester.orient(q.o);
      if (q.x + (o.box.minx + o.box.maxx) / 2 > cut) q.x -= from_len - len;
      sep.clamp_in(q);
    }
  };
  if (sb >= 0 && L > target) {
    L = feasible_L;
    const cInt len = std::max(target, L - step);
    shrink_to(m.s, L, len);
    L = len;
  }
  for (; base + sep.used() + tries < budget.limit && Clock::now() <= budget.until; ++tries) {
    if (sep.separate(m, kExploreNoImprove, kExploreStrikes, limit - tries, budget.until) && sep.feasible(m.s)) {
      if (sb < 0 || sep.right(m.s, sb) <= target) {
        ok = true;
        break;
      }
      // The strip is shorter: keep it, shorten it again.
      if (std::getenv("CRDBRD_NEST_DEBUG"))
        std::fprintf(stderr, "  strip %.1f mm over, step %.1f mm, %ld moves\n", double(sep.right(m.s, sb) - target) / nester.scale(),
                     double(step) / nester.scale(), sep.used());
      feasible_s = m.s;
      feasible_L = std::max(target, sep.right(m.s, sb));
      failures = 0;
      pool.clear();
      step = std::max<cInt>(1, cInt(double(step) * kStripGrow));
      const cInt len = std::max(target, feasible_L - step);
      sep.bins()[std::size_t(sb)].x1 = feasible_L;
      shrink_to(m.s, feasible_L, len);
      L = len;
      sep.reset_weights();
      continue;
    }
    if (sb >= 0 && ++failures >= kStripFailures && step > std::max<cInt>(1, cInt(double(W) * kStripStepMin))) {
      // Too long a step: back to the last feasible strip, half the step.
      step = std::max<cInt>(1, step / 2);
      failures = 0;
      pool.clear();
      m.s = feasible_s;
      sep.bins()[std::size_t(sb)].x1 = feasible_L;
      const cInt len = std::max(target, feasible_L - step);
      shrink_to(m.s, feasible_L, len);
      L = len;
      sep.reset_weights();
      continue;
    }
    sep.recompute_all(m);
    const double l = sep.total(m);
    auto at = std::find_if(pool.begin(), pool.end(), [&](const Failed& f) { return l < f.loss; });
    pool.insert(at, {m.s, l});
    if (pool.size() > kPool) pool.pop_back();
    std::normal_distribution<double> spread(0.0, kPoolSpread);
    const double u = std::min(0.999, std::abs(spread(sep.rng())));
    m.s = pool[std::size_t(u * double(pool.size()))].s;
    if (may_disrupt) sep.disrupt(m.s);
  }
  budget.used = base + sep.used() + tries;
  return ok;
}

bool pack_onto(Nester& nester, const std::vector<int>& kinds, const Packing& from, const std::vector<int>* home,
               Budget& budget, std::uint64_t seed, int threads, Packing& out) {
  const auto& K = nester.kinds();
  const std::size_t n = nester.items(), B = kinds.size();
  if (B == 0) return false;
  // Each sheet kept takes the fullest unmatched sheet of its kind in the start.
  std::vector<double> full(from.kinds.size(), 0);
  for (const Placed& p : from.placed)
    if (p.sheet >= 0) full[std::size_t(p.sheet)] += nester.item_area(p.item);
  std::vector<int> bin_of(from.kinds.size(), -1), sheet_of(B, -1);
  if (!home)
    for (std::size_t b = 0; b < B; ++b) {
      int pick = -1;
      for (std::size_t t = 0; t < from.kinds.size(); ++t)
        if (bin_of[t] < 0 && from.kinds[t] == kinds[b] && (pick < 0 || full[t] > full[std::size_t(pick)])) pick = int(t);
      if (pick >= 0) bin_of[std::size_t(pick)] = int(b), sheet_of[b] = pick;
    }
  // The strip bin (not with home): the parts of the sheets not kept, laid side by side after
  // those of its own sheet, form a strip that is then shortened until it fits the sheet. It is
  // an unmatched bin if there is one, else the one kept with the least-filled sheet; it comes
  // last on the x axis so the strip meets no other bin.
  int sb = -1;
  if (!home) {
    for (std::size_t b = 0; b < B && sb < 0; ++b)
      if (sheet_of[b] < 0) sb = int(b);
    if (sb < 0)
      for (std::size_t b = 0; b < B; ++b)
        if (sb < 0 || full[std::size_t(sheet_of[b])] < full[std::size_t(sheet_of[std::size_t(sb)])]) sb = int(b);
  }
  // The sheets side by side on one x axis, the widest part apart (the strip bin last).
  const cInt gap = widest_orient(nester) + 8 * kEps;
  std::vector<cInt> X(B);
  std::vector<Rect> rects(B);
  {
    cInt x = 0;
    for (std::size_t pass = 0; pass < 2; ++pass)
      for (std::size_t b = 0; b < B; ++b) {
        if ((int(b) == sb) != (pass == 1)) continue;
        const Kind& k = K[std::size_t(kinds[b])];
        X[b] = x;
        rects[b] = {X[b] + k.usable.x0, X[b] + k.usable.x1, k.usable.y0, k.usable.y1};
        x += k.w + gap;
      }
  }
  std::vector<Slot> slots(n);
  State s(n);
  for (std::size_t i = 0; i < n; ++i)
    slots[i] = {int(i), nester.item_orients(int(i)), nester.item_area(int(i)), false, home ? (*home)[i] : -1};
  for (std::size_t b = 0; b < B; ++b)
    for (const Placed& k : K[std::size_t(kinds[b])].keep_out) {
      slots.push_back({-1, {k.orient}, box_area(nester.orient(k.orient).box), true, int(b)});
      s.push_back({k.orient, int(b), X[b], 0});
    }
  std::vector<std::size_t> insert;
  {
    // Offsets of the sheets that go into the strip: its own sheet first, then the others in order.
    std::vector<cInt> strip_at(from.kinds.size(), -1);
    cInt ox = 0;
    if (sb >= 0 && sheet_of[std::size_t(sb)] >= 0) {
      strip_at[std::size_t(sheet_of[std::size_t(sb)])] = 0;
      ox = K[std::size_t(from.kinds[std::size_t(sheet_of[std::size_t(sb)])])].w;
    }
    if (sb >= 0)
      for (std::size_t t = 0; t < from.kinds.size(); ++t)
        if (bin_of[t] < 0) strip_at[t] = ox, ox += K[std::size_t(from.kinds[t])].w;
    for (std::size_t i = 0; i < n; ++i) {
      const Placed& p = from.placed[i];
      const int t = p.sheet;
      if (t >= 0 && sb >= 0 && strip_at[std::size_t(t)] >= 0) {
        s[i] = {p.orient, sb, X[std::size_t(sb)] + strip_at[std::size_t(t)] + p.x, p.y};
      } else if (t >= 0 && bin_of[std::size_t(t)] >= 0) {
        const int b = bin_of[std::size_t(t)];
        s[i] = {p.orient, b, X[std::size_t(b)] + p.x, p.y};
      } else {
        insert.push_back(i);
      }
    }
  }
  Separator sep(nester, std::move(slots), std::move(rects), seed, kWorkers, threads);
  Work m;
  m.rng.seed(mix(seed + 3));
  m.s = s;
  // Parts with no place yet (home: all) start at random places on their sheet; then, largest
  // first, each moves to its place of least overlap.
  std::stable_sort(insert.begin(), insert.end(),
                   [&](std::size_t a, std::size_t b) { return nester.item_area(int(a)) > nester.item_area(int(b)); });
  for (std::size_t i : insert) {
    const Slot& sl = sep.slot(i);
    Spot& p = m.s[i];
    p.o = sl.orients[m.rng() % sl.orients.size()];
    p.b = sl.home >= 0 ? sl.home : int(m.rng() % B);
    const auto [x0, x1] = sep.xr(p.o, p.b);
    const auto [y0, y1] = sep.yr(p.o, p.b);
    p.x = rint(m.rng, x0, x1);
    p.y = rint(m.rng, y0, y1);
  }
  // The strip: its right edge where its parts end; the target: the sheet's usable right edge.
  cInt target = 0;
  if (sb >= 0) {
    target = sep.bins()[std::size_t(sb)].x1;
    sep.bins()[std::size_t(sb)].x1 = std::max(target, sep.right(m.s, sb));
  }
  for (Spot& p : m.s) sep.clamp_in(p);
  sep.recompute_all(m);
  sep.index_all(m);
  for (std::size_t i : insert) sep.move_item(m, i);
  const bool ok = squeeze(nester, sep, m, sb, target, budget, !home);
  if (!ok) return false;
  if (sb >= 0) sep.bins()[std::size_t(sb)].x1 = target;
  if (!sep.feasible(m.s)) return false;
  // The result; sheets left empty are dropped.
  std::vector<int> count(B, 0);
  for (std::size_t i = 0; i < n; ++i) ++count[std::size_t(m.s[i].b)];
  std::vector<int> renumber(B, -1);
  out.kinds.clear();
  for (std::size_t b = 0; b < B; ++b)
    if (count[b] > 0) renumber[b] = int(out.kinds.size()), out.kinds.push_back(kinds[b]);
  out.placed.assign(n, Placed{});
  for (std::size_t i = 0; i < n; ++i) {
    const Spot& p = m.s[i];
    out.placed[i] = {int(i), p.o, renumber[std::size_t(p.b)], p.x - X[std::size_t(p.b)], p.y};
  }
  return true;
}

bool pack_strip(Nester& nester, int kind, int sheets, const Packing& from, Budget& budget, std::uint64_t seed,
                int threads, Packing& out) {
  const Kind& K = nester.kinds()[std::size_t(kind)];
  const std::size_t n = nester.items();
  if (sheets < 1 || K.barrier < 0 || !K.keep_out.empty()) return false;
  for (int k : from.kinds)
    if (k != kind) return false;
  // The start's sheets edge to edge, fullest first; walls between the first `sheets` of them.
  std::vector<double> full(from.kinds.size(), 0);
  for (const Placed& p : from.placed)
    if (p.sheet >= 0) full[std::size_t(p.sheet)] += nester.item_area(p.item);
  std::vector<int> order(from.kinds.size());
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) { return full[std::size_t(a)] > full[std::size_t(b)]; });
  std::vector<cInt> at(from.kinds.size());
  for (std::size_t r = 0; r < order.size(); ++r) at[std::size_t(order[r])] = cInt(r) * K.w;
  std::vector<Slot> slots(n);
  State s(n);
  for (std::size_t i = 0; i < n; ++i) {
    slots[i] = {int(i), nester.item_orients(int(i)), nester.item_area(int(i)), false, 0};
    const Placed& p = from.placed[i];
    if (p.sheet < 0) {
      if (std::getenv("CRDBRD_NEST_DEBUG")) std::fprintf(stderr, "  pack_strip: part %zu unplaced\n", i);
      return false;
    }
    s[i] = {p.orient, 0, at[std::size_t(p.sheet)] + p.x, p.y};
  }
  for (int j = 1; j < sheets; ++j) {
    slots.push_back({-1, {K.barrier}, box_area(nester.orient(K.barrier).box), true, 0});
    s.push_back({K.barrier, 0, cInt(j) * K.w, 0});
  }
  const cInt target = cInt(sheets - 1) * K.w + K.usable.x1;
  Rect strip = K.usable;
  Separator sep(nester, std::move(slots), {strip}, seed, kWorkers, threads);
  Work m;
  m.rng.seed(mix(seed + 5));
  m.s = s;
  sep.bins()[0].x1 = std::max(target, sep.right(m.s, 0));
  sep.recompute_all(m);
  sep.index_all(m);
  if (!squeeze(nester, sep, m, 0, target, budget, true)) {
    if (std::getenv("CRDBRD_NEST_DEBUG")) std::fprintf(stderr, "  pack_strip: squeeze failed, budget %ld of %ld\n", budget.used, budget.limit);
    return false;
  }
  // Each part to the sheet between the walls its centre lies in.
  out.kinds.assign(std::size_t(sheets), kind);
  out.placed.assign(n, Placed{});
  for (std::size_t i = 0; i < n; ++i) {
    const Spot& p = m.s[i];
    const Box& b = nester.orient(p.o).box;
    const int j = int(std::clamp<cInt>((p.x + (b.minx + b.maxx) / 2) / K.w, 0, sheets - 1));
    out.placed[i] = {int(i), p.o, j, p.x - cInt(j) * K.w, p.y};
  }
  // Sheets left empty are dropped; the result is checked exactly as sheets.
  std::vector<int> count(std::size_t(sheets), 0), renumber(std::size_t(sheets), -1);
  for (const Placed& p : out.placed) ++count[std::size_t(p.sheet)];
  std::vector<int> kinds;
  for (int j = 0; j < sheets; ++j)
    if (count[std::size_t(j)] > 0) renumber[std::size_t(j)] = int(kinds.size()), kinds.push_back(kind);
  out.kinds = kinds;
  for (Placed& p : out.placed) p.sheet = renumber[std::size_t(p.sheet)];
  return packing_feasible(nester, out);
}

bool packing_feasible(Nester& nester, const Packing& p) {
  const auto& K = nester.kinds();
  const std::size_t n = p.placed.size(), B = p.kinds.size();
  const cInt gap = widest_orient(nester) + 8 * kEps;
  std::vector<cInt> X(B);
  std::vector<Rect> rects(B);
  cInt x = 0;
  for (std::size_t b = 0; b < B; ++b) {
    const Kind& k = K[std::size_t(p.kinds[b])];
    X[b] = x;
    rects[b] = {x + k.usable.x0, x + k.usable.x1, k.usable.y0, k.usable.y1};
    x += k.w + gap;
  }
  std::vector<Slot> slots(n);
  State s(n);
  for (std::size_t i = 0; i < n; ++i) {
    const Placed& q = p.placed[i];
    if (q.sheet < 0 || q.sheet >= int(B)) return false;
    slots[i] = {int(i), nester.item_orients(int(i)), nester.item_area(int(i)), false, -1};
    s[i] = {q.orient, q.sheet, X[std::size_t(q.sheet)] + q.x, q.y};
  }
  for (std::size_t b = 0; b < B; ++b)
    for (const Placed& k : K[std::size_t(p.kinds[b])].keep_out) {
      slots.push_back({-1, {k.orient}, box_area(nester.orient(k.orient).box), true, int(b)});
      s.push_back({k.orient, int(b), X[b], 0});
    }
  Separator sep(nester, std::move(slots), std::move(rects), 1, 1, 1);
  return sep.feasible(s);
}

Rect offcut_of(const Nester& nester, const Packing& p, int sheet) {
  const Kind& k = nester.kinds()[std::size_t(p.kinds[std::size_t(sheet)])];
  cInt right = 0, top = 0;
  for (const Placed& q : p.placed) {
    if (q.sheet != sheet) continue;
    right = std::max(right, q.x + nester.orient(q.orient).box.maxx);
    top = std::max(top, q.y + nester.orient(q.orient).box.maxy);
  }
  const double beside = double(k.w - right) * double(k.h), above = double(k.w) * double(k.h - top);
  if (beside >= above) return {right, k.w, 0, k.h};
  return {0, k.w, top, k.h};
}

Rect compact(Nester& nester, Packing& p, int sheet, Budget& budget, std::uint64_t seed, int threads) {
  const Kind& k = nester.kinds()[std::size_t(p.kinds[std::size_t(sheet)])];
  std::vector<std::size_t> on;
  for (std::size_t i = 0; i < p.placed.size(); ++i)
    if (p.placed[i].sheet == sheet) on.push_back(i);
  if (on.empty() || !k.keep_out.empty()) return offcut_of(nester, p, sheet);
  std::vector<Slot> slots;
  State start;
  for (std::size_t i : on) {
    slots.push_back({int(i), nester.item_orients(int(i)), nester.item_area(int(i)), false, 0});
    start.push_back({p.placed[i].orient, 0, p.placed[i].x, p.placed[i].y});
  }
  Separator sep(nester, std::move(slots), {k.usable}, seed, kWorkers, threads);
  const long base = budget.used;
  const auto t0 = Clock::now();
  struct Result {
    State s;
    double offcut = 0;  // free area beside (x) or above (y)
  };
  // One axis: that side of the usable rectangle moves in slice by slice.
  auto squeeze = [&](bool along_x, long limit, Clock::time_point until) {
    State best = start;
    auto extent = [&](const State& s) { return along_x ? sep.right(s) : sep.top(s); };
    cInt L = extent(best);
    double r = kCompactStep0;
    long idle = 0;
    while (r >= kCompactStepMin && base + sep.used() < limit && Clock::now() <= until) {
      const cInt len = L - std::max<cInt>(1, cInt(double(along_x ? k.usable.x1 - k.usable.x0 : k.usable.y1 - k.usable.y0) * r));
      Rect& bin = sep.bins()[0];
      bin = k.usable;
      (along_x ? bin.x1 : bin.y1) = len;
      const cInt lo = along_x ? k.usable.x0 : k.usable.y0;
      const cInt cut = rint(sep.rng(), lo, len);
      Work m;
      m.rng.seed(mix(seed + std::uint64_t(sep.used())));
      m.s = best;
      for (Spot& q : m.s) {
        const Orient& o = nester.orient(q.o);
        const cInt c = along_x ? q.x + (o.box.minx + o.box.maxx) / 2 : q.y + (o.box.miny + o.box.maxy) / 2;
        if (c > cut) (along_x ? q.x : q.y) -= L - len;
        sep.clamp_in(q);
      }
      sep.reset_weights();
      const long before = sep.used();
      if (sep.separate(m, kCompressNoImprove, kCompressStrikes, limit - base, until) && sep.feasible(m.s) &&
          extent(m.s) <= len) {
        best = m.s;
        L = extent(best);
      } else {
        r /= 2;  // (a part wider than what is left is clamped, never inside: no progress there)
      }
      if (sep.used() == before) ++idle;  // every try counts, moves or not
      if (idle > 1000) break;
    }
    sep.bins()[0] = k.usable;
    const double free = along_x ? double(k.w - L) * double(k.h) : double(k.w) * double(k.h - L);
    return Result{best, free};
  };
  const long half = base + (budget.limit - base) / 2;
  const Clock::time_point mid = t0 + (budget.until - t0) / 2;
  const Result x = squeeze(true, half, mid);
  const Result y = squeeze(false, budget.limit, budget.until);
  budget.used = base + sep.used();
  const Result& pick = y.offcut > x.offcut ? y : x;
  for (std::size_t j = 0; j < on.size(); ++j) {
    Placed& q = p.placed[on[j]];
    q.orient = pick.s[j].o;
    q.x = pick.s[j].x;
    q.y = pick.s[j].y;
  }
  return offcut_of(nester, p, sheet);
}

}  // namespace crdbrd::layout::nest_detail
