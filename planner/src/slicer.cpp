// §4.1 slicing. Each triangle that the plane crosses contributes one oriented segment between the
// crossing points of two of its edges. Signs use simulation of simplicity (a vertex exactly on the
// plane counts as positive), so every crossed edge is crossed exactly once by the loops, and on a
// closed, consistently oriented mesh the segments chain into closed loops, counter-clockwise
// around material and clockwise around holes (seen from the plane's normal).
#include "crdbrd/planner/slicer.hpp"

#include <algorithm>
#include <cstdint>
#include <unordered_map>

namespace crdbrd {
namespace {

using EdgeKey = std::uint64_t;
EdgeKey edge_key(std::uint32_t a, std::uint32_t b) {
  if (a > b) std::swap(a, b);
  return (static_cast<EdgeKey>(a) << 32) | b;
}

struct Crossings {
  std::vector<double> dist;  // signed distance per vertex
  const Mesh* mesh;
  bool pos(std::uint32_t i) const { return dist[i] >= 0; }
  // Crossing point of edge (a,b), computed from the canonical (min,max) order so both triangles
  // sharing the edge get the bit-identical point.
  Vec3 point(std::uint32_t a, std::uint32_t b) const {
    if (a > b) std::swap(a, b);
    const double da = dist[a], db = dist[b];
    const double s = da / (da - db);
    const Vec3 pa = mesh->vertices[a], pb = mesh->vertices[b];
    return pa + s * (pb - pa);
  }
};

/// For a crossed triangle: (start edge, end edge) of its segment, oriented so material lies left.
/// Start = crossing on the edge going from positive to negative, end = negative to positive.
bool triangle_segment(const Crossings& c, const std::array<std::uint32_t, 3>& t,
                      std::pair<std::uint32_t, std::uint32_t>& start,
                      std::pair<std::uint32_t, std::uint32_t>& end) {
  const bool p0 = c.pos(t[0]), p1 = c.pos(t[1]), p2 = c.pos(t[2]);
  if (p0 == p1 && p1 == p2) return false;
  bool have_start = false, have_end = false;
  for (int e = 0; e < 3; ++e) {
    const std::uint32_t a = t[e], b = t[(e + 1) % 3];
    const bool pa = c.pos(a), pb = c.pos(b);
    if (pa && !pb) start = {a, b}, have_start = true;
    if (!pa && pb) end = {a, b}, have_end = true;
  }
  return have_start && have_end;
}

}  // namespace

double cross_section_area(const Mesh& mesh, const Plane& plane) {
  Crossings c{{}, &mesh};
  c.dist.resize(mesh.vertices.size());
  for (std::size_t i = 0; i < mesh.vertices.size(); ++i) c.dist[i] = plane.signed_distance(mesh.vertices[i]);
  double a = 0;
  std::pair<std::uint32_t, std::uint32_t> s, e;
  for (const auto& t : mesh.triangles) {
    if (!triangle_segment(c, t, s, e)) continue;
    a += dot(plane.normal, cross(c.point(s.first, s.second), c.point(e.first, e.second)));
  }
  return 0.5 * a;
}

namespace {

std::vector<Ring> slice_loops(const Mesh& mesh, const PlaneFrame& frame, const Budget& budget) {
  const Plane plane = frame.plane();
  Crossings c{{}, &mesh};
  c.dist.resize(mesh.vertices.size());
  for (std::size_t i = 0; i < mesh.vertices.size(); ++i) c.dist[i] = plane.signed_distance(mesh.vertices[i]);

  struct Segment {
    EdgeKey start, end;
    Vec2 p;  // start point
    bool used = false;
  };
  std::vector<Segment> segs;
  std::unordered_map<EdgeKey, std::size_t> by_start;
  std::pair<std::uint32_t, std::uint32_t> s, e;
  for (std::size_t ti = 0; ti < mesh.triangles.size(); ++ti) {
    if ((ti & 4095u) == 0) budget.check("slicing");
    const auto& t = mesh.triangles[ti];
    if (!triangle_segment(c, t, s, e)) continue;
    Segment seg{edge_key(s.first, s.second), edge_key(e.first, e.second),
                frame.to_2d(c.point(s.first, s.second))};
    by_start.emplace(seg.start, segs.size());
    segs.push_back(seg);
  }
  std::vector<Ring> rings;
  for (std::size_t i = 0; i < segs.size(); ++i) {
    if ((i & 4095u) == 0) budget.check("slicing");
    if (segs[i].used) continue;
    Ring ring;
    std::size_t cur = i;
    bool closed = false;
    while (true) {
      Segment& sg = segs[cur];
      if (sg.used) {
        closed = (cur == i);
        break;
      }
      sg.used = true;
      ring.push_back(sg.p);
      auto it = by_start.find(sg.end);
      if (it == by_start.end()) break;  // open chain: only on a broken mesh; dropped
      cur = it->second;
    }
    if (closed && ring.size() >= 3) rings.push_back(std::move(ring));
  }
  return rings;
}

// §4.4: the surface within gather_mm of the plane, clipped to that slab and projected.
std::vector<Ring> gathered_triangles(const Mesh& mesh, const PlaneFrame& frame, double gather_mm,
                                     const Budget& budget) {
  const Plane plane = frame.plane();
  std::vector<Ring> out;
  for (std::size_t ti = 0; ti < mesh.triangles.size(); ++ti) {
    if ((ti & 4095u) == 0) budget.check("slicing");
    const auto& t = mesh.triangles[ti];
    std::vector<Vec3> poly = {mesh.vertices[t[0]], mesh.vertices[t[1]], mesh.vertices[t[2]]};
    // Clip against both slab planes (Sutherland–Hodgman).
    for (double sign : {1.0, -1.0}) {
      std::vector<Vec3> next;
      for (std::size_t i = 0; i < poly.size(); ++i) {
        Vec3 a = poly[i], b = poly[(i + 1) % poly.size()];
        double da = sign * plane.signed_distance(a) - gather_mm, db = sign * plane.signed_distance(b) - gather_mm;
        if (da <= 0) next.push_back(a);
        if ((da <= 0) != (db <= 0)) next.push_back(a + (da / (da - db)) * (b - a));
      }
      poly.swap(next);
      if (poly.size() < 3) break;
    }
    if (poly.size() < 3) continue;
    Ring r;
    for (Vec3 p : poly) r.push_back(frame.to_2d(p));
    double a = signed_area(r);
    if (std::fabs(a) < 1e-9) continue;
    if (a < 0) std::reverse(r.begin(), r.end());
    out.push_back(std::move(r));
  }
  return out;
}

}  // namespace

Region slice_mesh(const Mesh& mesh, const PlaneFrame& frame, double gather_mm, const Budget& budget) {
  std::vector<Ring> rings = slice_loops(mesh, frame, budget);
  // A loop has a point per crossed triangle: tens of thousands on a finely divided surface or
  // where slivers meet the plane, most of them (near-)collinear. The polygon clipper's cost grows
  // faster than linearly in a ring's points (its strictly-simple pass compares a ring's points
  // pairwise), so the loops are thinned to kSliceMergeTolerance_mm first.
  for (Ring& r : rings) {
    budget.check("slicing");
    if (r.size() > 3) r = simplify_ring(r, kSliceMergeTolerance_mm);
  }
  budget.check("slicing");
  if (gather_mm <= 0) return region_from_rings(rings);
  // The section and the surface near the plane, projected; hairline cracks between projected
  // triangles are closed.
  std::vector<Ring> all = gathered_triangles(mesh, frame, gather_mm, budget);
  all.insert(all.end(), rings.begin(), rings.end());
  return union_closed(all, 0.05);
}

}  // namespace crdbrd
