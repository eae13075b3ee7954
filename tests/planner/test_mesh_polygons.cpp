// Tests of how load_mesh triangulates faces of more than 3 corners (planner/src/mesh_triangulate.cpp):
// convex ones are fanned (small) or swept (large), non-convex ones triangulated in their best-fit
// plane, self-crossing ones fanned with a warning. Prisms are generated here; CGAL's corner_poly.off
// and mpi.off come from its data set.
#include <gtest/gtest.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <string>
#include <vector>

#include "crdbrd/planner/error.hpp"
#include "crdbrd/planner/mesh.hpp"
#include "mesh_file_test.hpp"
#include "test_support.hpp"

namespace crdbrd {
namespace {

namespace fs = std::filesystem;

std::string joined(const MeshReport& r) {
  std::string s;
  for (const auto& w : r.warnings) s += w + "\n";
  return s;
}
bool has(const std::string& text, const std::string& phrase) { return text.find(phrase) != std::string::npos; }

/// A prism over the counter-clockwise outline `p` (in z = 0) of height h: two caps with
/// p.size() corners and one quad per side. `start` rotates the corner order of the caps (which
/// corner a fan would start from).
struct Prism {
  std::vector<Vec3> v;
  std::vector<std::vector<std::uint32_t>> f;
};
Prism prism(const std::vector<Vec2>& p, double h, std::size_t start = 0) {
  const auto n = static_cast<std::uint32_t>(p.size());
  Prism m;
  for (const Vec2& q : p) m.v.push_back({q.x, q.y, 0});
  for (const Vec2& q : p) m.v.push_back({q.x, q.y, h});
  std::vector<std::uint32_t> bottom, top;
  for (std::uint32_t k = 0; k < n; ++k) {
    const auto i = static_cast<std::uint32_t>((start + k) % n);
    top.push_back(n + i);
    bottom.push_back((start + n - k) % n);  // reversed: faces down
  }
  m.f = {bottom, top};
  for (std::uint32_t i = 0; i < n; ++i) m.f.push_back({i, (i + 1) % n, n + (i + 1) % n, n + i});
  return m;
}

double shoelace(const std::vector<Vec2>& p) {
  double a = 0;
  for (std::size_t i = 0; i < p.size(); ++i) a += cross(p[i], p[(i + 1) % p.size()]);
  return a / 2;
}

std::string num(double x) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.17g", x);
  return buf;
}

std::string to_off(const Prism& m) {
  std::string out = "OFF\n" + std::to_string(m.v.size()) + " " + std::to_string(m.f.size()) + " 0\n";
  for (const Vec3& p : m.v) out += num(p.x) + " " + num(p.y) + " " + num(p.z) + "\n";
  for (const auto& f : m.f) {
    out += std::to_string(f.size());
    for (auto i : f) (out += ' ') += std::to_string(i);
    out += '\n';
  }
  return out;
}

/// OBJ with the faces first and the vertices after them (OBJ allows it).
std::string to_obj(const Prism& m) {
  std::string out = "# faces before vertices\n";
  for (const auto& f : m.f) {
    out += "f";
    for (auto i : f) (out += ' ') += std::to_string(i + 1);  // (not " " + ...: GCC 12 warns falsely)
    out += '\n';
  }
  for (const Vec3& p : m.v) out += "v " + num(p.x) + " " + num(p.y) + " " + num(p.z) + "\n";
  return out;
}

/// A star of `tips` points, radii r_out and r_in, counter-clockwise.
std::vector<Vec2> star(std::size_t tips, double r_out, double r_in) {
  std::vector<Vec2> p;
  for (std::size_t i = 0; i < 2 * tips; ++i) {
    const double a = std::numbers::pi * static_cast<double>(i) / static_cast<double>(tips);
    const double r = i % 2 ? r_in : r_out;
    p.push_back({r * std::cos(a), r * std::sin(a)});
  }
  return p;
}

class MeshPolygons : public mesh_test::MeshFileTest {};

/// Every triangle of the loaded prism lying in a cap faces the cap's way (none is folded over), and
/// together they cover the cap's area exactly once.
void expect_caps_tiled(const Mesh& m, double h, double area) {
  double up = 0, down = 0;
  std::size_t folded = 0;
  const double mid = m.bounds().center().z;
  for (const auto& t : m.triangles) {
    const Vec3 a = m.vertices[t[0]], b = m.vertices[t[1]], c = m.vertices[t[2]];
    const double lo = std::min({a.z, b.z, c.z}), hi = std::max({a.z, b.z, c.z});
    if (hi - lo > 1e-9 * h) continue;  // a side
    const double nz = cross(b - a, c - a).z / 2;
    const bool top = lo > mid;
    if ((top && nz < 0) || (!top && nz > 0)) ++folded;
    (top ? up : down) += std::abs(nz);
  }
  EXPECT_EQ(folded, 0u);
  EXPECT_NEAR(up, area, 1e-9 * area);
  EXPECT_NEAR(down, area, 1e-9 * area);
}

TEST_F(MeshPolygons, NonConvexFacesAreTriangulatedInTheirPlane) {
  // An L: fanned from corner (2,1), its first triangle (2,1),(1,1),(1,2) would lie outside the L,
  // folded over the others.
  const std::vector<Vec2> L = {{0, 0}, {2, 0}, {2, 1}, {1, 1}, {1, 2}, {0, 2}};
  const Prism p = prism(L, 3, 2);
  for (const std::string& name : {std::string("l.off"), std::string("l.obj")}) {
    SCOPED_TRACE(name);
    MeshReport r;
    const Mesh m = load_mesh(write(name, name.ends_with(".off") ? to_off(p) : to_obj(p)), {.center = false}, &r);
    EXPECT_EQ(r.nonconvex_polygons, 2u);
    EXPECT_EQ(r.nonsimple_polygons, 0u);
    EXPECT_EQ(r.self_intersections, 0u);
    EXPECT_TRUE(r.warnings.empty()) << joined(r);  // quiet: nothing notable happened
    EXPECT_EQ(m.triangles.size(), 2 * 4u + 2 * 6u);
    EXPECT_NEAR(m.volume(), 3 * 3.0, 1e-12);
    expect_caps_tiled(m, 3, 3.0);
  }
}

TEST_F(MeshPolygons, StarShapedFacesAndNonPlanarOnes) {
  // A 5-pointed star starting at an inner corner, and the same with its top cap bent (non-planar).
  const std::vector<Vec2> s = star(5, 10, 4);
  Prism p = prism(s, 5, 1);
  MeshReport r;
  Mesh m = load_mesh(write("star.off", to_off(p)), {.center = false}, &r);
  EXPECT_EQ(r.nonconvex_polygons, 2u);
  EXPECT_EQ(r.self_intersections, 0u);
  EXPECT_TRUE(r.warnings.empty()) << joined(r);
  EXPECT_NEAR(m.volume(), 5 * shoelace(s), 1e-9 * m.volume());
  expect_caps_tiled(m, 5, shoelace(s));

  for (std::size_t i = 0; i < s.size(); ++i) p.v[s.size() + i].z += 0.3 * s[i].x / 10;  // tilt/bend the top
  r = {};
  m = load_mesh(write("bent.off", to_off(p)), {.center = false}, &r);
  EXPECT_EQ(r.nonconvex_polygons, 2u);
  EXPECT_EQ(r.self_intersections, 0u);
  EXPECT_TRUE(r.warnings.empty()) << joined(r);
  EXPECT_NEAR(m.volume(), 5 * shoelace(s), 1e-9 * m.volume());  // the tilt is linear in x: no volume change
}

TEST_F(MeshPolygons, SelfCrossingFaceIsFannedWithAWarning) {
  // A pyramid over a bowtie a,b,c,d (a-b crosses c-d): no simple polygon, so the fan stays, and
  // its two triangles overlap (a self-intersection, allowed here: 6 triangles are too few for it
  // to be "local").
  const std::string off = "OFF\n5 5 0\n0 0 0\n3 3 0\n3 0 0\n0 1 0\n1 1 4\n"
                          "4 0 1 2 3\n3 4 1 0\n3 4 2 1\n3 4 3 2\n3 4 0 3\n";
  MeshLoadOptions allow;
  allow.allow_self_intersections = true;
  MeshReport r;
  const Mesh m = load_mesh(write("bowtie.off", off), allow, &r);
  EXPECT_EQ(r.nonconvex_polygons, 1u);
  EXPECT_EQ(r.nonsimple_polygons, 1u);
  EXPECT_TRUE(has(joined(r), "1 polygon face is not a simple polygon in its plane (the outline crosses or overlaps "
                             "itself or repeats a corner; e.g. the face of 4 corners at (0, 0, 0) in file coordinates): "
                             "fanned from its first corner"))
      << joined(r);
  EXPECT_TRUE(has(joined(r), "Triangulate Faces")) << joined(r);
  EXPECT_EQ(m.triangles.size(), 6u);
}

TEST(MeshPolygonsRealMeshes, PolygonFilesDoNotCrossThemselves) {
  const std::string dir = test_support::data_dir();
  if (dir.empty() || !fs::exists(fs::path(dir) / "mpi.off")) GTEST_SKIP() << "CRDBRD_TEST_DATA not set";
  // Fanned from corner 0, corner_poly.off had 4 crossing pairs and mpi.off 127; CGAL finds none
  // on their polygons.
  for (const char* name : {"corner_poly.off", "mpi.off"}) {
    MeshReport r;
    const Mesh m = load_mesh(dir + "/" + name, {}, &r);
    EXPECT_EQ(r.self_intersections, 0u) << name;
    EXPECT_GT(r.nonconvex_polygons, 0u) << name;
    EXPECT_EQ(r.nonsimple_polygons, 0u) << name;
    EXPECT_FALSE(has(joined(r), "intersects itself")) << name << joined(r);
    EXPECT_GT(m.volume(), 0) << name;
    std::printf("%s: %zu non-convex faces triangulated\n", name, r.nonconvex_polygons);
  }
}

/// Turned about y by asin(0.6), and back. The huge faces are tilted: with thousands of triangles in
/// one axis-aligned plane, every box of CGAL's self-intersection check has the same z, which makes
/// that check (not the triangulation) slow: 5.6 s instead of 0.4 s for two 20,000-corner caps.
Prism tilted(Prism p) {
  for (Vec3& v : p.v) v = {0.8 * v.x + 0.6 * v.z, v.y, -0.6 * v.x + 0.8 * v.z};
  return p;
}
Mesh untilted(Mesh m) {
  for (Vec3& v : m.vertices) v = {0.8 * v.x - 0.6 * v.z, v.y, 0.6 * v.x + 0.8 * v.z};
  return m;
}

TEST_F(MeshPolygons, HugeFacesLoad) {
  // Printed, not asserted: timing belongs to the benchmarks.
  const std::size_t n = 200000;
  std::vector<Vec2> circle;
  for (std::size_t i = 0; i < n; ++i) {
    const double a = 2 * std::numbers::pi * static_cast<double>(i) / static_cast<double>(n);
    circle.push_back({50 * std::cos(a), 50 * std::sin(a)});
  }
  const std::string path = write("cylinder.off", to_off(tilted(prism(circle, 20, 12345))));
  auto t0 = std::chrono::steady_clock::now();
  MeshReport r;
  Mesh m = load_mesh(path, {.center = false}, &r);
  std::printf("prism with two 200,000-corner convex caps: %zu triangles loaded in %.2f s (self-intersection check %.2f s)\n",
              m.triangles.size(), std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(),
              r.self_intersection_s);
  EXPECT_EQ(r.nonconvex_polygons, 0u);
  EXPECT_EQ(r.self_intersections, 0u);
  EXPECT_EQ(m.triangles.size(), 2 * (n - 2) + 2 * n);
  EXPECT_NEAR(m.volume(), 20 * shoelace(circle), 1e-9 * m.volume());
  expect_caps_tiled(untilted(m), 20, shoelace(circle));

  const std::vector<Vec2> s = star(10000, 50, 45);  // 20,000 corners
  const std::string spath = write("star.off", to_off(tilted(prism(s, 20, 777))));
  t0 = std::chrono::steady_clock::now();
  r = {};
  m = load_mesh(spath, {.center = false}, &r);
  std::printf("prism with two 20,000-corner star caps: %zu triangles loaded in %.2f s (self-intersection check %.2f s)\n",
              m.triangles.size(), std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(),
              r.self_intersection_s);
  EXPECT_EQ(r.nonconvex_polygons, 2u);
  EXPECT_EQ(r.self_intersections, 0u);
  // Nothing to say about the faces; the self-intersection check may stop at its bound of candidate
  // pairs (the star's long thin triangles), and says so.
  for (const std::string& w : r.warnings) EXPECT_NE(w.find("the self-intersection check stopped"), std::string::npos) << w;
  EXPECT_NEAR(m.volume(), 20 * shoelace(s), 1e-9 * m.volume());
  expect_caps_tiled(untilted(m), 20, shoelace(s));
}

}  // namespace
}  // namespace crdbrd
