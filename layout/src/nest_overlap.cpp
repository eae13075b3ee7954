/// \file nest_overlap.cpp
/// Overlap minimisation: penetration depths on the cached no-fit polygons, and the guided local
/// search that separates parts on a strip shortened slice by slice.
#include <algorithm>
#include <barrier>
#include <limits>
#include <numeric>
#include <thread>

#include "nest_internal.hpp"

namespace crdbrd::layout::nest_detail {

// How deep a part of orient `moving` with its reference at t (relative to a part of orient `fixed`)
// penetrates that part: the distance from t to the boundary of their no-fit polygon when t is
// inside it (the shortest translation that separates the two), else 0; 0 too within kEps of the
// boundary (the overlap the decoder allows as well). Inside / outside is exact on the grid.
double Nester::penetration(int fixed, int moving, cInt tx, cInt ty) {
  const Nfp& n = nfp(fixed, moving);
  if (tx <= n.box.minx || tx >= n.box.maxx || ty <= n.box.miny || ty >= n.box.maxy) return 0;
  // Winding number of t (crossings of the ray to its right; rings whose box misses t cannot
  // contain it).
  int winding = 0;
  for (std::size_t r = 0; r < n.paths.size(); ++r) {
    const Box& b = n.ring_box[r];
    if (!(tx > b.minx && tx < b.maxx && ty > b.miny && ty < b.maxy)) continue;
    const Path& P = n.paths[r];
    const std::size_t m = P.size();
    bool inside = false;
    for (std::size_t k = 0, l = m - 1; k < m; l = k++) {
      const IntPoint& a = P[l];
      const IntPoint& c = P[k];
      if ((a.Y > ty) == (c.Y > ty)) continue;
      if (a.X < tx && c.X < tx) continue;  // wholly left of t
      const std::int64_t ex = c.X - a.X, ey = c.Y - a.Y;
      const std::int64_t cr = ex * (ty - a.Y) - ey * (tx - a.X);  // |coordinates| < 2^30: no overflow
      if (ey > 0 ? cr > 0 : cr < 0) inside = !inside;
    }
    if (inside) winding += n.ring_sign[r];
  }
  if (winding <= 0) return 0;
  // Inside: the distance to the boundary (0 on it).
  double best2 = std::numeric_limits<double>::max();
  for (std::size_t r = 0; r < n.paths.size(); ++r) {
    const Box& b = n.ring_box[r];
    const double bx = double(std::max<cInt>({b.minx - tx, 0, tx - b.maxx}));
    const double by = double(std::max<cInt>({b.miny - ty, 0, ty - b.maxy}));
    if (bx * bx + by * by >= best2) continue;
    const Path& P = n.paths[r];
    const std::size_t m = P.size();
    for (std::size_t k = 0, l = m - 1; k < m; l = k++) {
      const IntPoint& a = P[l];
      const IntPoint& c = P[k];
      const std::int64_t ex = c.X - a.X, ey = c.Y - a.Y;
      const std::int64_t px = tx - a.X, py = ty - a.Y;
      const double dot = double(ex) * double(px) + double(ey) * double(py);
      const double len2 = double(ex) * double(ex) + double(ey) * double(ey);
      double d2;
      if (dot <= 0) d2 = double(px) * double(px) + double(py) * double(py);
      else if (dot >= len2) {
        const double qx = double(tx - c.X), qy = double(ty - c.Y);
        d2 = qx * qx + qy * qy;
      } else {
        const double crd = double(ex) * double(py) - double(ey) * double(px);
        d2 = crd * crd / len2;
      }
      best2 = std::min(best2, d2);
    }
  }
  // Within kEps of the boundary counts as touching, like the clamped positions of the decoder
  // (degenerate fits, see the top); this also covers t on the boundary.
  const double d = std::sqrt(best2);
  return d <= double(kEps) ? 0 : d;
}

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
  struct P {
    int o;
    cInt x, y;
  };
  using State = std::vector<P>;
  // A separation worker's copy of the state, with its pair losses (ov, n x n), the index of its
  // parts by x (xs, see cost) and its own random draws.
  struct Work {
    State s;
    std::vector<double> ov;
    std::vector<std::pair<cInt, std::size_t>> xs;
    std::mt19937_64 rng;
    long moves = 0;
  };
  State cur(n);
  std::vector<char> have(n, 0);
  for (const auto* list : {&start.placed, &start.deferred})
    for (const Placed& p : *list)
      if (p.sheet >= 0) cur[p.item] = {p.orient, p.x, p.y}, have[p.item] = 1;
  for (std::size_t i = 0; i < n; ++i)
    if (!have[i]) return start;
  const auto t_start = Clock::now();
  auto right = [&](const State& s) {
    cInt r = 0;
    for (const P& p : s) r = std::max(r, p.x + orients_[p.o].box.maxx);
    return r;
  };
  std::mt19937_64 rng(seed);
  auto rint = [](std::mt19937_64& g, cInt a, cInt b) {
    return b <= a ? a : a + cInt(g() % std::uint64_t(b - a + 1));
  };
  // Inner-fit ranges of an orient for strip length len (right edges <= len).
  auto xr = [&](int o, cInt len) {
    const Orient& ori = orients_[o];
    const cInt x0 = margin_ - ori.box.minx;
    return std::pair<cInt, cInt>{x0, std::max(x0, len - ori.box.maxx)};
  };
  auto yr = [&](int o) {
    const Orient& ori = orients_[o];
    const cInt y0 = margin_ - ori.box.miny;
    return std::pair<cInt, cInt>{y0, std::max(y0, H_ - margin_ - ori.box.maxy)};
  };
  auto clamp_in = [&](P& p, cInt len) {
    const auto [x0, x1] = xr(p.o, len);
    const auto [y0, y1] = yr(p.o);
    p.x = std::clamp(p.x, x0, x1);
    p.y = std::clamp(p.y, y0, y1);
  };
  // Per part: size (sqrt of its area), diameter and least extent, grid units.
  std::vector<double> size(n), diam(n), min_dim(n);
  for (std::size_t i = 0; i < n; ++i) {
    const Box& b = orients_[item_orients_[i][0]].box;
    size[i] = std::sqrt(item_area_[i]);
    diam[i] = std::hypot(double(b.maxx - b.minx), double(b.maxy - b.miny));
    min_dim[i] = double(std::min(b.maxx - b.minx, b.maxy - b.miny));
  }
  // Pair loss of a penetration depth d between parts i and j.
  std::vector<double> eps(n * n), pen(n * n);
  for (std::size_t i = 0; i < n; ++i)
    for (std::size_t j = 0; j < n; ++j) {
      eps[i * n + j] = kEpsDiam * std::max(diam[i], diam[j]);
      pen[i * n + j] = std::sqrt(size[i] * size[j]);
    }
  auto loss = [&](std::size_t i, std::size_t j, double d) {
    return d > 0 ? (d + eps[i * n + j]) * pen[i * n + j] : 0.0;
  };
  std::vector<double> w(n * n, 1.0);  // guided-local-search weights, shared by the workers
  // Boxes of two placed orients apart (then so are the parts: no penetration)?
  auto apart = [&](int oi, cInt xi, cInt yi, const P& pj) {
    const Box& a = orients_[oi].nbox;
    const Box& b = orients_[pj.o].nbox;
    return xi + a.maxx <= pj.x + b.minx || xi + a.minx >= pj.x + b.maxx ||
           yi + a.maxy <= pj.y + b.miny || yi + a.miny >= pj.y + b.maxy;
  };
  auto pair_loss = [&](const State& s, std::size_t i, std::size_t j) {
    if (apart(s[i].o, s[i].x, s[i].y, s[j])) return 0.0;
    return loss(i, j, penetration(s[j].o, s[i].o, s[i].x - s[j].x, s[i].y - s[j].y));
  };
  auto recompute_row = [&](Work& k, std::size_t i) {
    for (std::size_t j = 0; j < n; ++j) {
      if (j == i) continue;
      const double v = pair_loss(k.s, i, j);
      k.ov[i * n + j] = k.ov[j * n + i] = v;
    }
  };
  auto recompute_all = [&](Work& k) {
    k.ov.assign(n * n, 0.0);
    for (std::size_t i = 0; i < n; ++i)
      for (std::size_t j = i + 1; j < n; ++j) k.ov[i * n + j] = k.ov[j * n + i] = pair_loss(k.s, i, j);
  };
  auto total = [&](const Work& k) {
    double t = 0;
    for (std::size_t i = 0; i < n; ++i)
      for (std::size_t j = i + 1; j < n; ++j) t += k.ov[i * n + j];
    return t;
  };
  auto weighted_total = [&](const Work& k) {
    double t = 0;
    for (std::size_t i = 0; i < n; ++i)
      for (std::size_t j = i + 1; j < n; ++j) t += w[i * n + j] * k.ov[i * n + j];
    return t;
  };
  // The parts of the state being separated, sorted by the left edge of their nesting box: a
  // query box meets only those from its left edge minus the widest box to its right edge.
  cInt widest = 0;
  for (const Orient& o : orients_) widest = std::max(widest, o.nbox.maxx - o.nbox.minx);
  auto left_key = [&](const P& p) { return p.x + orients_[p.o].nbox.minx; };
  auto index_all = [&](Work& k) {
    k.xs.resize(n);
    for (std::size_t i = 0; i < n; ++i) k.xs[i] = {left_key(k.s[i]), i};
    std::sort(k.xs.begin(), k.xs.end());
  };
  auto index_move = [&](Work& k, std::size_t i, const P& to) {
    auto& xs = k.xs;
    xs.erase(std::lower_bound(xs.begin(), xs.end(), std::pair<cInt, std::size_t>{left_key(k.s[i]), i}));
    const std::pair<cInt, std::size_t> e{left_key(to), i};
    xs.insert(std::lower_bound(xs.begin(), xs.end(), e), e);
    k.s[i] = to;
  };
  // Weighted loss of part i at (o, x, y) against all others; stops once at or above `cutoff`.
  auto cost = [&](const Work& k, std::size_t i, int o, cInt x, cInt y, double cutoff) {
    const State& s = k.s;
    const auto& xs = k.xs;
    double f = 0;
    const Box& nb = orients_[o].nbox;
    const cInt qa = x + nb.minx - widest, qb = x + nb.maxx;
    auto it = std::lower_bound(xs.begin(), xs.end(), std::pair<cInt, std::size_t>{qa, 0});
    for (; it != xs.end() && it->first < qb && f < cutoff; ++it) {
      const std::size_t j = it->second;
      if (j == i || apart(o, x, y, s[j])) continue;
      const double d = penetration(s[j].o, o, x - s[j].x, y - s[j].y);
      if (d > 0) f += w[i * n + j] * loss(i, j, d);
    }
    return f;
  };
  struct Sample {
    P p;
    double f;
  };
  // Moves part i of s to the position of least weighted loss found.
  auto move_item = [&](Work& k, std::size_t i, cInt len) {
    const State& s = k.s;
    std::mt19937_64& g = k.rng;
    const std::vector<int>& os = item_orients_[i];
    const P c = s[i];
    const double here = cost(k, i, c.o, c.x, c.y, std::numeric_limits<double>::max());
    if (here == 0) return;
    // The best kDescents samples, at least kUnique * least extent apart.
    const double unique = kUnique * min_dim[i];
    std::vector<Sample> top;
    top.reserve(kDescents + 1);
    auto bound = [&] { return top.size() < std::size_t(kDescents) ? std::numeric_limits<double>::max() : top.back().f; };
    auto report = [&](const P& p, double f) {
      if (f >= bound()) return;
      for (std::size_t t = 0; t < top.size(); ++t) {
        if (top[t].p.o == p.o && std::abs(double(top[t].p.x - p.x)) < unique &&
            std::abs(double(top[t].p.y - p.y)) < unique) {
          if (f < top[t].f) {
            top.erase(top.begin() + std::ptrdiff_t(t));
            break;
          }
          return;
        }
      }
      auto at = std::find_if(top.begin(), top.end(), [&](const Sample& t) { return f < t.f; });
      top.insert(at, {p, f});
      if (top.size() > std::size_t(kDescents)) top.pop_back();
    };
    auto eval = [&](P p, double cutoff) {
      clamp_in(p, len);
      return Sample{p, cost(k, i, p.o, p.x, p.y, cutoff)};
    };
    report(c, here);
    const Box& cb = orients_[c.o].box;
    const cInt hw = (cb.maxx - cb.minx) / 2, hh = (cb.maxy - cb.miny) / 2;
    for (int q = 0; q < kFocusSamples && top.front().f > 0; ++q) {
      const int o = os[g() % os.size()];
      const Sample t = eval({o, c.x + rint(g, -hw, hw), c.y + rint(g, -hh, hh)}, bound());
      report(t.p, t.f);
    }
    for (int q = 0; q < kContainerSamples && top.front().f > 0; ++q) {
      const int o = os[g() % os.size()];
      const auto [x0, x1] = xr(o, len);
      const auto [y0, y1] = yr(o);
      const Sample t = eval({o, rint(g, x0, x1), rint(g, y0, y1)}, bound());
      report(t.p, t.f);
    }
    // Coordinate descent: two candidates on a random axis (horizontal, vertical, diagonals), the
    // step grows on success and halves on failure (then the axis changes).
    auto descend = [&](Sample from, double step0, double limit) {
      double sx = step0, sy = step0;
      int axis = int(g() % 4);
      for (int it = 0; it < 1000 && from.f > 0 && (sx >= limit || sy >= limit); ++it) {
        const int dx = axis == 1 ? 0 : 1, dy = axis == 0 ? 0 : (axis == 3 ? -1 : 1);
        const cInt ax = cInt(std::llround(sx)) * dx, ay = cInt(std::llround(sy)) * dy;
        const Sample a = eval({from.p.o, from.p.x + ax, from.p.y + ay}, from.f);
        const Sample b = eval({from.p.o, from.p.x - ax, from.p.y - ay}, from.f);
        const Sample& m = b.f < a.f ? b : a;
        const bool better = m.f < from.f;
        if (m.f <= from.f) from = m;
        const double mul = better ? kStepUp : kStepDown;
        if (axis == 0) sx *= mul;
        else if (axis == 1) sy *= mul;
        else sx *= std::sqrt(mul), sy *= std::sqrt(mul);
        if (!better) axis = int(g() % 4);
      }
      return from;
    };
    const std::vector<Sample> starts = top;
    for (const Sample& t : starts) {
      if (top.front().f == 0) break;
      const Sample d = descend(t, kCoarse0 * min_dim[i], kCoarse1 * min_dim[i]);
      report(d.p, d.f);
    }
    Sample best = top.front();
    if (best.f > 0) best = descend(best, kFine0 * min_dim[i], std::max(1.0, kFine1 * min_dim[i]));
    index_move(k, i, best.p);
    recompute_row(k, i);
  };
  auto out_of_budget = [&](long limit, Clock::time_point until) {
    return used >= limit || Clock::now() > until;
  };
  // One pass: every overlapping part of k moved once, in random order.
  auto pass = [&](Work& k, cInt len) {
    std::vector<std::size_t> idx;
    for (std::size_t i = 0; i < n; ++i) {
      bool any = false;
      for (std::size_t j = 0; j < n && !any; ++j) any = k.ov[i * n + j] > 0;
      if (any) idx.push_back(i);
    }
    std::shuffle(idx.begin(), idx.end(), k.rng);
    for (std::size_t i : idx) move_item(k, i, len);
    k.moves += long(idx.size());
  };
  std::vector<Work> team(std::size_t(std::max(1, workers)));
  for (std::size_t t = 0; t < team.size(); ++t) team[t].rng.seed(mix(seed ^ mix(std::uint64_t(t) + 11)));
  // The workers each make a pass from m, on as many threads as there are (helpers kept for the
  // whole call, woken per pass); m becomes the one with the least weighted loss (ties: the
  // first), whatever the thread count.
  const int nt = std::min<int>(threads, int(team.size()));
  cInt pass_len = 0;
  std::atomic<std::size_t> next{0};
  bool stop = false;
  auto run_some = [&] {
    for (std::size_t t = next++; t < team.size(); t = next++) pass(team[t], pass_len);
  };
  std::barrier<> gate(nt);
  std::vector<std::jthread> helpers;
  for (int t = 1; t < nt; ++t)
    helpers.emplace_back([&] {
      for (;;) {
        gate.arrive_and_wait();  // a pass starts (or the call ends)
        if (stop) return;
        run_some();
        gate.arrive_and_wait();  // the pass is done
      }
    });
  struct Stop {
    std::barrier<>& gate;
    bool& stop;
    bool any;  // are there helpers to release?
    ~Stop() {
      if (!any) return;
      stop = true;
      gate.arrive_and_wait();
    }
  } stopper{gate, stop, nt > 1};
  auto team_pass = [&](Work& m, cInt len) {
    for (Work& k : team) k.s = m.s, k.ov = m.ov, k.xs = m.xs, k.moves = 0;
    pass_len = len;
    next = 0;
    if (nt > 1) gate.arrive_and_wait();
    run_some();
    if (nt > 1) gate.arrive_and_wait();
    std::size_t pick = 0;
    double best = std::numeric_limits<double>::max();
    for (std::size_t t = 0; t < team.size(); ++t) {
      used += team[t].moves;
      const double v = weighted_total(team[t]);
      if (v < best) best = v, pick = t;
    }
    std::swap(m.s, team[pick].s);
    std::swap(m.ov, team[pick].ov);
    std::swap(m.xs, team[pick].xs);
  };
  // Guided local search: drives the loss of m to zero within length len; false if it could not
  // (m is then the least-loss state found). The weights carry over between calls.
  auto separate = [&](Work& m, cInt len, int no_improve_limit, int strike_limit, long limit,
                      Clock::time_point until) {
    recompute_all(m);
    index_all(m);
    double min_loss = total(m);
    if (min_loss == 0) return true;
    State best_s = m.s;
    for (int strikes = 0; strikes < strike_limit;) {
      const double initial = total(m);
      for (int no_improve = 0; no_improve < no_improve_limit;) {
        if (out_of_budget(limit, until)) {
          m.s = best_s;
          return false;
        }
        team_pass(m, len);
        const double l = total(m);
        if (l == 0) return true;
        if (l < min_loss) {
          if (l < min_loss * 0.98) no_improve = 0;
          min_loss = l;
          best_s = m.s;
        } else {
          ++no_improve;
        }
        double max_loss = 0;
        for (double v : m.ov) max_loss = std::max(max_loss, v);
        for (std::size_t i = 0; i < n; ++i)
          for (std::size_t j = i + 1; j < n; ++j) {
            double& v = w[i * n + j];
            const double o = m.ov[i * n + j];
            v = std::max(1.0, v * (o > 0 ? kWeightMin + (kWeightMax - kWeightMin) * o / max_loss : kWeightDecay));
            w[j * n + i] = v;
          }
      }
      if (initial * 0.98 <= min_loss) ++strikes;
      else strikes = 0;
      m.s = best_s;
      recompute_all(m);
      index_all(m);
    }
    return false;
  };
  auto reset_weights = [&] { std::fill(w.begin(), w.end(), 1.0); };
  // s shortened from length L to len: a slice [cut, cut + L - len) removed at a random x.
  auto shrink = [&](const State& from, cInt L, cInt len) {
    State s = from;
    const cInt cut = rint(rng, 0, len);
    for (P& p : s) {
      const Orient& ori = orients_[p.o];
      if (p.x + (ori.box.minx + ori.box.maxx) / 2 > cut) p.x -= L - len;
      clamp_in(p, len);
    }
    return s;
  };
  // Is the point (px, py) inside part i of s (its nesting shape)?
  auto covers = [&](const State& s, std::size_t i, cInt px, cInt py) {
    const Orient& ori = orients_[s[i].o];
    const cInt x = px - s[i].x, y = py - s[i].y;
    if (x < ori.nbox.minx || x > ori.nbox.maxx || y < ori.nbox.miny || y > ori.nbox.maxy) return false;
    for (const Path& piece : ori.pieces) {
      bool in = true;
      for (std::size_t k = 0, l = piece.size() - 1; k < piece.size() && in; l = k++) {
        const double ex = double(piece[k].X - piece[l].X), ey = double(piece[k].Y - piece[l].Y);
        const double cr = ex * double(y - piece[l].Y) - ey * double(x - piece[l].X);
        in = cr >= 0;  // pieces are counter-clockwise
      }
      if (in) return true;
    }
    return false;
  };
  // Large parts: the biggest ones that make up kLargeShare of the total area.
  std::vector<std::size_t> large;
  {
    std::vector<std::size_t> by_area(n);
    std::iota(by_area.begin(), by_area.end(), std::size_t(0));
    std::stable_sort(by_area.begin(), by_area.end(),
                     [&](std::size_t a, std::size_t b) { return item_area_[a] > item_area_[b]; });
    double sum = 0, all = 0;
    for (std::size_t i = 0; i < n; ++i) all += item_area_[i];
    double cutoff = 0;
    for (std::size_t i : by_area) {
      sum += item_area_[i];
      if (sum > kLargeShare * all) {
        cutoff = item_area_[i];
        break;
      }
    }
    for (std::size_t i = 0; i < n; ++i)
      if (item_area_[i] >= cutoff) large.push_back(i);
  }
  // Two large parts of different shapes trade places; the parts whose reference point lies on one
  // of them move along with it.
  auto disrupt = [&](State& s, cInt len) {
    if (n < 2 || large.empty()) return;
    const std::size_t a = large[rng() % large.size()];
    std::vector<std::size_t> other;
    for (std::size_t b : large)
      if (std::abs(item_area_[b] - item_area_[a]) > 0.01 * item_area_[a] &&
          std::abs(diam[b] - diam[a]) > 0.01 * diam[a])
        other.push_back(b);
    if (other.empty())
      for (std::size_t b = 0; b < n; ++b)
        if (b != a) other.push_back(b);
    const std::size_t b = other[rng() % other.size()];
    std::vector<std::size_t> on_a, on_b;
    for (std::size_t k = 0; k < n; ++k) {
      if (k == a || k == b) continue;
      if (covers(s, a, s[k].x, s[k].y)) on_a.push_back(k);
      else if (covers(s, b, s[k].x, s[k].y)) on_b.push_back(k);
    }
    const cInt dx = s[b].x - s[a].x, dy = s[b].y - s[a].y;
    std::swap(s[a].x, s[b].x);
    std::swap(s[a].y, s[b].y);
    for (std::size_t k : on_a) s[k].x += dx, s[k].y += dy;
    for (std::size_t k : on_b) s[k].x -= dx, s[k].y -= dy;
    for (P& p : s) clamp_in(p, len);
  };

  cInt L = right(cur);
  State best_state = cur;
  cInt best_L = L;
  const long explore_budget = long(double(budget) * kExploreShare);
  const Clock::time_point explore_until = t_start + std::chrono::duration_cast<Clock::duration>((deadline - t_start) * kExploreShare);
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
    reset_weights();
    while (!out_of_budget(explore_budget, explore_until)) {
      const bool ok = separate(m, len, kExploreNoImprove, kExploreStrikes, explore_budget, explore_until);
      if (ok) {
        cur = s;
        L = right(cur);
        best_state = cur, best_L = L;
        pool.clear();
        len = cInt(double(L) * (1 - kExploreStep));
        s = shrink(cur, L, len);
        reset_weights();
        continue;
      }
      recompute_all(m);
      const double l = total(m);
      auto at = std::find_if(pool.begin(), pool.end(), [&](const Failed& f) { return l < f.loss; });
      pool.insert(at, {s, l});
      if (pool.size() > kPool) pool.pop_back();
      std::normal_distribution<double> spread(0.0, kPoolSpread);
      const double u = std::min(0.999, std::abs(spread(rng)));
      s = pool[std::size_t(u * double(pool.size()))].s;
      disrupt(s, len);
    }
  }
  // Compression.
  {
    const auto t0 = Clock::now();
    const long used0 = used;
    while (!out_of_budget(budget, deadline)) {
      const double tf = std::chrono::duration<double>(Clock::now() - t0).count() /
                        std::max(1e-9, std::chrono::duration<double>(deadline - t0).count());
      const double ef = double(used - used0) / std::max(1.0, double(budget - used0));
      const double r = kCompressFrom + (kCompressTo - kCompressFrom) * std::clamp(std::max(tf, ef), 0.0, 1.0);
      const cInt len = cInt(double(best_L) * (1 - r));
      if (len >= best_L) break;
      Work m;
      m.s = shrink(best_state, best_L, len);
      reset_weights();
      if (separate(m, len, kCompressNoImprove, kCompressStrikes, budget, deadline)) {
        best_state = m.s;
        best_L = right(m.s);
      }
    }
  }
  // Exact check before handing it out.
  Work check;
  check.s = best_state;
  recompute_all(check);
  if (total(check) != 0) return start;
  for (std::size_t i = 0; i < n; ++i) {
    const P& p = best_state[i];
    const auto [x0, x1] = xr(p.o, best_L);
    const auto [y0, y1] = yr(p.o);
    if (p.x < x0 || p.x > x1 || p.y < y0 || p.y > y1) return start;
  }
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
