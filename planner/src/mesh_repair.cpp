// The CGAL part of load_mesh (Polygon Mesh Processing): repairing a soup that is not a closed
// 2-manifold, and finding self-intersections. Only called when mesh_check.cpp's own checks found
// a defect (repair) or on the mesh it keeps (self-intersections). No I/O here.
#include "mesh_repair.hpp"

#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Polygon_mesh_processing/border.h>
#include <CGAL/Polygon_mesh_processing/measure.h>
#include <CGAL/Polygon_mesh_processing/orient_polygon_soup.h>
#include <CGAL/Polygon_mesh_processing/polygon_soup_to_polygon_mesh.h>
#include <CGAL/Polygon_mesh_processing/triangulate_hole.h>
#include <CGAL/Surface_mesh.h>
#include <CGAL/box_intersection_d.h>
#include <CGAL/boost/graph/Euler_operations.h>
#include <CGAL/intersections.h>

#include <boost/function_output_iterator.hpp>

#include <array>
#include <iterator>
#include <utility>
#include <vector>

namespace crdbrd::mesh_io {

namespace {

namespace PMP = CGAL::Polygon_mesh_processing;
using K = CGAL::Exact_predicates_inexact_constructions_kernel;
using Point = K::Point_3;
using SurfaceMesh = CGAL::Surface_mesh<Point>;
using face_descriptor = SurfaceMesh::Face_index;
using halfedge_descriptor = SurfaceMesh::Halfedge_index;
using Polygon = std::array<std::size_t, 3>;

void to_soup(const std::vector<Vec3>& V, const std::vector<Tri>& T, std::vector<Point>& pts,
             std::vector<Polygon>& polys) {
  pts.clear();
  pts.reserve(V.size());
  for (const Vec3& v : V) pts.emplace_back(v.x, v.y, v.z);
  polys.resize(T.size());
  for (std::size_t i = 0; i < T.size(); ++i) polys[i] = {T[i][0], T[i][1], T[i][2]};
}

/// Segment s0-s1 passes through the interior of triangle abc, its endpoints strictly on both sides.
bool strictly_crosses(const Point& s0, const Point& s1, const Point& a, const Point& b, const Point& c) {
  const CGAL::Orientation o0 = CGAL::orientation(a, b, c, s0), o1 = CGAL::orientation(a, b, c, s1);
  if (o0 == CGAL::COPLANAR || o1 == CGAL::COPLANAR || o0 == o1) return false;
  const CGAL::Orientation x = CGAL::orientation(s0, s1, a, b), y = CGAL::orientation(s0, s1, b, c),
                          z = CGAL::orientation(s0, s1, c, a);
  return x != CGAL::COPLANAR && x == y && y == z;
}

/// p lies strictly inside triangle abc, all four coplanar.
bool strictly_inside(const Point& p, const Point& a, const Point& b, const Point& c) {
  return CGAL::coplanar_orientation(a, b, c, p) == CGAL::POSITIVE &&
         CGAL::coplanar_orientation(b, c, a, p) == CGAL::POSITIVE &&
         CGAL::coplanar_orientation(c, a, b, p) == CGAL::POSITIVE;
}

/// Whether two non-degenerate triangles reported by CGAL as intersecting really cross: an edge of
/// one passes through the other, or they overlap in a common plane. Touching (at a corner, along
/// an edge, a corner on the other's edge: what a zero-area triangle or a cut non-manifold edge
/// leaves) is not crossing; corners with equal coordinates count as shared.
bool crosses(const std::array<Point, 3>& p, const std::array<Point, 3>& q) {
  std::array<int, 3> match{-1, -1, -1};  // match[i]: the corner of q at p[i], if any
  int shared = 0;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j)
      if (p[i] == q[j]) {
        match[i] = j;
        ++shared;
        break;
      }
  if (shared >= 3) return false;  // the same triangle twice: the surface touches itself there
  if (shared == 2) {
    int c = 0;
    while (match[c] >= 0) ++c;
    const int a = (c + 1) % 3, b = (c + 2) % 3;
    int d = 0;
    while (d == match[a] || d == match[b]) ++d;
    // Sharing an edge, they overlap only if coplanar with the other corners on the same side.
    if (CGAL::orientation(p[a], p[b], p[c], q[d]) != CGAL::COPLANAR) return false;
    return CGAL::coplanar_orientation(p[a], p[b], p[c], q[d]) == CGAL::POSITIVE;
  }
  for (int i = 0; i < 3; ++i)
    if (strictly_crosses(p[i], p[(i + 1) % 3], q[0], q[1], q[2]) || strictly_crosses(q[i], q[(i + 1) % 3], p[0], p[1], p[2]))
      return true;
  bool coplanar = true;
  for (int i = 0; i < 3; ++i) coplanar = coplanar && CGAL::orientation(q[0], q[1], q[2], p[i]) == CGAL::COPLANAR;
  if (!coplanar) return false;
  for (int i = 0; i < 3; ++i)
    if ((match[i] < 0 && strictly_inside(p[i], q[0], q[1], q[2])) || strictly_inside(q[i], p[0], p[1], p[2])) return true;
  return false;
}

/// A representative point of where two triangles meet.
Vec3 meeting_point(const std::array<Point, 3>& p, const std::array<Point, 3>& q) {
  const K::Triangle_3 tp(p[0], p[1], p[2]), tq(q[0], q[1], q[2]);
  Point at = CGAL::centroid(tp);
  if (const auto res = CGAL::intersection(tp, tq)) {
    if (const Point* pt = boost::get<Point>(&*res)) at = *pt;
    else if (const K::Segment_3* s = boost::get<K::Segment_3>(&*res)) at = CGAL::midpoint(s->source(), s->target());
    else if (const K::Triangle_3* t = boost::get<K::Triangle_3>(&*res)) at = CGAL::centroid(*t);
    else if (const auto* pts = boost::get<std::vector<Point>>(&*res); pts && !pts->empty())
      at = CGAL::centroid(pts->begin(), pts->end());
  }
  return {at.x(), at.y(), at.z()};
}

struct StopCounting {};

/// Fills the hole of border halfedge h with the fan (v0, vi, vi+1) if its corners are collinear
/// (a crack of zero area); appends the new faces to `patch`, or leaves the mesh unchanged.
void fan_fill(SurfaceMesh& sm, halfedge_descriptor h, std::vector<face_descriptor>& patch) {
  std::vector<SurfaceMesh::Vertex_index> cycle;
  for (const halfedge_descriptor e : CGAL::halfedges_around_face(h, sm)) cycle.push_back(sm.source(e));
  if (cycle.size() < 3) return;
  for (std::size_t i = 2; i < cycle.size(); ++i)
    if (!CGAL::collinear(sm.point(cycle[0]), sm.point(cycle[1]), sm.point(cycle[i]))) return;
  std::vector<face_descriptor> added;
  for (std::size_t i = 1; i + 1 < cycle.size(); ++i) {
    const face_descriptor f = sm.add_face(cycle[0], cycle[i], cycle[i + 1]);
    if (f == SurfaceMesh::null_face()) {  // the fan would need an edge the mesh already has
      for (const face_descriptor g : added) CGAL::Euler::remove_face(sm.halfedge(g), sm);
      return;
    }
    added.push_back(f);
  }
  patch.insert(patch.end(), added.begin(), added.end());
}

}  // namespace

SoupRepair repair_soup(std::vector<Vec3>& V, std::vector<Tri>& T, std::size_t max_hole_edges) {
  SoupRepair out;
  std::vector<Point> pts;
  std::vector<Polygon> polys;
  to_soup(V, T, pts, polys);
  const std::size_t points_before = pts.size();
  PMP::orient_polygon_soup(pts, polys);
  out.split_vertices = pts.size() - points_before;

  SurfaceMesh sm;
  PMP::polygon_soup_to_polygon_mesh(pts, polys, sm);

  std::vector<halfedge_descriptor> cycles;
  PMP::extract_boundary_cycles(sm, std::back_inserter(cycles));
  for (const halfedge_descriptor h : cycles) {
    RepairedHole hole;
    double x = 0, y = 0, z = 0;
    for (const halfedge_descriptor e : CGAL::halfedges_around_face(h, sm)) {
      const Point& p = sm.point(sm.target(e));
      x += p.x(), y += p.y(), z += p.z();
      ++hole.edges;
    }
    hole.at = {x / static_cast<double>(hole.edges), y / static_cast<double>(hole.edges),
               z / static_cast<double>(hole.edges)};
    if (hole.edges <= max_hole_edges) {
      std::vector<face_descriptor> patch;
      // The cubic search is exact but O(n^3): only for small holes, else Delaunay search spaces.
      PMP::triangulate_hole(sm, h, std::back_inserter(patch),
                            CGAL::parameters::do_not_use_cubic_algorithm(hole.edges > 40));
      // A hole whose corners coincide in pairs (a crack left where a non-manifold edge was cut
      // apart) has no area, and triangulate_hole finds nothing: close it with a fan of zero-area
      // triangles (kept for topology, like zero-area triangles of the file).
      if (patch.empty()) fan_fill(sm, h, patch);
      hole.filled = !patch.empty();
      for (const face_descriptor f : patch) hole.patch_area += PMP::face_area(f, sm);
      out.added_triangles += patch.size();
    }
    out.holes.push_back(hole);
  }

  // Back to indices: the mesh's vertices are the soup's points in order, its faces the soup's
  // polygons in order (all of them: orient_polygon_soup made the soup a valid mesh), then patches.
  V.resize(sm.number_of_vertices());
  for (const auto v : sm.vertices()) {
    const Point& p = sm.point(v);
    V[v.idx()] = {p.x(), p.y(), p.z()};
  }
  T.clear();
  T.reserve(sm.number_of_faces());
  for (const face_descriptor f : sm.faces()) {
    const halfedge_descriptor h = sm.halfedge(f);
    T.push_back({static_cast<std::uint32_t>(sm.source(h).idx()), static_cast<std::uint32_t>(sm.target(h).idx()),
                 static_cast<std::uint32_t>(sm.target(sm.next(h)).idx())});
  }
  return out;
}

SelfIntersections find_self_intersections(const std::vector<Vec3>& V, const std::vector<Tri>& T,
                                          std::size_t limit, std::size_t max_candidates) {
  SelfIntersections out;
  std::vector<Point> pts;
  pts.reserve(V.size());
  for (const Vec3& v : V) pts.emplace_back(v.x, v.y, v.z);
  using Box = CGAL::Box_intersection_d::Box_with_info_d<double, 3, std::uint32_t>;
  std::vector<Box> boxes;
  boxes.reserve(T.size());
  for (std::uint32_t i = 0; i < T.size(); ++i) {
    const Point &a = pts[T[i][0]], &b = pts[T[i][1]], &c = pts[T[i][2]];
    if (!CGAL::collinear(a, b, c)) boxes.emplace_back(a.bbox() + b.bbox() + c.bbox(), i);
  }
  const auto tri = [&](std::uint32_t i) {
    return std::array<Point, 3>{pts[T[i][0]], pts[T[i][1]], pts[T[i][2]]};
  };
  struct OutOfCandidates {};
  // Every pair of overlapping boxes is a candidate, tested with crosses(). Long thin triangles
  // (fans, slivers) make the candidates grow with the square of the triangles: the test stops at
  // max_candidates and says so rather than run for minutes.
  // Quick rejection: the corners of one triangle that it does not share (by index) with the other
  // all strictly on one side of the other's plane -> they cannot cross. Most candidates are
  // neighbours sharing a corner or an edge, or lie apart, and end here after 1-3 orientations.
  const auto one_side = [&](const Tri& a, const Tri& b) {
    int pos = 0, neg = 0;
    for (const std::uint32_t j : b) {
      if (j == a[0] || j == a[1] || j == a[2]) continue;
      const CGAL::Orientation o = CGAL::orientation(pts[a[0]], pts[a[1]], pts[a[2]], pts[j]);
      if (o == CGAL::POSITIVE) ++pos;
      else if (o == CGAL::NEGATIVE) ++neg;
      else return false;  // a corner in the plane: the full test decides
    }
    return (pos == 0) != (neg == 0);
  };
  auto test = [&](const Box* x, const Box* y) {
    if (++out.candidates > max_candidates) throw OutOfCandidates{};
    const Tri &a = T[x->info()], &b = T[y->info()];
    if (one_side(a, b) || one_side(b, a)) return;
    const auto p = tri(x->info()), q = tri(y->info());
    if (!crosses(p, q)) return;
    if (out.pairs++ == 0) out.example = meeting_point(p, q);
    if (out.pairs >= limit) throw StopCounting{};
  };
  try {
    // As CGAL's own self_intersections does: the boxes sorted through pointers (a box is 64 bytes),
    // and a large cutoff (the segment tree's leaves scanned directly).
    std::vector<const Box*> box_ptr;
    box_ptr.reserve(boxes.size());
    for (const Box& b : boxes) box_ptr.push_back(&b);
    CGAL::box_self_intersection_d<CGAL::Sequential_tag>(box_ptr.begin(), box_ptr.end(), test, std::ptrdiff_t{2000});
  } catch (const StopCounting&) {
    out.at_least = true;
  } catch (const OutOfCandidates&) {
    out.at_least = true;
    out.stopped_early = true;
    --out.candidates;
  }
  return out;
}

}  // namespace crdbrd::mesh_io
