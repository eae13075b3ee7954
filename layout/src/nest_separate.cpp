/// \file nest_separate.cpp
/// The separation machinery of overlap minimisation (nest_separate.hpp) and the penetration
/// depth it measures overlap by.
#include "nest_separate.hpp"

#include <algorithm>
#include <array>
#include <limits>
#include <numeric>

namespace crdbrd::layout::nest_detail {

// How deep a part of orient `moving` with its reference at t (relative to a part of orient `fixed`)
// penetrates that part: the distance from t to the boundary of their no-fit polygon when t is
// inside it (the shortest translation that separates the two), else 0; 0 too within kEps of the
// boundary (the overlap the decoder allows as well). Inside / outside is exact on the grid.
double Nester::penetration(int fixed, int moving, cInt tx, cInt ty) {
  const Nfp& n = nfp(fixed, moving);
  if (tx <= n.box.minx || tx >= n.box.maxx || ty <= n.box.miny || ty >= n.box.maxy) return 0;
  // Winding number of t: crossings of the ray to its right, per ring (rings whose box misses t
  // cannot contain it); only the edges of t's slab can cross it.
  const int k0 = int(std::clamp<cInt>((ty - n.sy0) / n.sh, 0, n.slabs - 1));
  constexpr std::size_t kRings = 64;
  std::array<signed char, kRings> parity{};
  std::vector<signed char> many;
  signed char* inside = parity.data();
  if (n.paths.size() > kRings) many.assign(n.paths.size(), 0), inside = many.data();
  for (std::uint32_t q = n.slab_start[std::size_t(k0)]; q < n.slab_start[std::size_t(k0) + 1]; ++q) {
    const Nfp::Edge& e = n.edges[n.slab_edges[q]];
    const IntPoint& a = e.a;
    const IntPoint& c = e.c;
    if ((a.Y > ty) == (c.Y > ty)) continue;
    if (a.X < tx && c.X < tx) continue;  // wholly left of t
    const Box& b = n.ring_box[std::size_t(e.ring)];
    if (!(tx > b.minx && tx < b.maxx && ty > b.miny && ty < b.maxy)) continue;
    const std::int64_t ex = c.X - a.X, ey = c.Y - a.Y;
    const std::int64_t cr = ex * (ty - a.Y) - ey * (tx - a.X);  // |coordinates| < 2^30: no overflow
    if (ey > 0 ? cr > 0 : cr < 0) inside[e.ring] ^= 1;
  }
  int winding = 0;
  for (std::size_t r = 0; r < n.paths.size(); ++r)
    if (inside[r]) winding += n.ring_sign[r];
  if (winding <= 0) return 0;
  // Inside: the distance to the boundary (0 on it), slab by slab outward from t's own until the
  // slabs left are farther away than the nearest edge found.
  double best2 = std::numeric_limits<double>::max();
  auto scan = [&](int k) {
    for (std::uint32_t q = n.slab_start[std::size_t(k)]; q < n.slab_start[std::size_t(k) + 1]; ++q) {
      const Nfp::Edge& e = n.edges[n.slab_edges[q]];
      const IntPoint& a = e.a;
      const IntPoint& c = e.c;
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
  };
  scan(k0);
  for (int d = 1;; ++d) {
    const int lo = k0 - d, hi = k0 + d;
    // The vertical gap from t to the nearest point of slab lo / hi.
    const double glo = lo >= 0 ? double(ty - (n.sy0 + cInt(lo + 1) * n.sh)) : -1;
    const double ghi = hi < n.slabs ? double(n.sy0 + cInt(hi) * n.sh - ty) : -1;
    const bool scan_lo = lo >= 0 && (glo <= 0 || glo * glo < best2);
    const bool scan_hi = hi < n.slabs && (ghi <= 0 || ghi * ghi < best2);
    if (!scan_lo && !scan_hi) break;
    if (scan_lo) scan(lo);
    if (scan_hi) scan(hi);
  }
  // Within kEps of the boundary counts as touching, like the clamped positions of the decoder
  // (degenerate fits, see the top); this also covers t on the boundary.
  const double d = std::sqrt(best2);
  return d <= double(kEps) ? 0 : d;
}

Separator::Separator(Nester& nester, std::vector<Slot> slots, std::vector<Rect> bins, std::uint64_t seed,
                     int workers, int threads)
    : nester_(nester),
      slots_(std::move(slots)),
      bins_(std::move(bins)),
      n_(slots_.size()),
      rng_(seed),
      team_(std::size_t(std::max(1, workers))),
      nt_(std::max(1, std::min<int>(threads, int(team_.size())))),
      gate_(nt_) {
  const std::size_t n = n_;
  const auto& orients = nester_.orients_;
  size_.resize(n), diam_.resize(n), min_dim_.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    const Box& b = orients[std::size_t(slots_[i].orients[0])].box;
    size_[i] = std::sqrt(slots_[i].area);
    diam_[i] = std::hypot(double(b.maxx - b.minx), double(b.maxy - b.miny));
    min_dim_[i] = double(std::min(b.maxx - b.minx, b.maxy - b.miny));
  }
  eps_.resize(n * n), pen_.resize(n * n);
  for (std::size_t i = 0; i < n; ++i)
    for (std::size_t j = 0; j < n; ++j) {
      eps_[i * n + j] = kEpsDiam * std::max(diam_[i], diam_[j]);
      pen_[i * n + j] = std::sqrt(size_[i] * size_[j]);
    }
  w_.assign(n * n, 1.0);
  for (const Slot& s : slots_)
    for (int o : s.orients)
      widest_ = std::max(widest_, orients[std::size_t(o)].nbox.maxx - orients[std::size_t(o)].nbox.minx);
  // Large parts: the biggest movable ones that make up kLargeShare of the movable area.
  {
    std::vector<std::size_t> by_area;
    for (std::size_t i = 0; i < n; ++i)
      if (!slots_[i].fixed) by_area.push_back(i);
    std::stable_sort(by_area.begin(), by_area.end(),
                     [&](std::size_t a, std::size_t b) { return slots_[a].area > slots_[b].area; });
    double sum = 0, all = 0;
    for (std::size_t i : by_area) all += slots_[i].area;
    double cutoff = 0;
    for (std::size_t i : by_area) {
      sum += slots_[i].area;
      if (sum > kLargeShare * all) {
        cutoff = slots_[i].area;
        break;
      }
    }
    for (std::size_t i = 0; i < n; ++i)
      if (!slots_[i].fixed && slots_[i].area >= cutoff) large_.push_back(i);
  }
  for (std::size_t t = 0; t < team_.size(); ++t) team_[t].rng.seed(mix(seed ^ mix(std::uint64_t(t) + 11)));
  for (int t = 1; t < nt_; ++t)
    helpers_.emplace_back([this] {
      for (;;) {
        gate_.arrive_and_wait();  // a pass starts (or the separator ends)
        if (stop_) return;
        for (std::size_t k = next_++; k < team_.size(); k = next_++) pass(team_[k]);
        gate_.arrive_and_wait();  // the pass is done
      }
    });
}

Separator::~Separator() {
  if (nt_ <= 1) return;
  stop_ = true;
  gate_.arrive_and_wait();
}

std::pair<cInt, cInt> Separator::xr(int o, int b) const {
  const Orient& ori = nester_.orients_[std::size_t(o)];
  const Rect& r = bins_[std::size_t(b)];
  const cInt x0 = r.x0 - ori.box.minx;
  return {x0, std::max(x0, r.x1 - ori.box.maxx)};
}

std::pair<cInt, cInt> Separator::yr(int o, int b) const {
  const Orient& ori = nester_.orients_[std::size_t(o)];
  const Rect& r = bins_[std::size_t(b)];
  const cInt y0 = r.y0 - ori.box.miny;
  return {y0, std::max(y0, r.y1 - ori.box.maxy)};
}

void Separator::clamp_in(Spot& p) const {
  const auto [x0, x1] = xr(p.o, p.b);
  const auto [y0, y1] = yr(p.o, p.b);
  p.x = std::clamp(p.x, x0, x1);
  p.y = std::clamp(p.y, y0, y1);
}

cInt Separator::right(const State& s, int b) const {
  cInt r = std::numeric_limits<cInt>::min();
  for (std::size_t i = 0; i < n_; ++i)
    if (!slots_[i].fixed && (b < 0 || s[i].b == b)) r = std::max(r, s[i].x + nester_.orients_[std::size_t(s[i].o)].box.maxx);
  return r;
}

cInt Separator::top(const State& s, int b) const {
  cInt r = std::numeric_limits<cInt>::min();
  for (std::size_t i = 0; i < n_; ++i)
    if (!slots_[i].fixed && (b < 0 || s[i].b == b)) r = std::max(r, s[i].y + nester_.orients_[std::size_t(s[i].o)].box.maxy);
  return r;
}

// Boxes of two placed orients apart (then so are the parts: no penetration)? Different bins
// never meet.
bool Separator::apart(int oi, int bi, cInt xi, cInt yi, const Spot& pj) const {
  if (bi != pj.b) return true;
  const Box& a = nester_.orients_[std::size_t(oi)].nbox;
  const Box& b = nester_.orients_[std::size_t(pj.o)].nbox;
  return xi + a.maxx <= pj.x + b.minx || xi + a.minx >= pj.x + b.maxx || yi + a.maxy <= pj.y + b.miny ||
         yi + a.miny >= pj.y + b.maxy;
}

double Separator::pair_loss(const State& s, std::size_t i, std::size_t j) {
  if (slots_[i].fixed && slots_[j].fixed) return 0.0;
  if (slots_[i].fixed) std::swap(i, j);  // the fixed one is the NFP's fixed part
  if (apart(s[i].o, s[i].b, s[i].x, s[i].y, s[j])) return 0.0;
  return loss(i, j, nester_.penetration(s[j].o, s[i].o, s[i].x - s[j].x, s[i].y - s[j].y));
}

void Separator::recompute_row(Work& k, std::size_t i) {
  for (std::size_t j = 0; j < n_; ++j) {
    if (j == i) continue;
    const double v = pair_loss(k.s, i, j);
    k.ov[i * n_ + j] = k.ov[j * n_ + i] = v;
  }
}

void Separator::recompute_all(Work& k) {
  const std::size_t n = n_;
  k.ov.assign(n * n, 0.0);
  for (std::size_t i = 0; i < n; ++i)
    for (std::size_t j = i + 1; j < n; ++j) k.ov[i * n + j] = k.ov[j * n + i] = pair_loss(k.s, i, j);
}

double Separator::total(const Work& k) const {
  double t = 0;
  for (std::size_t i = 0; i < n_; ++i)
    for (std::size_t j = i + 1; j < n_; ++j) t += k.ov[i * n_ + j];
  return t;
}

double Separator::weighted_total(const Work& k) const {
  double t = 0;
  for (std::size_t i = 0; i < n_; ++i)
    for (std::size_t j = i + 1; j < n_; ++j) t += w_[i * n_ + j] * k.ov[i * n_ + j];
  return t;
}

void Separator::reset_weights() { std::fill(w_.begin(), w_.end(), 1.0); }

// The slots sorted by the left edge of their nesting box: a query box meets only those from its
// left edge minus the widest box to its right edge.
void Separator::index_all(Work& k) {
  k.xs.resize(n_);
  for (std::size_t i = 0; i < n_; ++i) k.xs[i] = {left_key(k.s[i]), i};
  std::sort(k.xs.begin(), k.xs.end());
}

void Separator::index_move(Work& k, std::size_t i, const Spot& to) {
  auto& xs = k.xs;
  xs.erase(std::lower_bound(xs.begin(), xs.end(), std::pair<cInt, std::size_t>{left_key(k.s[i]), i}));
  const std::pair<cInt, std::size_t> e{left_key(to), i};
  xs.insert(std::lower_bound(xs.begin(), xs.end(), e), e);
  k.s[i] = to;
}

// Weighted loss of slot i at (o, b, x, y) against all others; stops once at or above `cutoff`.
double Separator::cost(const Work& k, std::size_t i, int o, int b, cInt x, cInt y, double cutoff) {
  const State& s = k.s;
  const auto& xs = k.xs;
  double f = 0;
  const Box& nb = nester_.orients_[std::size_t(o)].nbox;
  const cInt qa = x + nb.minx - widest_, qb = x + nb.maxx;
  auto it = std::lower_bound(xs.begin(), xs.end(), std::pair<cInt, std::size_t>{qa, 0});
  for (; it != xs.end() && it->first < qb && f < cutoff; ++it) {
    const std::size_t j = it->second;
    if (j == i || apart(o, b, x, y, s[j])) continue;
    const double d = nester_.penetration(s[j].o, o, x - s[j].x, y - s[j].y);
    if (d > 0) f += w_[i * n_ + j] * loss(i, j, d);
  }
  return f;
}

void Separator::move_item(Work& k, std::size_t i) {
  struct Sample {
    Spot p;
    double f;
  };
  const State& s = k.s;
  std::mt19937_64& g = k.rng;
  const std::vector<int>& os = slots_[i].orients;
  const Spot c = s[i];
  const double here = cost(k, i, c.o, c.b, c.x, c.y, std::numeric_limits<double>::max());
  if (here == 0) return;
  // The best kDescents samples, at least kUnique * least extent apart.
  const double unique = kUnique * min_dim_[i];
  std::vector<Sample> top;
  top.reserve(kDescents + 1);
  auto bound = [&] { return top.size() < std::size_t(kDescents) ? std::numeric_limits<double>::max() : top.back().f; };
  auto report = [&](const Spot& p, double f) {
    if (f >= bound()) return;
    for (std::size_t t = 0; t < top.size(); ++t) {
      if (top[t].p.o == p.o && top[t].p.b == p.b && std::abs(double(top[t].p.x - p.x)) < unique &&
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
  auto eval = [&](Spot p, double cutoff) {
    clamp_in(p);
    return Sample{p, cost(k, i, p.o, p.b, p.x, p.y, cutoff)};
  };
  report(c, here);
  const Box& cb = nester_.orients_[std::size_t(c.o)].box;
  const cInt hw = (cb.maxx - cb.minx) / 2, hh = (cb.maxy - cb.miny) / 2;
  for (int q = 0; q < kFocusSamples && top.front().f > 0; ++q) {
    const int o = os[g() % os.size()];
    const Sample t = eval({o, c.b, c.x + rint(g, -hw, hw), c.y + rint(g, -hh, hh)}, bound());
    report(t.p, t.f);
  }
  const int nb = int(bins_.size());
  for (int q = 0; q < kContainerSamples && top.front().f > 0; ++q) {
    const int o = os[g() % os.size()];
    const int b = slots_[i].home >= 0 ? slots_[i].home : (nb > 1 ? int(g() % std::uint64_t(nb)) : 0);
    const auto [x0, x1] = xr(o, b);
    const auto [y0, y1] = yr(o, b);
    const Sample t = eval({o, b, rint(g, x0, x1), rint(g, y0, y1)}, bound());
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
      const Sample a = eval({from.p.o, from.p.b, from.p.x + ax, from.p.y + ay}, from.f);
      const Sample b = eval({from.p.o, from.p.b, from.p.x - ax, from.p.y - ay}, from.f);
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
    const Sample d = descend(t, kCoarse0 * min_dim_[i], kCoarse1 * min_dim_[i]);
    report(d.p, d.f);
  }
  Sample best = top.front();
  if (best.f > 0) best = descend(best, kFine0 * min_dim_[i], std::max(1.0, kFine1 * min_dim_[i]));
  index_move(k, i, best.p);
  recompute_row(k, i);
}

// One pass: every overlapping movable slot of k moved once, in random order.
void Separator::pass(Work& k) {
  std::vector<std::size_t> idx;
  for (std::size_t i = 0; i < n_; ++i) {
    if (slots_[i].fixed) continue;
    bool any = false;
    for (std::size_t j = 0; j < n_ && !any; ++j) any = k.ov[i * n_ + j] > 0;
    if (any) idx.push_back(i);
  }
  std::shuffle(idx.begin(), idx.end(), k.rng);
  for (std::size_t i : idx) move_item(k, i);
  k.moves += long(idx.size());
}

// The workers each make a pass from m; m becomes the one with the least weighted loss (ties: the
// first), whatever the thread count.
void Separator::team_pass(Work& m) {
  for (Work& k : team_) k.s = m.s, k.ov = m.ov, k.xs = m.xs, k.moves = 0;
  next_ = 0;
  if (nt_ > 1) gate_.arrive_and_wait();
  for (std::size_t t = next_++; t < team_.size(); t = next_++) pass(team_[t]);
  if (nt_ > 1) gate_.arrive_and_wait();
  std::size_t pick = 0;
  double best = std::numeric_limits<double>::max();
  for (std::size_t t = 0; t < team_.size(); ++t) {
    used_ += team_[t].moves;
    const double v = weighted_total(team_[t]);
    if (v < best) best = v, pick = t;
  }
  std::swap(m.s, team_[pick].s);
  std::swap(m.ov, team_[pick].ov);
  std::swap(m.xs, team_[pick].xs);
}

bool Separator::separate(Work& m, int no_improve_limit, int strike_limit, long limit, Clock::time_point until) {
  const std::size_t n = n_;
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
      team_pass(m);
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
          double& v = w_[i * n + j];
          const double o = m.ov[i * n + j];
          v = std::max(1.0, v * (o > 0 ? kWeightMin + (kWeightMax - kWeightMin) * o / max_loss : kWeightDecay));
          w_[j * n + i] = v;
        }
    }
    if (initial * 0.98 <= min_loss) ++strikes;
    else strikes = 0;
    m.s = best_s;
    recompute_all(m);
    index_all(m);
  }
  return false;
}

// Is the point (px, py) inside slot i of s (its nesting shape)?
bool Separator::covers(const State& s, std::size_t i, cInt px, cInt py) const {
  const Orient& ori = nester_.orients_[std::size_t(s[i].o)];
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
}

void Separator::disrupt(State& s) {
  const std::size_t n = n_;
  if (n < 2 || large_.empty()) return;
  const std::size_t a = large_[rng_() % large_.size()];
  std::vector<std::size_t> other;
  for (std::size_t b : large_)
    if (std::abs(slots_[b].area - slots_[a].area) > 0.01 * slots_[a].area && std::abs(diam_[b] - diam_[a]) > 0.01 * diam_[a])
      other.push_back(b);
  if (other.empty())
    for (std::size_t b = 0; b < n; ++b)
      if (b != a && !slots_[b].fixed) other.push_back(b);
  if (other.empty()) return;
  const std::size_t b = other[rng_() % other.size()];
  std::vector<std::size_t> on_a, on_b;
  for (std::size_t k = 0; k < n; ++k) {
    if (k == a || k == b || slots_[k].fixed) continue;
    if (s[k].b == s[a].b && covers(s, a, s[k].x, s[k].y)) on_a.push_back(k);
    else if (s[k].b == s[b].b && covers(s, b, s[k].x, s[k].y)) on_b.push_back(k);
  }
  const cInt dx = s[b].x - s[a].x, dy = s[b].y - s[a].y;
  const int ba = s[a].b, bb = s[b].b;
  std::swap(s[a].x, s[b].x);
  std::swap(s[a].y, s[b].y);
  std::swap(s[a].b, s[b].b);
  for (std::size_t k : on_a) s[k].x += dx, s[k].y += dy, s[k].b = bb;
  for (std::size_t k : on_b) s[k].x -= dx, s[k].y -= dy, s[k].b = ba;
  for (std::size_t k = 0; k < n; ++k)
    if (!slots_[k].fixed) clamp_in(s[k]);
}

bool Separator::feasible(const State& s) {
  Work check;
  check.s = s;
  recompute_all(check);
  if (total(check) != 0) return false;
  for (std::size_t i = 0; i < n_; ++i) {
    if (slots_[i].fixed) continue;
    const Spot& p = s[i];
    if (p.b < 0 || p.b >= int(bins_.size())) return false;
    const auto [x0, x1] = xr(p.o, p.b);
    const auto [y0, y1] = yr(p.o, p.b);
    if (p.x < x0 || p.x > x1 || p.y < y0 || p.y > y1) return false;
  }
  return true;
}

}  // namespace crdbrd::layout::nest_detail
