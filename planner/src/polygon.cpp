// 2D regions on Clipper 6.4's integer grid (Debian libpolyclipping). Coordinates are scaled by
// 1 / kPolygonResolution_mm at the edge; every boolean is exact on that grid.
#include "crdbrd/planner/polygon.hpp"

#include <polyclipping/clipper.hpp>

#include <algorithm>
#include <cassert>
#include <cmath>

namespace crdbrd {
namespace {

namespace cl = ClipperLib;
constexpr double kScale = 1.0 / kPolygonResolution_mm;

cl::IntPoint to_int(Vec2 p) {
  return {static_cast<cl::cInt>(std::llround(p.x * kScale)),
          static_cast<cl::cInt>(std::llround(p.y * kScale))};
}
Vec2 to_dbl(const cl::IntPoint& p) { return {p.X / kScale, p.Y / kScale}; }

cl::Path to_path(const Ring& r) {
  cl::Path p;
  p.reserve(r.size());
  for (Vec2 v : r) p.push_back(to_int(v));
  return p;
}
Ring to_ring(const cl::Path& p) {
  Ring r;
  r.reserve(p.size());
  for (const auto& v : p) r.push_back(to_dbl(v));
  return r;
}

cl::Paths to_paths(const Region& region) {
  cl::Paths out;
  for (const auto& poly : region) {
    out.push_back(to_path(poly.outer));
    for (const auto& h : poly.holes) out.push_back(to_path(h));
  }
  return out;
}

void collect(const cl::PolyNode& node, Region& out) {
  // node is an outer ring; its children are holes; their children outers again.
  PolygonWithHoles poly;
  poly.outer = to_ring(node.Contour);
  if (signed_area(poly.outer) < 0) std::reverse(poly.outer.begin(), poly.outer.end());
  for (const cl::PolyNode* hole : node.Childs) {
    Ring h = to_ring(hole->Contour);
    if (signed_area(h) > 0) std::reverse(h.begin(), h.end());
    poly.holes.push_back(std::move(h));
    for (const cl::PolyNode* inner : hole->Childs) collect(*inner, out);
  }
  out.push_back(std::move(poly));
}

Region from_tree(const cl::PolyTree& tree) {
  Region out;
  for (const cl::PolyNode* n : tree.Childs) collect(*n, out);
  return out;
}

Region boolean(const cl::Paths& a, const cl::Paths& b, cl::ClipType type,
               cl::PolyFillType fill = cl::pftNonZero, bool strictly_simple = true) {
  cl::Clipper c;
  // Strictly simple output has no touching vertices: every ring is a simple cut path.
  c.StrictlySimple(strictly_simple);
  c.AddPaths(a, cl::ptSubject, true);
  if (!b.empty()) c.AddPaths(b, cl::ptClip, true);
  cl::PolyTree tree;
  c.Execute(type, tree, fill, fill);
  return from_tree(tree);
}

}  // namespace

double signed_area(const Ring& ring) {
  double a = 0;
  const std::size_t n = ring.size();
  for (std::size_t i = 0, j = n - 1; i < n; j = i++) a += cross(ring[j], ring[i]);
  return 0.5 * a;
}

double area(const PolygonWithHoles& polygon) {
  double a = std::fabs(signed_area(polygon.outer));
  for (const auto& h : polygon.holes) a -= std::fabs(signed_area(h));
  return a;
}

double area(const Region& region) {
  double a = 0;
  for (const auto& p : region) a += area(p);
  return a;
}

namespace {
// Winding-free point-in-ring by crossing count; points on the boundary count as inside.
int ring_side(const Ring& r, Vec2 p) {  // 1 inside, 0 outside, -1 on boundary
  bool in = false;
  const std::size_t n = r.size();
  for (std::size_t i = 0, j = n - 1; i < n; j = i++) {
    Vec2 a = r[j], b = r[i];
    // An edge whose y range misses p's by more than 1e-6 mm neither crosses p's ray nor has p on
    // it (vertices lie on a 1e-4 mm grid: the boundary test below is exact to far less), so it
    // is skipped before the products — the test runs for every interval of line_intervals.
    if ((a.y > p.y + 1e-6 && b.y > p.y + 1e-6) || (a.y < p.y - 1e-6 && b.y < p.y - 1e-6)) continue;
    Vec2 ab = b - a, ap = p - a;
    if (std::fabs(cross(ab, ap)) <= 1e-12 * (1 + dot(ab, ab)) && dot(ap, ab) >= 0 &&
        dot(ap, ab) <= dot(ab, ab))
      return -1;
    if ((a.y > p.y) != (b.y > p.y)) {
      double x = a.x + (p.y - a.y) * (b.x - a.x) / (b.y - a.y);
      if (x > p.x) in = !in;
    }
  }
  return in ? 1 : 0;
}
}  // namespace

bool contains(const PolygonWithHoles& polygon, Vec2 p) {
  int s = ring_side(polygon.outer, p);
  if (s == 0) return false;
  if (s == -1) return true;
  for (const auto& h : polygon.holes) {
    int hs = ring_side(h, p);
    if (hs == 1) return false;
  }
  return true;
}

bool contains(const Region& region, Vec2 p) {
  return std::any_of(region.begin(), region.end(), [&](const auto& poly) { return contains(poly, p); });
}

Region region_from_rings(const std::vector<Ring>& rings, bool strictly_simple) {
  cl::Paths paths;
  for (const auto& r : rings)
    if (r.size() >= 3) paths.push_back(to_path(r));
  return boolean(paths, {}, cl::ctUnion, cl::pftNonZero, strictly_simple);
}

Region union_closed(const std::vector<Ring>& rings, double close_mm) {
  // Paths all the way (no PolyTree until the end): the raw union of many small rings can hold
  // thousands of crack holes, and building a tree of them is quadratic.
  cl::Paths paths;
  for (const auto& r : rings)
    if (r.size() >= 3) paths.push_back(to_path(r));
  cl::Clipper c;
  c.AddPaths(paths, cl::ptSubject, true);
  cl::Paths merged;
  c.Execute(cl::ctUnion, merged, cl::pftNonZero, cl::pftNonZero);
  for (double delta : {close_mm, -close_mm}) {
    cl::ClipperOffset off(4.0, 0.25);
    off.AddPaths(merged, cl::jtMiter, cl::etClosedPolygon);
    cl::Paths next;
    off.Execute(next, delta * kScale);
    merged.swap(next);
  }
  return boolean(merged, {}, cl::ctUnion);
}

Region intersection(const Region& a, const Region& b) {
  if (a.empty() || b.empty()) return {};
  return boolean(to_paths(a), to_paths(b), cl::ctIntersection);
}
Region difference(const Region& a, const Region& b) {
  if (a.empty()) return {};
  if (b.empty()) return a;
  return boolean(to_paths(a), to_paths(b), cl::ctDifference);
}
Region unite(const Region& a, const Region& b) {
  return boolean(to_paths(a), to_paths(b), cl::ctUnion);
}

Region unite_all(const std::vector<Region>& regions) {
  cl::Paths all;
  for (const auto& r : regions) {
    cl::Paths p = to_paths(r);
    all.insert(all.end(), p.begin(), p.end());
  }
  if (all.empty()) return {};
  return boolean(all, {}, cl::ctUnion);
}

Region offset(const Region& a, double delta_mm) {
  if (a.empty()) return {};
  cl::ClipperOffset off(4.0, 0.25 * kScale * 0.01);
  off.AddPaths(to_paths(a), cl::jtMiter, cl::etClosedPolygon);
  cl::PolyTree tree;
  off.Execute(tree, delta_mm * kScale);
  return from_tree(tree);
}

namespace {
void douglas_peucker(const Ring& r, std::size_t a0, std::size_t b0, double tol, std::vector<char>& keep) {
  // Keeps the vertex between a and b (exclusive, indices mod n) farthest from chord a-b if it
  // is farther than tol, then does the same on both halves. An explicit stack, not recursion:
  // a ring of 200,000 points (a face of a mesh fanned into slivers) must not exhaust the stack.
  const std::size_t n = r.size();
  std::vector<std::pair<std::size_t, std::size_t>> todo{{a0, b0}};
  while (!todo.empty()) {
    const auto [a, b] = todo.back();
    todo.pop_back();
    const Vec2 pa = r[a % n], pb = r[b % n];
    const Vec2 ab = pb - pa;
    const double len = norm(ab);
    double best = -1;
    std::size_t at = a;
    for (std::size_t i = a + 1; i < b; ++i) {
      const Vec2 p = r[i % n];
      const double d = len > 0 ? std::fabs(cross(ab, p - pa)) / len : norm(p - pa);
      if (d > best) best = d, at = i;
    }
    if (best > tol) {
      keep[at % n] = 1;
      todo.push_back({at, b});
      todo.push_back({a, at});
    }
  }
}
}  // namespace

Ring simplify_ring(const Ring& r, double tol) {
  const std::size_t n = r.size();
  if (n < 4) return r;
  // Anchor at vertex 0 and at the vertex farthest from it.
  std::size_t far = 0;
  double fd = -1;
  for (std::size_t i = 1; i < n; ++i)
    if (norm(r[i] - r[0]) > fd) fd = norm(r[i] - r[0]), far = i;
  std::vector<char> keep(n, 0);
  keep[0] = keep[far] = 1;
  douglas_peucker(r, 0, far, tol, keep);
  douglas_peucker(r, far, n, tol, keep);
  Ring out;
  for (std::size_t i = 0; i < n; ++i)
    if (keep[i]) out.push_back(r[i]);
  return out;
}

Region simplify(const Region& a, double tol) {
  std::vector<Ring> rings;
  for (const auto& poly : a) {
    Ring o = simplify_ring(poly.outer, tol);
    if (o.size() >= 3) rings.push_back(std::move(o));
    for (const auto& h : poly.holes) {
      Ring hh = simplify_ring(h, tol);
      if (hh.size() >= 3) rings.push_back(std::move(hh));
    }
  }
  return region_from_rings(rings);
}

Region convex_region(const std::vector<Vec2>& points) {
  // Andrew's monotone chain.
  std::vector<Vec2> p = points;
  std::sort(p.begin(), p.end(), [](Vec2 a, Vec2 b) { return a.x < b.x || (a.x == b.x && a.y < b.y); });
  if (p.size() < 3) return {};
  std::vector<Vec2> h(2 * p.size());
  std::size_t k = 0;
  for (std::size_t i = 0; i < p.size(); ++i) {
    while (k >= 2 && cross(h[k - 1] - h[k - 2], p[i] - h[k - 2]) <= 0) --k;
    h[k++] = p[i];
  }
  for (std::size_t i = p.size() - 1, t = k + 1; i-- > 0;) {
    while (k >= t && cross(h[k - 1] - h[k - 2], p[i] - h[k - 2]) <= 0) --k;
    h[k++] = p[i];
  }
  h.resize(k - 1);
  if (h.size() < 3) return {};
  return {PolygonWithHoles{h, {}}};
}

Region strip_region(Vec2 origin, Vec2 dir, double half_width, double from, double to) {
  const Vec2 n = perp(dir);
  return convex_region({origin + from * dir - half_width * n, origin + to * dir - half_width * n,
                        origin + to * dir + half_width * n, origin + from * dir + half_width * n});
}

Region clip_half_plane(const Region& a, Vec2 point, Vec2 normal) {
  if (a.empty()) return {};
  // A large rectangle on the kept side, sized from the region's extent.
  double ext = 1;
  for (const auto& poly : a)
    for (Vec2 v : poly.outer) ext = std::max(ext, norm(v - point));
  ext *= 4;
  Vec2 n = normalized(normal), t = perp(n);
  Region half = convex_region({point + ext * t, point - ext * t, point - ext * t + ext * n,
                               point + ext * t + ext * n});
  return intersection(a, half);
}

std::vector<std::pair<double, double>> line_intervals(const Region& region, Vec2 origin,
                                                      Vec2 direction) {
  // Crossing parameters of the line with every ring edge; the parity rule between consecutive
  // crossings, evaluated at midpoints, tells inside from outside.
  std::vector<double> ts;
  Vec2 nrm = perp(direction);
  auto edges = [&](const Ring& r) {
    const std::size_t n = r.size();
    for (std::size_t i = 0, j = n - 1; i < n; j = i++) {
      double da = dot(r[j] - origin, nrm), db = dot(r[i] - origin, nrm);
      if (da == 0) ts.push_back(dot(r[j] - origin, direction));  // on the line: a possible breakpoint
      if ((da > 0) == (db > 0)) continue;  // no sign change (a vertex on the line counts as negative)
      double s = da / (da - db);
      Vec2 x = r[j] + s * (r[i] - r[j]);
      ts.push_back(dot(x - origin, direction));
    }
  };
  for (const auto& poly : region) {
    edges(poly.outer);
    for (const auto& h : poly.holes) edges(h);
  }
  std::sort(ts.begin(), ts.end());
  std::vector<std::pair<double, double>> out;
  ts.erase(std::unique(ts.begin(), ts.end()), ts.end());
  // Between consecutive breakpoints the line is either inside or outside (boundary counts as
  // inside, so an edge lying on the line belongs to the region whichever side its material is).
  for (std::size_t i = 0; i + 1 < ts.size(); ++i) {
    double mid = 0.5 * (ts[i] + ts[i + 1]);
    if (contains(region, origin + mid * direction)) {
      if (!out.empty() && std::fabs(out.back().second - ts[i]) < 1e-9)
        out.back().second = ts[i + 1];
      else
        out.push_back({ts[i], ts[i + 1]});
    }
  }
  return out;
}

}  // namespace crdbrd
