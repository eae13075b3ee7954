/// \file nest_stock.cpp
/// Sheet nesting onto stock (nest_stock): the lower bounds, the choice of sheets, the packing.
///  1. A bottom-left-fill search (nest_search.cpp) over every sheet available, in the stock's
///     order, gives a first layout: an upper bound.
///  2. Fewer or cheaper sheets: the sets of sheets of less total area that could hold the parts'
///     area (at most kMaxDensity of their usable area, every part fitting one of them, no fewer
///     than the lower bound), largest first, are tried by overlap minimisation from the best
///     layout so far (pack_onto, nest_bins.hpp), each with up to half the budget left; a set no
///     larger than one that failed is not tried. A success becomes the best and the sets are
///     listed again below it.
///  3. Optionally, the parts of one assembly step are given one sheet each (as far as the sheets'
///     areas allow, in step order) and the same sheets are packed again with every part held on
///     its sheet; that layout is kept when it succeeds (it costs no sheet).
///  4. The least-filled sheet goes last and is compacted toward one corner (compact).
/// Deterministic for a seed and max_evaluations whatever the thread count: each phase's share
/// of the budget is fixed, every attempt has its own seed.
/// Diagnostics: CRDBRD_NEST_DEBUG=1 in the environment prints the phases, their times and the
/// packing's progress to stderr.
#include <algorithm>
#include <atomic>
#include <cmath>
#include <limits>
#include <map>
#include <thread>
#include <cstdio>
#include <cstdlib>

#include "crdbrd/planner/error.hpp"
#include "nest_bins.hpp"

namespace crdbrd::layout {

namespace nest_detail {
std::vector<NestPlacement> to_placements(const Nester& nester, const Layout& layout);
}

namespace {

using namespace nest_detail;

constexpr double kBlfShare = 0.15;     // of the budget: the bottom-left search
constexpr double kGroupShare = 0.15;   // keep_groups: the packing with every step on its sheet
constexpr double kCompactShare = 0.1;  // the last sheet's compaction
constexpr double kMaxDensity = 0.92;   // a set of sheets is tried only below this density
constexpr std::size_t kMaxSets = 20000;

// Sets of sheets (a count per kind) of total area below `below`, that could hold area `need`.
std::vector<std::vector<int>> sheet_sets(const std::vector<Kind>& kinds, const std::vector<int>& cap, double need,
                                         double below, int min_sheets, const std::vector<std::uint64_t>& fit_masks,
                                         const std::vector<std::vector<int>>& failed) {
  std::vector<std::vector<int>> out;
  std::vector<int> c(kinds.size(), 0);
  auto rec = [&](auto&& self, std::size_t t, double area, double usable, int sheets) -> void {
    if (out.size() >= kMaxSets || area >= below) return;
    if (t == kinds.size()) {
      if (sheets < min_sheets || usable * kMaxDensity < need) return;
      // Every part must fit one of the kinds in the set.
      std::uint64_t present = 0;
      for (std::size_t k = 0; k < kinds.size() && k < 64; ++k)
        if (c[k] > 0) present |= std::uint64_t(1) << k;
      for (std::uint64_t m : fit_masks)
        if ((m & present) == 0) return;
      for (const auto& f : failed) {
        bool within = true;
        for (std::size_t k = 0; k < kinds.size() && within; ++k) within = c[k] <= f[k];
        if (within) return;
      }
      out.push_back(c);
      return;
    }
    const Kind& k = kinds[t];
    const double a = k.board_area;
    for (int m = 0; m <= cap[t]; ++m) {
      c[t] = m;
      self(self, t + 1, area + m * a, usable + m * k.usable_area, sheets + m);
      if (area + (m + 1) * a >= below) break;
    }
    c[t] = 0;
  };
  rec(rec, 0, 0.0, 0.0, 0);
  return out;
}

}  // namespace

StockNestResult nest_stock(const std::vector<NestItem>& items, const std::vector<NestBin>& stock,
                           const NestOptions& options) {
  if (stock.empty()) throw Error(ExitCode::usage, "nesting: no stock given (--sheets is empty)");
  for (const NestBin& b : stock)
    if (b.count == 0 || b.count < NestBin::kUnlimited)
      throw Error(ExitCode::usage, "nesting: the stock " + b.name + " has a count of " + std::to_string(b.count) +
                                       "; give a count of at least 1, or none for as many as needed");
  StockNestResult result;
  if (items.empty()) return result;
  const auto t0 = Clock::now();
  const double time_s = std::max(0.0, options.time_limit_s);
  const long max_eval = std::max(1L, options.max_evaluations);
  int threads = options.threads > 0 ? options.threads : int(std::thread::hardware_concurrency());
  threads = std::max(1, threads);
  auto at = [&](double share) { return t0 + std::chrono::microseconds(long(time_s * share * 1e6)); };

  Nester nester(items, stock, options);
  const std::vector<Kind>& kinds = nester.kinds();
  const std::size_t n = items.size();
  const double s2 = nester.scale() * nester.scale();
  double need = 0;
  for (std::size_t i = 0; i < n; ++i) need += nester.item_area(int(i));

  // Lower bounds: the parts' area, and the parts larger than half of any sheet's usable area
  // (no two of them share a sheet).
  double largest_usable = 0;
  for (const Kind& k : kinds) largest_usable = std::max(largest_usable, k.usable_area);
  int big = 0;
  for (std::size_t i = 0; i < n; ++i) big += nester.item_area(int(i)) > largest_usable / 2 ? 1 : 0;
  std::vector<int> cap(kinds.size());
  for (std::size_t t = 0; t < kinds.size(); ++t) {
    const int enough = int(std::ceil(need / std::max(1.0, kinds[t].usable_area))) + big + 1;
    cap[t] = kinds[t].count < 0 ? enough : std::min(kinds[t].count, enough);
  }
  {
    std::vector<double> u;
    for (std::size_t t = 0; t < kinds.size(); ++t)
      for (int m = 0; m < cap[t]; ++m) u.push_back(kinds[t].usable_area);
    std::sort(u.rbegin(), u.rend());
    double sum = 0;
    int k = 0;
    while (k < int(u.size()) && sum < need * (1 - 1e-9)) sum += u[std::size_t(k++)];
    result.lower_bound_sheets = std::max(k, big);
    // The least total area of sheets whose usable area holds the parts' area.
    double best = std::numeric_limits<double>::infinity();
    std::vector<int> c(kinds.size(), 0);
    auto rec = [&](auto&& self, std::size_t t, double area, double usable, int sheets) -> void {
      if (area >= best) return;
      if (usable >= need * (1 - 1e-9) && sheets >= big) {
        best = area;
        return;
      }
      if (t == kinds.size()) return;
      const double a = kinds[t].board_area;
      for (int m = 0; m <= cap[t]; ++m) self(self, t + 1, area + m * a, usable + m * kinds[t].usable_area, sheets + m);
    };
    rec(rec, 0, 0.0, 0.0, 0);
    result.lower_bound_area_mm2 = std::isfinite(best) ? best / s2 : 0;
  }

  // Every no-fit polygon is needed by the packing: computed up front on all threads.
  {
    std::vector<std::pair<int, int>> pairs;
    std::vector<int> moving;
    for (std::size_t i = 0; i < n; ++i)
      for (int o : nester.item_orients(int(i)))
        if (std::find(moving.begin(), moving.end(), o) == moving.end()) moving.push_back(o);
    std::vector<int> fixed = moving;
    for (const Kind& k : kinds)
      for (const Placed& p : k.keep_out) fixed.push_back(p.orient);
    for (int f : fixed)
      for (int m : moving) pairs.emplace_back(f, m);
    std::atomic<std::size_t> next{0};
    auto work = [&] {
      for (std::size_t k = next++; k < pairs.size() && Clock::now() < at(kBlfShare); k = next++)
        nester.nfp(pairs[k].first, pairs[k].second);
    };
    std::vector<std::thread> pool;
    for (int t = 1; t < threads; ++t) pool.emplace_back(work);
    work();
    for (auto& t : pool) t.join();
    if (std::getenv("CRDBRD_NEST_DEBUG"))
      std::fprintf(stderr, "%zu no-fit polygons after %.2f s\n", pairs.size(),
                   std::chrono::duration<double>(Clock::now() - t0).count());
  }

  // 1. The bottom-left search.
  // A part that finds no room on the sheets available stays unplaced (sheet -1) and counts as a
  // sheet's worth of stock; the packing below then places it, or the stock is too small.
  nester.set_sequence(nester.sequence(), true);
  nester.set_budget(time_s * kBlfShare, std::max(1L, long(double(max_eval) * kBlfShare)));
  const Layout blf = nester.run(result.evaluations);
  auto too_little = [&] {
    std::string given;
    for (const NestBin& b : stock)
      given += (given.empty() ? "" : ", ") + b.name + (b.count < 0 ? "" : " x " + std::to_string(b.count));
    return Error(ExitCode::layout_failed, "nesting: the stock given (" + given + ") cannot hold all " +
                                              std::to_string(n) + " parts; add sheets to --sheets or give a count "
                                              "of none for as many as needed");
  };
  if (!blf.valid) throw too_little();
  if (std::getenv("CRDBRD_NEST_DEBUG"))
    std::fprintf(stderr, "blf: %d sheets after %.2f s, %ld evaluations\n", blf.score.sheets,
                 std::chrono::duration<double>(Clock::now() - t0).count(), result.evaluations);
  Packing best;
  best.placed.assign(n, Placed{});
  int sheets_used = 0;
  for (const Placed& p : blf.placed) {
    best.placed[std::size_t(p.item)] = p;
    sheets_used = std::max(sheets_used, p.sheet + 1);
  }
  for (int s = 0; s < sheets_used; ++s) best.kinds.push_back(nester.sequence()[std::size_t(s)]);
  bool unplaced = false;
  for (const Placed& p : best.placed) unplaced = unplaced || p.sheet < 0;
  if (unplaced) {
    // Every sheet available, the parts left over inserted by overlap minimisation.
    const auto now = Clock::now();
    Budget b{std::max(1L, long(double(max_eval) * 0.5)), now + (at(0.6) - now), 0};
    Packing out;
    const bool ok = pack_onto(nester, nester.sequence(), best, nullptr, b, mix(mix(options.seed + 55)), threads, out);
    result.evaluations += std::max(1L, b.used);
    if (!ok) throw too_little();
    best = std::move(out);
  }

  // 2. Fewer or cheaper sheets.
  // Per part, the kinds it fits (as a bit set; more than 64 kinds: not checked).
  std::vector<std::uint64_t> fit_masks;
  if (kinds.size() <= 64)
    for (std::size_t i = 0; i < n; ++i) {
      std::uint64_t m = 0;
      for (std::size_t t = 0; t < kinds.size(); ++t)
        for (int o : nester.item_orients(int(i)))
          if (nester.fits(nester.orient(o), kinds[t].usable)) m |= std::uint64_t(1) << t;
      if (std::find(fit_masks.begin(), fit_masks.end(), m) == fit_masks.end()) fit_masks.push_back(m);
    }
  const double pack_until = 1 - kCompactShare - (options.keep_groups ? kGroupShare : 0);
  const long pack_evals = long(double(max_eval) * pack_until);
  std::vector<std::vector<int>> failed;
  for (std::uint64_t attempt = 0;; ++attempt) {
    const long left = pack_evals - result.evaluations;
    if (left <= 0 || Clock::now() >= at(pack_until)) break;
    const auto sets = sheet_sets(kinds, cap, need, best.stock_area(nester) * (1 - 1e-12),
                                 result.lower_bound_sheets, fit_masks, failed);
    if (sets.empty()) break;
    // The largest set first (the nearest to the best layout), then the fewest sheets.
    std::size_t pick = 0;
    double pick_area = -1;
    int pick_sheets = 0;
    for (std::size_t k = 0; k < sets.size(); ++k) {
      double a = 0;
      int m = 0;
      for (std::size_t t = 0; t < kinds.size(); ++t) a += sets[k][t] * kinds[t].board_area, m += sets[k][t];
      if (a > pick_area || (a == pick_area && m < pick_sheets)) pick = k, pick_area = a, pick_sheets = m;
    }
    std::vector<int> try_kinds;
    for (std::size_t t = 0; t < kinds.size(); ++t)
      for (int m = 0; m < sets[pick][t]; ++m) try_kinds.push_back(int(t));
    const double share = sets.size() > 1 ? 0.5 : 1.0;
    const auto now = Clock::now();
    Budget b{left > 1 ? long(double(left) * share) : left, now + std::chrono::duration_cast<Clock::duration>((at(pack_until) - now) * share), 0};
    Packing out;
    // One kind of sheet, as the best layout, and no keep-out regions: the sheets edge to edge as
    // one strip with walls between them (every sheet compressed); else sheet by sheet.
    bool one_kind = kinds[std::size_t(try_kinds.front())].keep_out.empty();
    for (int k : try_kinds) one_kind = one_kind && k == try_kinds.front();
    for (int k : best.kinds) one_kind = one_kind && k == try_kinds.front();
    const std::uint64_t seed = mix(mix(options.seed + 101) ^ attempt);
    const bool ok = one_kind ? pack_strip(nester, try_kinds.front(), int(try_kinds.size()), best, b, seed, threads, out)
                             : pack_onto(nester, try_kinds, best, nullptr, b, seed, threads, out);
    result.evaluations += std::max(1L, b.used);
    if (std::getenv("CRDBRD_NEST_DEBUG"))
      std::fprintf(stderr, "attempt %d sheets (best %zu, lb %d): %s after %.2f s, %ld moves\n", int(try_kinds.size()),
                   best.kinds.size(), result.lower_bound_sheets, ok ? "ok" : "failed",
                   std::chrono::duration<double>(Clock::now() - t0).count(), b.used);
    if (ok) best = std::move(out);
    else failed.push_back(sets[pick]);
  }

  // 3. Assembly steps kept together.
  if (options.keep_groups && best.kinds.size() > 1) {
    // Groups in order, each on one sheet while the sheet's share of the area allows.
    std::map<int, std::vector<int>> groups;
    for (std::size_t i = 0; i < n; ++i) groups[items[i].group].push_back(int(i));
    double usable_all = 0;
    for (int k : best.kinds) usable_all += kinds[std::size_t(k)].usable_area;
    std::vector<int> home(n, -1);
    std::size_t sheet = 0;
    double filled = 0;
    for (auto& [g, members] : groups) {
      double a = 0;
      for (int i : members) a += nester.item_area(i);
      for (int i : members) {
        const double cap_sheet = kinds[std::size_t(best.kinds[sheet])].usable_area * need / usable_all;
        if (filled + nester.item_area(i) > cap_sheet * 1.02 && sheet + 1 < best.kinds.size()) {
          // A group that does not fit the rest of this sheet starts the next one when it fits there.
          ++sheet;
          filled = 0;
        }
        home[std::size_t(i)] = int(sheet);
        filled += nester.item_area(i);
      }
      (void)a;
    }
    const long left = long(double(max_eval) * (1 - kCompactShare)) - result.evaluations;
    Budget b{std::max(1L, left), at(1 - kCompactShare), 0};
    Packing out;
    if (pack_onto(nester, best.kinds, best, &home, b, mix(mix(options.seed + 202)), threads, out) &&
        out.kinds.size() <= best.kinds.size())
      best = std::move(out);
    result.evaluations += std::max(1L, b.used);
  }

  // 4. The least-filled sheet without keep-out regions goes last, compacted.
  {
    const std::size_t S = best.kinds.size();
    std::vector<double> full(S, 0);
    for (const Placed& p : best.placed) full[std::size_t(p.sheet)] += nester.item_area(p.item);
    int last = -1;
    for (std::size_t s = 0; s < S; ++s)
      if (kinds[std::size_t(best.kinds[s])].keep_out.empty() && (last < 0 || full[s] <= full[std::size_t(last)]))
        last = int(s);
    if (last >= 0) {
      // Sheets in order: fullest first, the compacted one last.
      std::vector<int> order(S);
      for (std::size_t s = 0; s < S; ++s) order[s] = int(s);
      std::stable_sort(order.begin(), order.end(), [&](int a, int b) {
        if ((a == last) != (b == last)) return b == last;
        return full[std::size_t(a)] > full[std::size_t(b)];
      });
      std::vector<int> where(S);
      Packing sorted;
      for (std::size_t k = 0; k < S; ++k) where[std::size_t(order[k])] = int(k), sorted.kinds.push_back(best.kinds[std::size_t(order[k])]);
      sorted.placed = best.placed;
      for (Placed& p : sorted.placed) p.sheet = where[std::size_t(p.sheet)];
      best = std::move(sorted);
      const long left = max_eval - result.evaluations;
      Budget b{std::max(1L, left), at(1.0), 0};
      const Rect r = compact(nester, best, int(S) - 1, b, mix(mix(options.seed + 303)), threads);
      result.evaluations += b.used;
      if (std::getenv("CRDBRD_NEST_DEBUG"))
        std::fprintf(stderr, "compacted after %.2f s\n", std::chrono::duration<double>(Clock::now() - t0).count());
      const double sc = nester.scale();
      result.offcut = {int(S) - 1, double(r.x0) / sc, double(r.y0) / sc, double(r.x1 - r.x0) / sc, double(r.y1 - r.y0) / sc};
    }
  }

  // The result, in the items' frames.
  Layout out;
  for (const Placed& p : best.placed) out.placed.push_back(p);
  result.placements = to_placements(nester, out);
  for (int k : best.kinds) {
    result.sheets.push_back(k);
    result.sheets_area_mm2 += kinds[std::size_t(k)].board_area / s2;
  }
  return result;
}

}  // namespace crdbrd::layout
