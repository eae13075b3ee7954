/// \file test_nesting_check.cpp
/// The independent nesting check on hand-made placements: layouts that are right pass, and each
/// kind of mistake (overlap, outside the sheet or its margin, spacing, missing or doubled item,
/// parts in holes) is reported. No nester involved.
#include <gtest/gtest.h>

#include <algorithm>
#include <string>
#include <vector>

#include "nesting_check.hpp"

namespace crdbrd::nesting {
namespace {

Ring rect(double x0, double y0, double x1, double y1) { return {{x0, y0}, {x1, y0}, {x1, y1}, {x0, y1}}; }
PolygonWithHoles square(double side) { return {rect(0, 0, side, side), {}}; }
/// A side x side frame with a centred square hole leaving `wall` of material (hole clockwise).
PolygonWithHoles frame(double side, double wall) {
  Ring hole = rect(wall, wall, side - wall, side - wall);
  std::reverse(hole.begin(), hole.end());
  return {rect(0, 0, side, side), {hole}};
}

CheckSpec sheet(double w, double h, double margin = 0, double spacing = 0) {
  CheckSpec s;
  s.sheet_width_mm = w;
  s.sheet_height_mm = h;
  s.margin_mm = margin;
  s.spacing_mm = spacing;
  return s;
}

bool mentions(const CheckReport& r, const std::string& word) {
  for (const auto& v : r.violations)
    if (v.find(word) != std::string::npos) return true;
  return false;
}

TEST(NestingCheck, CleanLayoutPasses) {
  const std::vector<PolygonWithHoles> shapes = {square(10), square(10), square(20)};
  const std::vector<CheckPlacement> pl = {{0, 0, 0, {5, 5}}, {1, 0, 0, {17, 5}}, {2, 1, 0, {5, 5}}};
  const CheckReport r = check_nesting(shapes, pl, sheet(100, 50, 5, 2));
  EXPECT_TRUE(r.ok()) << describe(r);
  EXPECT_EQ(r.sheets_used, 2);
  EXPECT_NEAR(r.placed_area_mm2, 600, 1e-9);
  EXPECT_NEAR(r.max_x_mm, 27, 1e-9);
}

TEST(NestingCheck, TouchingPartsPassWithoutSpacing) {
  const std::vector<PolygonWithHoles> shapes = {square(10), square(10)};
  const std::vector<CheckPlacement> pl = {{0, 0, 0, {0, 0}}, {1, 0, 0, {10, 0}}};
  const CheckReport r = check_nesting(shapes, pl, sheet(20, 10));
  EXPECT_TRUE(r.ok()) << describe(r);
}

TEST(NestingCheck, OverlapFails) {
  const std::vector<PolygonWithHoles> shapes = {square(10), square(10)};
  const std::vector<CheckPlacement> pl = {{0, 0, 0, {0, 0}}, {1, 0, 0, {9, 0}}};
  const CheckReport r = check_nesting(shapes, pl, sheet(30, 30));
  EXPECT_TRUE(mentions(r, "overlap by 10 mm2")) << describe(r);
}

TEST(NestingCheck, PartInsideAnotherPartsMaterialFails) {
  const std::vector<PolygonWithHoles> shapes = {square(50), square(5)};
  const std::vector<CheckPlacement> pl = {{0, 0, 0, {0, 0}}, {1, 0, 0, {20, 20}}};
  const CheckReport r = check_nesting(shapes, pl, sheet(60, 60));
  EXPECT_TRUE(mentions(r, "overlap by 25 mm2")) << describe(r);
}

TEST(NestingCheck, OverlapOnDifferentSheetsIsFine) {
  const std::vector<PolygonWithHoles> shapes = {square(10), square(10)};
  const std::vector<CheckPlacement> pl = {{0, 0, 0, {0, 0}}, {1, 1, 0, {0, 0}}};
  const CheckReport r = check_nesting(shapes, pl, sheet(30, 30));
  EXPECT_TRUE(r.ok()) << describe(r);
}

TEST(NestingCheck, OutsideTheSheetFails) {
  const std::vector<PolygonWithHoles> shapes = {square(10)};
  const CheckReport right = check_nesting(shapes, {{0, 0, 0, {25, 0}}}, sheet(30, 30));
  EXPECT_TRUE(mentions(right, "outside the sheet")) << describe(right);
  const CheckReport below = check_nesting(shapes, {{0, 0, 0, {0, -1}}}, sheet(30, 30));
  EXPECT_TRUE(mentions(below, "outside the sheet")) << describe(below);
}

TEST(NestingCheck, MarginViolatedFails) {
  const std::vector<PolygonWithHoles> shapes = {square(10)};
  // 4 mm from the left edge with a 5 mm margin.
  const CheckReport r = check_nesting(shapes, {{0, 0, 0, {4, 10}}}, sheet(30, 30, 5));
  EXPECT_TRUE(mentions(r, "outside the sheet (margin 5 mm) by 1 mm")) << describe(r);
  const CheckReport ok = check_nesting(shapes, {{0, 0, 0, {5, 15}}}, sheet(30, 30, 5));
  EXPECT_TRUE(ok.ok()) << describe(ok);
}

TEST(NestingCheck, SpacingViolatedFails) {
  const std::vector<PolygonWithHoles> shapes = {square(10), square(10)};
  const std::vector<CheckPlacement> pl = {{0, 0, 0, {0, 0}}, {1, 0, 0, {11, 0}}};
  const CheckReport r = check_nesting(shapes, pl, sheet(40, 40, 0, 2));
  EXPECT_TRUE(mentions(r, "1 mm apart, less than the spacing 2 mm")) << describe(r);
  // Diagonal neighbours: the corner distance counts, sqrt(2) < 2.
  const std::vector<CheckPlacement> diag = {{0, 0, 0, {0, 0}}, {1, 0, 0, {11, 11}}};
  EXPECT_FALSE(check_nesting(shapes, diag, sheet(40, 40, 0, 2)).ok());
  const std::vector<CheckPlacement> far = {{0, 0, 0, {0, 0}}, {1, 0, 0, {12, 0}}};
  EXPECT_TRUE(check_nesting(shapes, far, sheet(40, 40, 0, 2)).ok());
}

TEST(NestingCheck, MissingItemFails) {
  const std::vector<PolygonWithHoles> shapes = {square(10), square(10)};
  const CheckReport r = check_nesting(shapes, {{0, 0, 0, {0, 0}}}, sheet(30, 30));
  EXPECT_TRUE(mentions(r, "item 1 is not placed")) << describe(r);
}

TEST(NestingCheck, ItemTwiceFails) {
  const std::vector<PolygonWithHoles> shapes = {square(10), square(10)};
  const std::vector<CheckPlacement> pl = {{0, 0, 0, {0, 0}}, {1, 0, 0, {15, 0}}, {1, 1, 0, {0, 0}}};
  const CheckReport r = check_nesting(shapes, pl, sheet(30, 30));
  EXPECT_TRUE(mentions(r, "item 1 is placed more than once")) << describe(r);
  EXPECT_NEAR(r.placed_area_mm2, 200, 1e-9);  // counted once
}

TEST(NestingCheck, UnknownItemAndBadSheetFail) {
  const std::vector<PolygonWithHoles> shapes = {square(10)};
  const std::vector<CheckPlacement> pl = {{0, -1, 0, {0, 0}}, {3, 0, 0, {0, 0}}};
  const CheckReport r = check_nesting(shapes, pl, sheet(30, 30));
  EXPECT_TRUE(mentions(r, "unknown item 3")) << describe(r);
  EXPECT_TRUE(mentions(r, "invalid sheet index -1")) << describe(r);
}

TEST(NestingCheck, RotationIsAppliedAboutTheOrigin) {
  // A 20 x 5 bar rotated by 90 deg covers [-5, 0] x [0, 20]; moved by (6, 1) it is [1, 6] x [1, 21].
  const std::vector<PolygonWithHoles> shapes = {{rect(0, 0, 20, 5), {}}};
  const PolygonWithHoles moved = transformed(shapes[0], 90, {6, 1});
  EXPECT_NEAR(moved.outer[2].x, 1, 1e-12);
  EXPECT_NEAR(moved.outer[2].y, 21, 1e-12);
  EXPECT_TRUE(check_nesting(shapes, {{0, 0, 90, {6, 1}}}, sheet(7, 22, 1)).ok());
  EXPECT_FALSE(check_nesting(shapes, {{0, 0, 0, {6, 1}}}, sheet(7, 22, 1)).ok());  // unrotated: too wide
}

TEST(NestingCheck, PartInAHoleIsMeasuredAgainstTheHole) {
  // Frame 100 with a hole [10, 90]^2; a 70 mm square at (15, 15) leaves 5 mm to the hole.
  const std::vector<PolygonWithHoles> shapes = {frame(100, 10), square(70)};
  const std::vector<CheckPlacement> inside = {{0, 0, 0, {0, 0}}, {1, 0, 0, {15, 15}}};
  const CheckReport ok = check_nesting(shapes, inside, sheet(100, 100, 0, 5));
  EXPECT_TRUE(ok.ok()) << describe(ok);
  EXPECT_NEAR(ok.placed_area_mm2, 100 * 100 - 80 * 80 + 70 * 70, 1e-6);
  // Spacing 6: the hole's boundary is 5 mm away.
  const CheckReport tight = check_nesting(shapes, inside, sheet(100, 100, 0, 6));
  EXPECT_TRUE(mentions(tight, "5 mm apart")) << describe(tight);
  // Shifted by 6 mm the square overlaps the frame's material.
  const std::vector<CheckPlacement> shifted = {{0, 0, 0, {0, 0}}, {1, 0, 0, {21, 15}}};
  const CheckReport over = check_nesting(shapes, shifted, sheet(100, 100));
  EXPECT_TRUE(mentions(over, "overlap by 70 mm2")) << describe(over);
}

TEST(NestingCheck, StripLengthAndHeight) {
  const std::vector<PolygonWithHoles> shapes = {square(10), square(10)};
  const std::vector<CheckPlacement> pl = {{0, 0, 0, {0, 0}}, {1, 0, 0, {10, 0}}};
  CheckSpec strip;
  strip.sheet_height_mm = 10;
  strip.strip_length_mm = 20;
  const CheckReport ok = check_nesting(shapes, pl, strip);
  EXPECT_TRUE(ok.ok()) << describe(ok);
  EXPECT_NEAR(ok.max_x_mm, 20, 1e-12);
  strip.strip_length_mm = 19;  // claims less than it uses
  EXPECT_TRUE(mentions(check_nesting(shapes, pl, strip), "outside the strip"));
  strip.strip_length_mm = -1;
  strip.sheet_height_mm = 9;  // too low
  EXPECT_TRUE(mentions(check_nesting(shapes, pl, strip), "outside the strip"));
  // A strip has one sheet only.
  strip.sheet_height_mm = 10;
  const std::vector<CheckPlacement> two = {{0, 0, 0, {0, 0}}, {1, 1, 0, {10, 0}}};
  EXPECT_TRUE(mentions(check_nesting(shapes, two, strip), "invalid sheet index 1"));
}

TEST(NestingCheck, InvalidInputShapeIsReported) {
  // A bow tie: self-intersecting.
  const std::vector<PolygonWithHoles> shapes = {{{{0, 0}, {10, 10}, {10, 0}, {0, 10}}, {}}};
  const CheckReport r = check_nesting(shapes, {{0, 0, 0, {0, 0}}}, sheet(20, 20));
  EXPECT_TRUE(mentions(r, "not a valid polygon")) << describe(r);
}

}  // namespace
}  // namespace crdbrd::nesting
