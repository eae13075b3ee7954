// Tests of plane sampling (planner/include/crdbrd/planner/sampling.hpp): the --grid and --plane
// parsers, planes files, and the §6.1 axis-aligned grid with its phase sweep, checked against a
// brute-force sweep with cross_section_area.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <set>
#include <string>
#include <vector>

#include "crdbrd/planner/error.hpp"
#include "crdbrd/planner/mesh.hpp"
#include "crdbrd/planner/sampling.hpp"
#include "crdbrd/planner/slicer.hpp"
#include "test_support.hpp"

namespace crdbrd {
namespace {

using namespace test_support;

namespace fs = std::filesystem;

// ------------------------------------------------------------------------------------------------
// parse_grid_spec

TEST(SamplingGridSpec, ParsesOneOrThreeCounts) {
  GridSpec g = parse_grid_spec("8");
  EXPECT_EQ(g.x, 8);
  EXPECT_EQ(g.y, 8);
  EXPECT_EQ(g.z, 8);
  EXPECT_TRUE(g.any());
  g = parse_grid_spec("6x4x2");
  EXPECT_EQ(g.x, 6);
  EXPECT_EQ(g.y, 4);
  EXPECT_EQ(g.z, 2);
  g = parse_grid_spec("0x0x3");
  EXPECT_EQ(g.x, 0);
  EXPECT_EQ(g.z, 3);
  EXPECT_TRUE(g.any());
  g = parse_grid_spec("0");
  EXPECT_FALSE(g.any());
  g = parse_grid_spec("64x1x64");
  EXPECT_EQ(g.x, 64);
  EXPECT_EQ(g.y, 1);
  g = parse_grid_spec("2X3X4");  // capital X too
  EXPECT_EQ(g.y, 3);
}

TEST(SamplingGridSpec, RejectsAnythingElseWithUsage) {
  for (const char* bad : {"x", "-1", "8x8", "abc", "100", "65", "", "8x8x8x8", "8x-1x2", "8.5", " 8", "8 ",
                          "8xx8", "x8x8", "1e1", "8x8x", "0x0x65", "+8"}) {
    EXPECT_EQ(code_of([&] { parse_grid_spec(bad); }), ExitCode::usage) << "'" << bad << "'";
  }
  // The message quotes the input and says what is expected.
  const std::string msg = message_of([] { parse_grid_spec("8x8"); });
  EXPECT_NE(msg.find("8x8"), std::string::npos) << msg;
  EXPECT_NE(msg.find("NxMxK"), std::string::npos) << msg;
}

// ------------------------------------------------------------------------------------------------
// parse_plane

void expect_plane(const Plane& p, Vec3 n, double offset) {
  EXPECT_NEAR(p.normal.x, n.x, 1e-12);
  EXPECT_NEAR(p.normal.y, n.y, 1e-12);
  EXPECT_NEAR(p.normal.z, n.z, 1e-12);
  EXPECT_NEAR(p.offset, offset, 1e-12);
}

TEST(SamplingParsePlane, NormalisesNormalAndOffset) {
  expect_plane(parse_plane("0,0,2,10"), {0, 0, 1}, 5);
  expect_plane(parse_plane("3,4,0,10"), {0.6, 0.8, 0}, 2);
  expect_plane(parse_plane("0,0,-1,5"), {0, 0, -1}, 5);  // the plane z = -5
  expect_plane(parse_plane("1 1 0 0"), {1 / std::sqrt(2.0), 1 / std::sqrt(2.0), 0}, 0);
  expect_plane(parse_plane("  1, 0,0 , -7.5 "), {1, 0, 0}, -7.5);
  expect_plane(parse_plane("0,1e-3,0,1e-3"), {0, 1, 0}, 1);
  // The parsed plane is nx*x+ny*y+nz*z = d: a point on it has zero signed distance.
  const Plane p = parse_plane("1,2,2,9");
  EXPECT_NEAR(p.signed_distance({1, 2, 2}), 0.0, 1e-12);
  EXPECT_NEAR(norm(p.normal), 1.0, 1e-12);
}

TEST(SamplingParsePlane, RejectsBadInputWithUsage) {
  for (const char* bad : {"", "0,0,0,1", "1,2,3", "1,2,3,4,5", "a,b,c,d", "1,0,0,inf", "1,0,0,nan",
                          "nan,0,0,1", "1,0,0,5mm", "1,,0,0", "1;0;0;0", "0,0,1e-20,0"}) {
    EXPECT_EQ(code_of([&] { parse_plane(bad); }), ExitCode::usage) << "'" << bad << "'";
  }
  const std::string msg = message_of([] { parse_plane("1,2,3"); });
  EXPECT_NE(msg.find("1,2,3"), std::string::npos) << msg;
  EXPECT_NE(msg.find("nx,ny,nz,d"), std::string::npos) << msg;
}

// ------------------------------------------------------------------------------------------------
// read_planes_file

class SamplingPlanesFile : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("crdbrd_test_sampling_" + std::to_string(::getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::string write(const std::string& name, const std::string& text) {
    const fs::path p = dir_ / name;
    std::ofstream(p) << text;
    return p.string();
  }
  fs::path dir_;
};

TEST_F(SamplingPlanesFile, CommentsAndBlankLinesAreSkipped) {
  const std::string path = write("planes.txt",
                                 "# planes for the elephant\n"
                                 "0,0,1,10\n"
                                 "\n"
                                 "1 0 0 -5   # trailing comment\n"
                                 "   \t \n"
                                 "#0,0,0,0 commented out\n"
                                 "0,2,0,4\r\n"
                                 "  3, 4, 0, 10");  // no final newline
  std::vector<Plane> planes;
  ASSERT_NO_THROW(planes = read_planes_file(path));
  ASSERT_EQ(planes.size(), 4u);
  expect_plane(planes[0], {0, 0, 1}, 10);
  expect_plane(planes[1], {1, 0, 0}, -5);
  expect_plane(planes[2], {0, 1, 0}, 2);
  expect_plane(planes[3], {0.6, 0.8, 0}, 2);
}

TEST_F(SamplingPlanesFile, EmptyFileGivesNoPlanes) {
  EXPECT_TRUE(read_planes_file(write("empty.txt", "")).empty());
  EXPECT_TRUE(read_planes_file(write("comments.txt", "# nothing\n\n#\n")).empty());
}

TEST_F(SamplingPlanesFile, BadLineNamesFileAndLine) {
  const std::string path = write("bad.txt", "# ok\n0,0,1,10\n\n0,0,1\n1,0,0,0\n");
  try {
    read_planes_file(path);
    FAIL() << "no error for a bad line";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ExitCode::bad_format);
    const std::string msg = e.what();
    EXPECT_NE(msg.find(path + ":4"), std::string::npos) << msg;
    EXPECT_NE(msg.find("0,0,1"), std::string::npos) << msg;
  }
  for (const char* line : {"0,0,0,1", "a b c d", "1,0,0,inf", "1,0,0,0,0"}) {
    const std::string p = write("bad2.txt", std::string("1,0,0,0\n") + line + "\n");
    const std::string msg = message_of([&] { read_planes_file(p); });
    EXPECT_EQ(code_of([&] { read_planes_file(p); }), ExitCode::bad_format) << line;
    EXPECT_NE(msg.find(p + ":2"), std::string::npos) << msg;
  }
}

TEST_F(SamplingPlanesFile, MissingFileIsUnreadable) {
  const std::string path = (dir_ / "nope.txt").string();
  EXPECT_EQ(code_of([&] { read_planes_file(path); }), ExitCode::file_unreadable);
  EXPECT_NE(message_of([&] { read_planes_file(path); }).find(path), std::string::npos);
}

// ------------------------------------------------------------------------------------------------
// grid_planes

/// Total cross-section area of the planes of one axis.
double total_area(const Mesh& m, const std::vector<SamplePlane>& planes) {
  double a = 0;
  for (const auto& p : planes) a += cross_section_area(m, p.plane);
  return a;
}

std::vector<SamplePlane> of_axis(const std::vector<SamplePlane>& planes, int axis) {
  std::vector<SamplePlane> out;
  for (const auto& p : planes)
    if (p.plane.normal[axis] == 1) out.push_back(p);
  return out;
}

TEST(SamplingGrid, CountsOriginsAndAxes) {
  const Mesh box = voxel_mesh(block(1, 2, 3), 10);  // [0,10]x[0,20]x[0,30]
  const auto planes = grid_planes(box, {2, 3, 4});
  ASSERT_EQ(planes.size(), 9u);
  const char* names[3] = {"grid-x", "grid-y", "grid-z"};
  const int counts[3] = {2, 3, 4};
  for (int axis = 0; axis < 3; ++axis) {
    const auto ax = of_axis(planes, axis);
    EXPECT_EQ(static_cast<int>(ax.size()), counts[axis]);
    for (const auto& p : ax) {
      EXPECT_EQ(p.origin, names[axis]);
      for (int i = 0; i < 3; ++i) EXPECT_EQ(p.plane.normal[i], i == axis ? 1.0 : 0.0);
    }
  }
  EXPECT_TRUE(grid_planes(box, {0, 0, 0}).empty());
  const auto only_z = grid_planes(box, {0, 0, 5});
  ASSERT_EQ(only_z.size(), 5u);
  for (const auto& p : only_z) EXPECT_EQ(p.origin, "grid-z");
}

TEST(SamplingGrid, StrictlyInsideAndEquidistant) {
  const Mesh box = voxel_mesh(block(1, 2, 3), 10);
  const BBox3 bb = box.bounds();
  for (int n : {1, 2, 5, 8}) {
    const auto planes = grid_planes(box, {n, n, n});
    for (int axis = 0; axis < 3; ++axis) {
      const auto ax = of_axis(planes, axis);
      ASSERT_EQ(static_cast<int>(ax.size()), n);
      const double extent = bb.max[axis] - bb.min[axis], spacing = extent / n;
      for (int k = 0; k < n; ++k) {
        EXPECT_GT(ax[k].plane.offset, bb.min[axis]) << "axis " << axis << " n " << n;
        EXPECT_LT(ax[k].plane.offset, bb.max[axis]) << "axis " << axis << " n " << n;
        if (k > 0) {
          EXPECT_NEAR(ax[k].plane.offset - ax[k - 1].plane.offset, spacing, 1e-9);
        }
      }
      // The phase lies within the first spacing.
      EXPECT_LT(ax[0].plane.offset - bb.min[axis], spacing);
    }
  }
}

TEST(SamplingGrid, TiedPhaseIsNotAtTheBoundary) {
  // A box's cross-section area does not depend on the phase: every phase ties. The planes should
  // then not hug the faces (a board there sticks out of the mesh by half its thickness and leaves
  // no room for slits); a phase in the middle half of the spacing is expected.
  const Mesh box = voxel_mesh(block(1, 1, 1), 100);
  const auto planes = grid_planes(box, {4, 0, 0});
  ASSERT_EQ(planes.size(), 4u);
  const double phase = planes[0].plane.offset;  // the box starts at 0
  if (phase < 0.25 * 25 || phase > 0.75 * 25)
    FAIL() << "regression: grid_planes() on a box puts the first plane at " << phase
                 << " mm from the face (spacing 25 mm): with tied areas it keeps the first sampled phase "
                    "(0.5/64 of the spacing; best_phase's initial 0.5*spacing is dead code because "
                    "best_area starts at -1). On a box this makes plan() fail to join any two pieces "
                    "(PlannerBox.GridFourGivesAValidDesign)";
  EXPECT_GE(planes[0].plane.offset, 0.25 * 25);
}

TEST(SamplingGrid, PhaseFindsTheWideMiddleLayer) {
  // Along z: a 1x1 column (z in [0,1]), a 3x3 slab (z in [1,2]), a 1x1 column (z in [2,3]).
  // One z-plane: its phase must land in the slab, where the area is 9 instead of 1.
  std::set<Voxel> s = block(3, 3, 1, 0, 0, 1);
  s.insert({1, 1, 0});
  s.insert({1, 1, 2});
  const Mesh m = voxel_mesh(s, 10);
  const auto one = grid_planes(m, {0, 0, 1});
  ASSERT_EQ(one.size(), 1u);
  EXPECT_GT(one[0].plane.offset, 10.0);
  EXPECT_LT(one[0].plane.offset, 20.0);
  EXPECT_NEAR(cross_section_area(m, one[0].plane), 900.0, 1e-9);
  // Along x with 3 planes (spacing 10), one per voxel layer whatever the phase: the slab gives
  // 30 x 10 each, the middle plane also cuts both columns: 300 + 500 + 300.
  const auto xs = grid_planes(m, {3, 0, 0});
  EXPECT_NEAR(total_area(m, xs), 1100.0, 1e-9);
}

TEST(SamplingGrid, PhaseAvoidsAThinStep) {
  // Along x: a 4-long, 1x1 bar (x in [0,40]) with a 3x3 block on x in [10,20] and on [30,40].
  // With 2 planes (spacing 20) both land in a block iff the phase is in (10,20).
  std::set<Voxel> s = block(4, 1, 1, 0, 1, 1);
  for (auto v : block(1, 3, 3, 1, 0, 0)) s.insert(v);
  for (auto v : block(1, 3, 3, 3, 0, 0)) s.insert(v);
  const Mesh m = voxel_mesh(s, 10);
  const auto xs = grid_planes(m, {2, 0, 0});
  ASSERT_EQ(xs.size(), 2u);
  EXPECT_GT(xs[0].plane.offset, 10.0);
  EXPECT_LT(xs[0].plane.offset, 20.0);
  EXPECT_NEAR(total_area(m, xs), 1800.0, 1e-9);
}

TEST(SamplingGrid, Deterministic) {
  std::set<Voxel> s = block(3, 2, 4);
  s.insert({5, 0, 0});
  s.insert({4, 0, 0});
  s.insert({3, 0, 0});
  const Mesh m = voxel_mesh(s, 7);
  const auto a = grid_planes(m, {3, 4, 5}), b = grid_planes(m, {3, 4, 5});
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(a[i].plane.offset, b[i].plane.offset);
    EXPECT_EQ(a[i].origin, b[i].origin);
  }
}

TEST(SamplingGrid, ElephantPhaseBeatsABruteForceSweep) {
  const Mesh* elephant_mesh = elephant();
  if (!elephant_mesh) GTEST_SKIP() << "CRDBRD_TEST_DATA not set";
  const Mesh& m = *elephant_mesh;
  const BBox3 bb = m.bounds();
  const int samples = 64;
  for (int n : {1, 4, 7}) {
    const auto planes = grid_planes(m, {n, n, n}, samples);
    ASSERT_EQ(static_cast<int>(planes.size()), 3 * n);
    for (int axis = 0; axis < 3; ++axis) {
      const auto ax = of_axis(planes, axis);
      const double chosen = total_area(m, ax);
      EXPECT_GT(chosen, 0);
      // The same candidate phases, evaluated with the slicer's own area function.
      const double spacing = (bb.max[axis] - bb.min[axis]) / n;
      double best = 0;
      for (int j = 0; j < samples; ++j) {
        double total = 0;
        for (int k = 0; k < n; ++k) {
          Plane p;
          p.normal = Vec3{};
          p.normal[axis] = 1;
          p.offset = bb.min[axis] + (j + 0.5) / samples * spacing + k * spacing;
          total += cross_section_area(m, p);
        }
        best = std::max(best, total);
      }
      EXPECT_NEAR(chosen, best, 1e-6 * best) << "axis " << axis << " n " << n;
      // A few phases off the sampling lattice are not much better (the sweep is fine enough).
      for (double f : {0.1, 0.37, 0.5, 0.81}) {
        double total = 0;
        for (int k = 0; k < n; ++k) {
          Plane p;
          p.normal = Vec3{};
          p.normal[axis] = 1;
          p.offset = bb.min[axis] + f * spacing + k * spacing;
          total += cross_section_area(m, p);
        }
        EXPECT_LE(total, chosen * 1.02) << "axis " << axis << " n " << n << " phase " << f;
      }
    }
  }
}

}  // namespace
}  // namespace crdbrd
