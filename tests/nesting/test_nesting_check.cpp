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

// Mixed stock and remnants (CheckSpec::sheets).

/// A remnant 200 x 100 whose left half [0, 100] x [0, 100] is used (one keep-out region).
CheckSpec remnant(double margin = 5, double spacing = 0) {
  CheckSpec s;
  s.margin_mm = margin;
  s.spacing_mm = spacing;
  s.sheets.push_back({200, 100, {square(100)}});
  return s;
}

TEST(NestingCheck, PartInARemnantsFreeAreaPasses) {
  const std::vector<PolygonWithHoles> shapes = {square(20), square(20)};
  // 10 mm and exactly 5 mm (the margin) from the used half.
  const std::vector<CheckPlacement> pl = {{0, 0, 0, {110, 10}}, {1, 0, 0, {105, 50}}};
  const CheckReport r = check_nesting(shapes, pl, remnant());
  EXPECT_TRUE(r.ok()) << describe(r);
  EXPECT_EQ(r.keep_out_checked, 1);  // the first is farther than the margin: boxes decide
  EXPECT_EQ(r.sheets_used, 1);
}

TEST(NestingCheck, PartOverAKeepOutRegionFails) {
  const std::vector<PolygonWithHoles> shapes = {square(20)};
  // [95, 115] x [10, 30]: 5 x 20 mm over the used half.
  const CheckReport r = check_nesting(shapes, {{0, 0, 0, {95, 10}}}, remnant());
  EXPECT_TRUE(mentions(r, "keep-out region 0 of sheet 0 overlap by 100 mm2")) << describe(r);
  // Wholly inside the used half: the sheet's margin holds, the keep-out region does not.
  const CheckReport inside = check_nesting(shapes, {{0, 0, 0, {40, 40}}}, remnant());
  EXPECT_TRUE(mentions(inside, "overlap by 400 mm2")) << describe(inside);
  EXPECT_FALSE(mentions(inside, "outside the sheet")) << describe(inside);
}

TEST(NestingCheck, PartCloserThanTheMarginToAKeepOutRegionFails) {
  const std::vector<PolygonWithHoles> shapes = {square(20)};
  const CheckReport r = check_nesting(shapes, {{0, 0, 0, {103, 10}}}, remnant(5));
  EXPECT_TRUE(mentions(r, "3 mm apart, less than the margin 5 mm")) << describe(r);
  // Diagonal to the region's corner (100, 100): (103, 103) is sqrt(18) = 4.24 mm from it.
  CheckSpec tall = remnant(5);
  tall.sheets[0].height_mm = 200;
  const CheckReport diag = check_nesting(shapes, {{0, 0, 0, {103, 103}}}, tall);
  EXPECT_TRUE(mentions(diag, "4.243 mm apart")) << describe(diag);
  // With no margin, touching the region is fine.
  const CheckReport touching = check_nesting(shapes, {{0, 0, 0, {100, 10}}}, remnant(0));
  EXPECT_TRUE(touching.ok()) << describe(touching);
}

TEST(NestingCheck, PartInsideARemnantsOutlineIsMeasuredAgainstIt) {
  // A triangular remnant (0,0)-(100,0)-(0,100): the keep-out region is its bounding square with
  // the outline as a hole, which touches the square along two sides. A 20 mm square at (10, 10)
  // is 10 mm from the bottom and left sides and (100 - 60) / sqrt(2) = 28.3 mm from the diagonal.
  Ring outline = {{0, 0}, {100, 0}, {0, 100}};
  std::reverse(outline.begin(), outline.end());
  CheckSpec spec;
  spec.margin_mm = 5;
  spec.sheets.push_back({100, 100, {{rect(0, 0, 100, 100), {outline}}}});
  const std::vector<PolygonWithHoles> shapes = {square(20)};
  const CheckReport ok = check_nesting(shapes, {{0, 0, 0, {10, 10}}}, spec);
  EXPECT_TRUE(ok.ok()) << describe(ok);
  // At (35, 35) its corner (55, 55) is beyond the diagonal x + y = 100.
  const CheckReport over = check_nesting(shapes, {{0, 0, 0, {35, 35}}}, spec);
  EXPECT_TRUE(mentions(over, "keep-out region 0 of sheet 0 overlap by")) << describe(over);
  // At (30, 30) the corner (50, 50) is on the diagonal: no overlap, 0 mm, less than the margin.
  const CheckReport close = check_nesting(shapes, {{0, 0, 0, {30, 30}}}, spec);
  EXPECT_TRUE(mentions(close, "0 mm apart, less than the margin 5 mm")) << describe(close);
  // (100 - 2 * 20 - 2 * x) / sqrt(2) >= 5 for x <= 26.46: (26, 26) keeps 5.66 mm.
  EXPECT_TRUE(check_nesting(shapes, {{0, 0, 0, {26, 26}}}, spec).ok());
}

TEST(NestingCheck, KeepOutRegionsBelongToTheirSheet) {
  CheckSpec spec = remnant();
  spec.sheets.push_back({200, 100, {}});  // a whole sheet
  const std::vector<PolygonWithHoles> shapes = {square(20)};
  EXPECT_TRUE(check_nesting(shapes, {{0, 1, 0, {40, 40}}}, spec).ok());
  EXPECT_FALSE(check_nesting(shapes, {{0, 0, 0, {40, 40}}}, spec).ok());
}

TEST(NestingCheck, SheetIndexBeyondTheSheetsGivenFails) {
  CheckSpec spec;
  spec.sheets = {{100, 100, {}}, {100, 100, {}}};
  const std::vector<PolygonWithHoles> shapes = {square(10), square(10)};
  const std::vector<CheckPlacement> pl = {{0, 1, 0, {10, 10}}, {1, 2, 0, {10, 10}}};
  const CheckReport r = check_nesting(shapes, pl, spec);
  EXPECT_TRUE(mentions(r, "item 1: invalid sheet index 2 (2 sheet(s) given)")) << describe(r);
  EXPECT_FALSE(mentions(r, "item 0")) << describe(r);
}

TEST(NestingCheck, PerSheetSizesAreHonoured) {
  CheckSpec spec;
  spec.margin_mm = 5;
  spec.sheet_width_mm = 10;  // ignored: the per-sheet list decides
  spec.sheet_height_mm = 10;
  spec.sheets = {{100, 50, {}}, {50, 100, {}}};
  const std::vector<PolygonWithHoles> shapes = {{rect(0, 0, 80, 20), {}}};
  const CheckReport wide = check_nesting(shapes, {{0, 0, 0, {5, 5}}}, spec);
  EXPECT_TRUE(wide.ok()) << describe(wide);
  const CheckReport tall = check_nesting(shapes, {{0, 1, 0, {5, 5}}}, spec);
  EXPECT_TRUE(mentions(tall, "outside the sheet (margin 5 mm) by 40 mm")) << describe(tall);
  // Turned upright it fits the tall sheet: 90 deg maps [0, 80] x [0, 20] to [-20, 0] x [0, 80].
  const CheckReport upright = check_nesting(shapes, {{0, 1, 90, {25, 5}}}, spec);
  EXPECT_TRUE(upright.ok()) << describe(upright);
  // A zero width means a strip only without the list.
  spec.sheet_width_mm = 0;
  EXPECT_TRUE(mentions(check_nesting(shapes, {{0, 1, 0, {5, 5}}}, spec), "outside the sheet"));
}

TEST(NestingCheck, InvalidKeepOutRegionIsReported) {
  CheckSpec spec;
  spec.sheets.push_back({100, 100, {{{{0, 0}, {10, 10}, {10, 0}, {0, 10}}, {}}}});
  const CheckReport r = check_nesting({square(10)}, {{0, 0, 0, {50, 50}}}, spec);
  EXPECT_TRUE(mentions(r, "keep-out region 0 of sheet 0 is not a valid polygon")) << describe(r);
  // A hole reaching out of its outer ring, and two holes overlapping.
  CheckSpec holes;
  holes.sheets.push_back({100, 100, {{rect(0, 0, 20, 20), {rect(10, 5, 30, 15)}},
                                     {rect(40, 40, 80, 80), {rect(45, 45, 60, 60), rect(55, 55, 70, 70)}}}});
  const CheckReport h = check_nesting({square(10)}, {{0, 0, 0, {85, 5}}}, holes);
  EXPECT_TRUE(mentions(h, "region 0 of sheet 0 is not a valid polygon (hole 0 is not inside")) << describe(h);
  EXPECT_TRUE(mentions(h, "region 1 of sheet 0 is not a valid polygon (holes 0 and 1 overlap")) << describe(h);
}

}  // namespace
}  // namespace crdbrd::nesting
