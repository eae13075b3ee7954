// Triangulating the polygon faces of a mesh file (OFF, OBJ, PLY and ASCII STL may hold faces of
// more than 3 corners). A fan from corner 0 is right only for a convex polygon: for a non-convex
// one its triangles overlap, and the surface would cross itself where the file's does not. Such
// polygons are projected onto their best-fit plane and triangulated there with CGAL's 2D
// constrained Delaunay triangulation (the only CGAL use of this file; no I/O here).
#include <CGAL/Constrained_Delaunay_triangulation_2.h>
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Triangulation_face_base_with_info_2.h>
#include <CGAL/Triangulation_vertex_base_with_info_2.h>

#include <algorithm>
#include <cmath>
#include <exception>
#include <utility>
#include <vector>

#include "mesh_io_common.hpp"

namespace crdbrd::mesh_io {

namespace {

using K = CGAL::Exact_predicates_inexact_constructions_kernel;
using Vb = CGAL::Triangulation_vertex_base_with_info_2<std::uint32_t, K>;  // the corner's number
using Fbb = CGAL::Triangulation_face_base_with_info_2<int, K>;              // nesting level (-1: not yet)
using Fb = CGAL::Constrained_triangulation_face_base_2<K, Fbb>;
using Tds = CGAL::Triangulation_data_structure_2<Vb, Fb>;
// Crossing outlines throw (no intersection point is constructed): such a polygon is not simple.
using CDT = CGAL::Constrained_Delaunay_triangulation_2<K, Tds, CGAL::No_constraint_intersection_requiring_constructions_tag>;

/// Convex seen in its plane: every turn is to the left or straight ahead (never back), and the
/// outline turns around once — the x component of its edge directions changes sign at most twice
/// (k turns around change it 2k times).
bool convex_in_plane(const std::vector<Vec2>& q) {
  const std::size_t n = q.size();
  int changes = 0, first = 0, last = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const Vec2 a = q[i], b = q[(i + 1) % n], c = q[(i + 2) % n];
    const Vec2 e = b - a, f = c - b;
    const double turn = cross(e, f);
    if (turn < 0 || (turn == 0 && dot(e, f) < 0)) return false;
    const int s = (e.x > 0) - (e.x < 0);
    if (s == 0) continue;
    if (first == 0) first = s;
    else if (s != last) ++changes;
    last = s;
  }
  if (first != 0 && last != first) ++changes;
  return changes <= 2;
}

/// Triangulates the simple polygon q (counter-clockwise) into n - 2 counter-clockwise triangles
/// of its corner numbers; false if q is not simple (crossing or overlapping edges, repeated
/// corners) or the triangles inside do not cover its area exactly.
bool triangulate_in_plane(const std::vector<Vec2>& q, std::vector<Tri>& out) {
  const std::size_t n = q.size();
  out.clear();
  try {
    std::vector<std::pair<K::Point_2, std::uint32_t>> pts;
    pts.reserve(n);
    for (std::size_t i = 0; i < n; ++i) pts.emplace_back(K::Point_2(q[i].x, q[i].y), static_cast<std::uint32_t>(i));
    CDT cdt;
    cdt.insert(pts.begin(), pts.end());  // spatially sorted: O(n log n)
    if (cdt.number_of_vertices() != n || cdt.dimension() != 2) return false;  // a corner repeated, or all collinear
    std::vector<CDT::Vertex_handle> vh(n);
    for (auto v = cdt.finite_vertices_begin(); v != cdt.finite_vertices_end(); ++v) vh[v->info()] = v;
    for (std::size_t i = 0; i < n; ++i) cdt.insert_constraint(vh[i], vh[(i + 1) % n]);
    if (cdt.number_of_vertices() != n) return false;

    // Nesting level of every face: 0 outside, +1 across each outline edge; odd is inside.
    for (auto f = cdt.all_faces_begin(); f != cdt.all_faces_end(); ++f) f->info() = -1;
    std::vector<CDT::Face_handle> here{cdt.infinite_face()}, across;
    cdt.infinite_face()->info() = 0;
    for (int level = 0; !here.empty(); ++level) {
      for (std::size_t k = 0; k < here.size(); ++k) {
        const CDT::Face_handle f = here[k];
        for (int i = 0; i < 3; ++i) {
          const CDT::Face_handle g = f->neighbor(i);
          if (g->info() != -1) continue;
          if (cdt.is_constrained({f, i})) {
            g->info() = level + 1;
            across.push_back(g);
          } else {
            g->info() = level;
            here.push_back(g);
          }
        }
      }
      here.swap(across);
      across.clear();
    }
    double inside_area = 0;
    for (auto f = cdt.finite_faces_begin(); f != cdt.finite_faces_end(); ++f) {
      if (f->info() % 2 == 0) continue;
      const Tri t{f->vertex(0)->info(), f->vertex(1)->info(), f->vertex(2)->info()};
      inside_area += cross(q[t[1]] - q[t[0]], q[t[2]] - q[t[0]]);
      out.push_back(t);
    }
    double area = 0;  // twice the outline's area (shoelace)
    for (std::size_t i = 0; i < n; ++i) area += cross(q[i] - q[0], q[(i + 1) % n] - q[0]);
    return out.size() == n - 2 && std::abs(inside_area - area) <= 1e-9 * std::abs(area);
  } catch (const std::exception&) {  // CDT::Intersection_of_constraints_exception: crossing edges
    return false;
  }
}

/// Up to this many corners a convex polygon keeps the fan from corner 0 (as files have always been
/// read). A larger one is swept instead: the fan's triangles all meet at corner 0, so their boxes
/// all overlap, and the self-intersection check would test every pair of them (2 * 10^10 for a
/// 200,000-corner face).
constexpr std::size_t kFanCorners = 16;

/// Triangulates the convex polygon q (counter-clockwise) by sweeping along x: from its leftmost
/// corner, the two chains towards the rightmost are zipped together, each triangle adding the
/// chain's corner that comes next in x. Every diagonal of a convex polygon lies inside it, so the
/// triangles are right whatever the order; sweeping keeps each one local. O(n).
void sweep_convex(const std::vector<Vec2>& q, std::vector<Tri>& out) {
  const std::size_t n = q.size();
  std::size_t left = 0;
  for (std::size_t i = 1; i < n; ++i)
    if (q[i].x < q[left].x || (q[i].x == q[left].x && q[i].y < q[left].y)) left = i;
  auto next = [n](std::size_t i) { return (i + 1) % n; };
  auto prev = [n](std::size_t i) { return (i + n - 1) % n; };
  out.clear();
  std::size_t a = next(left), b = prev(left);  // the lower chain runs forward, the upper backward
  out.push_back({static_cast<std::uint32_t>(left), static_cast<std::uint32_t>(a), static_cast<std::uint32_t>(b)});
  while (next(a) != b) {
    const std::size_t na = next(a), nb = prev(b);
    if (q[na].x <= q[nb].x) {
      out.push_back({static_cast<std::uint32_t>(a), static_cast<std::uint32_t>(na), static_cast<std::uint32_t>(b)});
      a = na;
    } else {
      out.push_back({static_cast<std::uint32_t>(a), static_cast<std::uint32_t>(nb), static_cast<std::uint32_t>(b)});
      b = nb;
    }
  }
}

}  // namespace

void triangulate_polygons(RawMesh& m) {
  std::vector<std::uint32_t> c;
  std::vector<Vec2> q;
  std::vector<Tri> tris;
  Vec3 example{};
  std::size_t example_corners = 0;
  for (const RawPolygon& p : m.polygons) {
    const std::size_t n = p.corners;
    Tri* fan = m.triangles.data() + p.first_triangle;
    c.resize(n);
    c[0] = fan[0][0];
    c[1] = fan[0][1];
    for (std::size_t k = 0; k + 2 < n; ++k) c[k + 2] = fan[k][2];

    // Newell's normal (the polygon's vector area; relative to corner 0 for accuracy): the normal
    // of its best-fit plane, pointing to the side from which the corners run counter-clockwise.
    const Vec3 o = m.vertices[c[0]];
    Vec3 normal{0, 0, 0};
    BBox3 box;
    for (std::size_t i = 0; i < n; ++i) {
      normal = normal + cross(m.vertices[c[i]] - o, m.vertices[c[(i + 1) % n]] - o);
      box.add(m.vertices[c[i]]);
    }
    const Vec3 size = box.size();
    const double extent = std::max({size.x, size.y, size.z});
    // No area at all (every corner on a line): any triangulation has zero area; the fan stays
    // (its zero-area triangles are reported as such).
    if (!(norm(normal) > 1e-14 * extent * extent)) continue;
    const Vec3 w = normalized(normal);
    const Vec3 axis = std::abs(w.x) <= std::abs(w.y) && std::abs(w.x) <= std::abs(w.z) ? Vec3{1, 0, 0}
                      : std::abs(w.y) <= std::abs(w.z)                              ? Vec3{0, 1, 0}
                                                                                    : Vec3{0, 0, 1};
    const Vec3 u = normalized(cross(axis, w)), v = cross(w, u);  // u x v = w: counter-clockwise stays so
    q.resize(n);
    for (std::size_t i = 0; i < n; ++i) {
      const Vec3 d = m.vertices[c[i]] - o;
      q[i] = {dot(d, u), dot(d, v)};
    }
    // Convex seen along w: the fan's triangles project one-to-one onto the plane, so they cannot
    // overlap, planar or not.
    if (convex_in_plane(q)) {
      if (n <= kFanCorners) continue;
      sweep_convex(q, tris);
      for (std::size_t k = 0; k < tris.size(); ++k) fan[k] = {c[tris[k][0]], c[tris[k][1]], c[tris[k][2]]};
      continue;
    }
    ++m.nonconvex_polygons;
    if (!triangulate_in_plane(q, tris)) {
      if (m.nonsimple_polygons++ == 0) {
        example = o;
        example_corners = n;
      }
      continue;
    }
    for (std::size_t k = 0; k < tris.size(); ++k) fan[k] = {c[tris[k][0]], c[tris[k][1]], c[tris[k][2]]};
  }
  if (m.nonsimple_polygons > 0) {
    const std::size_t done = m.nonconvex_polygons - m.nonsimple_polygons;
    m.warnings.push_back(
        count_of(m.nonsimple_polygons, "polygon face") + (m.nonsimple_polygons == 1 ? " is" : " are") +
        " not a simple polygon in its plane (the outline crosses or overlaps itself or repeats a corner; e.g. the face of " +
        group(example_corners) + " corners at " + fmt_point(example) +
        " in file coordinates): fanned from its first corner, which can make the surface cross itself there" +
        (done > 0 ? "; " + count_of(done, "other non-convex face") + " were triangulated in their plane" : std::string()) +
        "; if the model looks wrong there, split such faces into simple polygons or triangulate them in the modelling "
        "program (e.g. Blender 'Triangulate Faces') and re-export");
  }
}

}  // namespace crdbrd::mesh_io
