// Tests of the planar region toolkit (planner/include/crdbrd/planner/polygon.hpp): areas,
// point containment, building regions from rings, booleans, offsets, half-plane clips, convex hulls
// and line/region intervals. Known answers on squares, L-shapes and squares with holes.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <vector>

#include "crdbrd/planner/polygon.hpp"
#include "test_support.hpp"

namespace crdbrd {
namespace {

using namespace test_support;

constexpr double kEps = 1e-6;       // for pure double computations
constexpr double kGridEps = 1e-3;   // for results that went through Clipper's 1e-4 mm grid

Ring reversed(Ring r) {
  std::reverse(r.begin(), r.end());
  return r;
}
/// 10x10 square with a clockwise 2x2 hole [4,6]^2.
Region square_with_hole() { return {PolygonWithHoles{rect(0, 0, 10, 10), {reversed(rect(4, 4, 6, 6))}}}; }

/// Every outer ring counter-clockwise and every hole clockwise, as polygon.hpp promises.
void expect_oriented(const Region& r) {
  for (const auto& p : r) {
    EXPECT_GT(signed_area(p.outer), 0);
    for (const auto& h : p.holes) EXPECT_LT(signed_area(h), 0);
  }
}

// ------------------------------------------------------------------------------------------------
// signed_area, area, contains

TEST(PolygonArea, SignedAreaFollowsOrientation) {
  EXPECT_NEAR(signed_area(rect(0, 0, 1, 1)), 1.0, kEps);
  EXPECT_NEAR(signed_area(reversed(rect(0, 0, 1, 1))), -1.0, kEps);
  EXPECT_NEAR(signed_area(rect(-3, 2, 7, 6)), 40.0, kEps);
  EXPECT_NEAR(signed_area(Ring{{0, 0}, {4, 0}, {0, 3}}), 6.0, kEps);
  // Translation does not change the area.
  EXPECT_NEAR(signed_area(rect(1000, 1000, 1010, 1005)), 50.0, 1e-9);
}

TEST(PolygonArea, DegenerateRingsHaveZeroArea) {
  EXPECT_EQ(signed_area(Ring{}), 0.0);
  EXPECT_NEAR(signed_area(Ring{{0, 0}, {1, 1}, {2, 2}}), 0.0, kEps);
}

TEST(PolygonArea, HolesAreSubtractedWhateverTheirOrientation) {
  EXPECT_NEAR(area(square_with_hole()), 96.0, kEps);
  // A hole given counter-clockwise is still a hole for area().
  PolygonWithHoles p{rect(0, 0, 10, 10), {rect(4, 4, 6, 6), rect(1, 1, 2, 2)}};
  EXPECT_NEAR(area(p), 95.0, kEps);
  // An outer ring given clockwise still counts positive.
  PolygonWithHoles q{reversed(rect(0, 0, 10, 10)), {}};
  EXPECT_NEAR(area(q), 100.0, kEps);
  // Region area is the sum over its components.
  Region r = square_with_hole();
  r.push_back({rect(20, 0, 23, 2), {}});
  EXPECT_NEAR(area(r), 102.0, kEps);
  EXPECT_EQ(area(Region{}), 0.0);
}

TEST(PolygonContains, InteriorBoundaryAndOutside) {
  const Region r = square_with_hole();
  EXPECT_TRUE(contains(r, {1, 1}));
  EXPECT_TRUE(contains(r, {9.5, 5}));
  // Boundary counts as inside: edges and vertices of the outer ring.
  EXPECT_TRUE(contains(r, {0, 5}));
  EXPECT_TRUE(contains(r, {10, 3}));
  EXPECT_TRUE(contains(r, {5, 10}));
  EXPECT_TRUE(contains(r, {0, 0}));
  EXPECT_TRUE(contains(r, {10, 10}));
  // Inside the hole: outside the region; on the hole's boundary: inside.
  EXPECT_FALSE(contains(r, {5, 5}));
  EXPECT_TRUE(contains(r, {4, 5}));
  EXPECT_TRUE(contains(r, {6, 6}));
  // Outside.
  EXPECT_FALSE(contains(r, {-0.001, 5}));
  EXPECT_FALSE(contains(r, {10.001, 5}));
  EXPECT_FALSE(contains(r, {5, 11}));
  EXPECT_FALSE(contains(Region{}, {0, 0}));
}

TEST(PolygonContains, NonConvexRingAndRayThroughVertices) {
  // L-shape; the horizontal ray of a query point at y = 5 passes exactly through vertices.
  const Region l = {PolygonWithHoles{{{0, 0}, {10, 0}, {10, 5}, {5, 5}, {5, 10}, {0, 10}}, {}}};
  EXPECT_TRUE(contains(l, {2, 5}));
  EXPECT_TRUE(contains(l, {2, 2}));
  EXPECT_TRUE(contains(l, {8, 2}));
  EXPECT_TRUE(contains(l, {7, 5}));  // on the edge (10,5)-(5,5)
  EXPECT_FALSE(contains(l, {8, 8}));
  EXPECT_FALSE(contains(l, {7, 5.001}));
  // Diamond: the query ray runs through the vertex (10,5).
  const Region diamond = {PolygonWithHoles{{{5, 0}, {10, 5}, {5, 10}, {0, 5}}, {}}};
  EXPECT_TRUE(contains(diamond, {5, 5}));
  EXPECT_TRUE(contains(diamond, {1, 5}));
  EXPECT_FALSE(contains(diamond, {-1, 5}));
  EXPECT_FALSE(contains(diamond, {11, 5}));
}

// ------------------------------------------------------------------------------------------------
// region_from_rings

TEST(PolygonRegionFromRings, OuterAndClockwiseInnerMakeAHole) {
  const Region r = region_from_rings({rect(0, 0, 10, 10), reversed(rect(4, 4, 6, 6))});
  ASSERT_EQ(r.size(), 1u);
  ASSERT_EQ(r[0].holes.size(), 1u);
  EXPECT_NEAR(area(r), 96.0, kGridEps);
  expect_oriented(r);
  EXPECT_FALSE(contains(r, {5, 5}));
  EXPECT_TRUE(contains(r, {2, 5}));
}

TEST(PolygonRegionFromRings, NonZeroRuleTwoCounterClockwiseRingsFill) {
  // Same orientation nested: winding number 2 inside the inner ring, still inside.
  const Region r = region_from_rings({rect(0, 0, 10, 10), rect(4, 4, 6, 6)});
  ASSERT_EQ(r.size(), 1u);
  EXPECT_EQ(r[0].holes.size(), 0u);
  EXPECT_NEAR(area(r), 100.0, kGridEps);
  // Overlapping counter-clockwise rings: their union.
  const Region u = region_from_rings({rect(0, 0, 2, 2), rect(1, 1, 3, 3)});
  ASSERT_EQ(u.size(), 1u);
  EXPECT_NEAR(area(u), 7.0, kGridEps);
}

TEST(PolygonRegionFromRings, IslandInsideAHoleIsItsOwnComponent) {
  const Region r = region_from_rings({rect(0, 0, 10, 10), reversed(rect(1, 1, 9, 9)), rect(3, 3, 7, 7)});
  ASSERT_EQ(r.size(), 2u);
  EXPECT_EQ(hole_count(r), 1u);
  EXPECT_NEAR(area(r), 100 - 64 + 16, kGridEps);
  expect_oriented(r);
  // The frame has the hole, the island has none.
  const auto frame = std::find_if(r.begin(), r.end(), [](const auto& p) { return !p.holes.empty(); });
  ASSERT_NE(frame, r.end());
  EXPECT_NEAR(area(*frame), 36.0, kGridEps);
  EXPECT_TRUE(contains(r, {5, 5}));   // island
  EXPECT_FALSE(contains(r, {2, 2}));  // in the hole, outside the island
  EXPECT_TRUE(contains(r, {0.5, 5})); // frame
}

TEST(PolygonRegionFromRings, SeveralComponentsAndInputOrientationIrrelevantForOutput) {
  // Two disjoint squares, one given clockwise: with the non-zero rule (winding -1 != 0) both are
  // material, and the result is normalised (outer counter-clockwise).
  const Region r = region_from_rings({rect(0, 0, 1, 1), reversed(rect(5, 0, 7, 2))});
  ASSERT_EQ(r.size(), 2u);
  EXPECT_NEAR(area(r), 5.0, kGridEps);
  expect_oriented(r);
}

TEST(PolygonRegionFromRings, DegenerateInputs) {
  EXPECT_TRUE(region_from_rings({}).empty());
  // Rings of fewer than 3 points are ignored; collinear rings have no area.
  EXPECT_TRUE(region_from_rings({Ring{{0, 0}, {1, 1}}}).empty());
  EXPECT_NEAR(area(region_from_rings({Ring{{0, 0}, {1, 1}, {2, 2}}})), 0.0, kGridEps);
}

TEST(PolygonRegionFromRings, CoordinatesSnapToTheGrid) {
  // Values are kept to 1e-4 mm.
  const Region r = region_from_rings({rect(0.00001, 0, 1.23456789, 1)});
  ASSERT_EQ(r.size(), 1u);
  for (Vec2 p : r[0].outer) {
    EXPECT_NEAR(p.x * 1e4, std::round(p.x * 1e4), 1e-6);
    EXPECT_NEAR(p.y * 1e4, std::round(p.y * 1e4), 1e-6);
  }
  EXPECT_NEAR(area(r), 1.2346, 1e-9);
}

// ------------------------------------------------------------------------------------------------
// Booleans

TEST(PolygonBoolean, IntersectionOfOverlappingSquares) {
  const Region i = intersection(rect_region(0, 0, 10, 10), rect_region(5, 5, 15, 15));
  ASSERT_EQ(i.size(), 1u);
  EXPECT_NEAR(area(i), 25.0, kGridEps);
  EXPECT_TRUE(contains(i, {7, 7}));
  EXPECT_FALSE(contains(i, {3, 3}));
  // Disjoint and empty operands.
  EXPECT_TRUE(intersection(rect_region(0, 0, 1, 1), rect_region(2, 2, 3, 3)).empty());
  EXPECT_TRUE(intersection(rect_region(0, 0, 1, 1), {}).empty());
  EXPECT_TRUE(intersection({}, rect_region(0, 0, 1, 1)).empty());
  // Through a hole: the square [3,7]^2 minus the hole [4,6]^2.
  const Region h = intersection(square_with_hole(), rect_region(3, 3, 7, 7));
  ASSERT_EQ(h.size(), 1u);
  EXPECT_EQ(h[0].holes.size(), 1u);
  EXPECT_NEAR(area(h), 12.0, kGridEps);
}

TEST(PolygonBoolean, DifferenceMakesHolesAndSplits) {
  const Region holed = difference(rect_region(0, 0, 10, 10), rect_region(4, 4, 6, 6));
  ASSERT_EQ(holed.size(), 1u);
  ASSERT_EQ(holed[0].holes.size(), 1u);
  EXPECT_NEAR(area(holed), 96.0, kGridEps);
  expect_oriented(holed);
  // A band across splits the square in two.
  const Region split = difference(rect_region(0, 0, 10, 10), rect_region(-1, 4, 11, 6));
  ASSERT_EQ(split.size(), 2u);
  EXPECT_NEAR(area(split), 80.0, kGridEps);
  // Empty operands.
  EXPECT_TRUE(difference({}, rect_region(0, 0, 1, 1)).empty());
  EXPECT_NEAR(area(difference(rect_region(0, 0, 1, 1), {})), 1.0, kEps);
  // Everything removed.
  EXPECT_TRUE(difference(rect_region(1, 1, 2, 2), rect_region(0, 0, 3, 3)).empty());
  // Filling the hole back gives the full square.
  EXPECT_NEAR(area(unite(holed, rect_region(4, 4, 6, 6))), 100.0, kGridEps);
  EXPECT_EQ(hole_count(unite(holed, rect_region(4, 4, 6, 6))), 0u);
}

TEST(PolygonBoolean, UniteMergesTouchingAndKeepsDisjoint) {
  const Region touching = unite(rect_region(0, 0, 1, 1), rect_region(1, 0, 2, 1));
  ASSERT_EQ(touching.size(), 1u);
  EXPECT_NEAR(area(touching), 2.0, kGridEps);
  const Region overlapping = unite(rect_region(0, 0, 2, 2), rect_region(1, 1, 3, 3));
  ASSERT_EQ(overlapping.size(), 1u);
  EXPECT_NEAR(area(overlapping), 7.0, kGridEps);
  const Region disjoint = unite(rect_region(0, 0, 1, 1), rect_region(5, 5, 6, 6));
  EXPECT_EQ(disjoint.size(), 2u);
  EXPECT_NEAR(area(disjoint), 2.0, kGridEps);
  EXPECT_NEAR(area(unite({}, rect_region(0, 0, 1, 1))), 1.0, kGridEps);
  EXPECT_TRUE(unite({}, {}).empty());
  // A ring of four bars encloses a hole.
  const Region frame = unite_all({rect_region(0, 0, 10, 2), rect_region(0, 8, 10, 10), rect_region(0, 0, 2, 10),
                                  rect_region(8, 0, 10, 10)});
  ASSERT_EQ(frame.size(), 1u);
  EXPECT_EQ(frame[0].holes.size(), 1u);
  EXPECT_NEAR(area(frame), 64.0, kGridEps);
  expect_oriented(frame);
}

TEST(PolygonBoolean, UniteAllEqualsPairwiseUnion) {
  std::vector<Region> parts;
  for (int i = 0; i < 6; ++i) parts.push_back(rect_region(i * 1.5, 0.25 * i, i * 1.5 + 2, 0.25 * i + 3));
  Region pairwise;
  for (const auto& p : parts) pairwise = unite(pairwise, p);
  const Region all = unite_all(parts);
  EXPECT_NEAR(area(all), area(pairwise), kGridEps);
  EXPECT_EQ(all.size(), pairwise.size());
  EXPECT_TRUE(unite_all({}).empty());
  EXPECT_TRUE(unite_all({Region{}, Region{}}).empty());
}

TEST(PolygonBoolean, InclusionExclusion) {
  const Region a = square_with_hole();
  const Region b = {PolygonWithHoles{{{3, -2}, {12, 3}, {6, 12}}, {}}};
  const double ia = area(intersection(a, b)), ua = area(unite(a, b));
  EXPECT_NEAR(ua + ia, area(a) + area(b), 1e-2);
  EXPECT_NEAR(area(difference(a, b)) + ia, area(a), 1e-2);
}

// ------------------------------------------------------------------------------------------------
// offset

TEST(PolygonOffset, GrowAndShrinkASquareWithMitredCorners) {
  EXPECT_NEAR(area(offset(rect_region(0, 0, 10, 10), 1)), 144.0, kGridEps);  // corners stay square
  EXPECT_NEAR(area(offset(rect_region(0, 0, 10, 10), -1)), 64.0, kGridEps);
  EXPECT_NEAR(area(offset(rect_region(0, 0, 10, 10), 0)), 100.0, kGridEps);
  const Region grown = offset(rect_region(0, 0, 10, 10), 1);
  EXPECT_TRUE(contains(grown, {-0.99, -0.99}));  // mitred corner, not rounded
  EXPECT_FALSE(contains(grown, {-1.01, 5}));
}

TEST(PolygonOffset, ShrinkingBelowHalfTheWidthVanishes) {
  EXPECT_TRUE(offset(rect_region(0, 0, 10, 2), -1.001).empty());
  EXPECT_NEAR(area(offset(rect_region(0, 0, 10, 2), -0.5)), 9.0 * 1.0, kGridEps);
  EXPECT_TRUE(offset({}, 1).empty());
}

TEST(PolygonOffset, HolesShrinkWhenTheRegionGrows) {
  const Region g = offset(square_with_hole(), 0.5);
  ASSERT_EQ(g.size(), 1u);
  ASSERT_EQ(g[0].holes.size(), 1u);
  EXPECT_NEAR(area(g), 11 * 11 - 1 * 1, kGridEps);
  // Growing by the hole's half width closes it.
  const Region closed = offset(square_with_hole(), 1.01);
  ASSERT_EQ(closed.size(), 1u);
  EXPECT_EQ(closed[0].holes.size(), 0u);
  // Shrinking widens the hole.
  EXPECT_NEAR(area(offset(square_with_hole(), -1)), 8 * 8 - 4 * 4, kGridEps);
}

TEST(PolygonOffset, ShrinkingSplitsAtANeck) {
  // Two 10x10 squares joined by a 1 mm neck: shrinking by 1 leaves two parts.
  const Region dumbbell = unite_all({rect_region(0, 0, 10, 10), rect_region(10, 4.5, 15, 5.5), rect_region(15, 0, 25, 10)});
  ASSERT_EQ(dumbbell.size(), 1u);
  EXPECT_EQ(offset(dumbbell, -1).size(), 2u);
}

// ------------------------------------------------------------------------------------------------
// clip_half_plane, convex_region

TEST(PolygonClipHalfPlane, KeepsTheSideTheNormalPointsTo) {
  const Region sq = rect_region(0, 0, 10, 10);
  const Region right = clip_half_plane(sq, {3, 0}, {1, 0});
  EXPECT_NEAR(area(right), 70.0, kGridEps);
  EXPECT_TRUE(contains(right, {9, 5}));
  EXPECT_FALSE(contains(right, {2, 5}));
  const Region left = clip_half_plane(sq, {3, 0}, {-1, 0});
  EXPECT_NEAR(area(left), 30.0, kGridEps);
  // The normal need not be unit.
  EXPECT_NEAR(area(clip_half_plane(sq, {3, 0}, {7, 0})), 70.0, kGridEps);
  // Diagonal cut through the centre.
  const Region diag = clip_half_plane(sq, {5, 5}, {1, 1});
  EXPECT_NEAR(area(diag), 50.0, kGridEps);
  EXPECT_TRUE(contains(diag, {9, 9}));
  EXPECT_FALSE(contains(diag, {1, 1}));
}

TEST(PolygonClipHalfPlane, WhollyKeptOrWhollyRemoved) {
  const Region sq = rect_region(0, 0, 10, 10);
  EXPECT_NEAR(area(clip_half_plane(sq, {-5, 0}, {1, 0})), 100.0, kGridEps);
  EXPECT_TRUE(clip_half_plane(sq, {15, 0}, {1, 0}).empty());
  EXPECT_TRUE(clip_half_plane({}, {0, 0}, {1, 0}).empty());
  // The line far from the region (the kept half-plane must still cover all of it).
  EXPECT_NEAR(area(clip_half_plane(sq, {-1000, 0}, {1, 0.001})), 100.0, kGridEps);
}

TEST(PolygonClipHalfPlane, CutsThroughAHoleAndSeveralComponents) {
  Region r = square_with_hole();
  r.push_back({rect(20, 0, 30, 10), {}});
  const Region top = clip_half_plane(r, {0, 5}, {0, 1});
  EXPECT_NEAR(area(top), 48.0 + 50.0, kGridEps);
  EXPECT_EQ(top.size(), 2u);
}

TEST(PolygonConvexRegion, HullOfPointsCounterClockwise) {
  // Interior points and duplicates are dropped; clockwise input gives a counter-clockwise hull.
  const Region h = convex_region({{0, 0}, {0, 4}, {4, 4}, {4, 0}, {2, 2}, {1, 3}, {4, 4}});
  ASSERT_EQ(h.size(), 1u);
  EXPECT_EQ(h[0].outer.size(), 4u);
  EXPECT_GT(signed_area(h[0].outer), 0);
  EXPECT_NEAR(area(h), 16.0, kEps);
  // Collinear points on an edge are not hull vertices.
  const Region t = convex_region({{0, 0}, {2, 0}, {4, 0}, {0, 3}});
  ASSERT_EQ(t.size(), 1u);
  EXPECT_EQ(t[0].outer.size(), 3u);
  EXPECT_NEAR(area(t), 6.0, kEps);
}

TEST(PolygonConvexRegion, DegenerateInputIsEmpty) {
  EXPECT_TRUE(convex_region({}).empty());
  EXPECT_TRUE(convex_region({{0, 0}, {1, 1}}).empty());
  EXPECT_TRUE(convex_region({{0, 0}, {1, 1}, {2, 2}, {3, 3}}).empty());
  EXPECT_TRUE(convex_region({{1, 1}, {1, 1}, {1, 1}}).empty());
}

// ------------------------------------------------------------------------------------------------
// simplify

/// Largest distance from any vertex of `from` to the outline (all rings) of `to`.
double max_vertex_distance(const Region& from, const Region& to) {
  auto seg_dist = [](Vec2 p, Vec2 a, Vec2 b) {
    const Vec2 ab = b - a;
    const double l2 = dot(ab, ab);
    const double t = l2 > 0 ? std::clamp(dot(p - a, ab) / l2, 0.0, 1.0) : 0.0;
    return norm(p - (a + t * ab));
  };
  auto ring_dist = [&](Vec2 p, const Ring& r) {
    double d = 1e300;
    for (std::size_t i = 0, j = r.size() - 1; i < r.size(); j = i++) d = std::min(d, seg_dist(p, r[j], r[i]));
    return d;
  };
  double worst = 0;
  for (const auto& poly : from) {
    std::vector<const Ring*> rings = {&poly.outer};
    for (const auto& h : poly.holes) rings.push_back(&h);
    for (const Ring* r : rings)
      for (Vec2 p : *r) {
        double d = 1e300;
        for (const auto& q : to) {
          d = std::min(d, ring_dist(p, q.outer));
          for (const auto& h : q.holes) d = std::min(d, ring_dist(p, h));
        }
        worst = std::max(worst, d);
      }
  }
  return worst;
}

std::size_t vertex_count(const Region& r) {
  std::size_t n = 0;
  for (const auto& p : r) {
    n += p.outer.size();
    for (const auto& h : p.holes) n += h.size();
  }
  return n;
}

TEST(PolygonSimplify, DropsCollinearAndNearlyCollinearVertices) {
  // A 10x10 square with 9 extra points on each edge, some off the edge by 0.01.
  Ring r;
  for (int i = 0; i < 10; ++i) r.push_back({double(i), (i % 2) * 0.01});
  for (int i = 0; i < 10; ++i) r.push_back({10 - (i % 2) * 0.01, double(i)});
  for (int i = 0; i < 10; ++i) r.push_back({10 - double(i), 10});
  for (int i = 0; i < 10; ++i) r.push_back({0, 10 - double(i)});
  const Region in = {PolygonWithHoles{r, {}}};
  const Region s = simplify(in, 0.05);
  ASSERT_EQ(s.size(), 1u);
  EXPECT_LE(s[0].outer.size(), 5u);  // the 4 corners (vertex 0 is an anchor anyway)
  EXPECT_NEAR(area(s), 100.0, 0.05 * 40);
  EXPECT_LE(max_vertex_distance(in, s), 0.05 + 1e-4);
  expect_oriented(s);
}

TEST(PolygonSimplify, KeepsFeaturesLargerThanTheTolerance) {
  // A notch 1 mm deep survives a 0.1 mm tolerance; with 2 mm it is cut across.
  const Region notched = difference(rect_region(0, 0, 20, 10), rect_region(9, 9, 11, 11));
  const Region fine = simplify(notched, 0.1);
  EXPECT_NEAR(area(fine), area(notched), 1e-3);
  EXPECT_EQ(vertex_count(fine), vertex_count(notched));
  const Region coarse = simplify(notched, 2);
  EXPECT_LT(vertex_count(coarse), vertex_count(notched));
  EXPECT_LE(max_vertex_distance(notched, coarse), 2 + 1e-4);
  // Tolerance zero changes nothing but collinear points.
  EXPECT_NEAR(area(simplify(notched, 0)), area(notched), 1e-6);
}

TEST(PolygonSimplify, HolesAreSimplifiedOrDroppedWhenTheyCollapse) {
  Region r = square_with_hole();  // hole [4,6]^2
  EXPECT_EQ(hole_count(simplify(r, 0.1)), 1u);
  EXPECT_NEAR(area(simplify(r, 0.1)), 96.0, kGridEps);
  // A hole smaller than the tolerance disappears.
  const Region tiny = {PolygonWithHoles{rect(0, 0, 10, 10), {reversed(rect(5, 5, 5.05, 5.05))}}};
  const Region st = simplify(tiny, 0.1);
  ASSERT_EQ(st.size(), 1u);
  EXPECT_EQ(st[0].holes.size(), 0u);
  // Several components stay separate.
  r.push_back({rect(20, 0, 23, 3), {}});
  EXPECT_EQ(simplify(r, 0.1).size(), 2u);
  EXPECT_TRUE(simplify({}, 1).empty());
}

TEST(PolygonSimplify, DenseCircleWithinTolerance) {
  // A circle of radius 10 with 720 vertices: simplified within 0.05 mm, far fewer vertices.
  Ring c;
  for (int i = 0; i < 720; ++i) {
    const double a = 2 * std::numbers::pi * i / 720;
    c.push_back({10 * std::cos(a), 10 * std::sin(a)});
  }
  const Region in = {PolygonWithHoles{c, {}}};
  const Region s = simplify(in, 0.05);
  ASSERT_EQ(s.size(), 1u);
  EXPECT_LT(s[0].outer.size(), 100u);
  EXPECT_GT(s[0].outer.size(), 8u);
  EXPECT_LE(max_vertex_distance(in, s), 0.05 + 2e-4);
  EXPECT_NEAR(area(s), area(in), 2 * std::numbers::pi * 10 * 0.05);
}

// ------------------------------------------------------------------------------------------------
// line_intervals

void expect_intervals(const std::vector<std::pair<double, double>>& got,
                      const std::vector<std::pair<double, double>>& want, double tol = kEps) {
  ASSERT_EQ(got.size(), want.size());
  for (std::size_t i = 0; i < want.size(); ++i) {
    EXPECT_NEAR(got[i].first, want[i].first, tol) << "interval " << i;
    EXPECT_NEAR(got[i].second, want[i].second, tol) << "interval " << i;
  }
}

TEST(PolygonLineIntervals, ThroughASquareAndThroughItsHole) {
  const Region r = square_with_hole();
  expect_intervals(line_intervals(r, {0, 2}, {1, 0}), {{0, 10}});
  expect_intervals(line_intervals(r, {0, 5}, {1, 0}), {{0, 4}, {6, 10}});
  // Parameters are measured from `origin` along `direction`.
  expect_intervals(line_intervals(r, {-3, 5}, {1, 0}), {{3, 7}, {9, 13}});
  // Reversed direction: sorted by parameter again.
  expect_intervals(line_intervals(r, {10, 5}, {-1, 0}), {{0, 4}, {6, 10}});
  // Vertical line.
  expect_intervals(line_intervals(r, {5, 0}, {0, 1}), {{0, 4}, {6, 10}});
  // A line that misses.
  EXPECT_TRUE(line_intervals(r, {0, 11}, {1, 0}).empty());
  EXPECT_TRUE(line_intervals({}, {0, 0}, {1, 0}).empty());
}

TEST(PolygonLineIntervals, ObliqueLineAndSeveralComponents) {
  const double s2 = std::numbers::sqrt2;
  Region r = rect_region(0, 0, 10, 10);
  // The diagonal passes through two vertices.
  expect_intervals(line_intervals(r, {0, 0}, {1 / s2, 1 / s2}), {{0, 10 * s2}});
  // A line through the other diagonal, origin outside the square.
  expect_intervals(line_intervals(r, {-1, 11}, {1 / s2, -1 / s2}), {{s2, 11 * s2}});
  r.push_back({rect(20, 0, 30, 10), {}});
  expect_intervals(line_intervals(r, {0, 3}, {1, 0}), {{0, 10}, {20, 30}});
}

TEST(PolygonLineIntervals, VertexOnTheLine) {
  // Diamond: the line passes through two opposite vertices.
  const Region diamond = {PolygonWithHoles{{{0, 0}, {5, -5}, {10, 0}, {5, 5}}, {}}};
  expect_intervals(line_intervals(diamond, {-2, 0}, {1, 0}), {{2, 12}});
  // Only touching a vertex: no interval of positive length.
  const Region tri = {PolygonWithHoles{{{0, 0}, {10, 0}, {5, 5}}, {}}};
  for (auto [a, b] : line_intervals(tri, {0, 5}, {1, 0})) EXPECT_NEAR(a, b, kEps);
  // A concave vertex on the line: the L-shape at y = 5 (material from x = 0 to 5 above and below
  // the line, the edge (5,5)-(10,5) of the lower arm).
  const Region l_up = {PolygonWithHoles{{{0, 0}, {5, 0}, {5, 5}, {10, 5}, {10, 10}, {0, 10}}, {}}};
  const auto iv = line_intervals(l_up, {0, 5}, {1, 0});
  ASSERT_FALSE(iv.empty());
  EXPECT_NEAR(iv.front().first, 0.0, kEps);
  EXPECT_GE(iv.back().second, 5.0 - kEps);
}

TEST(PolygonLineIntervals, LineAlongABottomEdge) {
  // The line runs along the square's bottom edge: the boundary is part of the region.
  expect_intervals(line_intervals(rect_region(0, 0, 10, 10), {-1, 0}, {1, 0}), {{1, 11}});
}

TEST(PolygonLineIntervals, LineAlongAnEdgeDoesNotDependOnWhichSideTheMaterialIs) {
  // Boundary counts as inside (contains), so a line running along an edge should give the edge's
  // interval whichever side of it the material lies on. The bottom edge of a square gives [0,10];
  // the top edge — the same configuration mirrored — must too.
  const Region sq = rect_region(0, 0, 10, 10);
  const auto bottom = line_intervals(sq, {0, 0}, {1, 0});
  const auto top = line_intervals(sq, {0, 10}, {1, 0});
  const auto left = line_intervals(sq, {0, 0}, {0, 1});
  const auto right = line_intervals(sq, {10, 0}, {0, 1});
  // The L-shape with the edge (5,5)-(10,5) on the material's upper side: boundary-inclusive answer
  // is [0,10] (material x in [0,5], edge x in [5,10]); its mirror image l_up gives [0,10].
  const Region l_down = {PolygonWithHoles{{{0, 0}, {10, 0}, {10, 5}, {5, 5}, {5, 10}, {0, 10}}, {}}};
  const auto l = line_intervals(l_down, {0, 5}, {1, 0});
  const bool consistent = top.size() == bottom.size() && right.size() == left.size() && l.size() == 1 &&
                          std::fabs(l[0].second - 10) < kEps;
  if (!consistent)
    FAIL() << "regression: line_intervals along a region edge depends on the side of the material: "
                    "square [0,10]^2, y=0 gives "
                 << bottom.size() << " interval(s), y=10 gives " << top.size() << "; x=0 gives " << left.size()
                 << ", x=10 gives " << right.size() << "; L-shape edge on the upper side gives "
                 << (l.empty() ? 0.0 : l.back().second) << " instead of 10 (vertices on the line count "
                 << "as the negative side, so edges lying on the line are dropped only when the material "
                    "is below/left of them)";
  expect_intervals(top, {{0, 10}});
  expect_intervals(right, {{0, 10}});
  expect_intervals(bottom, {{0, 10}});
  expect_intervals(left, {{0, 10}});
}

TEST(PolygonLineIntervals, TouchingComponentsMerge) {
  // Two squares sharing an edge crossed by the line: one merged interval.
  const Region r = {PolygonWithHoles{rect(0, 0, 5, 10), {}}, PolygonWithHoles{rect(5, 0, 10, 10), {}}};
  expect_intervals(line_intervals(r, {0, 3}, {1, 0}), {{0, 10}});
}

}  // namespace
}  // namespace crdbrd
