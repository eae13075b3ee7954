/// \file nest_geometry.cpp
/// Integer-grid geometry for the nester: see nest_geometry.hpp.
///
/// No-fit polygons are built from convex pieces: A ⊕ (−B) = ∪ (A_i ⊕ (−B_j)) exactly, and the sum
/// of two convex polygons is the convex hull of the pairwise vertex sums. Unlike Clipper's own
/// MinkowskiSum (a union of |A|·|B| edge quads, far slower for outlines with slit notches) this
/// is a union of a few dozen small convex polygons, and the real holes of the NFP (where B fits
/// into a hole or a closed concavity of A) come out of the union by themselves.
#include "nest_geometry.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <map>
#include <utility>

namespace crdbrd::layout::nestgeo {

namespace CL = ClipperLib;

namespace {

using i64 = std::int64_t;

i64 cross3(const IntPoint& a, const IntPoint& b, const IntPoint& c) {
  return (b.X - a.X) * (c.Y - a.Y) - (b.Y - a.Y) * (c.X - a.X);
}

double seg_dist(const IntPoint& p, const IntPoint& a, const IntPoint& b) {
  const double dx = double(b.X - a.X), dy = double(b.Y - a.Y);
  const double px = double(p.X - a.X), py = double(p.Y - a.Y);
  const double l2 = dx * dx + dy * dy;
  double t = l2 > 0 ? (px * dx + py * dy) / l2 : 0;
  t = std::clamp(t, 0.0, 1.0);
  const double ex = px - t * dx, ey = py - t * dy;
  return std::sqrt(ex * ex + ey * ey);
}

// Ear clipping of a simple counter-clockwise ring; empty on failure.
std::vector<std::array<int, 3>> ear_clip(const Path& P) {
  std::vector<std::array<int, 3>> tris;
  std::vector<int> idx(P.size());
  for (std::size_t i = 0; i < P.size(); ++i) idx[i] = int(i);
  auto in_tri = [&](const IntPoint& p, int a, int b, int c) {
    return cross3(P[a], P[b], p) >= 0 && cross3(P[b], P[c], p) >= 0 && cross3(P[c], P[a], p) >= 0;
  };
  std::size_t i = 0;
  while (idx.size() > 3) {
    const std::size_t m = idx.size();
    bool found = false;
    for (std::size_t tries = 0; tries < m; ++tries) {
      if (i >= m) i = 0;
      const int a = idx[(i + m - 1) % m], b = idx[i], c = idx[(i + 1) % m];
      const i64 cr = cross3(P[a], P[b], P[c]);
      if (cr == 0) {  // collinear or a zero-area spike: dropping b changes no area
        idx.erase(idx.begin() + long(i));
        found = true;
        break;
      }
      if (cr > 0) {
        bool ok = true;
        for (int j : idx) {
          if (j == a || j == b || j == c) continue;
          const IntPoint& q = P[j];
          if (q == P[a] || q == P[b] || q == P[c]) continue;
          if (in_tri(q, a, b, c)) {
            ok = false;
            break;
          }
        }
        if (ok) {
          tris.push_back({a, b, c});
          idx.erase(idx.begin() + long(i));
          found = true;
          break;
        }
      }
      ++i;
    }
    if (!found) return {};
  }
  if (idx.size() == 3 && cross3(P[idx[0]], P[idx[1]], P[idx[2]]) > 0)
    tris.push_back({idx[0], idx[1], idx[2]});
  return tris;
}

bool convex_ring(const Path& P, const std::vector<int>& poly) {
  const std::size_t m = poly.size();
  for (std::size_t k = 0; k < m; ++k)
    if (cross3(P[poly[(k + m - 1) % m]], P[poly[k]], P[poly[(k + 1) % m]]) < 0) return false;
  return true;
}

// Hertel–Mehlhorn: merge triangles across diagonals while the union stays convex.
std::vector<Path> merge_convex(const Path& P, const std::vector<std::array<int, 3>>& tris) {
  std::vector<std::vector<int>> polys;
  for (const auto& t : tris) polys.push_back({t[0], t[1], t[2]});
  std::vector<bool> alive(polys.size(), true);
  std::map<std::pair<int, int>, int> owner;  // directed edge -> polygon
  for (std::size_t p = 0; p < polys.size(); ++p)
    for (std::size_t k = 0; k < 3; ++k) owner[{polys[p][k], polys[p][(k + 1) % 3]}] = int(p);
  bool changed = true;
  while (changed) {
    changed = false;
    for (std::size_t p = 0; p < polys.size(); ++p) {
      if (!alive[p]) continue;
      for (std::size_t k = 0; k < polys[p].size(); ++k) {
        const std::vector<int>& A = polys[p];
        const int a = A[k], b = A[(k + 1) % A.size()];
        auto it = owner.find({b, a});
        if (it == owner.end()) continue;
        const int q = it->second;
        if (q == int(p) || !alive[q]) continue;
        const std::vector<int>& B = polys[q];
        // merged: A from b around to a, then B from after a to before b.
        std::vector<int> merged;
        const std::size_t na = A.size(), nb = B.size();
        for (std::size_t s = 0; s < na; ++s) merged.push_back(A[(k + 1 + s) % na]);  // b ... a
        std::size_t ia = 0;
        while (B[ia] != a) ++ia;
        for (std::size_t s = 1; s + 1 < nb; ++s) merged.push_back(B[(ia + s) % nb]);
        if (!convex_ring(P, merged)) continue;
        for (std::size_t s = 0; s < nb; ++s) owner.erase({B[s], B[(s + 1) % nb]});
        for (std::size_t s = 0; s < na; ++s) owner.erase({A[s], A[(s + 1) % na]});
        polys[p] = std::move(merged);
        alive[q] = false;
        const std::vector<int>& M = polys[p];
        for (std::size_t s = 0; s < M.size(); ++s) owner[{M[s], M[(s + 1) % M.size()]}] = int(p);
        changed = true;
        break;
      }
    }
  }
  std::vector<Path> out;
  for (std::size_t p = 0; p < polys.size(); ++p) {
    if (!alive[p]) continue;
    Path piece;
    for (int v : polys[p]) piece.push_back(P[v]);
    out.push_back(std::move(piece));
  }
  return out;
}

void pieces_of(const Path& outer, const Paths& holes, std::vector<Path>& out, int depth);

void pieces_of_tree(const CL::PolyTree& tree, std::vector<Path>& out, int depth) {
  for (CL::PolyNode* node = tree.GetFirst(); node; node = node->GetNext()) {
    if (node->IsHole()) continue;
    Paths holes;
    for (CL::PolyNode* h : node->Childs) holes.push_back(h->Contour);
    pieces_of(node->Contour, holes, out, depth);
  }
}

void pieces_of(const Path& outer_in, const Paths& holes, std::vector<Path>& out, int depth) {
  Path outer = outer_in;
  if (CL::Area(outer) < 0) std::reverse(outer.begin(), outer.end());
  if (holes.empty() || depth > 64) {
    const auto tris = ear_clip(outer);
    if (tris.empty()) {
      std::vector<IntPoint> pts(outer.begin(), outer.end());
      out.push_back(convex_hull(std::move(pts)));
    } else {
      for (Path& p : merge_convex(outer, tris)) out.push_back(std::move(p));
    }
    return;
  }
  // Cut the first hole open with two overlapping vertical half-planes.
  const Box hb = bounds(holes[0]);
  const Box ob = bounds(outer);
  if (hb.maxx - hb.minx < 6) {  // a hole too thin to cut: fill it (the shape only grows)
    pieces_of(outer, Paths(holes.begin() + 1, holes.end()), out, depth + 1);
    return;
  }
  const cInt c = hb.minx + (hb.maxx - hb.minx) / 2;
  Paths subject{outer};
  for (const Path& h : holes) subject.push_back(h);
  for (int side = 0; side < 2; ++side) {
    const cInt x0 = side == 0 ? ob.minx - 10 : c - 1;
    const cInt x1 = side == 0 ? c + 1 : ob.maxx + 10;
    const Path rect{{x0, ob.miny - 10}, {x1, ob.miny - 10}, {x1, ob.maxy + 10}, {x0, ob.maxy + 10}};
    CL::Clipper clip;
    clip.StrictlySimple(true);
    clip.AddPaths(subject, CL::ptSubject, true);
    clip.AddPath(rect, CL::ptClip, true);
    CL::PolyTree tree;
    clip.Execute(CL::ctIntersection, tree, CL::pftNonZero, CL::pftNonZero);
    pieces_of_tree(tree, out, depth + 1);
  }
}

}  // namespace

Box bounds(const Path& path) {
  Box b{std::numeric_limits<cInt>::max(), std::numeric_limits<cInt>::max(),
        std::numeric_limits<cInt>::min(), std::numeric_limits<cInt>::min()};
  for (const IntPoint& p : path) {
    b.minx = std::min(b.minx, p.X);
    b.miny = std::min(b.miny, p.Y);
    b.maxx = std::max(b.maxx, p.X);
    b.maxy = std::max(b.maxy, p.Y);
  }
  return b;
}

Box bounds(const Paths& paths) {
  Box b{std::numeric_limits<cInt>::max(), std::numeric_limits<cInt>::max(),
        std::numeric_limits<cInt>::min(), std::numeric_limits<cInt>::min()};
  for (const Path& path : paths) {
    const Box c = bounds(path);
    b.minx = std::min(b.minx, c.minx);
    b.miny = std::min(b.miny, c.miny);
    b.maxx = std::max(b.maxx, c.maxx);
    b.maxy = std::max(b.maxy, c.maxy);
  }
  return b;
}

Path simplify_ring(const Path& ring, double tolerance) {
  const std::size_t n = ring.size();
  if (n < 5 || tolerance <= 0) return ring;
  // Split at vertex 0 and the vertex farthest from it, then Douglas–Peucker on both chains.
  std::size_t far = 0;
  double best = -1;
  for (std::size_t i = 1; i < n; ++i) {
    const double dx = double(ring[i].X - ring[0].X), dy = double(ring[i].Y - ring[0].Y);
    if (dx * dx + dy * dy > best) best = dx * dx + dy * dy, far = i;
  }
  std::vector<bool> keep(n + 1, false);
  keep[0] = keep[far] = keep[n] = true;
  auto at = [&](std::size_t i) -> const IntPoint& { return ring[i % n]; };
  std::vector<std::pair<std::size_t, std::size_t>> stack{{0, far}, {far, n}};
  while (!stack.empty()) {
    auto [a, b] = stack.back();
    stack.pop_back();
    double dmax = -1;
    std::size_t imax = a;
    for (std::size_t i = a + 1; i < b; ++i) {
      const double d = seg_dist(at(i), at(a), at(b));
      if (d > dmax) dmax = d, imax = i;
    }
    if (dmax > tolerance) {
      keep[imax] = true;
      stack.push_back({a, imax});
      stack.push_back({imax, b});
    }
  }
  Path out;
  for (std::size_t i = 0; i < n; ++i)
    if (keep[i]) out.push_back(ring[i]);
  return out;
}

Paths grow_and_simplify(const Paths& region, double delta, double tolerance) {
  Paths grown;
  CL::ClipperOffset co(2.0);
  co.AddPaths(region, CL::jtMiter, CL::etClosedPolygon);
  co.Execute(grown, delta);
  if (tolerance <= 0) return grown;
  Paths rings;
  for (const Path& r : grown) {
    Path s = simplify_ring(r, tolerance);
    const bool hole = CL::Area(r) < 0;
    if (s.size() < 3 || (CL::Area(s) < 0) != hole) {
      if (hole) continue;  // a collapsed hole is filled: the shape only grows
      s = r;
    }
    rings.push_back(std::move(s));
  }
  Paths clean;
  CL::Clipper clip;
  clip.AddPaths(rings, CL::ptSubject, true);
  clip.Execute(CL::ctUnion, clean, CL::pftPositive, CL::pftPositive);
  return clean;
}

void append_cropped(Paths& out, const Path& ring, cInt dx, cInt dy, const Box& box) {
  const std::size_t n = ring.size();
  if (n == 0) return;
  auto side = [&](const IntPoint& p) {
    const cInt x = p.X + dx, y = p.Y + dy;
    return x > box.maxx ? 1 : x < box.minx ? 2 : y > box.maxy ? 3 : y < box.miny ? 4 : 0;
  };
  std::vector<unsigned char> code(n);
  for (std::size_t i = 0; i < n; ++i) code[i] = static_cast<unsigned char>(side(ring[i]));
  std::size_t start = n;
  for (std::size_t i = 0; i < n && start == n; ++i)
    if (code[i] != code[(i + n - 1) % n]) start = i;
  if (start == n && code[0] != 0) return;  // wholly beyond one side
  Path t;
  t.reserve(n);
  auto put = [&](std::size_t i) { t.push_back({ring[i].X + dx, ring[i].Y + dy}); };
  if (start == n) {
    for (std::size_t i = 0; i < n; ++i) put(i);
  } else {
    for (std::size_t k = 0; k < n;) {  // runs of equal codes, from a run's first vertex
      const std::size_t i = (start + k) % n;
      std::size_t len = 1;
      while (k + len < n && code[(start + k + len) % n] == code[i]) ++len;
      if (code[i] == 0 || len <= 2) {
        for (std::size_t m = 0; m < len; ++m) put((i + m) % n);
      } else {
        put(i);
        put((i + len - 1) % n);
      }
      k += len;
    }
  }
  if (t.size() >= 3) out.push_back(std::move(t));
}

std::vector<Path> convex_pieces(const Paths& region) {
  CL::Clipper clip;
  clip.StrictlySimple(true);
  clip.AddPaths(region, CL::ptSubject, true);
  CL::PolyTree tree;
  clip.Execute(CL::ctUnion, tree, CL::pftNonZero, CL::pftNonZero);
  std::vector<Path> out;
  pieces_of_tree(tree, out, 0);
  return out;
}

Path convex_hull(std::vector<IntPoint> pts) {
  std::sort(pts.begin(), pts.end(), [](const IntPoint& a, const IntPoint& b) {
    return a.X < b.X || (a.X == b.X && a.Y < b.Y);
  });
  pts.erase(std::unique(pts.begin(), pts.end()), pts.end());
  if (pts.size() < 3) return Path(pts.begin(), pts.end());
  Path h(2 * pts.size());
  std::size_t k = 0;
  for (std::size_t i = 0; i < pts.size(); ++i) {
    while (k >= 2 && cross3(h[k - 2], h[k - 1], pts[i]) <= 0) --k;
    h[k++] = pts[i];
  }
  for (std::size_t i = pts.size() - 1, t = k + 1; i > 0; --i) {
    while (k >= t && cross3(h[k - 2], h[k - 1], pts[i - 1]) <= 0) --k;
    h[k++] = pts[i - 1];
  }
  h.resize(k - 1);
  return h;
}

namespace {

// The Minkowski sum of two strictly convex counter-clockwise polygons: their edges merged by
// angle, from the sum of their lowest (then leftmost) vertices; linear time, exact on the grid.
Path convex_sum(const Path& a, const Path& b) {
  auto lowest = [](const Path& p) {
    std::size_t k = 0;
    for (std::size_t i = 1; i < p.size(); ++i)
      if (p[i].Y < p[k].Y || (p[i].Y == p[k].Y && p[i].X < p[k].X)) k = i;
    return k;
  };
  const std::size_t n = a.size(), m = b.size(), i0 = lowest(a), j0 = lowest(b);
  Path out;
  out.reserve(n + m);
  std::size_t i = 0, j = 0;
  while (i < n || j < m) {
    const IntPoint& p = a[(i0 + i) % n];
    const IntPoint& q = b[(j0 + j) % m];
    out.push_back({p.X + q.X, p.Y + q.Y});
    if (i == n) { ++j; continue; }
    if (j == m) { ++i; continue; }
    const IntPoint& p1 = a[(i0 + i + 1) % n];
    const IntPoint& q1 = b[(j0 + j + 1) % m];
    // Edge vectors < 2^31: the exact cross product fits an int64, its sign is what matters.
    const std::int64_t cr = std::int64_t(p1.X - p.X) * std::int64_t(q1.Y - q.Y) -
                            std::int64_t(p1.Y - p.Y) * std::int64_t(q1.X - q.X);
    if (cr > 0) ++i;
    else if (cr < 0) ++j;
    else ++i, ++j;
  }
  return out;
}

}  // namespace

Paths no_fit_polygon(const std::vector<Path>& fixed_pieces, const std::vector<Path>& moving_pieces) {
  Paths sums;
  sums.reserve(fixed_pieces.size() * moving_pieces.size());
  // Strictly convex, counter-clockwise (the hull drops collinear and repeated points); the moving
  // pieces reflected through the origin.
  std::vector<Path> fixed, moving;
  for (const Path& a : fixed_pieces) {
    Path h = convex_hull(std::vector<IntPoint>(a.begin(), a.end()));
    if (h.size() >= 3) fixed.push_back(std::move(h));
  }
  for (const Path& b : moving_pieces) {
    std::vector<IntPoint> neg;
    neg.reserve(b.size());
    for (const IntPoint& q : b) neg.push_back({-q.X, -q.Y});
    Path h = convex_hull(std::move(neg));
    if (h.size() >= 3) moving.push_back(std::move(h));
  }
  for (const Path& a : fixed)
    for (const Path& b : moving) sums.push_back(convex_sum(a, b));
  // Balanced union: the sums overlap heavily, and one union of them all makes Clipper find every
  // crossing of every pair of hulls; unions of halves only meet the halves' outlines.
  auto unite = [](auto&& self, const Paths& all, std::size_t from, std::size_t to) -> Paths {
    Paths out;
    CL::Clipper clip;
    if (to - from <= 4) {
      for (std::size_t k = from; k < to; ++k) clip.AddPath(all[k], CL::ptSubject, true);
    } else {
      const std::size_t mid = from + (to - from) / 2;
      clip.AddPaths(self(self, all, from, mid), CL::ptSubject, true);
      clip.AddPaths(self(self, all, mid, to), CL::ptClip, true);
    }
    clip.Execute(CL::ctUnion, out, CL::pftNonZero, CL::pftNonZero);
    return out;
  };
  if (sums.empty()) return {};
  return unite(unite, sums, 0, sums.size());
}

}  // namespace crdbrd::layout::nestgeo
