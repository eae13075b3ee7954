// Tests of what load_mesh repairs (planner/src/mesh_check.cpp, mesh_repair.cpp): small holes filled,
// non-manifold edges cut apart, local self-intersections planned with a warning; what it refuses:
// large holes, crumpled self-intersecting surfaces (unless allowed), coordinates too large to use; and that huge or tiny file units are judged relative to
// the bounding box. Meshes are generated here; real ones come from CGAL's data set.
#include <gtest/gtest.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <random>
#include <string>
#include <utility>
#include <vector>

#include "crdbrd/planner/error.hpp"
#include "crdbrd/planner/mesh.hpp"
#include "mesh_file_test.hpp"
#include "test_support.hpp"

namespace crdbrd {
namespace {

namespace fs = std::filesystem;
using Tris = std::vector<std::array<std::uint32_t, 3>>;

/// An octahedron subdivided `levels` times (1:4 at edge midpoints) and pushed onto the sphere of
/// radius r: 8 * 4^levels triangles, outward.
Mesh sphere(int levels, double r = 50) {
  Mesh m;
  m.vertices = {{1, 0, 0}, {-1, 0, 0}, {0, 1, 0}, {0, -1, 0}, {0, 0, 1}, {0, 0, -1}};
  m.triangles = {{0, 2, 4}, {2, 1, 4}, {1, 3, 4}, {3, 0, 4}, {2, 0, 5}, {1, 2, 5}, {3, 1, 5}, {0, 3, 5}};
  for (int l = 0; l < levels; ++l) test_support::split_in_four(m);
  for (Vec3& v : m.vertices) v = (r / norm(v)) * v;
  return m;
}

Mesh cube(double side = 2) {
  Mesh m;
  for (int i = 0; i < 8; ++i) m.vertices.push_back({side * (i & 1), side * ((i >> 1) & 1), side * ((i >> 2) & 1)});
  m.triangles = {{0, 2, 3}, {0, 3, 1}, {4, 5, 7}, {4, 7, 6}, {0, 1, 5}, {0, 5, 4},
                 {2, 6, 7}, {2, 7, 3}, {0, 4, 6}, {0, 6, 2}, {1, 3, 7}, {1, 7, 5}};
  return m;
}

class MeshRepair : public mesh_test::MeshFileTest {
 protected:
  using MeshFileTest::write;
  /// Writes `m` as an OFF file `name` in the test's folder; its path.
  std::string write(const std::string& name, const Mesh& m) {
    std::string off = "OFF\n" + std::to_string(m.vertices.size()) + " " + std::to_string(m.triangles.size()) + " 0\n";
    char buf[96];
    for (const Vec3& v : m.vertices) {
      std::snprintf(buf, sizeof buf, "%.17g %.17g %.17g\n", v.x, v.y, v.z);
      off += buf;
    }
    for (const auto& t : m.triangles) {
      std::snprintf(buf, sizeof buf, "3 %u %u %u\n", t[0], t[1], t[2]);
      off += buf;
    }
    return write(name, off);
  }
};

/// The Error's message, or "" if it loaded.
std::string error_of(const std::string& path, const MeshLoadOptions& o = {}) {
  try {
    load_mesh(path, o);
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ExitCode::bad_mesh) << e.what();
    EXPECT_NE(std::string(e.what()).find(fs::path(path).filename().string()), std::string::npos) << e.what();
    return e.what();
  }
  return "";
}

bool has(const std::string& text, const std::string& phrase) { return text.find(phrase) != std::string::npos; }

/// 12345 -> "12,345", as the messages write counts.
std::string test_group(std::size_t n) {
  std::string d = std::to_string(n), out;
  for (std::size_t i = 0; i < d.size(); ++i) {
    if (i > 0 && (d.size() - i) % 3 == 0) out += ',';
    out += d[i];
  }
  return out;
}

std::string joined(const MeshReport& r) {
  std::string s;
  for (const auto& w : r.warnings) s += w + "\n";
  return s;
}

MeshLoadOptions allowing() {
  MeshLoadOptions o;
  o.allow_self_intersections = true;
  return o;
}

TEST_F(MeshRepair, CleanMeshIsNotTouched) {
  MeshReport r;
  const Mesh m = load_mesh(write("s.off", sphere(3)), {}, &r);
  EXPECT_EQ(m.triangles.size(), 512u);
  EXPECT_TRUE(r.warnings.empty()) << joined(r);
  EXPECT_EQ(r.holes_filled + r.nonmanifold_edges_repaired + r.split_vertices + r.self_intersections, 0u);
}

TEST_F(MeshRepair, TinyHoleIsFilledAndReported) {
  Mesh s = sphere(3);  // 512 triangles: one is 0.2 % of the surface
  const double full = load_mesh(write("full.off", s), {}).volume();
  s.triangles.erase(s.triangles.begin() + 100);
  MeshReport r;
  const Mesh m = load_mesh(write("holed.off", s), {}, &r);
  EXPECT_EQ(r.holes_filled, 1u);
  EXPECT_EQ(r.hole_triangles, 1u);
  EXPECT_EQ(m.triangles.size(), 512u);
  EXPECT_TRUE(has(joined(r), "filled 1 small hole (3 boundary edges) with 1 triangle; the largest, around (")) << joined(r);
  EXPECT_NEAR(m.volume(), full, 1e-9 * full);  // the same triangle is put back
}

TEST_F(MeshRepair, SeveralHolesAreFilled) {
  Mesh s = sphere(4);  // 2048 triangles
  for (std::size_t i : {1500u, 900u, 20u}) s.triangles.erase(s.triangles.begin() + static_cast<long>(i));
  MeshReport r;
  const Mesh m = load_mesh(write("holes.off", s), {}, &r);
  EXPECT_EQ(r.holes_filled, 3u) << joined(r);
  EXPECT_EQ(m.triangles.size(), 2048u);
  EXPECT_GT(m.volume(), 0);
}

TEST_F(MeshRepair, LargeHoleIsRefusedWithItsSize) {
  Mesh s = sphere(3);
  Tris kept;
  for (const auto& t : s.triangles)  // a cap around the north pole, about 10 % of the surface
    if (!(s.vertices[t[0]].z > 35 && s.vertices[t[1]].z > 35 && s.vertices[t[2]].z > 35)) kept.push_back(t);
  ASSERT_LT(kept.size(), s.triangles.size() - 10);
  s.triangles = kept;
  const std::string e = error_of(write("cap.off", s));
  EXPECT_TRUE(has(e, "the mesh is not closed: it has")) << e;
  EXPECT_TRUE(has(e, "is not small: its patch would cover")) << e;
  EXPECT_TRUE(has(e, "crdbrd fills only holes up to 1 % by itself")) << e;
  EXPECT_TRUE(has(e, "Close Holes")) << e;
  // A cube without a face: the patch is a fifth of what is left.
  Mesh c = cube();
  c.triangles.resize(10);
  const std::string ec = error_of(write("open.off", c));
  EXPECT_TRUE(has(ec, "it has 4 boundary edges around 1 hole")) << ec;
  EXPECT_TRUE(has(ec, "would cover 20 % of the surface")) << ec;
}

TEST_F(MeshRepair, NonManifoldEdgeOfOneSurfaceIsCutApart) {
  // Two spheres touching along one edge, welded there: that edge has four triangles. Cut apart,
  // they are two closed components again (the larger is kept), touching but not crossing.
  const Mesh a = sphere(2, 50);
  const auto ea = a.triangles[0];  // its edge ea[0]-ea[1] is shared with exactly one other triangle
  const Vec3 pa = a.vertices[ea[0]], qa = a.vertices[ea[1]];
  Vec3 n{0, 0, 0};  // the mean normal of the two triangles at that edge: a supporting plane there
  for (const auto& t : a.triangles) {
    int on = 0;
    for (std::uint32_t i : t) on += i == ea[0] || i == ea[1];
    if (on == 2) {
      const Vec3 u = a.vertices[t[1]] - a.vertices[t[0]], w = a.vertices[t[2]] - a.vertices[t[0]];
      const Vec3 c = cross(u, w);
      n = n + (1 / norm(c)) * c;
    }
  }
  n = (1 / norm(n)) * n;
  const double d = dot(n, pa);
  ASSERT_NEAR(dot(n, qa), d, 1e-9);
  // The mirror image of a through that plane touches a along the edge only.
  Mesh m = a;
  std::vector<std::uint32_t> map(a.vertices.size());
  for (std::uint32_t i = 0; i < a.vertices.size(); ++i) {
    if (i == ea[0] || i == ea[1]) {
      map[i] = i;  // shared: same vertex
      continue;
    }
    const Vec3 v = a.vertices[i];
    map[i] = static_cast<std::uint32_t>(m.vertices.size());
    m.vertices.push_back(v - (2 * (dot(n, v) - d)) * n);
  }
  for (const auto& t : a.triangles) m.triangles.push_back({map[t[0]], map[t[2]], map[t[1]]});  // mirrored: reverse
  MeshReport r;
  const Mesh out = load_mesh(write("touching.off", m), {}, &r);
  EXPECT_EQ(r.nonmanifold_edges_repaired, 1u) << joined(r);
  EXPECT_EQ(r.split_vertices, 2u) << joined(r);
  EXPECT_TRUE(has(joined(r), "repaired 1 non-manifold edge shared by more than two triangles (e.g. the edge between ("))
      << joined(r);
  EXPECT_EQ(r.components, 2u);
  EXPECT_EQ(out.triangles.size(), a.triangles.size());
  EXPECT_EQ(r.self_intersections, 0u);  // touching along the cut edge is not crossing
}

/// A sphere whose north pole is pulled through the south side: its fan crosses the surface.
Mesh poked_sphere() {
  Mesh s = sphere(3);
  for (Vec3& v : s.vertices)
    if (v.z > 49.9) v = {1, 2, -80};
  return s;
}

TEST_F(MeshRepair, LocalSelfIntersectionIsPlannedWithAWarning) {
  // The poked fan crosses the southern cap on a few of the 512 triangles: local overlaps, planned.
  const std::string path = write("poked.off", poked_sphere());
  MeshReport r;
  Mesh m;
  ASSERT_NO_THROW(m = load_mesh(path, {}, &r)) << error_of(path);
  EXPECT_GT(r.self_intersections, 0u);
  EXPECT_LT(r.self_intersections, 26u);  // below 5 % of 512 triangles
  EXPECT_FALSE(r.self_intersections_at_least);
  // The example lies where the poked fan passes the southern cap, in file coordinates.
  EXPECT_LT(r.self_intersection_at.z, -40) << r.self_intersection_at.z;
  EXPECT_LT(std::hypot(r.self_intersection_at.x, r.self_intersection_at.y), 50);
  const std::string w = joined(r);
  EXPECT_TRUE(has(w, "the surface intersects itself: " + std::to_string(r.self_intersections) +
                         " pairs of triangles cross each other (e.g. at (")) << w;
  EXPECT_TRUE(has(w, "in file coordinates")) << w;
  EXPECT_TRUE(has(w, "slices follow the union of the overlapping parts")) << w;
  EXPECT_TRUE(has(w, "MeshLab")) << w;
  EXPECT_FALSE(has(w, "planned anyway")) << w;  // no option was needed
  EXPECT_FALSE(has(w, "at least")) << w;
  EXPECT_EQ(m.triangles.size(), 512u);
  // The same with the option: nothing more to allow.
  MeshReport ra;
  load_mesh(path, allowing(), &ra);
  EXPECT_EQ(ra.self_intersections, r.self_intersections);
  EXPECT_EQ(ra.warnings, r.warnings);
}

TEST_F(MeshRepair, ManyLocalSelfIntersectionsOfALargeMeshAreCountedAndPlanned) {
  // 131,072 triangles whose northern cap is crumpled: well over 1,000 crossing pairs, but below
  // 5 % of the triangles (6,554): counted exactly and planned with the warning.
  Mesh s = sphere(7);
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(-0.6, 0.6);
  for (Vec3& v : s.vertices)
    if (v.z > 47) v = v + Vec3{u(rng), u(rng), u(rng)};
  MeshReport r;
  const std::string path = write("cap.off", s);
  ASSERT_NO_THROW(load_mesh(path, {}, &r)) << error_of(path);
  std::printf("crumpled cap: %zu crossing pairs of %zu triangles\n", r.self_intersections, s.triangles.size());
  EXPECT_GT(r.self_intersections, 1000u);
  EXPECT_LT(r.self_intersections, 6554u);
  EXPECT_FALSE(r.self_intersections_at_least);
  EXPECT_GT(r.self_intersection_at.z, 45);
  EXPECT_TRUE(has(joined(r), "the surface intersects itself: " + test_group(r.self_intersections) + " pairs")) << joined(r);
}

TEST_F(MeshRepair, CrumpledSphereIsRefusedUnlessAllowed) {
  Mesh s = sphere(5);  // 8192 triangles: 5 % is 410 pairs
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-25, 25);
  for (Vec3& v : s.vertices) v = v + Vec3{u(rng), u(rng), u(rng)};
  const std::string path = write("crumpled.off", s);
  const auto t0 = std::chrono::steady_clock::now();
  const std::string e = error_of(path);
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  // Counting stops one past the limit.
  EXPECT_TRUE(has(e, "the surface intersects itself: at least 411 pairs of triangles cross each other (e.g. at (")) << e;
  EXPECT_TRUE(has(e, "on 5 % or more of its 8,192 triangles: the surface is crumpled")) << e;
  EXPECT_TRUE(has(e, "in file coordinates")) << e;
  EXPECT_TRUE(has(e, "MeshLab")) << e;
  EXPECT_TRUE(has(e, "--allow-self-intersections")) << e;
  // Printed, not asserted (timing belongs to bench/crdbrd_bench_mesh_repair).
  std::printf("crumpled sphere (8192 triangles) refused in %.3f s\n", seconds);

  MeshReport r;
  Mesh m;
  ASSERT_NO_THROW(m = load_mesh(path, allowing(), &r));
  EXPECT_EQ(r.self_intersections, 411u);
  EXPECT_TRUE(r.self_intersections_at_least);
  EXPECT_TRUE(has(joined(r), "at least 411 pairs")) << joined(r);
  EXPECT_TRUE(has(joined(r), "planned anyway (--allow-self-intersections)")) << joined(r);
  EXPECT_TRUE(has(joined(r), "slices follow the union of the overlapping parts")) << joined(r);
  EXPECT_EQ(m.triangles.size(), 8192u);
}

/// The tester's sliver cylinder (r 50, h 150): `segments` quads of two full-height slivers round
/// the side, both caps fanned from their centre. Every fan triangle's box overlaps the others'
/// near the centre: box-overlapping pairs grow with the square of the segments.
Mesh fanned_cylinder(std::uint32_t segments) {
  Mesh m;
  m.vertices = {{0, 0, 0}, {0, 0, 150}};
  for (std::uint32_t i = 0; i < segments; ++i) {
    const double a = 2 * M_PI * i / segments;
    m.vertices.push_back({50 * std::cos(a), 50 * std::sin(a), 0});
    m.vertices.push_back({50 * std::cos(a), 50 * std::sin(a), 150});
  }
  for (std::uint32_t i = 0; i < segments; ++i) {
    const std::uint32_t j = (i + 1) % segments, b0 = 2 + 2 * i, t0 = b0 + 1, b1 = 2 + 2 * j, t1 = b1 + 1;
    m.triangles.insert(m.triangles.end(), {{b0, b1, t1}, {b0, t1, t0}, {0, b1, b0}, {1, t0, t1}});
  }
  return m;
}

TEST_F(MeshRepair, SelfIntersectionCheckOfFansStopsAtItsLinearBound) {
  // 12,500 segments, 50,000 triangles: about 4 million box-overlapping pairs in the fans (the
  // check took 73 s on them before it had a bound). It stops at 32 per triangle + 2^20, says so,
  // and the mesh loads.
  const Mesh c = fanned_cylinder(12500);
  MeshReport r;
  Mesh m;
  const std::string path = write("cylinder.off", c);
  ASSERT_NO_THROW(m = load_mesh(path, {}, &r)) << error_of(path);
  EXPECT_EQ(m.triangles.size(), 50000u);
  EXPECT_FALSE(r.self_intersection_check_complete);
  EXPECT_EQ(r.self_intersection_candidates, 32u * 50000u + (1u << 20));
  EXPECT_EQ(r.self_intersections, 0u);
  EXPECT_TRUE(has(joined(r), "the self-intersection check stopped after 2,648,576 pairs of triangles whose bounding "
                             "boxes overlap, having found no crossing")) << joined(r);
  EXPECT_TRUE(has(joined(r), "long, thin triangles")) << joined(r);
  std::printf("fanned cylinder (50,000 triangles): self-intersection check %.3f s\n", r.self_intersection_s);
  // Well-shaped triangles of the same count: the check sees every pair (6-7 per triangle).
  MeshReport rs;
  load_mesh(write("sphere.off", sphere(6)), {}, &rs);
  EXPECT_TRUE(rs.self_intersection_check_complete);
  EXPECT_LT(rs.self_intersection_candidates, 16u * 32768u);
  EXPECT_TRUE(joined(rs).find("check stopped") == std::string::npos) << joined(rs);
}

TEST_F(MeshRepair, HugeAndTinyUnitsAreJudgedRelativeToTheBox) {
  for (double f : {1e-100, 1e-30, 1e30, 1e103, 1e200, 1e300}) {
    Mesh c = cube();
    for (Vec3& v : c.vertices) v = f * v;
    MeshLoadOptions o;
    o.size_mm = 100;
    MeshReport r;
    Mesh m;
    ASSERT_NO_THROW(m = load_mesh(write("c.off", c), o, &r)) << f;
    EXPECT_NEAR(m.volume(), 1e6, 1e-6) << f;
    EXPECT_FALSE(r.flipped) << f;
    EXPECT_EQ(r.degenerate_triangles, 0u) << f;
  }
  // A sphere far from the origin at 1e103: still its volume, not "encloses no volume".
  Mesh s = sphere(3, 1e103);
  for (Vec3& v : s.vertices) v = v + Vec3{3e103, 0, 0};
  MeshLoadOptions o;
  o.size_mm = 100;
  EXPECT_GT(load_mesh(write("s.off", s), o).volume(), 0.9 * 4.0 / 3 * 3.14159 * 50 * 50 * 50 * 0.95);
}

TEST_F(MeshRepair, CoordinatesTooLargeOrScaledToAbsurdSizes) {
  Mesh c = cube();
  for (Vec3& v : c.vertices) v = v + Vec3{-1, -1, -1};
  for (Vec3& v : c.vertices) v = 1.5e308 * v;  // the box is 3e308 across: not a finite number
  const std::string e = error_of(write("huge.off", c), [] {
    MeshLoadOptions o;
    o.size_mm = 100;
    return o;
  }());
  EXPECT_TRUE(has(e, "the coordinates are too large to be used")) << e;

  MeshLoadOptions big;
  big.scale = 1e9;  // a 2-unit cube -> 2000 km
  const std::string eb = error_of(write("c.off", cube()), big);
  EXPECT_TRUE(has(eb, "after scaling, the mesh would be 2e+09 mm across")) << eb;
  EXPECT_TRUE(has(eb, "larger than 1 km")) << eb;
  EXPECT_TRUE(has(eb, "--size")) << eb;
  MeshLoadOptions tiny;
  tiny.scale = 1e-5;
  const std::string et = error_of(write("c.off", cube()), tiny);
  EXPECT_TRUE(has(et, "smaller than 1 µm")) << et;
  MeshLoadOptions file_units;  // 1e103 in file units as millimetres
  Mesh h = cube(1e103);
  EXPECT_TRUE(has(error_of(write("h.off", h), file_units), "larger than 1 km"));
}

// ------------------------------------------------------------------------------------------------
// CGAL's meshes that were refused before the repair

TEST(MeshRepairRealMeshes, RepairedAndReported) {
  const std::string dir = test_support::data_dir();
  if (dir.empty() || !fs::exists(fs::path(dir) / "diplodocus.off")) GTEST_SKIP() << "CRDBRD_TEST_DATA not set";
  // blade.off: two small holes (240 boundary edges), no other defect.
  MeshReport r;
  Mesh m = load_mesh(dir + "/blade.off", {}, &r);
  EXPECT_EQ(r.holes_filled, 2u) << joined(r);
  EXPECT_TRUE(has(joined(r), "filled 2 small holes (240 boundary edges)")) << joined(r);
  EXPECT_GT(m.volume(), 0);
  // diplodocus.off: two non-manifold edges (two vertices of the file coincide), cut apart; the
  // cracks left are closed with zero-area triangles. It also crosses itself a little: planned.
  r = {};
  m = load_mesh(dir + "/diplodocus.off", {}, &r);
  EXPECT_EQ(r.nonmanifold_edges_repaired, 2u) << joined(r);
  EXPECT_TRUE(has(joined(r), "repaired 2 non-manifold edges")) << joined(r);
  EXPECT_GT(r.self_intersections, 0u);
  EXPECT_TRUE(has(joined(r), "intersects itself")) << joined(r);
  EXPECT_GT(m.volume(), 0);
  // ChineseDragon-10kv.off: two tiny holes (6 edges), and it crosses itself.
  r = {};
  m = load_mesh(dir + "/ChineseDragon-10kv.off", {}, &r);
  EXPECT_EQ(r.holes_filled, 2u) << joined(r);
  EXPECT_GT(r.self_intersections, 0u);
  EXPECT_GT(m.volume(), 0);
}

TEST(MeshRepairRealMeshes, SelfIntersectingMeshesOfTheDataSet) {
  const std::string dir = test_support::data_dir();
  if (dir.empty() || !fs::exists(fs::path(dir) / "cow.off")) GTEST_SKIP() << "CRDBRD_TEST_DATA not set";
  // Local overlaps from modelling (well below 5 % of the triangles): planned, with the warning.
  struct Case {
    const char* name;
    std::size_t pairs, triangles;
  };
  for (const Case& c : {Case{"cow.off", 89, 5804}, Case{"camel.off", 20, 19536}, Case{"man.off", 848, 34986},
                        Case{"bull.off", 3, 12396}, Case{"elk.off", 7, 3290}}) {
    MeshReport r;
    Mesh m;
    ASSERT_NO_THROW(m = load_mesh(dir + "/" + c.name, {}, &r)) << error_of(dir + "/" + c.name);
    EXPECT_EQ(r.self_intersections, c.pairs) << c.name;
    EXPECT_EQ(m.triangles.size(), c.triangles) << c.name;
    EXPECT_TRUE(has(joined(r), "the surface intersects itself: " + test_group(c.pairs) + " pair")) << c.name << joined(r);
    EXPECT_GT(m.volume(), 0) << c.name;
  }
  for (const char* name : {"elephant.off", "bunny00.off", "armadillo.off", "cheese.off"}) {
    MeshReport r;
    EXPECT_NO_THROW(load_mesh(dir + "/" + name, {}, &r)) << name;
    EXPECT_EQ(r.self_intersections, 0u) << name;
  }
}

}  // namespace
}  // namespace crdbrd
