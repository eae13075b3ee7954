// Tests of the planning time budget (planner/include/crdbrd/planner/budget.hpp): the budget on its
// own, plan() ending in each stage with Error(time_limit) and a message naming the stage, a
// generous budget giving the same design as none, and a crumpled (heavily self-intersecting)
// sphere whose construction would run for minutes stopping within seconds of a 2-s budget.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <map>
#include <random>
#include <string>
#include <thread>

#include "crdbrd/planner/budget.hpp"
#include "crdbrd/planner/error.hpp"
#include "crdbrd/planner/mesh.hpp"
#include "crdbrd/planner/planner.hpp"
#include "crdbrd/planner/slicer.hpp"
#include "test_support.hpp"

namespace crdbrd {
namespace {

using namespace test_support;
using Clock = std::chrono::steady_clock;

bool has(const std::string& s, const std::string& part) { return s.find(part) != std::string::npos; }

/// A unit icosahedron split `levels` times (20 * 4^levels triangles), pushed onto the sphere of
/// radius r, counter-clockwise seen from outside.
Mesh sphere(int levels, double r) {
  const double p = (1 + std::sqrt(5.0)) / 2;
  Mesh m;
  m.vertices = {{-1, p, 0}, {1, p, 0}, {-1, -p, 0}, {1, -p, 0}, {0, -1, p}, {0, 1, p},
                {0, -1, -p}, {0, 1, -p}, {p, 0, -1}, {p, 0, 1}, {-p, 0, -1}, {-p, 0, 1}};
  m.triangles = {{0, 11, 5}, {0, 5, 1}, {0, 1, 7}, {0, 7, 10}, {0, 10, 11}, {1, 5, 9}, {5, 11, 4},
                 {11, 10, 2}, {10, 7, 6}, {7, 1, 8}, {3, 9, 4}, {3, 4, 2}, {3, 2, 6}, {3, 6, 8},
                 {3, 8, 9}, {4, 9, 5}, {2, 4, 11}, {6, 2, 10}, {8, 6, 7}, {9, 8, 1}};
  for (int l = 0; l < levels; ++l) test_support::split_in_four(m);
  for (Vec3& v : m.vertices) v = (r / norm(v)) * v;
  return m;
}

/// The tester's case: a sphere (r 100 mm) whose every vertex moved randomly by up to 60 mm. Still
/// closed and manifold, but it crosses itself everywhere: slices are thickets of overlapping loops.
Mesh crumpled_sphere() {
  Mesh m = sphere(4, 100);
  std::mt19937 rng(16);
  std::uniform_real_distribution<double> u(-60, 60);
  for (Vec3& v : m.vertices) v = v + Vec3{u(rng), u(rng), u(rng)};
  return m;
}

PlanOptions grid4() {
  PlanOptions o;
  o.grid = {4, 4, 4};
  return o;
}

TEST(Budget, UnlimitedNeverRunsOut) {
  const Budget b;
  EXPECT_FALSE(b.limited());
  EXPECT_FALSE(b.expired());
  EXPECT_NO_THROW(b.check("slicing"));
  b.cancel();  // nothing to cancel
  EXPECT_FALSE(b.expired());
}

TEST(Budget, RunsOutAtItsDeadlineWithTheStageInTheMessage) {
  const Budget b(0.05, "--time-limit");
  EXPECT_TRUE(b.limited());
  EXPECT_DOUBLE_EQ(b.seconds(), 0.05);
  EXPECT_NO_THROW(b.check("slicing"));
  std::this_thread::sleep_for(std::chrono::milliseconds(80));
  EXPECT_TRUE(b.expired());
  const Error e = error_of([&] { b.check("slicing"); });
  EXPECT_EQ(e.code(), ExitCode::time_limit);
  EXPECT_EQ(e.exit_code(), 14);
  EXPECT_TRUE(has(e.what(), "in the slicing stage")) << e.what();
  EXPECT_TRUE(has(e.what(), "raise --time-limit")) << e.what();
  EXPECT_TRUE(has(e.what(), "0.05 s")) << e.what();
}

TEST(Budget, CancelEndsEveryCopy) {
  const Budget b(1000, "x");
  const Budget copy = b;
  EXPECT_FALSE(copy.expired());
  b.cancel();
  EXPECT_TRUE(copy.expired());
  EXPECT_EQ(code_of([&] { copy.check("construction"); }), ExitCode::time_limit);
}

TEST(Budget, ANonPositiveLimitIsAUsageError) {
  EXPECT_EQ(code_of([] { Budget(0, "--time-limit"); }), ExitCode::usage);
  EXPECT_EQ(code_of([] { Budget(-1, "--time-limit"); }), ExitCode::usage);
  EXPECT_EQ(code_of([] { Budget(std::nan(""), "--time-limit"); }), ExitCode::usage);
  EXPECT_TRUE(has(message_of([] { Budget(0, "--time-limit"); }), "--time-limit must be a positive number of seconds"));
}

TEST(Budget, TheTestHookExpiresOnlyItsStage) {
  Budget b(1000, "--time-limit");
  b.expire_in_stage("construction");
  EXPECT_NO_THROW(b.check("slicing"));
  EXPECT_TRUE(has(message_of([&] { b.check("construction"); }), "in the construction stage"));
  // Once it ran out, every stage stops.
  EXPECT_EQ(code_of([&] { b.check("slicing"); }), ExitCode::time_limit);
}

/// plan() on the elephant with the budget running out at the first check in `stage`.
class PlanStageOutOfTime : public testing::TestWithParam<const char*> {};

TEST_P(PlanStageOutOfTime, EndsWithTheExitCodeAndNamesTheStage) {
  if (!elephant()) GTEST_SKIP() << "CRDBRD_TEST_DATA not set";
  PlanOptions o = grid4();
  const std::string stage = GetParam();
  if (stage == "plane quality") {
    o.quality_planes = 2;
    o.quality.normals = 200;
    o.quality.offsets = 20;
  }
  o.budget = Budget(600, "--time-limit");
  o.budget.expire_in_stage(stage);
  const Error e = error_of([&] { plan(*elephant(), o); });
  EXPECT_EQ(e.code(), ExitCode::time_limit) << e.what();
  EXPECT_TRUE(has(e.what(), "in the " + stage + " stage")) << e.what();
  EXPECT_TRUE(has(e.what(), "raise --time-limit")) << e.what();
  EXPECT_TRUE(has(e.what(), "fewer planes")) << e.what();
  // The worker pool is usable afterwards: a plan without a budget still works.
  EXPECT_FALSE(plan(*elephant(), grid4()).design.pieces.empty());
}

INSTANTIATE_TEST_SUITE_P(EveryStage, PlanStageOutOfTime,
                         testing::Values("plane quality", "sampling", "slicing", "construction"),
                         [](const testing::TestParamInfo<const char*>& i) {
                           std::string n = i.param;
                           for (char& c : n)
                             if (c == ' ') c = '_';
                           return n;
                         });

TEST(PlanBudget, AGenerousBudgetGivesTheSameDesignAsNone) {
  if (!elephant()) GTEST_SKIP() << "CRDBRD_TEST_DATA not set";
  const PlanResult none = plan(*elephant(), grid4());
  PlanOptions o = grid4();
  o.budget = Budget(600, "--time-limit");
  const PlanResult with = plan(*elephant(), o);
  ASSERT_EQ(with.design.pieces.size(), none.design.pieces.size());
  EXPECT_EQ(with.candidates, none.candidates);
  EXPECT_DOUBLE_EQ(with.design.inserted_area_mm2, none.design.inserted_area_mm2);
  for (std::size_t i = 0; i < none.design.pieces.size(); ++i) {
    const Piece &a = with.design.pieces[i], &b = none.design.pieces[i];
    EXPECT_EQ(a.pivot, b.pivot);
    EXPECT_EQ(a.plane_index, b.plane_index);
    ASSERT_EQ(a.outline.size(), b.outline.size()) << "piece " << i;
    for (std::size_t k = 0; k < a.outline.size(); ++k) {
      EXPECT_EQ(a.outline[k].x, b.outline[k].x);
      EXPECT_EQ(a.outline[k].y, b.outline[k].y);
    }
  }
}

TEST(PlanBudget, ATinyRealBudgetEndsInTheFirstStage) {
  if (!elephant()) GTEST_SKIP() << "CRDBRD_TEST_DATA not set";
  PlanOptions o = grid4();
  o.budget = Budget(1e-9, "--time-limit");
  const Error e = error_of([&] { plan(*elephant(), o); });
  EXPECT_EQ(e.code(), ExitCode::time_limit);
  EXPECT_TRUE(has(e.what(), "in the sampling stage")) << e.what();
}

TEST(PlanBudget, ACrumpledMeshStopsWithinSecondsOfATwoSecondBudget) {
  const Mesh m = crumpled_sphere();
  // It is closed: every plane through it gives closed (overlapping) loops.
  EXPECT_FALSE(slice_mesh(m, make_frame(Plane{{0, 0, 1}, 0}, {0, 0, 0})).empty());
  PlanOptions o;
  o.grid = {8, 8, 8};
  o.budget = Budget(2, "--time-limit");
  const auto t0 = Clock::now();
  const Error e = error_of([&] { plan(m, o); });
  const double took = std::chrono::duration<double>(Clock::now() - t0).count();
  EXPECT_EQ(e.code(), ExitCode::time_limit) << "planning a crumpled sphere should take minutes, but: " << e.what();
  EXPECT_TRUE(has(e.what(), "stage")) << e.what();
  EXPECT_GE(took, 2.0);
  EXPECT_LT(took, 5.0) << "it should stop within a few seconds of its 2-s budget";
}

}  // namespace
}  // namespace crdbrd
