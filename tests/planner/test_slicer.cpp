// Tests of the slicer (planner/include/crdbrd/planner/slicer.hpp): cross-sections of meshes built
// in code from voxels (boxes, subdivided cubes, a square torus, two boxes, a step) with known
// areas, including planes exactly through vertices, edges and faces; cross_section_area against
// slice_mesh; the elephant at 200 mm over many planes; and §4.4 gathering.
#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <numbers>
#include <set>
#include <string>
#include <vector>

#include "crdbrd/planner/mesh.hpp"
#include "crdbrd/planner/polygon.hpp"
#include "crdbrd/planner/slicer.hpp"
#include "test_support.hpp"

namespace crdbrd {
namespace {

using namespace test_support;

PlaneFrame frame_at(Vec3 normal, double offset, Vec3 near = {0, 0, 0}) {
  return make_frame(Plane{normalized(normal), offset / norm(normal)}, near);
}
Plane plane_of(Vec3 normal, double offset) { return Plane{normalized(normal), offset / norm(normal)}; }

/// A valid slice: outer rings counter-clockwise, holes clockwise, at least 3 vertices each.
void expect_well_formed(const Region& r) {
  for (const auto& p : r) {
    EXPECT_GE(p.outer.size(), 3u);
    EXPECT_GT(signed_area(p.outer), 0);
    for (const auto& h : p.holes) {
      EXPECT_GE(h.size(), 3u);
      EXPECT_LT(signed_area(h), 0);
    }
  }
}

TEST(SlicerMeshBuilder, VoxelMeshesAreClosedAndOutward) {
  const Mesh cube = box_mesh({0, 0, 0}, {1, 1, 1});
  EXPECT_EQ(cube.vertices.size(), 8u);
  EXPECT_EQ(cube.triangles.size(), 12u);
  EXPECT_NEAR(cube.volume(), 1.0, 1e-12);
  EXPECT_NEAR(cube.surface_area(), 6.0, 1e-12);
  const Mesh sub = voxel_mesh(block(3, 3, 3));
  EXPECT_NEAR(sub.volume(), 27.0, 1e-9);
  EXPECT_EQ(sub.vertices.size(), 4u * 4 * 4 - 2 * 2 * 2);
  // Every undirected edge is used by exactly two triangles, once in each direction.
  std::map<std::pair<std::uint32_t, std::uint32_t>, int> directed;
  for (const auto& t : sub.triangles)
    for (int e = 0; e < 3; ++e) ++directed[{t[e], t[(e + 1) % 3]}];
  for (const auto& [e, n] : directed) {
    EXPECT_EQ(n, 1);
    EXPECT_EQ(directed.count({e.second, e.first}), 1u);
  }
}

// ------------------------------------------------------------------------------------------------
// Known cross-sections of simple solids

TEST(SlicerBox, MidHeightSliceIsTheFace) {
  const Mesh box = box_mesh({0, 0, 0}, {10, 20, 30});
  const Region r = slice_mesh(box, frame_at({0, 0, 1}, 15));
  ASSERT_EQ(r.size(), 1u);
  EXPECT_EQ(r[0].holes.size(), 0u);
  EXPECT_NEAR(area(r), 200.0, 1e-3);
  expect_well_formed(r);
  EXPECT_NEAR(area(slice_mesh(box, frame_at({1, 0, 0}, 5))), 600.0, 1e-3);
  EXPECT_NEAR(area(slice_mesh(box, frame_at({0, 1, 0}, 7))), 300.0, 1e-3);
}

TEST(SlicerBox, SliceLiesInTheFramesCoordinates) {
  // make_frame for z = const: u = x, v = y; origin at the projection of `near`.
  const Mesh box = box_mesh({0, 0, 0}, {10, 20, 30});
  const PlaneFrame f = frame_at({0, 0, 1}, 15, {3, 4, 100});
  const Region r = slice_mesh(box, f);
  ASSERT_EQ(r.size(), 1u);
  for (Vec2 p : r[0].outer) {
    const Vec3 q = f.to_3d(p);
    EXPECT_NEAR(q.z, 15, 1e-9);
    EXPECT_TRUE(std::fabs(q.x) < 1e-3 || std::fabs(q.x - 10) < 1e-3) << q.x;
    EXPECT_TRUE(std::fabs(q.y) < 1e-3 || std::fabs(q.y - 20) < 1e-3) << q.y;
  }
  EXPECT_TRUE(contains(r, f.to_2d({5, 10, 15})));
  EXPECT_FALSE(contains(r, f.to_2d({11, 10, 15})));
}

TEST(SlicerBox, ObliquePlanes) {
  const Mesh cube = box_mesh({0, 0, 0}, {1, 1, 1});
  // Through two opposite vertical edges: a sqrt(2) x 1 rectangle.
  EXPECT_NEAR(area(slice_mesh(cube, frame_at({1, -1, 0}, 0))), std::numbers::sqrt2, 1e-3);
  // Perpendicular to the body diagonal through the centre: a regular hexagon of side sqrt(2)/2.
  const Region hex = slice_mesh(cube, frame_at({1, 1, 1}, 1.5));
  ASSERT_EQ(hex.size(), 1u);
  EXPECT_GE(hex[0].outer.size(), 6u);  // collinear points of the split faces may remain
  EXPECT_NEAR(area(hex), 3 * std::sqrt(3.0) / 4, 1e-3);
  EXPECT_NEAR(cross_section_area(cube, plane_of({1, 1, 1}, 1.5)), 3 * std::sqrt(3.0) / 4, 1e-12);
  // Near a corner: a triangle with legs 0.3 (area sqrt(3)/4 * (0.3 sqrt 2)^2).
  EXPECT_NEAR(cross_section_area(cube, plane_of({1, 1, 1}, 0.3)), std::sqrt(3.0) / 4 * 0.18, 1e-12);
}

TEST(SlicerBox, PlanesThatMissGiveNothing) {
  const Mesh box = box_mesh({0, 0, 0}, {10, 20, 30});
  EXPECT_TRUE(slice_mesh(box, frame_at({0, 0, 1}, 31)).empty());
  EXPECT_TRUE(slice_mesh(box, frame_at({0, 0, 1}, -1)).empty());
  EXPECT_EQ(cross_section_area(box, plane_of({0, 0, 1}, 31)), 0.0);
  EXPECT_TRUE(slice_mesh(Mesh{}, frame_at({0, 0, 1}, 0)).empty());
}

TEST(SlicerBox, FlippedNormalGivesTheSameAreaMirrored) {
  const Mesh box = box_mesh({0, 0, 0}, {10, 20, 30});
  const Region up = slice_mesh(box, frame_at({0, 0, 1}, 12));
  const Region down = slice_mesh(box, frame_at({0, 0, -1}, -12));
  EXPECT_NEAR(area(up), area(down), 1e-6);
  expect_well_formed(down);
  EXPECT_NEAR(cross_section_area(box, plane_of({0, 0, -1}, -12)), 200.0, 1e-9);
}

// ------------------------------------------------------------------------------------------------
// Robustness: planes exactly through vertices, edges and faces

TEST(SlicerDegenerate, PlaneExactlyAtTheTopFace) {
  // Vertices on the plane count as positive: at the top face z = 1 the top vertices are on the
  // positive side with nothing above, so the loops run around the face: area 1, closed.
  const Mesh cube = box_mesh({0, 0, 0}, {1, 1, 1});
  const Region top = slice_mesh(cube, frame_at({0, 0, 1}, 1));
  ASSERT_EQ(top.size(), 1u);
  EXPECT_NEAR(area(top), 1.0, 1e-6);
  EXPECT_NEAR(cross_section_area(cube, plane_of({0, 0, 1}, 1)), 1.0, 1e-12);
  // At the bottom face z = 0 with normal +z every vertex is on the positive side: nothing.
  const Region bottom = slice_mesh(cube, frame_at({0, 0, 1}, 0));
  EXPECT_NEAR(area(bottom), 0.0, 1e-9);
  // Looking the other way (normal -z) the bottom face is the "top": area 1.
  const Region bottom_down = slice_mesh(cube, frame_at({0, 0, -1}, 0));
  ASSERT_EQ(bottom_down.size(), 1u);
  EXPECT_NEAR(area(bottom_down), 1.0, 1e-6);
  // Side faces, all axes.
  EXPECT_NEAR(area(slice_mesh(cube, frame_at({1, 0, 0}, 1))), 1.0, 1e-6);
  EXPECT_NEAR(area(slice_mesh(cube, frame_at({0, 1, 0}, 1))), 1.0, 1e-6);
  EXPECT_NEAR(area(slice_mesh(cube, frame_at({-1, 0, 0}, 0))), 1.0, 1e-6);
}

TEST(SlicerDegenerate, PlaneThroughAVertexLayerOfASubdividedCube) {
  // [0,3]^3 made of 27 voxels: the planes z = 1 and z = 2 contain 16 surface vertices each, and
  // the side faces' triangle edges lie in the plane.
  const Mesh cube = voxel_mesh(block(3, 3, 3));
  for (double z : {1.0, 2.0, 3.0}) {
    const Region r = slice_mesh(cube, frame_at({0, 0, 1}, z));
    ASSERT_EQ(r.size(), 1u) << "z = " << z;
    EXPECT_EQ(r[0].holes.size(), 0u);
    EXPECT_NEAR(area(r), 9.0, 1e-6) << "z = " << z;
    expect_well_formed(r);
    EXPECT_NEAR(cross_section_area(cube, plane_of({0, 0, 1}, z)), 9.0, 1e-9);
  }
  for (double x : {1.0, 2.0}) {
    EXPECT_NEAR(area(slice_mesh(cube, frame_at({1, 0, 0}, x))), 9.0, 1e-6);
    EXPECT_NEAR(area(slice_mesh(cube, frame_at({0, -1, 0}, -x))), 9.0, 1e-6);
  }
}

TEST(SlicerDegenerate, PlaneAlongFaceDiagonalsAndThroughVertices) {
  // x + y = 3 through [0,3]^3: a 3 sqrt(2) x 3 rectangle through the vertical edges at (3,0) and
  // (0,3) and through lattice vertices (1,2), (2,1) on the top and bottom faces.
  const Mesh cube = voxel_mesh(block(3, 3, 3));
  const Region r = slice_mesh(cube, frame_at({1, 1, 0}, 3));
  ASSERT_EQ(r.size(), 1u);
  EXPECT_NEAR(area(r), 9 * std::numbers::sqrt2, 1e-3);
  // x + y + z = 3 through lattice vertices (corners (3,0,0), (0,3,0), (0,0,3) and others):
  // the triangle of side 3 sqrt(2).
  const Region t = slice_mesh(cube, frame_at({1, 1, 1}, 3));
  ASSERT_EQ(t.size(), 1u);
  EXPECT_NEAR(area(t), std::sqrt(3.0) / 4 * 18, 1e-3);
  // x + y + z = 4.5 through the centre: the regular hexagon, side 3 sqrt(2)/2.
  EXPECT_NEAR(area(slice_mesh(cube, frame_at({1, 1, 1}, 4.5))), 27 * std::sqrt(3.0) / 4, 1e-3);
}

TEST(SlicerDegenerate, ManyRandomisedPlanesThroughVerticesStayClosed) {
  // Planes through a lattice vertex with small integer normals: always a closed, consistent slice
  // whose area equals the fast cross_section_area.
  const Mesh cube = voxel_mesh(block(3, 3, 3));
  int checked = 0;
  for (int a = -2; a <= 2; ++a)
    for (int b = -2; b <= 2; ++b)
      for (int c = 0; c <= 2; ++c) {
        if (a == 0 && b == 0 && c == 0) continue;
        for (Vec3 p : {Vec3{1, 1, 1}, Vec3{2, 1, 0}, Vec3{1, 2, 3}}) {
          const Vec3 n{double(a), double(b), double(c)};
          const double off = dot(n, p);
          const Region r = slice_mesh(cube, frame_at(n, off));
          const double fast = cross_section_area(cube, plane_of(n, off));
          EXPECT_NEAR(area(r), fast, 1e-3) << "n = " << a << "," << b << "," << c;
          EXPECT_GE(fast, -1e-9);
          expect_well_formed(r);
          ++checked;
        }
      }
  EXPECT_GT(checked, 100);
}

// ------------------------------------------------------------------------------------------------
// Holes and several components

TEST(SlicerTopology, SquareTorusHasAHole) {
  // A 3x3x1 ring of voxels around an empty centre column (genus 1), scaled by 10.
  std::set<Voxel> ring = block(3, 3, 1);
  ring.erase({1, 1, 0});
  const Mesh torus = voxel_mesh(ring, 10);
  EXPECT_NEAR(torus.volume(), 8000.0, 1e-6);
  for (double z : {5.0, 0.1, 10.0}) {
    const Region r = slice_mesh(torus, frame_at({0, 0, 1}, z));
    ASSERT_EQ(r.size(), 1u) << "z = " << z;
    ASSERT_EQ(r[0].holes.size(), 1u) << "z = " << z;
    EXPECT_NEAR(area(r), 800.0, 1e-3);
    EXPECT_NEAR(std::fabs(signed_area(r[0].holes[0])), 100.0, 1e-3);
    expect_well_formed(r);
    const PlaneFrame f = frame_at({0, 0, 1}, z);
    EXPECT_FALSE(contains(r, f.to_2d({15, 15, z})));
    EXPECT_TRUE(contains(r, f.to_2d({5, 15, z})));
    EXPECT_NEAR(cross_section_area(torus, plane_of({0, 0, 1}, z)), 800.0, 1e-9);
  }
  // Vertically through the hole: two separate 10x10 squares.
  const Region v = slice_mesh(torus, frame_at({1, 0, 0}, 15));
  EXPECT_EQ(v.size(), 2u);
  EXPECT_EQ(hole_count(v), 0u);
  EXPECT_NEAR(area(v), 200.0, 1e-3);
  // Exactly through the hole's wall x = 10 (a vertex layer): 10 x 30 (the wall face plus material).
  EXPECT_NEAR(area(slice_mesh(torus, frame_at({1, 0, 0}, 10))), 300.0, 1e-3);
}

TEST(SlicerTopology, IslandInsideAHole) {
  // A 5x5x1 frame with a 1x1 column standing in the middle of its 3x3 hole, both joined by a
  // bottom plate: at mid-height of the frame the section is frame (with hole) + island.
  std::set<Voxel> s = block(5, 5, 1);                  // plate z in [0,1]
  for (auto v : block(5, 5, 1, 0, 0, 1)) s.insert(v);  // frame layer z in [1,2]
  for (auto v : block(3, 3, 1, 1, 1, 1)) s.erase(v);
  s.insert({2, 2, 1});  // the island
  const Mesh m = voxel_mesh(s);
  const Region r = slice_mesh(m, frame_at({0, 0, 1}, 1.5));
  ASSERT_EQ(r.size(), 2u);
  EXPECT_EQ(hole_count(r), 1u);
  EXPECT_NEAR(area(r), 25 - 9 + 1, 1e-6);
  expect_well_formed(r);
  EXPECT_NEAR(cross_section_area(m, plane_of({0, 0, 1}, 1.5)), 17.0, 1e-9);
}

TEST(SlicerTopology, TwoSeparateBoxesGiveTwoComponents) {
  std::set<Voxel> s = block(1, 1, 1);
  s.insert({3, 0, 0});
  const Mesh m = voxel_mesh(s, 10);
  const Region r = slice_mesh(m, frame_at({0, 0, 1}, 5));
  ASSERT_EQ(r.size(), 2u);
  EXPECT_NEAR(area(r[0]), 100.0, 1e-3);
  EXPECT_NEAR(area(r[1]), 100.0, 1e-3);
  // A plane through only one of them.
  EXPECT_EQ(slice_mesh(m, frame_at({1, 0, 0}, 35)).size(), 1u);
  // Four boxes on a 2x2 layout.
  std::set<Voxel> four = s;
  four.insert({0, 3, 0});
  four.insert({3, 3, 0});
  EXPECT_EQ(slice_mesh(voxel_mesh(four, 10), frame_at({0, 0, 1}, 5)).size(), 4u);
}

TEST(SlicerTopology, CrossSectionAreaMatchesSliceOnAStaircase) {
  // A staircase of voxel columns of heights 1..5 (4 wide): the section at height h has the area
  // of the columns taller than h.
  std::set<Voxel> s;
  for (int x = 0; x < 5; ++x)
    for (auto v : block(1, 4, x + 1, x, 0, 0)) s.insert(v);
  const Mesh m = voxel_mesh(s, 2);
  for (double z = 0.25; z < 10; z += 0.5) {
    const int taller = 5 - static_cast<int>(z / 2);
    const double want = taller * 2.0 * 8.0;
    EXPECT_NEAR(cross_section_area(m, plane_of({0, 0, 1}, z)), want, 1e-9) << "z = " << z;
    EXPECT_NEAR(area(slice_mesh(m, frame_at({0, 0, 1}, z))), want, 1e-3) << "z = " << z;
  }
}

// ------------------------------------------------------------------------------------------------
// §4.4 gathering

TEST(SlicerGather, StepWithinTheDistanceIsProjected) {
  // Two voxels side by side (z in [0,1]) and one on top of the left one (z in [1,2]), side 10.
  // At z = 15 the plain section is the top voxel (100); the step's top face at z = 10 is 5 away.
  std::set<Voxel> s = {{0, 0, 0}, {1, 0, 0}, {0, 0, 1}};
  const Mesh m = voxel_mesh(s, 10);
  const PlaneFrame f = frame_at({0, 0, 1}, 15);
  EXPECT_NEAR(area(slice_mesh(m, f)), 100.0, 1e-3);
  EXPECT_NEAR(area(slice_mesh(m, f, 4)), 100.0, 1e-2);
  const Region g = slice_mesh(m, f, 6);
  ASSERT_EQ(g.size(), 1u);
  EXPECT_NEAR(area(g), 200.0, 1e-2);
  EXPECT_TRUE(contains(g, f.to_2d({15, 5, 15})));
}

TEST(SlicerGather, GatheringNeverLosesArea) {
  const Mesh torus = [] {
    std::set<Voxel> ring = block(3, 3, 1);
    ring.erase({1, 1, 0});
    return voxel_mesh(ring, 10);
  }();
  for (double z : {1.0, 5.0, 9.5}) {
    const PlaneFrame f = frame_at({0, 0, 1}, z);
    const double plain = area(slice_mesh(torus, f));
    for (double g : {0.5, 2.0, 20.0}) EXPECT_GE(area(slice_mesh(torus, f, g)), plain - 1e-3) << z << " " << g;
  }
}

// ------------------------------------------------------------------------------------------------
// A real mesh: the elephant at 200 mm

TEST(SlicerElephant, ManyPlanesAreConsistent) {
  const Mesh* m = elephant();
  if (!m) GTEST_SKIP() << "CRDBRD_TEST_DATA not set";
  const BBox3 box = m->bounds();
  EXPECT_NEAR(std::max({box.size().x, box.size().y, box.size().z}), 200.0, 1e-6);
  int planes = 0;
  for (int axis = 0; axis < 3; ++axis)
    for (int k = 1; k < 10; ++k) {
      Vec3 n{};
      n[axis] = 1;
      const double off = box.min[axis] + k / 10.0 * (box.max[axis] - box.min[axis]);
      const PlaneFrame f = make_frame(Plane{n, off}, box.center());
      const Region r = slice_mesh(*m, f);
      const double a = area(r);
      EXPECT_GT(a, 0) << "axis " << axis << " k " << k;
      expect_well_formed(r);
      // The polygons against the fast signed sum (Clipper's grid: relative 1e-4 suffices).
      const double fast = cross_section_area(*m, Plane{n, off});
      EXPECT_NEAR(a, fast, 1e-4 * fast + 1e-3) << "axis " << axis << " k " << k;
      // Flipping the plane's normal gives the same section.
      EXPECT_NEAR(cross_section_area(*m, Plane{-n, -off}), fast, 1e-6 * fast);
      // Every component is inside the mesh's bounds.
      for (const auto& poly : r)
        for (Vec2 p : poly.outer) {
          const Vec3 q = f.to_3d(p);
          for (int i = 0; i < 3; ++i) {
            EXPECT_GE(q[i], box.min[i] - 1e-3);
            EXPECT_LE(q[i], box.max[i] + 1e-3);
          }
        }
      ++planes;
    }
  EXPECT_EQ(planes, 27);
}

TEST(SlicerElephant, ObliquePlanesMatchTheFastArea) {
  const Mesh* m = elephant();
  if (!m) GTEST_SKIP() << "CRDBRD_TEST_DATA not set";
  for (Vec3 n : {Vec3{1, 1, 0}, Vec3{1, -2, 3}, Vec3{0.2, 1, -0.7}})
    for (double off : {-20.0, 0.0, 15.0}) {
      const Plane p = plane_of(n, off);
      const double fast = cross_section_area(*m, p);
      const double slow = area(slice_mesh(*m, make_frame(p, {0, 0, 0})));
      EXPECT_NEAR(slow, fast, 1e-4 * fast + 1e-3);
    }
}

TEST(SlicerElephant, IntegratedSectionsGiveTheVolume) {
  // Cavalieri: the integral of the cross-section area along z is the volume.
  const Mesh* m = elephant();
  if (!m) GTEST_SKIP() << "CRDBRD_TEST_DATA not set";
  const BBox3 box = m->bounds();
  const int n = 400;
  const double h = (box.max.z - box.min.z) / n;
  double integral = 0;
  for (int i = 0; i < n; ++i) integral += h * cross_section_area(*m, Plane{{0, 0, 1}, box.min.z + (i + 0.5) * h});
  EXPECT_NEAR(integral, m->volume(), 0.002 * m->volume());
}

TEST(SlicerElephant, GatherGivesAtLeastThePlainArea) {
  const Mesh* m = elephant();
  if (!m) GTEST_SKIP() << "CRDBRD_TEST_DATA not set";
  const BBox3 box = m->bounds();
  bool grew = false;
  for (int axis = 0; axis < 3; ++axis)
    for (double k : {0.3, 0.5, 0.7}) {
      Vec3 n{};
      n[axis] = 1;
      const PlaneFrame f = make_frame(Plane{n, box.min[axis] + k * (box.max[axis] - box.min[axis])}, box.center());
      const double plain = area(slice_mesh(*m, f));
      const double gathered = area(slice_mesh(*m, f, 3));
      EXPECT_GE(gathered, plain - 1e-2) << "axis " << axis << " k " << k;
      grew = grew || gathered > plain + 1;
    }
  EXPECT_TRUE(grew) << "gathering 3 mm of a curved surface should add area somewhere";
}

}  // namespace
}  // namespace crdbrd
