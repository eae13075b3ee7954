// Tests of §4.5 joints (planner/include/crdbrd/planner/joints.hpp): plan_joint on two 100 x 60
// boards crossing at right angles and at 60 degrees (overlap, width, where the slits open and meet),
// the failure cases, cut_slit's refusal of cuts that sever or leave slivers, and clean_part.
#include <gtest/gtest.h>

#include <cmath>
#include <exception>
#include <vector>

#include "crdbrd/planner/board.hpp"
#include "crdbrd/planner/joints.hpp"
#include "crdbrd/planner/polygon.hpp"
#include "test_support.hpp"

namespace crdbrd {
namespace {

using namespace test_support;

constexpr double kEps = 1e-9;
constexpr double kGridEps = 1e-3;
const double kSqrt3 = std::sqrt(3.0);

/// Joint parameters by name (JointParams may grow fields; no positional initialisation).
JointParams params(double thickness, double clearance, double min_connection) {
  JointParams p;
  p.thickness_mm = thickness;
  p.clearance_mm = clearance;
  p.min_connection_mm = min_connection;
  return p;
}

void expect_vec(Vec3 a, Vec3 b, double tol = 1e-6) {
  EXPECT_NEAR(a.x, b.x, tol);
  EXPECT_NEAR(a.y, b.y, tol);
  EXPECT_NEAR(a.z, b.z, tol);
}
void expect_vec(Vec2 a, Vec2 b, double tol = 1e-6) {
  EXPECT_NEAR(a.x, b.x, tol);
  EXPECT_NEAR(a.y, b.y, tol);
}

/// Two 100 x 60 boards crossing at right angles along the vertical line through `at`:
/// P on the plane y = at.y (frame u = -x, v = z), material s in [-50,50], t in [-30,30];
/// Q on the plane x = at.x (frame u = y, v = z), material s in [-50,50], t in [-10,50].
/// Along the line P covers z - at.z in [-30,30], Q in [-10,50]: the overlap is [-10,30].
struct Cross {
  PlaneFrame pf;
  Region p_material;
  Board q;
};
Cross right_angle(Vec3 at) {
  Cross c;
  c.pf = make_frame({{0, 1, 0}, at.y}, at);
  c.p_material = rect_region(-50, -30, 50, 30);
  c.q.id = 7;
  c.q.frame = make_frame({{1, 0, 0}, at.x}, at);
  c.q.material = rect_region(-50, -10, 50, 50);
  return c;
}

class JointsRightAngle : public ::testing::TestWithParam<Vec3> {};

TEST_P(JointsRightAngle, SlitsMeetAtTheMiddleOfTheOverlap) {
  const Vec3 at = GetParam();
  const Cross c = right_angle(at);
  ASSERT_NEAR(c.pf.u.x, -1, kEps);  // the frames this test assumes
  ASSERT_NEAR(c.q.frame.u.y, 1, kEps);
  const Vec3 d{0, 0, 1};
  const JointParams jp = params(3, 0, 6);
  const Joint j = plan_joint(c.pf, c.p_material, c.q, d, jp);
  ASSERT_TRUE(j.ok) << j.reason;
  EXPECT_NEAR(j.overlap_mm, 40, 1e-6);
  EXPECT_NEAR(j.width_mm, 3, kEps);
  // m = the middle of [-10,30] along the line.
  expect_vec(j.meet3, at + Vec3{0, 0, 10});
  // Both slits end at m.
  expect_vec(c.pf.to_3d(j.slit_p.end), j.meet3);
  expect_vec(c.q.frame.to_3d(j.slit_q.end), j.meet3);
  // P's slit opens at P's leading (+d) end of the overlap: its top edge z = 30.
  expect_vec(j.slit_p.mouth, {0, 30});
  expect_vec(j.slit_p.end, {0, 10});
  EXPECT_GT(dot(c.pf.to_3d(j.slit_p.mouth) - c.pf.to_3d(j.slit_p.end), d), 0);
  // Q's slit opens at Q's trailing end: its bottom edge z = -10.
  expect_vec(j.slit_q.mouth, {0, -10});
  expect_vec(j.slit_q.end, {0, 10});
  EXPECT_LT(dot(c.q.frame.to_3d(j.slit_q.mouth) - c.q.frame.to_3d(j.slit_q.end), d), 0);
  EXPECT_EQ(j.slit_p.partner, 7);
  EXPECT_NEAR(j.slit_p.width_mm, 3, kEps);
  EXPECT_NEAR(j.slit_q.width_mm, 3, kEps);
  // The cut rectangles: the slit inside each board, opening through the contour.
  const Region in_p = intersection(c.p_material, j.cut_p);
  EXPECT_NEAR(area(in_p), 3 * 20, kGridEps);
  EXPECT_TRUE(contains(j.cut_p, {0, 20}));
  EXPECT_TRUE(contains(j.cut_p, {1.4, 29}));
  EXPECT_FALSE(contains(j.cut_p, {0, 5}));
  EXPECT_FALSE(contains(j.cut_p, {1.6, 20}));
  const Region in_q = intersection(c.q.material, j.cut_q);
  EXPECT_NEAR(area(in_q), 3 * 20, kGridEps);
  EXPECT_TRUE(contains(j.cut_q, {0, 0}));
  EXPECT_FALSE(contains(j.cut_q, {0, 15}));
  // Cutting leaves one board each (the slit reaches the contour once).
  EXPECT_EQ(difference(c.p_material, j.cut_p).size(), 1u);
  EXPECT_EQ(difference(c.q.material, j.cut_q).size(), 1u);
}

TEST_P(JointsRightAngle, SidesAndLineParametersAroundTheOverlap) {
  const Vec3 at = GetParam();
  const Cross c = right_angle(at);
  JointParams jp = params(3, 0, 6);
  const Joint j = plan_joint(c.pf, c.p_material, c.q, {0, 0, 1}, jp);
  ASSERT_TRUE(j.ok) << j.reason;
  // lo, m, hi are parameters along the line in P's (s,t): the overlap [-10,30] and its middle.
  auto at_tau = [&](double tau) { return c.pf.to_3d(j.p_origin + tau * j.p_dir); };
  expect_vec(at_tau(j.lo), at + Vec3{0, 0, -10});
  expect_vec(at_tau(j.m), j.meet3);
  expect_vec(at_tau(j.hi), at + Vec3{0, 0, 30});
  EXPECT_NEAR(j.hi - j.lo, j.overlap_mm, 1e-9);
  // Each board's side of the joint starts where the slits meet and keeps half the connection.
  expect_vec(c.pf.to_3d(j.side_p.at), j.meet3);
  expect_vec(c.q.frame.to_3d(j.side_q.at), j.meet3);
  EXPECT_NEAR(j.side_p.keep_mm, 3.0, 1e-12);
  EXPECT_NEAR(j.side_q.keep_mm, 3.0, 1e-12);
  EXPECT_NEAR(dot(j.side_p.dir, j.p_dir), -1.0, 1e-12);  // P keeps material behind m (before its notch)
  EXPECT_NEAR(j.side_p.wall_offset_mm, 0.5 * j.width_mm + 0.01, 1e-12);
  EXPECT_EQ(j.side_p.partner, c.q.id);
}

TEST_P(JointsRightAngle, JointSidesHoldUntilTheLineOrAWallIsCut) {
  const Cross c = right_angle(GetParam());
  const Joint j = plan_joint(c.pf, c.p_material, c.q, {0, 0, 1}, params(3, 0, 6));
  ASSERT_TRUE(j.ok);
  // A box in P's (s,t) by line parameter tau and lateral offset.
  auto box = [&](double tau0, double tau1, double lat0, double lat1) {
    const Vec2 n = perp(j.p_dir);
    auto at = [&](double tau, double lat) { return j.p_origin + tau * j.p_dir + lat * n; };
    return convex_region({at(tau0, lat0), at(tau1, lat0), at(tau1, lat1), at(tau0, lat1)});
  };
  const Region slit = difference(c.p_material, j.cut_p);
  EXPECT_TRUE(sides_intact(slit, {j.side_p}));
  EXPECT_TRUE(sides_intact(difference(c.q.material, j.cut_q), {j.side_q}));
  // The line behind m, within half the connection, is what the partner's slit holds.
  EXPECT_FALSE(sides_intact(difference(slit, box(j.m - 2, j.m - 1, -5, 5)), {j.side_p}));
  // Either wall of P's notch, within half the connection ahead of m, holds the partner.
  EXPECT_FALSE(sides_intact(difference(slit, box(j.m + 1, j.m + 2, 1.4, 5)), {j.side_p}));
  EXPECT_FALSE(sides_intact(difference(slit, box(j.m + 1, j.m + 2, -5, -1.4)), {j.side_p}));
  // Farther away nothing matters.
  EXPECT_TRUE(sides_intact(difference(slit, box(j.m - 8, j.m - 7, -5, 5)), {j.side_p}));
  EXPECT_TRUE(sides_intact(difference(slit, box(j.m + 8, j.m + 9, 1.4, 5)), {j.side_p}));
  EXPECT_FALSE(sides_intact({}, {j.side_p}));
}

INSTANTIATE_TEST_SUITE_P(Placements, JointsRightAngle,
                         ::testing::Values(Vec3{0, 0, 0}, Vec3{7, -3, 11}, Vec3{-120.5, 40.25, 3}));

TEST(JointsPlan, OppositeDirectionSwapsTheMouths) {
  const Cross c = right_angle({0, 0, 0});
  const Vec3 d{0, 0, -1};
  const Joint j = plan_joint(c.pf, c.p_material, c.q, d, params(3, 0, 6));
  ASSERT_TRUE(j.ok) << j.reason;
  EXPECT_NEAR(j.overlap_mm, 40, 1e-6);
  expect_vec(j.meet3, {0, 0, 10});
  // P now leads downwards: its slit opens at its bottom edge; Q's at its top edge.
  expect_vec(j.slit_p.mouth, {0, -30});
  expect_vec(j.slit_q.mouth, {0, 50});
  expect_vec(j.slit_p.end, {0, 10});
  expect_vec(j.slit_q.end, {0, 10});
}

TEST(JointsPlan, ClearanceWidensTheSlits) {
  const Cross c = right_angle({0, 0, 0});
  const Joint j = plan_joint(c.pf, c.p_material, c.q, {0, 0, 1}, params(3, 0.2, 6));
  ASSERT_TRUE(j.ok);
  EXPECT_NEAR(j.width_mm, 3.2, kEps);
  EXPECT_NEAR(area(intersection(c.p_material, j.cut_p)), 3.2 * 20, kGridEps);
  const Joint press = plan_joint(c.pf, c.p_material, c.q, {0, 0, 1}, params(3, -0.1, 6));
  ASSERT_TRUE(press.ok);
  EXPECT_NEAR(press.width_mm, 2.9, kEps);
  const Joint thick = plan_joint(c.pf, c.p_material, c.q, {0, 0, 1}, params(5, 0, 6));
  EXPECT_NEAR(thick.width_mm, 5, kEps);
}

TEST(JointsPlan, SixtyDegreeJointIsWider) {
  // Q through the z axis with its normal 60 degrees from P's: n = (sin 60, cos 60, 0).
  Cross c = right_angle({0, 0, 0});
  c.q.frame = make_frame({{kSqrt3 / 2, 0.5, 0}, 0}, {0, 0, 0});
  ASSERT_NEAR(c.q.frame.v.z, 1, kEps);
  const Joint j = plan_joint(c.pf, c.p_material, c.q, {0, 0, 1}, params(3, 0.1, 6));
  ASSERT_TRUE(j.ok) << j.reason;
  EXPECT_NEAR(j.overlap_mm, 40, 1e-6);
  EXPECT_NEAR(j.width_mm, 3 / (kSqrt3 / 2) + 3 * (0.5 / (kSqrt3 / 2)) + 0.1, 1e-9);  // 5.196 + 0.1
  expect_vec(j.meet3, {0, 0, 10});
  expect_vec(c.q.frame.to_3d(j.slit_q.end), j.meet3);
  expect_vec(c.pf.to_3d(j.slit_p.end), j.meet3);
}

TEST(JointsPlan, HoleOnTheLineUsesTheLastInterval) {
  // P has a hole across the line at t in [-5,5]: its intervals are [-30,-5] and [5,30]; the slit
  // must run from P's leading contour, so only [5,30] can hold it: overlap [5,30].
  Cross c = right_angle({0, 0, 0});
  c.p_material = {PolygonWithHoles{rect(-50, -30, 50, 30), {{{-10, -5}, {-10, 5}, {10, 5}, {10, -5}}}}};
  const Joint j = plan_joint(c.pf, c.p_material, c.q, {0, 0, 1}, params(3, 0, 6));
  ASSERT_TRUE(j.ok) << j.reason;
  EXPECT_NEAR(j.overlap_mm, 25, 1e-6);
  expect_vec(j.meet3, {0, 0, 17.5});
  expect_vec(j.slit_p.mouth, {0, 30});
}

TEST(JointsPlan, MouthWhereASlantedContourLeavesTheSlit) {
  // P's top edge slants: t = 30 - 0.1 s. The slit (|s| <= 1.5) leaves the material at
  // t = 30.15, beyond the centre line's exit at t = 30: the mouth is at the far end.
  Cross c = right_angle({0, 0, 0});
  c.p_material = {PolygonWithHoles{{{-50, -30}, {50, -30}, {50, 25}, {-50, 35}}, {}}};
  Joint j = plan_joint(c.pf, c.p_material, c.q, {0, 0, 1}, params(3, 0, 6));
  ASSERT_TRUE(j.ok) << j.reason;
  // plan_joint puts the mouth where the centre line leaves the material; locate_mouths moves it.
  EXPECT_NEAR(j.slit_p.mouth.y, 30, 2e-4);
  locate_mouths(j, c.p_material, c.q.material);
  EXPECT_NEAR(j.slit_p.mouth.x, 0, 1e-6);
  EXPECT_NEAR(j.slit_p.mouth.y, 30.15, 2e-4);
  // The overlap is measured on the centre line: [-10, 30].
  EXPECT_NEAR(j.overlap_mm, 40, 1e-6);
  // The removed notch ends exactly at the mouth.
  double far = -1e300;
  for (const auto& poly : intersection(c.p_material, j.cut_p))
    for (Vec2 v : poly.outer) far = std::max(far, v.y);
  EXPECT_NEAR(far, j.slit_p.mouth.y, 1e-9);
}

TEST(JointsPlan, TooShortOverlapFails) {
  const Cross c = right_angle({0, 0, 0});
  const Joint j = plan_joint(c.pf, c.p_material, c.q, {0, 0, 1}, params(3, 0, 41));
  EXPECT_FALSE(j.ok);
  EXPECT_FALSE(j.reason.empty());
  EXPECT_NEAR(j.overlap_mm, 40, 1e-6);
  // Exactly the minimal connection is enough.
  EXPECT_TRUE(plan_joint(c.pf, c.p_material, c.q, {0, 0, 1}, params(3, 0, 40 - 1e-6)).ok);
}

TEST(JointsPlan, BoardsThatDoNotMeetFail) {
  Cross c = right_angle({0, 0, 0});
  // P's material stops 10 mm short of the line (x in [-50,-10]).
  Region short_p = rect_region(10, -30, 50, 30);
  Joint j = plan_joint(c.pf, short_p, c.q, {0, 0, 1}, params(3, 0, 6));
  EXPECT_FALSE(j.ok);
  EXPECT_FALSE(j.reason.empty());
  // Both reach the line but at different heights: P at z in [60,100], Q at [-10,50].
  j = plan_joint(c.pf, rect_region(-50, 60, 50, 100), c.q, {0, 0, 1}, params(3, 0, 6));
  EXPECT_FALSE(j.ok);
  EXPECT_FALSE(j.reason.empty());
  // Parallel boards have no crossing line.
  Board parallel = c.q;
  parallel.frame = make_frame({{0, 1, 0}, 20}, {0, 0, 0});
  j = plan_joint(c.pf, c.p_material, parallel, {0, 0, 1}, params(3, 0, 6));
  EXPECT_FALSE(j.ok);
  EXPECT_FALSE(j.reason.empty());
}

// ------------------------------------------------------------------------------------------------
// cut_slit

const Region kBoard = rect_region(-50, -30, 50, 30);  // 100 x 60

TEST(JointsCutSlit, AcceptsAnOrdinarySlit) {
  Region m = kBoard;
  ASSERT_TRUE(cut_slit(m, rect_region(-1.5, 0, 1.5, 40), 2));
  ASSERT_EQ(m.size(), 1u);
  EXPECT_NEAR(area(m), 6000 - 3 * 30, kGridEps);
  EXPECT_TRUE(contains(m, {0, -10}));
  EXPECT_FALSE(contains(m, {0, 20}));
  // A second slit from the other side, offset.
  ASSERT_TRUE(cut_slit(m, rect_region(18.5, -40, 21.5, 0), 2));
  EXPECT_NEAR(area(m), 6000 - 90 - 90, kGridEps);
  EXPECT_EQ(m.size(), 1u);
}

TEST(JointsCutSlit, RefusesACutThatSevers) {
  Region m = kBoard;
  const Region before = m;
  EXPECT_FALSE(cut_slit(m, rect_region(-1.5, -40, 1.5, 40), 2));
  ASSERT_EQ(m.size(), 1u);
  EXPECT_EQ(m[0].outer, before[0].outer);  // untouched
  // Cutting off a corner also severs.
  EXPECT_FALSE(cut_slit(m, Region{PolygonWithHoles{{{30, 40}, {60, 10}, {62, 12}, {32, 42}}, {}}}, 2));
  EXPECT_NEAR(area(m), 6000, kGridEps);
}

TEST(JointsCutSlit, RefusesAThinWallAlongTheSlit) {
  // The slit s in [46,49] leaves a 1 mm wall to the edge s = 50.
  Region m = kBoard;
  EXPECT_FALSE(cut_slit(m, rect_region(46, 0, 49, 40), 2));
  EXPECT_NEAR(area(m), 6000, kGridEps);
  // A 3 mm wall is fine with min_feature 2.
  EXPECT_TRUE(cut_slit(m, rect_region(44, 0, 47, 40), 2));
  EXPECT_NEAR(area(m), 6000 - 90, kGridEps);
}

TEST(JointsCutSlit, RefusesAThinNeck) {
  // A slit from the top down to t = -29 leaves the halves joined by a 1 mm neck.
  Region m = kBoard;
  EXPECT_FALSE(cut_slit(m, rect_region(-1.5, -29, 1.5, 40), 2));
  EXPECT_NEAR(area(m), 6000, kGridEps);
  // With a 4 mm neck and min_feature 2 it is accepted.
  EXPECT_TRUE(cut_slit(m, rect_region(-1.5, -26, 1.5, 40), 2));
  EXPECT_NEAR(area(m), 6000 - 3 * 56, kGridEps);
}

TEST(JointsCutSlit, InteriorSlotKeepsTheBoardWithAHole) {
  // A slot that does not reach the contour leaves a hole; the board stays one part.
  Region m = kBoard;
  EXPECT_TRUE(cut_slit(m, rect_region(-1.5, -10, 1.5, 10), 2));
  ASSERT_EQ(m.size(), 1u);
  EXPECT_EQ(m[0].holes.size(), 1u);
  EXPECT_NEAR(area(m), 6000 - 60, kGridEps);
}

TEST(JointsCutSlit, ACutThatMissesTheBoardLeavesItUntouched) {
  // A cut far from the material removes nothing; it severs nothing and leaves no sliver, so it
  // should succeed (or at least return) with the material unchanged — not throw.
  Region m = kBoard;
  bool ok = false;
  try {
    ok = cut_slit(m, rect_region(200, 0, 203, 40), 2);
  } catch (const std::exception& e) {
    FAIL() << "regression: cut_slit throws (" << e.what()
                 << ") for a cut that does not touch the material: window_around() of the empty "
                    "intersection builds a rectangle from +-1e300 sentinels, outside Clipper's range";
  }
  EXPECT_TRUE(ok);
  EXPECT_NEAR(area(m), 6000, kGridEps);
}

// ------------------------------------------------------------------------------------------------
// clean_part

// Two 20x20 squares joined by a 0.5 mm wide, 5 mm long neck.
Region dumbbell() {
  return unite_all({rect_region(0, 0, 20, 20), rect_region(19, 9.75, 26, 10.25), rect_region(25, 0, 45, 20)});
}

TEST(JointsCleanPart, DropsAThinNeckAndKeepsThePartWithTheKeepPoint) {
  const Region d = dumbbell();
  ASSERT_EQ(d.size(), 1u);
  const Region left = clean_part(d, {5, 5}, 2);
  ASSERT_EQ(left.size(), 1u);
  EXPECT_NEAR(area(left), 400, 0.01);
  EXPECT_TRUE(contains(left, {5, 5}));
  EXPECT_TRUE(contains(left, {19.9, 19.9}));  // corners kept
  EXPECT_FALSE(contains(left, {22.5, 10}));
  EXPECT_FALSE(contains(left, {35, 5}));
  const Region right = clean_part(d, {35, 5}, 2);
  ASSERT_EQ(right.size(), 1u);
  EXPECT_NEAR(area(right), 400, 0.01);
  EXPECT_TRUE(contains(right, {35, 5}));
  EXPECT_FALSE(contains(right, {5, 5}));
  // A neck wider than min_feature stays.
  const Region thick = unite_all({rect_region(0, 0, 20, 20), rect_region(19, 8, 26, 12), rect_region(25, 0, 45, 20)});
  EXPECT_NEAR(area(clean_part(thick, {5, 5}, 2)), area(thick), 0.01);
}

TEST(JointsCleanPart, RemovesASpikeAndKeepsThickShapes) {
  const Region spiky = unite(rect_region(0, 0, 20, 20), rect_region(19, 9.75, 30, 10.25));
  const Region c = clean_part(spiky, {10, 10}, 2);
  EXPECT_NEAR(area(c), 400, 0.01);
  EXPECT_FALSE(contains(c, {25, 10}));
  // An L with 5 mm arms is unchanged.
  const Region l = unite(rect_region(0, 0, 30, 5), rect_region(0, 0, 5, 30));
  EXPECT_NEAR(area(clean_part(l, {1, 1}, 2)), area(l), 0.01);
  // A hole survives.
  const Region holed = difference(rect_region(0, 0, 20, 20), rect_region(5, 5, 15, 15));
  const Region ch = clean_part(holed, {1, 1}, 2);
  ASSERT_EQ(ch.size(), 1u);
  EXPECT_EQ(ch[0].holes.size(), 1u);
  EXPECT_NEAR(area(ch), 300, 0.01);
}

TEST(JointsCleanPart, PicksTheComponentAndEmptyWhenKeepIsOutside) {
  Region two = rect_region(0, 0, 10, 10);
  two.push_back({rect(20, 0, 30, 10), {}});
  const Region second = clean_part(two, {25, 5}, 2);
  ASSERT_EQ(second.size(), 1u);
  EXPECT_NEAR(area(second), 100, 0.01);
  EXPECT_TRUE(contains(second, {25, 5}));
  EXPECT_TRUE(clean_part(two, {15, 5}, 2).empty());
  EXPECT_TRUE(clean_part({}, {0, 0}, 2).empty());
  // A part thinner than min_feature everywhere vanishes.
  EXPECT_TRUE(clean_part(rect_region(0, 0, 50, 1), {25, 0.5}, 2).empty());
}

}  // namespace
}  // namespace crdbrd
