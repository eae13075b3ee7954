// Tests of the geometry between two boards (planner/include/crdbrd/planner/board.hpp) and of the
// plane frames it relies on (geometry.hpp): crossing lines, crossing widths, footprints and sweep
// shadows, with known answers for perpendicular, 60-degree, parallel and coplanar boards.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <vector>

#include "crdbrd/planner/board.hpp"
#include "crdbrd/planner/geometry.hpp"
#include "crdbrd/planner/polygon.hpp"
#include "test_support.hpp"

namespace crdbrd {
namespace {

using namespace test_support;

constexpr double kEps = 1e-9;
constexpr double kGridEps = 1e-3;  // results through Clipper's 1e-4 mm grid
const double kSqrt3 = std::sqrt(3.0);

void expect_vec(Vec3 a, Vec3 b, double tol = kEps) {
  EXPECT_NEAR(a.x, b.x, tol);
  EXPECT_NEAR(a.y, b.y, tol);
  EXPECT_NEAR(a.z, b.z, tol);
}
void expect_vec(Vec2 a, Vec2 b, double tol = kEps) {
  EXPECT_NEAR(a.x, b.x, tol);
  EXPECT_NEAR(a.y, b.y, tol);
}

Board make_board(int id, const Plane& plane, Vec3 near, Region material) {
  Board b;
  b.id = id;
  b.frame = make_frame(plane, near);
  b.material = std::move(material);
  return b;
}

/// Bounding box of a region in (s,t): {min, max}.
std::pair<Vec2, Vec2> bbox(const Region& r) {
  Vec2 lo{1e300, 1e300}, hi{-1e300, -1e300};
  for (const auto& p : r)
    for (Vec2 v : p.outer) {
      lo = {std::min(lo.x, v.x), std::min(lo.y, v.y)};
      hi = {std::max(hi.x, v.x), std::max(hi.y, v.y)};
    }
  return {lo, hi};
}

// ------------------------------------------------------------------------------------------------
// make_frame (geometry.hpp)

TEST(BoardFrame, MakeFrameIsOrthonormalRightHandedAndOnThePlane) {
  for (Vec3 n : {Vec3{0, 0, 1}, Vec3{0, 0, -1}, Vec3{1, 0, 0}, Vec3{0, 1, 0}, Vec3{-1, 0, 0}, Vec3{1, 1, 0},
                 Vec3{1, 2, 3}, Vec3{0.1, 0.2, -1}, Vec3{-0.3, 0.9, 0.05}}) {
    const Plane p{normalized(n), 7.5};
    const Vec3 near{3, -4, 12};
    const PlaneFrame f = make_frame(p, near);
    EXPECT_NEAR(norm(f.u), 1, kEps);
    EXPECT_NEAR(norm(f.v), 1, kEps);
    EXPECT_NEAR(dot(f.u, f.v), 0, kEps);
    expect_vec(cross(f.u, f.v), f.normal);
    expect_vec(f.normal, p.normal);
    EXPECT_NEAR(p.signed_distance(f.origin), 0, kEps);
    // The origin is the projection of `near`.
    expect_vec(f.origin, near - p.signed_distance(near) * p.normal);
    // to_3d / to_2d are inverse on the plane.
    const Vec2 st{2.5, -1.25};
    expect_vec(f.to_2d(f.to_3d(st)), st);
    EXPECT_NEAR(p.signed_distance(f.to_3d(st)), 0, kEps);
    expect_vec(f.plane().normal, p.normal);
    EXPECT_NEAR(f.plane().offset, p.offset, kEps);
  }
}

TEST(BoardFrame, AxisAlignedFramesFollowTheAxes) {
  // z = c: u = x, v = y. x = c: u = y, v = z. y = c: u = -x, v = z (upright pieces: v = +z).
  PlaneFrame f = make_frame({{0, 0, 1}, 2}, {0, 0, 0});
  expect_vec(f.u, {1, 0, 0});
  expect_vec(f.v, {0, 1, 0});
  f = make_frame({{1, 0, 0}, 2}, {0, 0, 0});
  expect_vec(f.u, {0, 1, 0});
  expect_vec(f.v, {0, 0, 1});
  f = make_frame({{0, 1, 0}, 2}, {0, 0, 0});
  expect_vec(f.u, {-1, 0, 0});
  expect_vec(f.v, {0, 0, 1});
}

// ------------------------------------------------------------------------------------------------
// crossing_line

void expect_line_on_both(const PlaneFrame& host, const Plane& other, const CrossingLine& L) {
  ASSERT_FALSE(L.parallel);
  for (double t : {-50.0, 0.0, 3.0, 80.0}) {
    const Vec3 p3 = L.origin3 + t * L.dir3;
    EXPECT_NEAR(host.plane().signed_distance(p3), 0, 1e-9);
    EXPECT_NEAR(other.signed_distance(p3), 0, 1e-9);
    // The 2D line is the same line.
    const Vec3 q3 = host.to_3d(L.origin + t * L.dir);
    EXPECT_NEAR(other.signed_distance(q3), 0, 1e-9);
  }
  expect_vec(host.to_2d(L.origin3), L.origin);
  EXPECT_NEAR(norm(L.dir3), 1, kEps);
  EXPECT_NEAR(norm(L.dir), 1, kEps);
  EXPECT_NEAR(norm(L.toward_front), 1, kEps);
  EXPECT_NEAR(dot(L.dir, L.toward_front), 0, 1e-9);
  expect_vec(L.dir3, normalized(cross(host.normal, other.normal)));
  // toward_front points to other's positive side.
  EXPECT_GT(other.signed_distance(host.to_3d(L.origin + L.toward_front)), 0);
}

TEST(BoardCrossingLine, PerpendicularPlanes) {
  const PlaneFrame host = make_frame({{0, 0, 1}, 0}, {0, 0, 0});  // u = x, v = y
  const Plane other{{1, 0, 0}, 5};
  const CrossingLine L = crossing_line(host, other);
  expect_line_on_both(host, other, L);
  EXPECT_NEAR(L.sin_angle, 1, kEps);
  expect_vec(L.dir3, {0, 1, 0});
  expect_vec(L.dir, {0, 1});
  expect_vec(L.toward_front, {1, 0});
  EXPECT_NEAR(L.origin.x, 5, kEps);
  // The host's frame need not sit at the world origin.
  const PlaneFrame host2 = make_frame({{0, 0, 1}, 4}, {10, -3, 0});
  const CrossingLine L2 = crossing_line(host2, other);
  expect_line_on_both(host2, other, L2);
  EXPECT_NEAR(host2.to_3d(L2.origin).x, 5, kEps);
  // Flipping the other plane flips the direction and the front side, not the line.
  const Plane flipped{{-1, 0, 0}, -5};
  const CrossingLine F = crossing_line(host, flipped);
  expect_line_on_both(host, flipped, F);
  expect_vec(F.dir3, -L.dir3);
  expect_vec(F.toward_front, -L.toward_front);
}

TEST(BoardCrossingLine, SixtyDegreePlanes) {
  const PlaneFrame host = make_frame({{0, 0, 1}, 1}, {0, 0, 0});
  // Normals 60 degrees apart: n2 = (sin 60, 0, cos 60).
  const Plane other{{kSqrt3 / 2, 0, 0.5}, 2};
  const CrossingLine L = crossing_line(host, other);
  expect_line_on_both(host, other, L);
  EXPECT_NEAR(L.sin_angle, kSqrt3 / 2, kEps);
  EXPECT_NEAR(std::fabs(L.dir3.y), 1, kEps);
  // An oblique pair, frame far from the origin.
  const PlaneFrame h3 = make_frame(Plane{normalized({1, 2, 3}), -4}, {30, 20, 10});
  const Plane o3{normalized({-2, 1, 0.5}), 6};
  const CrossingLine L3 = crossing_line(h3, o3);
  expect_line_on_both(h3, o3, L3);
  EXPECT_NEAR(L3.sin_angle, norm(cross(h3.normal, o3.normal)), kEps);
}

TEST(BoardCrossingLine, ParallelPlanesAndGap) {
  const PlaneFrame host = make_frame({{0, 0, 1}, 2}, {0, 0, 0});
  CrossingLine L = crossing_line(host, {{0, 0, 1}, 6});
  EXPECT_TRUE(L.parallel);
  EXPECT_NEAR(L.plane_gap_mm, 4, kEps);
  // The same plane given with the opposite normal: the gap is still measured along host's normal.
  L = crossing_line(host, {{0, 0, -1}, -6});
  EXPECT_TRUE(L.parallel);
  EXPECT_NEAR(L.plane_gap_mm, 4, kEps);
  L = crossing_line(host, {{0, 0, 1}, -1});
  EXPECT_TRUE(L.parallel);
  EXPECT_NEAR(L.plane_gap_mm, -3, kEps);
  L = crossing_line(host, {{0, 0, 1}, 2});
  EXPECT_TRUE(L.parallel);
  EXPECT_NEAR(L.plane_gap_mm, 0, kEps);
  // Nearly parallel (2 degrees) counts as parallel; 5 degrees does not.
  const double a2 = 2 * std::numbers::pi / 180, a5 = 5 * std::numbers::pi / 180;
  EXPECT_TRUE(crossing_line(host, {{std::sin(a2), 0, std::cos(a2)}, 3}).parallel);
  const CrossingLine L5 = crossing_line(host, {{std::sin(a5), 0, std::cos(a5)}, 3});
  EXPECT_FALSE(L5.parallel);
  EXPECT_NEAR(L5.sin_angle, std::sin(a5), 1e-12);
}

// ------------------------------------------------------------------------------------------------
// crossing_half_width

TEST(BoardCrossingHalfWidth, KnownAngles) {
  EXPECT_NEAR(crossing_half_width(3, 1), 1.5, kEps);
  EXPECT_NEAR(crossing_half_width(4, 1), 2.0, kEps);
  // 60 degrees: t/2/sin + t/2*cot.
  const double s60 = kSqrt3 / 2;
  EXPECT_NEAR(crossing_half_width(3, s60), 1.5 / s60 + 1.5 * (0.5 / s60), kEps);
  EXPECT_NEAR(crossing_half_width(3, s60), 1.5 * kSqrt3, kEps);  // = 2.598
  // 30 degrees: t/2/0.5 + t/2*sqrt(3).
  EXPECT_NEAR(crossing_half_width(2, 0.5), 2 + kSqrt3, kEps);
  // Grows as the angle closes, stays finite when parallel.
  EXPECT_GT(crossing_half_width(3, 0.5), crossing_half_width(3, 0.7));
  EXPECT_TRUE(std::isfinite(crossing_half_width(3, 0)));
  EXPECT_EQ(crossing_half_width(3, 0), crossing_half_width(3, 0.01));
}

TEST(BoardCrossingHalfWidth, IsTheWidthOfTheSlabsIntersection) {
  // Brute force: in host's plane (coordinate w across the line), the set of w where some point of
  // host's slab |z| <= t/2 lies in other's slab |w sin + z cos| <= t/2.
  const double t = 3;
  for (double deg : {35.0, 60.0, 80.0, 90.0}) {
    const double a = deg * std::numbers::pi / 180, s = std::sin(a), c = std::cos(a);
    double wmax = 0;
    for (double w = 0; w < 20; w += 1e-4) {
      const double lo = w * s - t / 2 * std::fabs(c);  // the z range gives w*s + [-|c|, |c|] t/2
      if (lo <= t / 2) wmax = w;
    }
    EXPECT_NEAR(crossing_half_width(t, s), wmax, 2e-4) << deg;
  }
}

// ------------------------------------------------------------------------------------------------
// footprint

// The host: the plane z = 0 (u = x, v = y). Other boards stand on x = 0 (u = y, v = z).
const PlaneFrame kHost = make_frame({{0, 0, 1}, 0}, {0, 0, 0});

TEST(BoardFootprint, PerpendicularBoardIsARectangleAroundTheLine) {
  // Other: y in [-20, 20], z in [-30, 30] on x = 0: meets the host slab along y in [-20, 20].
  const Board other = make_board(2, {{1, 0, 0}, 0}, {0, 0, 0}, rect_region(-20, -30, 20, 30));
  const Region fp = footprint(other, kHost, 3, 0);
  ASSERT_EQ(fp.size(), 1u);
  EXPECT_NEAR(area(fp), 3.0 * 40.0, kGridEps);
  auto [lo, hi] = bbox(fp);
  expect_vec(lo, {-1.5, -20}, kGridEps);
  expect_vec(hi, {1.5, 20}, kGridEps);
  // With a gap g the rectangle grows by g on every side.
  const Region fpg = footprint(other, kHost, 3, 0.5);
  EXPECT_NEAR(area(fpg), 4.0 * 41.0, kGridEps);
  // Thicker boards, wider footprint.
  EXPECT_NEAR(area(footprint(other, kHost, 5, 0)), 5.0 * 40.0, kGridEps);
}

TEST(BoardFootprint, LengthIsTheOverlapWithTheHostSlab) {
  // Other stands at x = 7 with y in [5, 25]: footprint x in [5.5, 8.5], y in [5, 25].
  const Board other = make_board(2, {{1, 0, 0}, 7}, {0, 0, 0}, rect_region(5, -10, 25, 10));
  const Region fp = footprint(other, kHost, 3, 0);
  auto [lo, hi] = bbox(fp);
  expect_vec(lo, {5.5, 5}, kGridEps);
  expect_vec(hi, {8.5, 25}, kGridEps);
  // A triangle whose tip dips into the slab only over a short length: the interval is that of
  // the part inside the slab, |z| <= 1.5. Triangle (y,z): (0,-1), (10, 40), (-10, 40).
  const Board tip = make_board(3, {{1, 0, 0}, 0}, {0, 0, 0}, {PolygonWithHoles{{{0, -1}, {10, 40}, {-10, 40}}, {}}});
  const Region ft = footprint(tip, kHost, 3, 0);
  ASSERT_FALSE(ft.empty());
  auto [tlo, thi] = bbox(ft);
  const double half = 10.0 * 2.5 / 41.0;  // y half-extent at z = 1.5
  EXPECT_NEAR(tlo.y, -half, kGridEps);
  EXPECT_NEAR(thi.y, half, kGridEps);
}

TEST(BoardFootprint, BoardThatDoesNotReachTheHostIsEmpty) {
  const Board above = make_board(2, {{1, 0, 0}, 0}, {0, 0, 0}, rect_region(-20, 5, 20, 30));
  EXPECT_TRUE(footprint(above, kHost, 3, 0).empty());
  // Reaching into the slab (z >= 1.4 < 1.5) is enough.
  const Board touching = make_board(2, {{1, 0, 0}, 0}, {0, 0, 0}, rect_region(-20, 1.4, 20, 30));
  EXPECT_FALSE(footprint(touching, kHost, 3, 0).empty());
}

TEST(BoardFootprint, HoleOnTheLineGivesTwoRectangles) {
  Board other = make_board(2, {{1, 0, 0}, 0}, {0, 0, 0}, {});
  other.material = {PolygonWithHoles{rect(-20, -30, 20, 30), {{{-5, -10}, {-5, 10}, {5, 10}, {5, -10}}}}};
  const Region fp = footprint(other, kHost, 3, 0);
  EXPECT_EQ(fp.size(), 2u);
  EXPECT_NEAR(area(fp), 2 * 3.0 * 15.0, kGridEps);
  EXPECT_FALSE(contains(fp, {0, 0}));
  EXPECT_TRUE(contains(fp, {0, 12}));
}

TEST(BoardFootprint, SixtyDegreeBoardIsWider) {
  // Other through the origin with normal (sin 60, 0, cos 60): make_frame gives u = y.
  const Board other = make_board(2, {{kSqrt3 / 2, 0, 0.5}, 0}, {0, 0, 0}, rect_region(-20, -30, 20, 30));
  expect_vec(other.frame.u, {0, 1, 0});
  const Region fp = footprint(other, kHost, 3, 0);
  ASSERT_EQ(fp.size(), 1u);
  const double w = 3 * kSqrt3;  // 2 * (t/2/sin 60 + t/2 * cot 60)
  EXPECT_NEAR(area(fp), w * 40.0, 1e-2);
  auto [lo, hi] = bbox(fp);
  EXPECT_NEAR(hi.x - lo.x, w, kGridEps);
  EXPECT_NEAR(hi.y - lo.y, 40.0, kGridEps);
  EXPECT_NEAR(0.5 * (lo.x + hi.x), 0.0, kGridEps);  // centred on the line x = 0
}

TEST(BoardFootprint, ObliqueBoardCountsItsOwnThickness) {
  // Regression (found by random oblique planes against the independent check): at 60° the other
  // board's faces reach t/2 * cos 60 nearer to the host's slab than its mid-plane, so its
  // material as far as (t/2)(1 + cos)/sin = 2.598 mm from the line (in its own plane) meets the
  // host board, not only t/2/sin = 1.732 mm. An hourglass board, 4 mm wide on the line and
  // widening by 0.6 mm per mm away from it, spans y in +-(2 + 0.6 * 2.598) along the line.
  Board other = make_board(2, {{kSqrt3 / 2, 0, 0.5}, 0}, {0, 0, 0}, {});
  other.material = {PolygonWithHoles{{{-20, -30}, {20, -30}, {2, 0}, {20, 30}, {-20, 30}, {-2, 0}}, {}}};
  // In other's (s,t), s = y runs along the line and t across it: the waist is on the line.
  const Region fp = footprint(other, kHost, 3, 0);
  auto [lo, hi] = bbox(fp);
  const double reach = 2 + 0.6 * (1.5 * 1.5 / (kSqrt3 / 2));
  EXPECT_NEAR(hi.y, reach, 1e-3);
  EXPECT_NEAR(lo.y, -reach, 1e-3);
}

TEST(BoardFootprint, FarParallelBoardsNeverMeet) {
  const Board b = make_board(2, {{0, 0, 1}, 3}, {0, 0, 0}, rect_region(0, 0, 10, 10));
  EXPECT_TRUE(footprint(b, kHost, 3, 0).empty());  // slabs touch exactly: no overlap
  const Board far = make_board(2, {{0, 0, 1}, -40}, {0, 0, 0}, rect_region(0, 0, 10, 10));
  EXPECT_TRUE(footprint(far, kHost, 3, 0).empty());
  // The gap widens the reach: 3 apart with a gap of 0.5 meets.
  EXPECT_FALSE(footprint(b, kHost, 3, 0.5).empty());
}

TEST(BoardFootprint, CoplanarAndNearParallelBoardsProjectTheirMaterial) {
  // A board 1 mm above the host: its material projected (u = x, v = y for both).
  const Board near = make_board(2, {{0, 0, 1}, 1}, {0, 0, 0}, rect_region(2, 3, 12, 13));
  const Region fp = footprint(near, kHost, 3, 0);
  EXPECT_NEAR(area(fp), 100.0, kGridEps);
  EXPECT_TRUE(contains(fp, {7, 8}));
  EXPECT_FALSE(contains(fp, {1, 8}));
  // Grown by the gap with square corners.
  EXPECT_NEAR(area(footprint(near, kHost, 3, 0.5)), 121.0, kGridEps);
  // With a hole.
  Board holed = near;
  holed.material = {PolygonWithHoles{rect(0, 0, 10, 10), {{{4, 4}, {4, 6}, {6, 6}, {6, 4}}}}};
  const Region fh = footprint(holed, kHost, 3, 0);
  EXPECT_NEAR(area(fh), 96.0, kGridEps);
  EXPECT_FALSE(contains(fh, {5, 5}));
  // Tilted by 2 degrees about the y axis (treated as parallel): the material projected.
  const double a = 2 * std::numbers::pi / 180;
  const Board tilted = make_board(2, {{std::sin(a), 0, std::cos(a)}, 0.5}, {0, 0, 0}, rect_region(-5, -5, 5, 5));
  const Region ftl = footprint(tilted, kHost, 3, 0);
  EXPECT_NEAR(area(ftl), 100.0 * std::cos(a), 0.05);
}

TEST(BoardFootprint, CoplanarBoardWithAFlippedFrame) {
  // Other's frame faces down (normal -z, u = x, v = -y): its counter-clockwise ring is clockwise
  // in the host. The footprint is still the material, holes still holes.
  Board b;
  b.id = 2;
  b.frame = {{0, 0, 0.5}, {1, 0, 0}, {0, -1, 0}, {0, 0, -1}};
  b.material = {PolygonWithHoles{rect(0, 0, 10, 10), {{{4, 4}, {4, 6}, {6, 6}, {6, 4}}}}};
  const Region fp = footprint(b, kHost, 3, 0);
  EXPECT_NEAR(area(fp), 96.0, kGridEps);
  EXPECT_TRUE(contains(fp, {1, -1}));
  EXPECT_FALSE(contains(fp, {5, -5}));
  EXPECT_FALSE(contains(fp, {1, 1}));
}

// ------------------------------------------------------------------------------------------------
// sweep_shadow, region_radius

TEST(BoardSweepShadow, SquareAlongAnAxis) {
  const Region sh = sweep_shadow(rect_region(0, 0, 1, 1), {1, 0}, 5);
  EXPECT_NEAR(area(sh), 6.0, kGridEps);
  EXPECT_TRUE(contains(sh, {5.5, 0.5}));
  EXPECT_FALSE(contains(sh, {-0.5, 0.5}));  // only along +d
  EXPECT_FALSE(contains(sh, {6.5, 0.5}));
}

TEST(BoardSweepShadow, SquareAlongADiagonal) {
  // Area = square + reach * (width of the square across d) = 1 + 5 * (0.6 + 0.8).
  const Region sh = sweep_shadow(rect_region(0, 0, 1, 1), {0.6, 0.8}, 5);
  EXPECT_NEAR(area(sh), 1 + 5 * 1.4, kGridEps);
  EXPECT_TRUE(contains(sh, {3.5, 4.5}));
  EXPECT_FALSE(contains(sh, {4, 0.5}));
  // Zero reach: the footprint itself.
  EXPECT_NEAR(area(sweep_shadow(rect_region(0, 0, 1, 1), {0.6, 0.8}, 0)), 1.0, kGridEps);
}

TEST(BoardSweepShadow, NonConvexFootprint) {
  // L-shape (area 3) along +x by 3: rows y in [0,1]: x in [0,5]; y in [1,2]: x in [0,4].
  const Region l = {PolygonWithHoles{{{0, 0}, {2, 0}, {2, 1}, {1, 1}, {1, 2}, {0, 2}}, {}}};
  const Region sh = sweep_shadow(l, {1, 0}, 3);
  EXPECT_NEAR(area(sh), 9.0, kGridEps);
  // Along +y by 3: columns x in [0,1]: y in [0,5]; x in [1,2]: y in [0,4].
  EXPECT_NEAR(area(sweep_shadow(l, {0, 1}, 3)), 9.0, kGridEps);
  // U-shape opening upwards swept down by 10: the notch [1,2]x[1,3] stays free, everything below
  // is shadow. Columns: x in [0,1] and [2,3]: y in [-10,3]; x in [1,2]: y in [-10,1].
  const Region u = {PolygonWithHoles{{{0, 0}, {3, 0}, {3, 3}, {2, 3}, {2, 1}, {1, 1}, {1, 3}, {0, 3}}, {}}};
  const Region su = sweep_shadow(u, {0, -1}, 10);
  EXPECT_NEAR(area(su), 13 + 13 + 11, kGridEps);
  EXPECT_FALSE(contains(su, {1.5, 2}));
  EXPECT_TRUE(contains(su, {1.5, -5}));
  // Swept up, the base fills the notch: x in [1,2] covers y in [0,11].
  const Region up = sweep_shadow(u, {0, 1}, 10);
  EXPECT_NEAR(area(up), 13 + 13 + 11, kGridEps);
  EXPECT_TRUE(contains(up, {1.5, 2}));
}

TEST(BoardSweepShadow, HolesAreFilledAndComponentsSweptSeparately) {
  const Region holed = {PolygonWithHoles{rect(0, 0, 4, 4), {{{1, 1}, {1, 3}, {3, 3}, {3, 1}}}}};
  EXPECT_NEAR(area(sweep_shadow(holed, {1, 0}, 1)), 20.0, kGridEps);
  Region two = rect_region(0, 0, 1, 1);
  two.push_back({rect(0, 5, 1, 6), {}});
  const Region s2 = sweep_shadow(two, {1, 0}, 2);
  EXPECT_EQ(s2.size(), 2u);
  EXPECT_NEAR(area(s2), 6.0, kGridEps);
  EXPECT_TRUE(sweep_shadow({}, {1, 0}, 5).empty());
}

TEST(BoardRegionRadius, FarthestVertex) {
  EXPECT_NEAR(region_radius(rect_region(0, 0, 10, 10), {0, 0}), 10 * std::numbers::sqrt2, kEps);
  EXPECT_NEAR(region_radius(rect_region(0, 0, 10, 10), {5, 5}), 5 * std::numbers::sqrt2, kEps);
  EXPECT_EQ(region_radius({}, {0, 0}), 0.0);
}

}  // namespace
}  // namespace crdbrd
