/// \file test_stock_nester.cpp
/// nest_stock (layout/nest.hpp): sheets packed by overlap minimisation, lower bounds, the choice
/// of stock, remnants' keep-out regions, steps kept together, the offcut; every layout judged by
/// the independent check (nesting_check.hpp, Boost.Geometry). Budgets are in evaluations with a
/// generous time limit, so the results do not depend on the machine's speed.
#include <gtest/gtest.h>

#include <map>
#include <set>

#include "crdbrd/layout/nest.hpp"
#include "crdbrd/planner/error.hpp"
#include "nest_support.hpp"
#include "nesting_check.hpp"

namespace {

using namespace crdbrd;
using layout::NestBin;
using layout::NestItem;
using layout::NestOptions;

NestItem rect(double w, double h, std::vector<double> rotations = {0, 90}) {
  NestItem it;
  it.shape.outer = {{0, 0}, {w, 0}, {w, h}, {0, h}};
  it.rotations_deg = std::move(rotations);
  return it;
}

// An L-shaped part (a w x h rectangle less its top-right quarter).
NestItem ell(double w, double h) {
  NestItem it;
  it.shape.outer = {{0, 0}, {w, 0}, {w, h / 2}, {w / 2, h / 2}, {w / 2, h}, {0, h}};
  it.rotations_deg = {0, 90, 180, 270};
  return it;
}

NestOptions budget(long evaluations, int threads = 2) {
  NestOptions o;
  o.spacing_mm = 2;
  o.margin_mm = 5;
  o.time_limit_s = 600;  // the evaluations bind
  o.max_evaluations = evaluations;
  o.threads = threads;
  return o;
}

NestBin sheet(double w, double h, int count = NestBin::kUnlimited, std::string name = "sheet") {
  NestBin b;
  b.width_mm = w;
  b.height_mm = h;
  b.count = count;
  b.name = std::move(name);
  return b;
}

nesting::CheckReport check(const std::vector<NestItem>& items, const std::vector<NestBin>& stock,
                           const layout::StockNestResult& r, const NestOptions& o) {
  nesting::CheckSpec spec;
  spec.margin_mm = o.margin_mm;
  spec.spacing_mm = o.spacing_mm;
  for (int k : r.sheets) spec.sheets.push_back({stock[std::size_t(k)].width_mm, stock[std::size_t(k)].height_mm,
                                                stock[std::size_t(k)].keep_out});
  auto report = nesting::check_nesting(nesting::shapes_of(items), nesting::check_placements(r.placements), spec);
  nesting::check_rotations(items, r.placements, report);
  return report;
}

// Eight L-shapes that pair up: two 120 x 100 sheets hold them only when the Ls interlock (four
// per sheet, 69 % of the usable area); one sheet cannot (the area).
TEST(StockNester, InterlockingPartsReachTheLowerBound) {
  std::vector<NestItem> items(8, ell(52, 44));
  const std::vector<NestBin> stock{sheet(120, 100)};
  const auto o = budget(40000);
  const auto r = layout::nest_stock(items, stock, o);
  const auto report = check(items, stock, r, o);
  EXPECT_TRUE(report.ok()) << nesting::describe(report);
  EXPECT_EQ(r.lower_bound_sheets, 2);
  EXPECT_EQ(r.sheets.size(), 2u);
  EXPECT_NEAR(r.sheets_area_mm2, 2 * 120 * 100, 1e-6);
}

TEST(StockNester, LowerBoundsFromAreaAndFromLargeParts) {
  // Three parts larger than half the usable area: no two share a sheet, whatever the area says.
  std::vector<NestItem> items(3, rect(70, 70));
  const std::vector<NestBin> stock{sheet(100, 100)};
  const auto o = budget(2000);
  const auto r = layout::nest_stock(items, stock, o);
  EXPECT_EQ(r.lower_bound_sheets, 3);
  EXPECT_EQ(r.sheets.size(), 3u);
  EXPECT_NEAR(r.lower_bound_area_mm2, 3 * 100 * 100, 1e-6);
  EXPECT_TRUE(check(items, stock, r, o).ok());
}

TEST(StockNester, ChoosesTheStockOfLeastArea) {
  // Four 60 x 40 parts: one 300 x 200 sheet holds them, and so does one 150 x 110 sheet, listed
  // second, of less area: that one is chosen.
  std::vector<NestItem> items(4, rect(60, 40));
  const std::vector<NestBin> stock{sheet(300, 200, NestBin::kUnlimited, "big"),
                                   sheet(150, 110, NestBin::kUnlimited, "small")};
  const auto o = budget(20000);
  const auto r = layout::nest_stock(items, stock, o);
  ASSERT_EQ(r.sheets.size(), 1u);
  EXPECT_EQ(r.sheets[0], 1);
  EXPECT_NEAR(r.sheets_area_mm2, 150 * 110, 1e-6);
  EXPECT_TRUE(check(items, stock, r, o).ok());
}

TEST(StockNester, RespectsCountsAndSaysWhenTheStockIsShort) {
  std::vector<NestItem> items(4, rect(60, 40));
  // Only one small sheet: the rest goes onto the big one.
  const std::vector<NestBin> stock{sheet(80, 60, 1, "small"), sheet(300, 200, 1, "big")};
  const auto o = budget(20000);
  const auto r = layout::nest_stock(items, stock, o);
  std::map<int, int> used;
  for (int k : r.sheets) ++used[k];
  EXPECT_LE(used[0], 1);
  EXPECT_LE(used[1], 1);
  EXPECT_TRUE(check(items, stock, r, o).ok());
  // Two sheets that hold one part each cannot hold four.
  const std::vector<NestBin> short_stock{sheet(80, 60, 2, "small")};
  try {
    layout::nest_stock(items, short_stock, o);
    FAIL() << "no error for stock that cannot hold the parts";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("cannot hold"), std::string::npos) << e.what();
  }
}

TEST(StockNester, RemnantKeepOutRegionsAreAvoided) {
  // A 200 x 150 remnant whose left half is used: the parts must go into the right half.
  NestBin remnant = sheet(200, 150, 1, "remnant");
  PolygonWithHoles used;
  used.outer = {{0, 0}, {100, 0}, {100, 150}, {0, 150}};
  remnant.keep_out.push_back(used);
  std::vector<NestItem> items(4, rect(40, 30));
  const std::vector<NestBin> stock{remnant, sheet(300, 200, NestBin::kUnlimited, "sheet")};
  const auto o = budget(20000);
  const auto r = layout::nest_stock(items, stock, o);
  const auto report = check(items, stock, r, o);
  EXPECT_TRUE(report.ok()) << nesting::describe(report);
  // The remnant is the cheaper choice: all four fit its free half.
  ASSERT_EQ(r.sheets.size(), 1u);
  EXPECT_EQ(r.sheets[0], 0);
  for (const auto& p : r.placements) {
    const auto shape = layout::placed(items[std::size_t(p.item)].shape, p.placement);
    for (Vec2 v : shape.outer) EXPECT_GE(v.x, 100 + o.margin_mm - 1e-3);
  }
}

TEST(StockNester, SameResultOnOneOrTwoThreads) {
  std::vector<NestItem> items;
  for (int k = 0; k < 6; ++k) items.push_back(ell(40 + 3 * k, 30 + 2 * k));
  for (int k = 0; k < 6; ++k) items.push_back(rect(25 + 2 * k, 18));
  const std::vector<NestBin> stock{sheet(150, 110)};
  const auto a = layout::nest_stock(items, stock, budget(15000, 1));
  const auto b = layout::nest_stock(items, stock, budget(15000, 2));
  ASSERT_EQ(a.placements.size(), b.placements.size());
  EXPECT_EQ(a.sheets, b.sheets);
  for (std::size_t i = 0; i < a.placements.size(); ++i) {
    EXPECT_EQ(a.placements[i].sheet, b.placements[i].sheet);
    EXPECT_EQ(a.placements[i].placement.rotation_deg, b.placements[i].placement.rotation_deg);
    EXPECT_EQ(a.placements[i].placement.translation_mm.x, b.placements[i].placement.translation_mm.x);
    EXPECT_EQ(a.placements[i].placement.translation_mm.y, b.placements[i].placement.translation_mm.y);
  }
}

TEST(StockNester, StepsKeptOnOneSheetWhenThatCostsNoSheet) {
  // Three steps of four parts each; three sheets hold four each. Without the option the parts
  // are spread by size; with it, each step lands on one sheet.
  std::vector<NestItem> items;
  for (int step = 0; step < 3; ++step)
    for (int k = 0; k < 4; ++k) {
      NestItem it = rect(40 + 10 * k, 30);
      it.group = step;
      items.push_back(it);
    }
  const std::vector<NestBin> stock{sheet(130, 90)};
  auto o = budget(30000);
  o.keep_groups = true;
  const auto r = layout::nest_stock(items, stock, o);
  EXPECT_TRUE(check(items, stock, r, o).ok());
  const auto plain = layout::nest_stock(items, stock, budget(30000));
  EXPECT_EQ(r.sheets.size(), plain.sheets.size());
  std::map<int, std::set<int>> sheets_of;
  for (const auto& p : r.placements) sheets_of[items[std::size_t(p.item)].group].insert(p.sheet);
  for (const auto& [g, s] : sheets_of) EXPECT_EQ(s.size(), 1u) << "step " << g;
}

TEST(StockNester, OffcutIsFreeAndOnTheLastSheet) {
  std::vector<NestItem> items;
  for (int k = 0; k < 10; ++k) items.push_back(ell(50 + 2 * k, 40));
  const std::vector<NestBin> stock{sheet(200, 150)};
  const auto o = budget(30000);
  const auto r = layout::nest_stock(items, stock, o);
  ASSERT_FALSE(r.sheets.empty());
  EXPECT_EQ(r.offcut.sheet, int(r.sheets.size()) - 1);
  EXPECT_GT(r.offcut.area_mm2(), 0);
  // The offcut as a keep-out region of its sheet: the layout still passes (no part on it).
  std::vector<NestBin> with = {stock[0]};
  nesting::CheckSpec spec;
  spec.margin_mm = 0;
  spec.spacing_mm = o.spacing_mm;
  for (std::size_t s = 0; s < r.sheets.size(); ++s) {
    nesting::CheckSheet cs{200, 150, {}};
    if (int(s) == r.offcut.sheet) {
      PolygonWithHoles cut;
      const double x0 = r.offcut.x_mm, y0 = r.offcut.y_mm, x1 = x0 + r.offcut.width_mm, y1 = y0 + r.offcut.height_mm;
      cut.outer = {{x0, y0}, {x1, y0}, {x1, y1}, {x0, y1}};
      cs.keep_out.push_back(cut);
    }
    spec.sheets.push_back(cs);
  }
  const auto report = nesting::check_nesting(nesting::shapes_of(items), nesting::check_placements(r.placements), spec);
  EXPECT_TRUE(report.ok()) << nesting::describe(report);
}

TEST(StockNester, BadStockIsAClearError) {
  std::vector<NestItem> items(1, rect(10, 10));
  EXPECT_THROW(layout::nest_stock(items, {}, budget(100)), Error);
  EXPECT_THROW(layout::nest_stock(items, {sheet(100, 100, 0)}, budget(100)), Error);
  try {
    layout::nest_stock({rect(300, 300, {0})}, {sheet(100, 100)}, budget(100));
    FAIL() << "no error for a part larger than every sheet";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("does not fit"), std::string::npos) << e.what();
  }
}

}  // namespace
