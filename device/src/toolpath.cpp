// Cut order and travel: score first, insides before the contours around them, short travel.
#include "crdbrd/device/toolpath.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <unordered_map>

namespace crdbrd::device {

using layout::Operation;

double Stroke::length_mm() const {
  double l = 0;
  for (std::size_t i = 1; i < points.size(); ++i) l += norm(points[i] - points[i - 1]);
  return l;
}

double travel_length_mm(const std::vector<Stroke>& strokes, Vec2 start) {
  double t = 0;
  Vec2 at = start;
  for (const Stroke& s : strokes) {
    t += norm(s.start() - at);
    at = s.end();
  }
  return t;
}

namespace {

struct Box {
  double x0 = std::numeric_limits<double>::max(), y0 = x0, x1 = -x0, y1 = -x0;
  void add(Vec2 p) {
    x0 = std::min(x0, p.x), y0 = std::min(y0, p.y), x1 = std::max(x1, p.x), y1 = std::max(y1, p.y);
  }
  bool contains(const Box& b) const { return b.x0 >= x0 && b.x1 <= x1 && b.y0 >= y0 && b.y1 <= y1; }
};

/// A path to run: closed contours may start at any vertex, open ones run either way.
struct Item {
  Operation op;
  int piece;
  std::vector<Vec2> pts;  // closed: no repeated first point
  bool closed;
  Box box;
  std::vector<int> before;  // items that must run before this one
};

/// Even-odd point in polygon.
bool inside(Vec2 p, const std::vector<Vec2>& poly) {
  bool in = false;
  for (std::size_t i = 0, j = poly.size() - 1; i < poly.size(); j = i++) {
    const Vec2 a = poly[i], b = poly[j];
    if ((a.y > p.y) != (b.y > p.y) && p.x < (b.x - a.x) * (p.y - a.y) / (b.y - a.y) + a.x) in = !in;
  }
  return in;
}

/// A visit of an item: where the tool goes down and where it comes up.
struct Visit {
  int item;
  int vertex = 0;        // closed: the start vertex
  bool reversed = false;  // open: run from the last point
};

class Tour {
 public:
  Tour(const std::vector<Item>& items, Vec2 start) : items_(items), start_(start) {}

  Vec2 entry(const Visit& v) const {
    const Item& it = items_[v.item];
    if (it.closed) return it.pts[v.vertex];
    return v.reversed ? it.pts.back() : it.pts.front();
  }
  Vec2 exit(const Visit& v) const {
    const Item& it = items_[v.item];
    if (it.closed) return it.pts[v.vertex];
    return v.reversed ? it.pts.front() : it.pts.back();
  }
  Vec2 exit_before(const std::vector<Visit>& t, std::size_t i) const { return i == 0 ? start_ : exit(t[i - 1]); }

  /// Nearest neighbour among the items whose predecessors have all run.
  std::vector<Visit> nearest_neighbour(const std::vector<int>& group) const {
    std::vector<Visit> t;
    std::unordered_map<int, int> waiting;  // item -> predecessors not yet run
    std::vector<int> ready;
    std::map<int, std::vector<int>> after;  // item -> items waiting on it
    for (int i : group) {
      waiting[i] = static_cast<int>(items_[i].before.size());
      for (int b : items_[i].before) after[b].push_back(i);
      if (items_[i].before.empty()) ready.push_back(i);
    }
    Vec2 at = start_;
    while (!ready.empty()) {
      double best = std::numeric_limits<double>::max();
      std::size_t best_k = 0;
      Visit bv{0};
      for (std::size_t k = 0; k < ready.size(); ++k) {
        const Item& it = items_[ready[k]];
        if (it.closed) {
          for (std::size_t v = 0; v < it.pts.size(); ++v) {
            const double d = norm(it.pts[v] - at);
            if (d < best) best = d, best_k = k, bv = Visit{ready[k], static_cast<int>(v), false};
          }
        } else {
          const double d0 = norm(it.pts.front() - at), d1 = norm(it.pts.back() - at);
          if (d0 < best) best = d0, best_k = k, bv = Visit{ready[k], 0, false};
          if (d1 < best) best = d1, best_k = k, bv = Visit{ready[k], 0, true};
        }
      }
      t.push_back(bv);
      at = exit(bv);
      ready.erase(ready.begin() + static_cast<std::ptrdiff_t>(best_k));
      for (int n : after[bv.item])
        if (--waiting[n] == 0) ready.push_back(n);
    }
    return t;
  }

  /// 2-opt: reverse t[i..j] when it shortens the travel and no item in it must run before
  /// another in it. Returns whether anything improved.
  bool two_opt(std::vector<Visit>& t, int max_rounds) const {
    const std::size_t n = t.size();
    if (n < 3) return false;
    std::vector<std::size_t> pos(items_.size(), 0);
    bool any = false;
    for (int round = 0; round < max_rounds; ++round) {
      bool improved = false;
      for (std::size_t k = 0; k < n; ++k) pos[t[k].item] = k;
      for (std::size_t i = 0; i + 1 < n; ++i) {
        const Vec2 a = exit_before(t, i);
        const Vec2 b = entry(t[i]);
        const double ab = norm(b - a);
        for (std::size_t j = i + 1; j < n; ++j) {
          // Reversed, t[j] comes first (entered where it used to exit) and t[i] last.
          const double before = ab + (j + 1 < n ? norm(entry(t[j + 1]) - exit(t[j])) : 0);
          const double after = norm(exit(t[j]) - a) + (j + 1 < n ? norm(entry(t[j + 1]) - entry(t[i])) : 0);
          if (after >= before - 1e-9) continue;
          if (!reversible(t, pos, i, j)) continue;
          std::reverse(t.begin() + static_cast<std::ptrdiff_t>(i), t.begin() + static_cast<std::ptrdiff_t>(j) + 1);
          for (std::size_t k = i; k <= j; ++k) {
            t[k].reversed = !t[k].reversed;
            pos[t[k].item] = k;
          }
          improved = any = true;
          break;  // t[i] changed: restart its inner loop with the new neighbour
        }
      }
      if (!improved) break;
    }
    return any;
  }

  /// Each closed contour starts at the vertex closest to both its neighbours' ends.
  void choose_starts(std::vector<Visit>& t) const {
    for (std::size_t k = 0; k < t.size(); ++k) {
      const Item& it = items_[t[k].item];
      if (!it.closed) continue;
      const Vec2 a = exit_before(t, k);
      const bool has_next = k + 1 < t.size();
      const Vec2 b = has_next ? entry(t[k + 1]) : Vec2{};
      double best = std::numeric_limits<double>::max();
      for (std::size_t v = 0; v < it.pts.size(); ++v) {
        const double d = norm(it.pts[v] - a) + (has_next ? norm(it.pts[v] - b) : 0);
        if (d < best) best = d, t[k].vertex = static_cast<int>(v);
      }
    }
  }

 private:
  bool reversible(const std::vector<Visit>& t, const std::vector<std::size_t>& pos, std::size_t i,
                  std::size_t j) const {
    for (std::size_t k = i; k <= j; ++k)
      for (int b : items_[t[k].item].before)
        if (pos[b] >= i && pos[b] <= j) return false;
    return true;
  }

  const std::vector<Item>& items_;
  Vec2 start_;
};

Stroke to_stroke(const Item& it, const Visit& v) {
  Stroke s;
  s.operation = it.op;
  s.piece_id = it.piece;
  s.closed = it.closed;
  if (it.closed) {
    const std::size_t n = it.pts.size();
    for (std::size_t k = 0; k <= n; ++k) s.points.push_back(it.pts[(v.vertex + k) % n]);
  } else {
    s.points = it.pts;
    if (v.reversed) std::reverse(s.points.begin(), s.points.end());
  }
  return s;
}

/// Cuts that run along an earlier cut are left out there: the strokes are split into the parts
/// no earlier stroke covered. Segments are matched when collinear within `tol` and overlapping.
class SharedEdges {
 public:
  explicit SharedEdges(double tol) : tol_(tol), cell_(std::max(5.0, 100 * tol)) {}

  /// The parts of `s` not yet cut; then `s` counts as cut.
  std::vector<Stroke> cut(const Stroke& s, int& merged) {
    std::vector<Stroke> out;
    int touched = 0;
    Stroke cur = s;
    cur.points.clear();
    cur.closed = false;
    auto flush = [&] {
      if (cur.points.size() >= 2) out.push_back(cur);
      cur.points.clear();
    };
    for (std::size_t k = 1; k < s.points.size(); ++k) {
      const Vec2 a = s.points[k - 1], b = s.points[k];
      // Parameter intervals of [a, b] covered by earlier segments.
      std::vector<std::pair<double, double>> cov;
      const Vec2 d = b - a;
      const double len = norm(d);
      if (len > 0) {
        for (std::size_t id : nearby(a, b)) {
          const auto& [p, q] = segs_[id];
          const double dp = std::abs(cross(d, p - a)) / len, dq = std::abs(cross(d, q - a)) / len;
          if (dp > tol_ || dq > tol_) continue;
          double t0 = dot(p - a, d) / (len * len), t1 = dot(q - a, d) / (len * len);
          if (t0 > t1) std::swap(t0, t1);
          t0 = std::max(t0, 0.0), t1 = std::min(t1, 1.0);
          if (t1 - t0 > tol_ / len) cov.emplace_back(t0, t1);
        }
      }
      std::sort(cov.begin(), cov.end());
      if (!cov.empty()) ++touched;
      double t = 0;
      auto keep = [&](double u0, double u1) {
        if ((u1 - u0) * len <= tol_) return;
        const Vec2 p0 = a + u0 * d, p1 = a + u1 * d;
        if (cur.points.empty() || norm(cur.points.back() - p0) > 1e-9) {  // after a gap
          flush();
          cur.points.push_back(p0);
        }
        cur.points.push_back(p1);
      };
      for (const auto& [c0, c1] : cov) {
        if (c0 > t) keep(t, c0);
        t = std::max(t, c1);
      }
      if (t < 1) keep(t, 1);
    }
    flush();
    for (std::size_t k = 1; k < s.points.size(); ++k) add(s.points[k - 1], s.points[k]);
    if (touched == 0) return {s};  // an untouched closed contour stays closed
    merged += touched;
    return out;
  }

 private:
  using Key = std::pair<long, long>;
  Key key(double x, double y) const { return {std::lround(std::floor(x / cell_)), std::lround(std::floor(y / cell_))}; }
  template <class F>
  void cells(Vec2 a, Vec2 b, F&& f) const {
    const Key k0 = key(std::min(a.x, b.x) - tol_, std::min(a.y, b.y) - tol_);
    const Key k1 = key(std::max(a.x, b.x) + tol_, std::max(a.y, b.y) + tol_);
    for (long i = k0.first; i <= k1.first; ++i)
      for (long j = k0.second; j <= k1.second; ++j) f(Key{i, j});
  }
  void add(Vec2 a, Vec2 b) {
    const std::size_t id = segs_.size();
    segs_.emplace_back(a, b);
    cells(a, b, [&](Key k) { grid_[k].push_back(id); });
  }
  std::vector<std::size_t> nearby(Vec2 a, Vec2 b) const {
    std::vector<std::size_t> ids;
    cells(a, b, [&](Key k) {
      auto it = grid_.find(k);
      if (it != grid_.end()) ids.insert(ids.end(), it->second.begin(), it->second.end());
    });
    std::sort(ids.begin(), ids.end());
    ids.erase(std::unique(ids.begin(), ids.end()), ids.end());
    return ids;
  }

  double tol_, cell_;
  std::vector<std::pair<Vec2, Vec2>> segs_;
  std::map<Key, std::vector<std::size_t>> grid_;
};

}  // namespace

SheetToolpath plan_toolpath(const layout::Sheet& sheet, const ToolpathOptions& options) {
  std::vector<Item> items;
  for (const auto& p : sheet.paths) {
    std::vector<Vec2> pts = p.line.points;
    if (p.line.closed && pts.size() > 1 && pts.front() == pts.back()) pts.pop_back();
    if (pts.size() < 2) continue;
    Item it{p.operation, p.piece_id, std::move(pts), p.line.closed && p.line.points.size() >= 3, {}, {}};
    for (Vec2 q : it.pts) it.box.add(q);
    items.push_back(std::move(it));
  }
  // Rule 2: a cut inside a closed cut runs before it.
  for (std::size_t b = 0; b < items.size(); ++b) {
    if (!items[b].closed || items[b].op == Operation::score) continue;
    for (std::size_t a = 0; a < items.size(); ++a) {
      if (a == b || items[a].op == Operation::score || !items[b].box.contains(items[a].box)) continue;
      if (inside(items[a].pts[0], items[b].pts)) items[b].before.push_back(static_cast<int>(a));
    }
  }
  std::vector<int> score, cuts;
  for (std::size_t i = 0; i < items.size(); ++i)
    (items[i].op == Operation::score ? score : cuts).push_back(static_cast<int>(i));

  SheetToolpath out;
  Vec2 at = options.start_mm;
  for (const std::vector<int>* group : {&score, &cuts}) {
    const Tour tour(items, at);
    std::vector<Visit> t;
    if (options.optimize) {
      t = tour.nearest_neighbour(*group);
      for (int round = 0; round < 3; ++round) {
        const bool changed = tour.two_opt(t, 50);
        tour.choose_starts(t);
        if (!changed) break;
      }
    } else {
      // The layout's own order, made to keep rule 2 (a stable topological order).
      std::vector<char> done(items.size(), 0);
      std::size_t left = group->size();
      while (left > 0) {
        for (int i : *group) {
          if (done[i]) continue;
          bool ok = true;
          for (int b : items[i].before) ok = ok && done[b];
          if (!ok) continue;
          done[i] = 1, --left;
          t.push_back(Visit{i});
        }
      }
    }
    for (const Visit& v : t) out.strokes.push_back(to_stroke(items[v.item], v));
    if (!out.strokes.empty()) at = out.strokes.back().end();
  }
  if (options.merge_shared_edges) {
    SharedEdges shared(options.merge_tolerance_mm);
    std::vector<Stroke> merged;
    for (const Stroke& s : out.strokes) {
      if (s.operation == Operation::score) {
        merged.push_back(s);
        continue;
      }
      for (Stroke& part : shared.cut(s, out.merged_segments)) merged.push_back(std::move(part));
    }
    out.strokes = std::move(merged);
  }
  out.travel_mm = travel_length_mm(out.strokes, options.start_mm);
  for (const Stroke& s : out.strokes) out.cut_mm += s.length_mm();
  return out;
}

}  // namespace crdbrd::device
