// Tests of the §4.2 extended BSP tree (planner/include/crdbrd/planner/bsp_tree.hpp) and the §4.3
// castability tests (castability.hpp) on small hand-built boards:
//   board 1 — the pivot, on the plane x = 0 (u = y, v = z), 100 x 60;
//   a new polygon P on the plane y = 0 (u = -x, v = z), 100 x 60, sliding up (d = +z);
//   blockers on z = 0, parallel boards on x = 30, boards that P does not meet.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include "crdbrd/planner/board.hpp"
#include "crdbrd/planner/bsp_tree.hpp"
#include "crdbrd/planner/castability.hpp"
#include "crdbrd/planner/planner.hpp"
#include "crdbrd/planner/polygon.hpp"
#include "test_support.hpp"

namespace crdbrd {
namespace {

using namespace test_support;

constexpr double kGridEps = 1e-3;

Board board(int id, const Plane& plane, Region material) {
  Board b;
  b.id = id;
  b.frame = make_frame(plane, {0, 0, 0});
  b.material = std::move(material);
  b.pivot_point = b.frame.origin;
  return b;
}

Board pivot_board() { return board(1, {{1, 0, 0}, 0}, rect_region(-50, -30, 50, 30)); }
/// A horizontal board on z = 0 crossing P's plane along x in [-40, 40].
Board blocker() {
  Board b = board(3, {{0, 0, 1}, 0}, rect_region(-40, -40, 40, 40));
  b.pivot = 1;
  b.direction = Vec2{0, 1};
  b.pivot_point = {0, 0, 0};
  return b;
}
/// A horizontal board on z = 0 that stays on y in [20, 60]: P's plane y = 0 does not meet it.
Board bystander() { return board(5, {{0, 0, 1}, 0}, rect_region(-40, 20, 40, 60)); }
/// A board parallel to the pivot, on x = 30: its crossing line with P is vertical, parallel to d.
Board parallel_board() { return board(2, {{1, 0, 0}, 30}, rect_region(-50, -30, 50, 30)); }

BspQuery query_p(Vec3 c, ClipMode mode = ClipMode::half_space) {
  BspQuery q{};
  q.frame = make_frame({{0, 1, 0}, 0}, {0, 0, 0});
  q.part = rect_region(-50, -30, 50, 30);
  q.pivot = 1;
  q.c = c;
  q.d = {0, 0, 1};
  q.thickness_mm = 3;
  q.gap_mm = 0;
  q.mode = mode;
  return q;
}

std::vector<InsertionRule> rules(const BspFilterResult& r) {
  std::vector<InsertionRule> out;
  for (auto [node, rule] : r.decisions) out.push_back(rule);
  return out;
}
InsertionRule rule_at(const BspFilterResult& r, int node) {
  for (auto [n, rule] : r.decisions)
    if (n == node) return rule;
  ADD_FAILURE() << "node " << node << " not visited";
  return InsertionRule::pass;
}

// ------------------------------------------------------------------------------------------------
// BspTree::insert

TEST(BspInsert, SplitsABoardByTheEarlierPlanes) {
  BspTree tree;
  EXPECT_TRUE(tree.empty());
  tree.insert(pivot_board());
  ASSERT_EQ(tree.nodes().size(), 1u);
  EXPECT_EQ(tree.nodes()[0].board, 1);
  EXPECT_NEAR(area(tree.nodes()[0].fragment), 6000, kGridEps);
  EXPECT_NEAR(norm(tree.nodes()[0].d), 0, 1e-12);  // the first board has no direction
  tree.insert(blocker());
  // The blocker crosses x = 0: one fragment in front (x >= 0), one behind.
  ASSERT_EQ(tree.nodes().size(), 3u);
  const BspNode& root = tree.nodes()[0];
  ASSERT_GE(root.front, 0);
  ASSERT_GE(root.back, 0);
  const BspNode& front = tree.nodes()[root.front];
  const BspNode& back = tree.nodes()[root.back];
  EXPECT_EQ(front.board, 3);
  EXPECT_EQ(back.board, 3);
  EXPECT_NEAR(area(front.fragment), 3200, kGridEps);
  EXPECT_NEAR(area(back.fragment), 3200, kGridEps);
  EXPECT_TRUE(contains(front.fragment, {20, 0}));   // blocker's (s,t) = (x,y)
  EXPECT_FALSE(contains(front.fragment, {-20, 0}));
  EXPECT_TRUE(contains(back.fragment, {-20, 0}));
  // c and d are stored; d in 3D from the board's (s,t) direction: v = +y.
  EXPECT_NEAR(front.d.y, 1, 1e-12);
  EXPECT_NEAR(front.c.z, 0, 1e-12);
}

TEST(BspInsert, ParallelBoardGoesToOneSide) {
  BspTree tree;
  tree.insert(pivot_board());
  tree.insert(parallel_board());
  ASSERT_EQ(tree.nodes().size(), 2u);
  // x = 30 lies in front of x = 0 (its normal +x).
  EXPECT_EQ(tree.nodes()[0].front, 1);
  EXPECT_EQ(tree.nodes()[0].back, -1);
  EXPECT_NEAR(area(tree.nodes()[1].fragment), 6000, kGridEps);
  // One behind: the plane x = -20.
  tree.insert(board(4, {{1, 0, 0}, -20}, rect_region(-10, -10, 10, 10)));
  ASSERT_EQ(tree.nodes().size(), 3u);
  EXPECT_EQ(tree.nodes()[0].back, 2);
}

TEST(BspInsert, AntiParallelBoardGoesToItsSide) {
  // The plane x = -20 given with the normal -x (as a manual plane "-1,0,0,20" would be): it lies
  // behind the pivot's plane x = 0 whatever its own normal says.
  BspTree tree;
  tree.insert(pivot_board());
  tree.insert(board(4, {{-1, 0, 0}, 20}, rect_region(-10, -10, 10, 10)));
  ASSERT_EQ(tree.nodes().size(), 2u);
  if (tree.nodes()[0].back != 1)
    FAIL() << "regression: bsp_tree.cpp parallel_side() ignores the orientation of the two normals: "
                    "a board on x = -20 with normal -x is stored in FRONT of the node x = 0 (normal +x); "
                    "plane_gap_mm is measured along the new board's normal, so for anti-parallel normals "
                    "the side must be flipped (side = front iff -gap * sign(n1.n2) > 0)";
  EXPECT_EQ(tree.nodes()[0].front, -1);
}

TEST(BspInsert, CutRemovesASlitFromTheFragments) {
  BspTree tree;
  tree.insert(pivot_board());
  tree.insert(blocker());
  tree.cut(3, rect_region(10, -1.5, 50, 1.5));  // a slit from +x, in the blocker's (s,t)
  tree.cut(99, rect_region(-100, -100, 100, 100));  // no such board: nothing changes
  EXPECT_NEAR(area(tree.nodes()[0].fragment), 6000, kGridEps);
  double sum = 0;
  for (const auto& n : tree.nodes())
    if (n.board == 3) sum += area(n.fragment);
  EXPECT_NEAR(sum, 6400 - 30 * 3, kGridEps);
  EXPECT_NEAR(area(tree.nodes()[tree.nodes()[0].back].fragment), 3200, kGridEps);
}

// ------------------------------------------------------------------------------------------------
// BspTree::filter — the three rules

TEST(BspFilter, PivotIsAttachedAndThePolygonKeptWhole) {
  BspTree tree;
  tree.insert(pivot_board());
  const BspFilterResult r = tree.filter(query_p({0, 0, 0}));
  EXPECT_EQ(rules(r), std::vector<InsertionRule>{InsertionRule::attach});
  EXPECT_NEAR(area(r.kept), 6000, kGridEps);
  EXPECT_TRUE(r.clip_lines.empty());
}

TEST(BspFilter, BoardWithCrossingLineParallelToDIsAttached) {
  BspTree tree;
  tree.insert(pivot_board());
  tree.insert(parallel_board());
  const BspFilterResult r = tree.filter(query_p({0, 0, 0}));
  ASSERT_EQ(r.decisions.size(), 2u);
  EXPECT_EQ(rule_at(r, 0), InsertionRule::attach);
  EXPECT_EQ(rule_at(r, 1), InsertionRule::attach);
  EXPECT_NEAR(area(r.kept), 6000, kGridEps);
  EXPECT_TRUE(r.clip_lines.empty());
}

TEST(BspFilter, BoardThePolygonDoesNotMeetIsPassed) {
  BspTree tree;
  tree.insert(pivot_board());
  tree.insert(bystander());
  ASSERT_EQ(tree.nodes().size(), 3u);
  for (ClipMode mode : {ClipMode::half_space, ClipMode::exact}) {
    const BspFilterResult r = tree.filter(query_p({0, 0, -20}, mode));
    EXPECT_EQ(rule_at(r, 0), InsertionRule::attach);
    EXPECT_EQ(rule_at(r, 1), InsertionRule::pass);
    EXPECT_EQ(rule_at(r, 2), InsertionRule::pass);
    EXPECT_NEAR(area(r.kept), 6000, kGridEps);
    EXPECT_TRUE(r.clip_lines.empty());
  }
}

TEST(BspFilter, BlockingBoardClipsToTheHalfSpaceOfC) {
  BspTree tree;
  tree.insert(pivot_board());
  tree.insert(blocker());
  // c below the blocker: keep z <= -1.5 (the blocker's half thickness), both sides of the pivot.
  const BspFilterResult below = tree.filter(query_p({0, 0, -20}));
  EXPECT_EQ(rule_at(below, 0), InsertionRule::attach);
  EXPECT_EQ(rule_at(below, 1), InsertionRule::clip);
  EXPECT_EQ(rule_at(below, 2), InsertionRule::clip);
  EXPECT_EQ(below.decisions.size(), 3u);
  EXPECT_NEAR(area(below.kept), 100 * 28.5, 1e-2);
  EXPECT_TRUE(contains(below.kept, {0, -20}));   // c itself
  EXPECT_TRUE(contains(below.kept, {45, -25}));
  EXPECT_FALSE(contains(below.kept, {0, 0}));
  EXPECT_FALSE(contains(below.kept, {-30, 20}));
  ASSERT_EQ(below.clip_lines.size(), 2u);
  for (const ClipLine& cl : below.clip_lines) {
    EXPECT_EQ(cl.board, 3);
    EXPECT_NEAR(cl.point.y, -1.5, 1e-9);
    EXPECT_NEAR(cl.normal.x, 0, 1e-9);
    EXPECT_NEAR(cl.normal.y, -1, 1e-9);  // kept side: dot(x - point, normal) >= 0, i.e. t <= -1.5
  }
  // c above: keep z >= 1.5.
  const BspFilterResult above = tree.filter(query_p({0, 0, 20}));
  EXPECT_NEAR(area(above.kept), 100 * 28.5, 1e-2);
  EXPECT_TRUE(contains(above.kept, {0, 20}));
  EXPECT_FALSE(contains(above.kept, {0, -20}));
  // The filter leaves the tree alone.
  EXPECT_EQ(tree.nodes().size(), 3u);
}

TEST(BspFilter, ThickerBoardsClipFurther) {
  BspTree tree;
  tree.insert(pivot_board());
  tree.insert(blocker());
  BspQuery q = query_p({0, 0, -20});
  q.thickness_mm = 5;
  EXPECT_NEAR(area(tree.filter(q).kept), 100 * 27.5, 1e-2);
  q.thickness_mm = 3;
  q.gap_mm = 0.5;
  EXPECT_NEAR(area(tree.filter(q).kept), 100 * 28.0, 1e-2);
}

TEST(BspFilter, ExactModeRemovesOnlyTheSweepShadow) {
  BspTree tree;
  tree.insert(pivot_board());
  tree.insert(blocker());
  // P slides up: above the blocker (x in [-40,40], z >= -1.5) is shadow; the strips x in
  // [40,50] and [-50,-40] beside the blocker stay whole: 2 * 10 * 60 + 80 * 28.5.
  const BspFilterResult r = tree.filter(query_p({0, 0, -20}, ClipMode::exact));
  EXPECT_EQ(rule_at(r, 1), InsertionRule::clip);
  EXPECT_EQ(rule_at(r, 2), InsertionRule::clip);
  EXPECT_TRUE(r.clip_lines.empty());
  EXPECT_NEAR(area(r.kept), 2 * 600 + 80 * 28.5, 1e-2);
  EXPECT_TRUE(contains(r.kept, {45, 25}));
  EXPECT_FALSE(contains(r.kept, {0, 25}));
  EXPECT_GE(area(r.kept), area(tree.filter(query_p({0, 0, -20})).kept));
}

TEST(BspFilter, ParallelPlanesNeverClip) {
  BspTree tree;
  tree.insert(pivot_board());
  // Boards parallel to P: far (y = 10) and within a thickness (y = -2, overlapping P's material).
  tree.insert(board(6, {{0, 1, 0}, 10}, rect_region(-20, -20, 20, 20)));
  tree.insert(board(7, {{0, 1, 0}, -2}, rect_region(-20, -20, 20, 20)));
  const BspFilterResult r = tree.filter(query_p({0, 0, 0}));
  EXPECT_NEAR(area(r.kept), 6000, kGridEps);
  EXPECT_TRUE(r.clip_lines.empty());
  for (auto [node, rule] : r.decisions) {
    const int b = tree.nodes()[node].board;
    if (b == 6) {
      EXPECT_EQ(rule, InsertionRule::pass);
    }
    if (b == 7) {
      EXPECT_EQ(rule, InsertionRule::clip);  // near: left to the sweep test
    }
  }
}

TEST(BspFilter, AntiParallelPolygonIsSentToItsSide) {
  // The tree: pivot x = 0, the blocker z = 0 split into x >= 0 (front) and x <= 0 (back).
  BspTree tree;
  tree.insert(pivot_board());
  tree.insert(blocker());
  const int back_node = tree.nodes()[0].back;
  // A polygon on x = -20 whose frame faces -x (u = -y, v = z), sliding up, pivot not in the tree:
  // only the blocker's back fragment (x in [-40,0]) can meet it, and it does, along z = 0.
  BspQuery q{};
  q.frame = make_frame({{-1, 0, 0}, 20}, {0, 0, 0});
  ASSERT_NEAR(q.frame.v.z, 1, 1e-12);
  q.part = rect_region(-30, -30, 30, 30);
  q.pivot = 9;
  q.c = {-20, 0, -20};
  q.d = {0, 0, 1};
  q.thickness_mm = 3;
  q.mode = ClipMode::half_space;
  const BspFilterResult r = tree.filter(q);
  bool visited_back = false;
  for (auto [node, rule] : r.decisions) visited_back = visited_back || node == back_node;
  if (!visited_back)
    FAIL() << "regression: a polygon parallel to a node's plane with the opposite normal is sent to the "
                    "wrong child (bsp_tree.cpp parallel_side()): the polygon on x = -20 (normal -x) went "
                    "to the front of x = 0, missed the blocker behind it and kept "
                 << area(r.kept) << " mm² instead of 60 x 28.5 = 1710";
  EXPECT_EQ(rule_at(r, back_node), InsertionRule::clip);
  EXPECT_NEAR(area(r.kept), 60 * 28.5, 1e-2);
}

TEST(BspFilter, EmptyTreeKeepsEverything) {
  BspTree tree;
  const BspFilterResult r = tree.filter(query_p({0, 0, 0}));
  EXPECT_NEAR(area(r.kept), 6000, kGridEps);
  EXPECT_TRUE(r.decisions.empty());
}

// ------------------------------------------------------------------------------------------------
// clip_path_monotone (§4.3, Fig. 7)

const std::vector<ClipLine> kStairLines = {{{0, 20}, {0, -1}, 1}, {{0, 10}, {0, -1}, 2}};

// The part below two clip lines y = 20 (x in [10,20]) and y = 10 (x in [0,10]): a staircase.
Region staircase() { return {PolygonWithHoles{{{0, 0}, {20, 0}, {20, 20}, {10, 20}, {10, 10}, {0, 10}}, {}}}; }
// An S: the top-left arm x in [0,20], y in [20,30] hooks over the notch x in [10,30], y in [10,20].
Region folded() {
  return {PolygonWithHoles{{{0, 0}, {30, 0}, {30, 10}, {10, 10}, {10, 20}, {20, 20}, {20, 30}, {0, 30}}, {}}};
}

TEST(BspCastability, StaircaseIsMonotone) {
  EXPECT_TRUE(clip_path_monotone(staircase(), kStairLines, {0, 1}));
  // The same ring started in the middle of its clip path.
  const Region rotated = {PolygonWithHoles{{{10, 20}, {10, 10}, {0, 10}, {0, 0}, {20, 0}, {20, 20}}, {}}};
  EXPECT_TRUE(clip_path_monotone(rotated, kStairLines, {0, 1}));
  EXPECT_TRUE(clip_path_monotone(staircase(), kStairLines, {0, -1}));
}

TEST(BspCastability, FoldedPathIsNotMonotone) {
  const std::vector<ClipLine> lines = {{{0, 10}, {0, -1}, 1}, {{0, 20}, {0, 1}, 2}};
  EXPECT_FALSE(clip_path_monotone(folded(), lines, {0, 1}));
  const Region rotated = {
      PolygonWithHoles{{{10, 20}, {20, 20}, {20, 30}, {0, 30}, {0, 0}, {30, 0}, {30, 10}, {10, 10}}, {}}};
  EXPECT_FALSE(clip_path_monotone(rotated, lines, {0, 1}));
  // Monotonicity depends on the direction only: along +x the same path is monotone in y.
  EXPECT_TRUE(clip_path_monotone(folded(), lines, {1, 0}));
}

TEST(BspCastability, NoClipLinesOrPointsOffTheLinesAreMonotone) {
  EXPECT_TRUE(clip_path_monotone(folded(), {}, {0, 1}));
  EXPECT_TRUE(clip_path_monotone({}, kStairLines, {0, 1}));
  // Lines the ring does not touch.
  EXPECT_TRUE(clip_path_monotone(folded(), {{{0, 55}, {0, -1}, 1}}, {0, 1}));
  // The folded vertices 1e-2 off the lines are not on them with the default tolerance.
  Region off = folded();
  for (Vec2& p : off[0].outer)
    if (p.y == 10 || p.y == 20) p.y += 1e-2;
  EXPECT_TRUE(clip_path_monotone(off, {{{0, 10}, {0, -1}, 1}, {{0, 20}, {0, 1}, 2}}, {0, 1}));
  EXPECT_FALSE(clip_path_monotone(off, {{{0, 10}, {0, -1}, 1}, {{0, 20}, {0, 1}, 2}}, {0, 1}, 0.02));
}

TEST(BspCastability, HalfSpaceClipOfTheTreeIsCastable) {
  BspTree tree;
  tree.insert(pivot_board());
  tree.insert(blocker());
  const BspFilterResult r = tree.filter(query_p({0, 0, -20}));
  EXPECT_TRUE(clip_path_monotone(r.kept, r.clip_lines, {0, 1}));
}

// ------------------------------------------------------------------------------------------------
// sweep_overlap_mm2

TEST(BspCastability, SweepOverlapZeroWhenFreePositiveWhenBlocked) {
  const Region part = rect_region(0, 0, 10, 10);
  const Region obstacle = rect_region(-5, -20, 15, -18);
  // The part slides along +y from below, through the obstacle's shadow.
  const Region up = sweep_shadow(obstacle, {0, 1}, 100);
  EXPECT_NEAR(sweep_overlap_mm2(part, up), (10 - 2 * 5e-3) * (10 - 2 * 5e-3), 1e-3);
  // Along -y the obstacle's shadow goes away from the part.
  EXPECT_EQ(sweep_overlap_mm2(part, sweep_shadow(obstacle, {0, -1}, 100)), 0.0);
  // Touching along an edge is free (the tolerance).
  EXPECT_EQ(sweep_overlap_mm2(part, rect_region(10, 0, 20, 10)), 0.0);
  EXPECT_EQ(sweep_overlap_mm2(part, {}), 0.0);
  EXPECT_EQ(sweep_overlap_mm2({}, up), 0.0);
  // Partly blocked: the obstacle under the left half only.
  const Region half = sweep_shadow(rect_region(0, -20, 5, -18), {0, 1}, 100);
  EXPECT_NEAR(sweep_overlap_mm2(part, half), 5 * 10, 0.2);
}

TEST(BspCastability, HalfSpaceClippedPartIsFreeOfTheBlockersShadow) {
  BspTree tree;
  tree.insert(pivot_board());
  tree.insert(blocker());
  const BspQuery q = query_p({0, 0, -20});
  const Region fp = footprint(blocker(), q.frame, 3, 0);
  ASSERT_FALSE(fp.empty());
  const Region shadow = sweep_shadow(fp, {0, 1}, 200);
  EXPECT_GT(sweep_overlap_mm2(q.part, shadow), 1000);  // the whole polygon would collide
  EXPECT_NEAR(sweep_overlap_mm2(tree.filter(q).kept, shadow), 0.0, 1e-6);
  EXPECT_NEAR(sweep_overlap_mm2(tree.filter(query_p({0, 0, -20}, ClipMode::exact)).kept, shadow), 0.0, 1e-6);
}

}  // namespace
}  // namespace crdbrd
