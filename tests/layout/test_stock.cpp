// Stock lists (--sheets): parse_stock, make_layout on mixed stock (each sheet its stock's size,
// counts respected, every part inside its own sheet), layout.json and summary.json with stock,
// lower bound and offcut, the single-sheet layout.json of older jobs, and `crdbrd layout --sheets`.
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <string>
#include <vector>

#include "cli_support.hpp"
#include "crdbrd/layout/job.hpp"
#include "crdbrd/layout/layout.hpp"
#include "crdbrd/layout/sheet.hpp"
#include "real_job.hpp"
#include "test_support.hpp"

namespace {

using namespace crdbrd;
using namespace crdbrd::layout;
using nlohmann::json;
using test_support::error_of;
namespace fs = std::filesystem;
constexpr double kTol = 0.01;  // mm: the geometric tolerance of the output checks (as test_job)

bool contains(const std::string& text, const std::string& phrase) { return text.find(phrase) != std::string::npos; }

// ------------------------------------------------------------------------------------------------
// parse_stock

TEST(ParseStock, SizesWithCountsInTheOrderGiven) {
  const std::vector<NestBin> s = parse_stock("600x400*2,A4*10");
  ASSERT_EQ(s.size(), 2u);
  EXPECT_EQ(s[0].name, "600x400");
  EXPECT_DOUBLE_EQ(s[0].width_mm, 600);
  EXPECT_DOUBLE_EQ(s[0].height_mm, 400);
  EXPECT_EQ(s[0].count, 2);
  EXPECT_EQ(s[1].name, "A4");
  EXPECT_DOUBLE_EQ(s[1].width_mm, 297);
  EXPECT_DOUBLE_EQ(s[1].height_mm, 210);
  EXPECT_EQ(s[1].count, 10);
  for (const NestBin& b : s) EXPECT_TRUE(b.keep_out.empty());
}

TEST(ParseStock, NoCountMeansAsManyAsNeeded) {
  const std::vector<NestBin> s = parse_stock("A3");
  ASSERT_EQ(s.size(), 1u);
  EXPECT_EQ(s[0].count, NestBin::kUnlimited);
  EXPECT_DOUBLE_EQ(s[0].width_mm, 420);
  EXPECT_DOUBLE_EQ(s[0].height_mm, 297);
}

TEST(ParseStock, PresetsInAnyCaseInchesAndSpaces) {
  const std::vector<NestBin> s = parse_stock(" a4 * 3 , 12x24in, 20x10in*1 ,letter");
  ASSERT_EQ(s.size(), 4u);
  EXPECT_EQ(s[0].name, "A4");  // the preset's own name
  EXPECT_EQ(s[0].count, 3);
  EXPECT_NEAR(s[1].width_mm, 609.6, 1e-9);
  EXPECT_NEAR(s[1].height_mm, 304.8, 1e-9);
  EXPECT_EQ(s[1].count, NestBin::kUnlimited);
  EXPECT_NEAR(s[2].width_mm, 508, 1e-9);
  EXPECT_NEAR(s[2].height_mm, 254, 1e-9);
  EXPECT_EQ(s[2].count, 1);
  EXPECT_EQ(s[3].name, "Letter");
}

TEST(ParseStock, BadEntriesNameTheEntryTheProblemAndTheFix) {
  struct Bad {
    const char* text;
    std::vector<const char*> phrases;
  };
  const std::vector<Bad> bad = {
      {"A4*0", {"'A4*0'", "whole number from 1", "A4*10"}},
      {"A4*1.5", {"'A4*1.5'", "'1.5'", "whole number"}},
      {"A4*-2", {"'-2'", "whole number"}},
      {"A4*", {"'A4*'", "whole number"}},
      {"A4*x", {"'x'", "leave the count out"}},
      {"*3", {"'*3'", "no size"}},
      {"A4,,A3", {"entry 2", "is empty", "600x400*2"}},
      {"A4,", {"entry 2", "is empty"}},
      {"", {"no stock"}},
      {"A4,B9*2", {"entry 2", "'B9*2'", "not a known preset", "A4, A3", "12x24in"}},
      {"600xabc*2", {"'600xabc*2'", "numbers"}},
      {"0x400", {"positive"}},
      {"5x5*2", {"at least 10 x 10 mm"}},
      {"old.svg*2", {"'old.svg*2'", "remnant file is one sheet", "*2"}},
      {"OLD.DXF * 3", {"remnant file is one sheet"}},
  };
  for (const Bad& b : bad) {
    SCOPED_TRACE(b.text);
    const Error e = error_of([&] { parse_stock(b.text); });
    EXPECT_EQ(e.code(), ExitCode::usage) << e.what();
    EXPECT_TRUE(contains(e.what(), "--sheets")) << e.what();
    for (const char* p : b.phrases) EXPECT_TRUE(contains(e.what(), p)) << "expected \"" << p << "\" in: " << e.what();
  }
}

TEST(ParseStock, TheSingleSheetOptionKeepsItsOwnMessages) {
  const Error e = error_of([] { parse_sheet_size("B9"); });
  EXPECT_EQ(e.code(), ExitCode::usage);
  EXPECT_TRUE(contains(e.what(), "--sheet B9:")) << e.what();
  EXPECT_TRUE(contains(e.what(), "preset")) << e.what();
}

/// A file in a fresh scratch folder of the test output.
std::string scratch_file(const std::string& name, const std::string& content) {
  const fs::path dir = fs::path(CRDBRD_TEST_OUTPUT_DIR) / "stock";
  fs::create_directories(dir);
  const fs::path path = dir / name;
  std::ofstream(path, std::ios::binary) << content;
  return path.string();
}

/// A 297 x 210 mm remnant with a 100 x 100 mm hole at (100, 50) (sheet frame, y up).
std::string remnant_svg() {
  return scratch_file("holed-a4.svg",
                      "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"297mm\" height=\"210mm\" "
                      "viewBox=\"0 0 297 210\"><rect x=\"0\" y=\"0\" width=\"297\" height=\"210\"/>"
                      "<rect x=\"100\" y=\"60\" width=\"100\" height=\"100\"/></svg>\n");
}

TEST(ParseStock, ARemnantFileIsOneSheetNamedByTheFile) {
  const std::vector<NestBin> s = parse_stock("A4*2, " + remnant_svg());
  ASSERT_EQ(s.size(), 2u);
  EXPECT_EQ(s[1].name, "holed-a4.svg");
  EXPECT_EQ(s[1].count, 1);
  EXPECT_NEAR(s[1].width_mm, 297, 1e-6);
  EXPECT_NEAR(s[1].height_mm, 210, 1e-6);
  EXPECT_EQ(s[1].keep_out.size(), 1u);
  const Error e = error_of([] { parse_stock("A4," + (fs::path(CRDBRD_TEST_OUTPUT_DIR) / "no-such-remnant.dxf").string()); });
  EXPECT_NE(e.code(), ExitCode::ok);
  EXPECT_TRUE(contains(e.what(), "no-such-remnant.dxf")) << e.what();
}

// ------------------------------------------------------------------------------------------------
// make_layout on stock

LayoutOptions stock_options(const std::string& stock, bool fit_test = false) {
  LayoutOptions o;
  o.stock = parse_stock(stock);
  o.rotations_deg = {0, 90, 180, 270};
  o.fit_test = fit_test;
  o.max_evaluations = 30;
  o.time_limit_s = 20;
  return o;
}

/// Every sheet has the size and name of a stock kind, no kind is used more often than its count,
/// every part is placed once and every path point lies inside its own sheet less the margin.
void expect_on_its_stock(const Layout& L, const LayoutOptions& o) {
  ASSERT_FALSE(L.sheets.empty());
  std::map<std::string, int> used;
  for (std::size_t i = 0; i < L.sheets.size(); ++i) {
    SCOPED_TRACE("sheet " + std::to_string(i + 1));
    const Sheet& s = L.sheets[i];
    const auto kind = std::find_if(o.stock.begin(), o.stock.end(), [&](const NestBin& b) { return b.name == s.stock_name; });
    ASSERT_NE(kind, o.stock.end()) << "sheet of unknown stock '" << s.stock_name << "'";
    EXPECT_DOUBLE_EQ(s.width_mm, kind->width_mm);
    EXPECT_DOUBLE_EQ(s.height_mm, kind->height_mm);
    ++used[s.stock_name];
    int outers = 0;
    for (const SheetPath& p : s.paths) {
      outers += p.operation == Operation::cut_outer;
      for (Vec2 q : p.line.points) {
        EXPECT_GE(q.x, o.margin_mm - kTol);
        EXPECT_GE(q.y, o.margin_mm - kTol);
        EXPECT_LE(q.x, s.width_mm - o.margin_mm + kTol);
        EXPECT_LE(q.y, s.height_mm - o.margin_mm + kTol);
      }
    }
    EXPECT_GT(outers, 0) << "an empty sheet";
  }
  for (const NestBin& b : o.stock)
    if (b.count != NestBin::kUnlimited) {
      EXPECT_LE(used[b.name], b.count) << b.name;
    }
  // One cut-outer per part, on the sheet its placement names.
  ASSERT_EQ(L.placements.size(), L.tiles.size());
  std::vector<int> outers_per_sheet(L.sheets.size(), 0), placed_per_sheet(L.sheets.size(), 0);
  for (const PlacedTile& pt : L.placements) {
    ASSERT_GE(pt.sheet, 0);
    ASSERT_LT(pt.sheet, static_cast<int>(L.sheets.size()));
    ++placed_per_sheet[static_cast<std::size_t>(pt.sheet)];
  }
  for (std::size_t i = 0; i < L.sheets.size(); ++i)
    for (const SheetPath& p : L.sheets[i].paths) outers_per_sheet[i] += p.operation == Operation::cut_outer;
  EXPECT_EQ(outers_per_sheet, placed_per_sheet);
  // The lower bound is a lower bound.
  EXPECT_GE(L.lower_bound_sheets, 1);
  EXPECT_LE(L.lower_bound_sheets, static_cast<int>(L.sheets.size()));
  const LayoutSummary s = summarize(L);
  EXPECT_GT(L.lower_bound_area_mm2, 0);
  EXPECT_LE(L.lower_bound_area_mm2, s.sheets_area_mm2 + 1e-6);
  EXPECT_GE(L.lower_bound_area_mm2, s.parts_area_mm2 - 1e-6);
  if (L.offcut.sheet >= 0) {
    ASSERT_LT(L.offcut.sheet, static_cast<int>(L.sheets.size()));
    const Sheet& sh = L.sheets[static_cast<std::size_t>(L.offcut.sheet)];
    EXPECT_GE(L.offcut.x_mm, -1e-6);
    EXPECT_GE(L.offcut.y_mm, -1e-6);
    EXPECT_LE(L.offcut.x_mm + L.offcut.width_mm, sh.width_mm + 1e-6);
    EXPECT_LE(L.offcut.y_mm + L.offcut.height_mm, sh.height_mm + 1e-6);
  }
}

class MixedStock : public ::testing::TestWithParam<const char*> {};

TEST_P(MixedStock, EverySheetIsItsStocksSizeAndCountsAreRespected) {
  if (test_support::data_file("elephant.off").empty()) GTEST_SKIP() << "set CRDBRD_TEST_DATA";
  const LayoutOptions o = stock_options(GetParam());
  const Layout L = make_layout(layout_test::planned_design("elephant.off"), o);
  expect_on_its_stock(L, o);
  // The summary counts the sheets per stock kind.
  const LayoutSummary s = summarize(L);
  int total = 0;
  for (const StockUse& u : s.stock_used) total += u.sheets;
  EXPECT_EQ(total, s.sheets);
}

// A4*1 first: one A4 is all the elephant needs. A5*1 first: one A5 is too small, so the layout
// takes A4 (or more A5 than given, which must not happen).
INSTANTIATE_TEST_SUITE_P(Elephant, MixedStock, ::testing::Values("A4*1,600x400*3", "A5*1,A4*3"));

bool inside(const std::vector<Vec2>& ring, Vec2 p) {
  bool in = false;
  for (std::size_t i = 0, j = ring.size() - 1; i < ring.size(); j = i++)
    if ((ring[i].y > p.y) != (ring[j].y > p.y) &&
        p.x < (ring[j].x - ring[i].x) * (p.y - ring[i].y) / (ring[j].y - ring[i].y) + ring[i].x)
      in = !in;
  return in;
}

TEST(MixedStock, PartsOnARemnantKeepOutOfItsHole) {
  if (test_support::data_file("elephant.off").empty()) GTEST_SKIP() << "set CRDBRD_TEST_DATA";
  // One A5 cannot hold the elephant's parts, the holed A4 can: the remnant is used.
  LayoutOptions o = stock_options(remnant_svg() + ",A5*1");
  o.time_limit_s = 4;  // the budget only bounds the search: any layout it returns must keep out
  const Layout L = make_layout(layout_test::planned_design("elephant.off"), o);
  int on_remnant = 0;
  for (const Sheet& s : L.sheets) {
    if (s.stock_name != "holed-a4.svg") continue;
    ++on_remnant;
    EXPECT_EQ(s.keep_out.size(), 1u);
    // The hole is 100..200 x 50..150 in the sheet frame: every part keeps the margin from it.
    // Outlines are sampled every 0.2 mm (distance is 1-Lipschitz: the samples miss at most 0.1 mm).
    auto distance_to_hole = [](Vec2 q) {
      const double dx = std::max({100 - q.x, 0.0, q.x - 200}), dy = std::max({50 - q.y, 0.0, q.y - 150});
      return std::hypot(dx, dy);
    };
    const std::vector<Vec2> hole = {{100, 50}, {200, 50}, {200, 150}, {100, 150}};
    for (const SheetPath& p : s.paths) {
      if (p.operation != Operation::cut_outer) continue;
      double nearest = 1e9;
      const auto& pts = p.line.points;
      for (std::size_t i = 0; i < pts.size(); ++i) {
        const Vec2 a = pts[i], b = pts[(i + 1) % pts.size()];
        const int steps = 1 + static_cast<int>(std::hypot(b.x - a.x, b.y - a.y) / 0.2);
        for (int k = 0; k <= steps; ++k) {
          const double t = double(k) / steps;
          nearest = std::min(nearest, distance_to_hole({a.x + t * (b.x - a.x), a.y + t * (b.y - a.y)}));
        }
      }
      EXPECT_GE(nearest, o.margin_mm - 0.1 - kTol) << "piece " << p.piece_id;
      for (Vec2 c : hole) EXPECT_FALSE(inside(pts, c)) << "piece " << p.piece_id << " covers the hole";
    }
  }
  EXPECT_EQ(on_remnant, 1);
  expect_on_its_stock(L, o);
}

TEST(MixedStock, TheFitTestPartsStayOnTheFirstSheetWhoseSizeIsItsStocks) {
  if (test_support::data_file("elephant.off").empty()) GTEST_SKIP() << "set CRDBRD_TEST_DATA";
  const LayoutOptions o = stock_options("A4*1,600x400*3", true);
  const Layout L = make_layout(layout_test::planned_design("elephant.off"), o);
  expect_on_its_stock(L, o);
  int fit_parts = 0;
  for (const PlacedTile& pt : L.placements)
    if (L.tiles[static_cast<std::size_t>(pt.tile)].piece_id <= 0) {
      ++fit_parts;
      EXPECT_EQ(pt.sheet, 0);
    }
  EXPECT_EQ(fit_parts, 3);
}

TEST(MixedStock, StepGroupsKeepEveryPartAndTheStock) {
  if (test_support::data_file("elephant.off").empty()) GTEST_SKIP() << "set CRDBRD_TEST_DATA";
  LayoutOptions o = stock_options("A4*2,A3");
  o.group_steps = true;
  const Layout L = make_layout(layout_test::planned_design("elephant.off"), o);
  expect_on_its_stock(L, o);
}

TEST(MixedStock, APartThatFitsNoStockNamesTheStockGiven) {
  if (test_support::data_file("elephant.off").empty()) GTEST_SKIP() << "set CRDBRD_TEST_DATA";
  const Error e = error_of([] { make_layout(layout_test::planned_design("elephant.off"), stock_options("60x60*4,50x70")); });
  EXPECT_EQ(e.code(), ExitCode::layout_failed) << e.what();
  for (const char* p : {"does not fit", "any stock given", "60x60 50.0 x 50.0 mm", "50x70 40.0 x 60.0 mm", "--sheets"})
    EXPECT_TRUE(contains(e.what(), p)) << "expected \"" << p << "\" in: " << e.what();
}

TEST(MixedStock, AMarginThatLeavesNothingOfAStockKindNamesIt) {
  if (test_support::data_file("elephant.off").empty()) GTEST_SKIP() << "set CRDBRD_TEST_DATA";
  LayoutOptions o = stock_options("A3,60x60*2");
  o.margin_mm = 30;
  const Error e = error_of([&] { make_layout(layout_test::planned_design("elephant.off"), o); });
  EXPECT_EQ(e.code(), ExitCode::usage) << e.what();
  for (const char* p : {"--margin 30.0", "60x60", "--sheets", "smaller margin"})
    EXPECT_TRUE(contains(e.what(), p)) << "expected \"" << p << "\" in: " << e.what();
}

TEST(SingleSheet, TheSheetOptionStillWorksAndNamesItsSheet) {
  if (test_support::data_file("elephant.off").empty()) GTEST_SKIP() << "set CRDBRD_TEST_DATA";
  const Layout& L = layout_test::real_layout("elephant.off", "A4", false);
  for (const Sheet& s : L.sheets) {
    EXPECT_EQ(s.stock_name, "A4");
    EXPECT_DOUBLE_EQ(s.width_mm, 297);
    EXPECT_DOUBLE_EQ(s.height_mm, 210);
  }
  const LayoutSummary s = summarize(L);
  ASSERT_EQ(s.stock_used.size(), 1u);
  EXPECT_EQ(s.stock_used[0].sheets, s.sheets);
  EXPECT_GE(L.lower_bound_sheets, 1);
  EXPECT_LE(L.lower_bound_sheets, s.sheets);
}

// ------------------------------------------------------------------------------------------------
// layout.json and summary.json

/// A layout by hand: a whole A4 and a remnant with a used corner, an offcut on the remnant.
Layout hand_layout() {
  Layout L;
  L.design_name = "hand.json";
  L.thickness_mm = 3;
  L.options.stock = parse_stock("A4*2,300x300");
  NestBin remnant;
  remnant.width_mm = 500;
  remnant.height_mm = 250.5;
  remnant.count = 1;
  remnant.name = "sheet-2.svg";
  remnant.keep_out.push_back({{{0, 0}, {200, 0}, {200, 100}, {0, 100}}, {{{10, 10}, {20, 10}, {20, 20}}}});
  remnant.keep_out.push_back({{{400, 200}, {500, 200}, {500, 250.5}}, {}});
  L.options.stock.push_back(remnant);
  auto add_sheet = [&](const NestBin& b) {
    Sheet s;
    s.width_mm = b.width_mm;
    s.height_mm = b.height_mm;
    s.stock_name = b.name;
    s.keep_out = b.keep_out;
    s.paths.push_back({Operation::cut_outer, 1, Polyline{{{20, 120}, {60, 120}, {60, 160}}, true}});
    s.parts_area_mm2 = 800;
    L.sheets.push_back(std::move(s));
  };
  add_sheet(L.options.stock[0]);
  add_sheet(L.options.stock[2]);
  L.lower_bound_sheets = 1;
  L.lower_bound_area_mm2 = 62370.4;
  L.offcut = {1, 250, 0, 250, 200};
  return L;
}

TEST(StockJson, LayoutJsonRoundTripsMixedStockRemnantsLowerBoundAndOffcut) {
  const Layout L = hand_layout();
  const std::string text = layout_to_json(L);
  const json j = json::parse(text);
  EXPECT_FALSE(j["options"].contains("sheet")) << "no one sheet size with a stock list";
  ASSERT_EQ(j["options"]["stock"].size(), 3u);
  EXPECT_EQ(j["options"]["stock"][0]["count"], 2);
  EXPECT_TRUE(j["options"]["stock"][1]["count"].is_null());
  EXPECT_EQ(j["sheets"][1]["stock"], "sheet-2.svg");
  EXPECT_EQ(j["sheets"][1]["keep_out"].size(), 2u);
  EXPECT_FALSE(j["sheets"][0].contains("keep_out"));
  EXPECT_EQ(j["offcut"]["sheet"], 2);  // 1-based as every sheet number in the file

  const Layout R = layout_from_json(text, "layout.json");
  ASSERT_EQ(R.options.stock.size(), L.options.stock.size());
  for (std::size_t i = 0; i < L.options.stock.size(); ++i) {
    SCOPED_TRACE(i);
    EXPECT_EQ(R.options.stock[i].name, L.options.stock[i].name);
    EXPECT_DOUBLE_EQ(R.options.stock[i].width_mm, L.options.stock[i].width_mm);
    EXPECT_DOUBLE_EQ(R.options.stock[i].height_mm, L.options.stock[i].height_mm);
    EXPECT_EQ(R.options.stock[i].count, L.options.stock[i].count);
    EXPECT_EQ(R.options.stock[i].keep_out.size(), L.options.stock[i].keep_out.size());
  }
  ASSERT_EQ(R.sheets.size(), 2u);
  for (std::size_t i = 0; i < 2; ++i) {
    SCOPED_TRACE(i);
    EXPECT_EQ(R.sheets[i].stock_name, L.sheets[i].stock_name);
    EXPECT_DOUBLE_EQ(R.sheets[i].width_mm, L.sheets[i].width_mm);
    EXPECT_DOUBLE_EQ(R.sheets[i].height_mm, L.sheets[i].height_mm);
    ASSERT_EQ(R.sheets[i].keep_out.size(), L.sheets[i].keep_out.size());
    for (std::size_t k = 0; k < L.sheets[i].keep_out.size(); ++k) {
      EXPECT_EQ(R.sheets[i].keep_out[k].outer, L.sheets[i].keep_out[k].outer);
      EXPECT_EQ(R.sheets[i].keep_out[k].holes, L.sheets[i].keep_out[k].holes);
    }
  }
  EXPECT_EQ(R.lower_bound_sheets, 1);
  EXPECT_NEAR(R.lower_bound_area_mm2, 62370.4, 0.05);
  EXPECT_EQ(R.offcut.sheet, 1);
  EXPECT_DOUBLE_EQ(R.offcut.x_mm, 250);
  EXPECT_DOUBLE_EQ(R.offcut.width_mm, 250);
  EXPECT_DOUBLE_EQ(R.offcut.height_mm, 200);
  // And once more: the same text.
  EXPECT_EQ(layout_to_json(R).substr(text.find("\"placements\"")), text.substr(text.find("\"placements\"")));
}

TEST(StockJson, ASingleSheetLayoutKeepsOptionsSheet) {
  Layout L;
  L.options.sheet = parse_sheet_size("A3");
  Sheet s;
  s.width_mm = 420;
  s.height_mm = 297;
  s.stock_name = "A3";
  L.sheets.push_back(s);
  const json j = json::parse(layout_to_json(L));
  EXPECT_EQ(j["options"]["sheet"]["name"], "A3");
  EXPECT_EQ(j["options"]["sheet"]["width"], 420);
  ASSERT_EQ(j["options"]["stock"].size(), 1u);
  EXPECT_TRUE(j["options"]["stock"][0]["count"].is_null());
  EXPECT_TRUE(j["offcut"].is_null());
  const Layout R = layout_from_json(j.dump(), "layout.json");
  EXPECT_TRUE(R.options.stock.empty()) << "read back as --sheet";
  EXPECT_EQ(R.options.sheet.name, "A3");
}

TEST(StockJson, AnOlderSingleSheetLayoutJsonStillLoads) {
  // As crdbrd wrote layout.json before stock lists: options.sheet, sheets without a stock name,
  // no lower bound, no offcut.
  const std::string old = R"({
    "format": "crdbrd.layout", "version": 1, "units": "mm",
    "coordinates": {"origin": "bottom-left corner of each sheet", "x": "right", "y": "up"},
    "design": "elephant.off", "thickness": 3,
    "options": {"sheet": {"name": "600x400", "width": 600, "height": 400}, "margin": 5, "spacing": 2,
                "rotations_deg": [0, 90, 180, 270], "nest_in_holes": true, "kerf": 0, "flare": 0,
                "labels": true, "fit_test": false},
    "placements": [],
    "sheets": [
      {"sheet": 1, "width": 600, "height": 400, "parts_area": 1600,
       "files": {"svg": "sheet-1.svg", "dxf": "sheet-1.dxf", "png": "sheet-1.png"},
       "paths": {"score": [], "cut-inner": [],
                 "cut-outer": [{"piece": 1, "closed": true, "points": [[10, 10], [50, 10], [50, 50], [10, 50]]}]}},
      {"sheet": 2, "width": 600, "height": 400, "parts_area": 0,
       "files": {"svg": "sheet-2.svg", "dxf": "sheet-2.dxf", "png": "sheet-2.png"},
       "paths": {"score": [], "cut-inner": [],
                 "cut-outer": [{"piece": 2, "closed": true, "points": [[10, 10], [50, 10], [50, 50]]}]}}
    ]})";
  const Layout L = layout_from_json(old, "old/layout.json");
  EXPECT_EQ(L.options.sheet.name, "600x400");
  EXPECT_DOUBLE_EQ(L.options.sheet.width_mm, 600);
  EXPECT_TRUE(L.options.stock.empty());
  ASSERT_EQ(L.sheets.size(), 2u);
  for (const Sheet& s : L.sheets) {
    EXPECT_EQ(s.stock_name, "600x400");
    EXPECT_TRUE(s.keep_out.empty());
    EXPECT_DOUBLE_EQ(s.width_mm, 600);
  }
  EXPECT_EQ(L.offcut.sheet, -1);
  EXPECT_EQ(L.lower_bound_sheets, 0);
  const LayoutSummary s = summarize(L);
  ASSERT_EQ(s.stock_used.size(), 1u);
  EXPECT_EQ(s.stock_used[0].sheets, 2);
}

TEST(StockJson, BadStockFieldsNameTheField) {
  json j = json::parse(layout_to_json(hand_layout()));
  auto message = [](const json& doc) {
    return std::string(error_of([&] { layout_from_json(doc.dump(), "job/layout.json"); }).what());
  };
  json bad = j;
  bad["options"]["stock"][0]["count"] = 0;
  EXPECT_TRUE(contains(message(bad), "options.stock[0].count")) << message(bad);
  bad = j;
  bad["sheets"][1]["keep_out"][0]["outer"] = json::array({json::array({1, 2})});
  EXPECT_TRUE(contains(message(bad), "sheets[1].keep_out[0].outer")) << message(bad);
  bad = j;
  bad["offcut"]["sheet"] = 7;
  EXPECT_TRUE(contains(message(bad), "offcut.sheet")) << message(bad);
  EXPECT_TRUE(contains(message(bad), "job/layout.json")) << message(bad);
}

TEST(StockJson, SummaryJsonHasTheLowerBoundTheOffcutAndTheStockUsed) {
  const Layout L = hand_layout();
  const json s = json::parse(summary_to_json(L, summarize(L)));
  EXPECT_EQ(s["lower_bound_sheets"], 1);
  EXPECT_EQ(s["lower_bound_area_mm2"].get<double>(), 62370);
  EXPECT_EQ(s["offcut"]["sheet"], 2);
  EXPECT_EQ(s["offcut"]["x"], 250);
  EXPECT_EQ(s["offcut"]["y"], 0);
  EXPECT_EQ(s["offcut"]["width"], 250);
  EXPECT_EQ(s["offcut"]["height"], 200);
  EXPECT_FALSE(s.contains("sheet")) << "sheets of two sizes have no one sheet";
  ASSERT_EQ(s["stock_used"].size(), 2u);
  EXPECT_EQ(s["stock_used"][0]["name"], "A4");
  EXPECT_EQ(s["stock_used"][0]["sheets"], 1);
  EXPECT_EQ(s["stock_used"][0]["remnant"], false);
  EXPECT_EQ(s["stock_used"][1]["name"], "sheet-2.svg");
  EXPECT_EQ(s["stock_used"][1]["remnant"], true);
  EXPECT_EQ(s["sheets_area_mm2"].get<double>(), std::round(297.0 * 210 + 500 * 250.5));
}

// ------------------------------------------------------------------------------------------------
// crdbrd layout --sheets

class CliStock : public cli_support::CliTest {
 protected:
  std::string job() const { return (dir_ / "job").string(); }
  cli_support::Result layout(const std::string& options) {
    return run("layout " + cli_support::shell_quote(elephant_design()) + " -o " + cli_support::shell_quote(job()) +
               " --nest-time 1 " + options);
  }
};

TEST_F(CliStock, LayoutPrintsTheSheetsUsedNextToTheLowerBound) {
  const cli_support::Result r = layout("--sheets 'A4*1,600x400*3'");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const json sum = json::parse(cli_support::slurp(fs::path(job()) / "summary.json"));
  const int lb = sum["lower_bound_sheets"];
  EXPECT_GE(lb, 1);
  EXPECT_LE(lb, sum["sheets"].get<int>());
  EXPECT_TRUE(contains(r.out, "lower bound " + std::to_string(lb) + " sheet")) << r.out;
  EXPECT_TRUE(contains(r.out, " m²")) << r.out;  // a choice of stock: the area bound too
  int used = 0;
  for (const json& u : sum["stock_used"]) {
    used += u["sheets"].get<int>();
    const int limit = u["name"] == "A4" ? 1 : 3;
    EXPECT_LE(u["sheets"].get<int>(), limit) << u.dump();
  }
  EXPECT_EQ(used, sum["sheets"].get<int>());
  const json lay = json::parse(cli_support::slurp(fs::path(job()) / "layout.json"));
  for (const json& s : lay["sheets"]) {
    const bool a4 = s["stock"] == "A4";
    EXPECT_TRUE(a4 || s["stock"] == "600x400") << s["stock"];
    EXPECT_EQ(s["width"].get<double>(), a4 ? 297 : 600);
    EXPECT_EQ(s["height"].get<double>(), a4 ? 210 : 400);
  }
  if (!sum["offcut"].is_null()) {
    EXPECT_TRUE(contains(r.out, "left on sheet " + std::to_string(sum["offcut"]["sheet"].get<int>()))) << r.out;
  }
}

TEST_F(CliStock, OneSheetSizeSaysItsSizeAndTheLowerBound) {
  const cli_support::Result r = layout("--sheet A4");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const json sum = json::parse(cli_support::slurp(fs::path(job()) / "summary.json"));
  const std::string expect = std::to_string(sum["sheets"].get<int>()) + " of A4 (297 x 210 mm), lower bound " +
                             std::to_string(sum["lower_bound_sheets"].get<int>()) + ",";
  EXPECT_TRUE(contains(r.out, expect)) << "expected \"" << expect << "\" in:\n" << r.out;
  EXPECT_EQ(sum["sheet"]["name"], "A4");
}

TEST_F(CliStock, SheetAndSheetsTogetherAreRefused) {
  const cli_support::Result r = layout("--sheet A3 --sheets 'A4*2'");
  expect_error(r, 2, "--sheet A3 and --sheets A4*2");
  EXPECT_FALSE(fs::exists(fs::path(job()) / "layout.json"));
  expect_error(layout("--sheets 'A4*0'"), 2, "whole number");
  expect_error(layout("--sheets 'A4,,A3'"), 2, "entry 2 is empty");
}

TEST_F(CliStock, TooLittleStockIsALayoutFailure) {
  const cli_support::Result r = layout("--sheets 'A5*1'");
  EXPECT_EQ(r.exit_code, 9) << r.out << r.err;  // ExitCode::layout_failed
  EXPECT_FALSE(fs::exists(fs::path(job()) / "layout.json"));
}

}  // namespace
