// leftover-N.svg (layout/src/leftover.hpp): what is left of each sheet after a job, written by
// write_job as a remnant file. Read back with read_remnant, its free area must be the sheet's
// less the parts cut from it and less the sheet's earlier keep-out regions; a second job laid out
// on it must keep the margin from the first job's parts (judged by the independent check,
// tests/nesting/nesting_check.hpp, against the first job's outlines, not against the file).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "../../layout/src/leftover.hpp"  // private: the leftover region and its SVG
#include "crdbrd/layout/job.hpp"
#include "crdbrd/layout/layout.hpp"
#include "crdbrd/layout/remnant.hpp"
#include "crdbrd/layout/sheet.hpp"
#include "crdbrd/planner/error.hpp"
#include "nesting_check.hpp"
#include "real_job.hpp"
#include "test_support.hpp"

namespace {

using namespace crdbrd;
using namespace crdbrd::layout;
namespace fs = std::filesystem;

/// build/test-output/leftover/<name>/, emptied first.
fs::path scratch_dir(const std::string& name) {
  const fs::path dir = fs::path(CRDBRD_TEST_OUTPUT_DIR) / "leftover" / name;
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

std::string read_text(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

bool contains(const std::string& text, const std::string& phrase) { return text.find(phrase) != std::string::npos; }

/// The bin's free area: its rectangle less its keep-out regions (disjoint, as the reader makes them).
double free_area(const NestBin& bin) {
  double a = bin.width_mm * bin.height_mm;
  for (const PolygonWithHoles& k : bin.keep_out) a -= area(k);
  return a;
}

bool in_keep_out(const NestBin& bin, Vec2 p) {
  return std::any_of(bin.keep_out.begin(), bin.keep_out.end(), [&](const PolygonWithHoles& k) { return contains(k, p); });
}

Ring placed_ring(const Ring& ring, const Placement2& pl) {
  Ring out;
  for (Vec2 p : ring) out.push_back(pl.apply(p));
  return out;
}

/// The outer rings (sheet mm, from the tiles and placements, not from the sheet's paths) of the
/// parts on `sheet` that lie in no other part's outline (a part nested in another's hole leaves
/// with it: no hole of its own in the leftover).
std::vector<Ring> outer_rings(const Layout& L, int sheet) {
  std::vector<Ring> all;
  for (const PlacedTile& pt : L.placements)
    if (pt.sheet == sheet) all.push_back(placed_ring(L.tiles[static_cast<std::size_t>(pt.tile)].cut.outer, pt.placement));
  std::vector<Ring> out;
  for (std::size_t i = 0; i < all.size(); ++i) {
    bool nested = false;
    for (std::size_t j = 0; j < all.size() && !nested; ++j)
      nested = j != i && std::fabs(signed_area(all[j])) > std::fabs(signed_area(all[i])) &&
               contains(PolygonWithHoles{all[j], {}}, all[i].front());
    if (!nested) out.push_back(all[i]);
  }
  return out;
}

/// Points just inside a ring (its vertices moved 0.05 mm inward): a hole's boundary in the file is
/// rounded to 0.001 mm, so the ring's own vertices may fall either side of it.
std::vector<Vec2> inside_points(const Ring& ring) {
  std::vector<Vec2> out;
  for (const PolygonWithHoles& p : offset({PolygonWithHoles{ring, {}}}, -0.05))
    out.insert(out.end(), p.outer.begin(), p.outer.end());
  return out;
}

double rings_area(const std::vector<Ring>& rings) {
  double a = 0;
  for (const Ring& r : rings) a += std::fabs(signed_area(r));
  return a;
}

fs::path write_leftover(const Layout& L, int sheet, const fs::path& dir) {
  const fs::path p = dir / detail::leftover_file(sheet);
  std::ofstream(p, std::ios::binary) << detail::leftover_svg(L, sheet);
  return p;
}

SheetPath outer_path(int id, const Ring& ring) { return {Operation::cut_outer, id, Polyline{ring, true}}; }
Ring box(double x0, double y0, double x1, double y1) { return {{x0, y0}, {x1, y0}, {x1, y1}, {x0, y1}}; }

// ------------------------------------------------------------------------------------------------
// Real jobs

TEST(LeftoverJob, EverySheetLeavesItsRectangleLessItsPartsOneHolePerPart) {
  if (test_support::data_file("elephant.off").empty()) GTEST_SKIP() << "set CRDBRD_TEST_DATA";
  const Layout& L = layout_test::real_layout("elephant.off", "A4", false);
  const fs::path dir = scratch_dir("elephant-a4");
  write_job(L, layout_test::planned_design("elephant.off"), dir.string());
  ASSERT_FALSE(L.sheets.empty());
  for (int k = 0; k < static_cast<int>(L.sheets.size()); ++k) {
    SCOPED_TRACE("sheet " + std::to_string(k + 1));
    const Sheet& s = L.sheets[static_cast<std::size_t>(k)];
    const fs::path file = dir / ("leftover-" + std::to_string(k + 1) + ".svg");
    ASSERT_TRUE(fs::exists(file));
    const std::string text = read_text(file);
    EXPECT_TRUE(contains(text, "--sheets")) << "the file should say what it is for";
    EXPECT_TRUE(contains(text, "not for cutting"));
    EXPECT_FALSE(contains(text, "cut-outer")) << "the reader would take the page as the board";
    const NestBin bin = read_remnant(file.string());
    // The parts keep the margin from the edges: the board left is the whole rectangle, in the
    // sheet's own frame, with one hole per part and nothing outside its outline.
    EXPECT_NEAR(bin.width_mm, s.width_mm, 1e-3);
    EXPECT_NEAR(bin.height_mm, s.height_mm, 1e-3);
    const std::vector<Ring> parts = outer_rings(L, k);
    ASSERT_FALSE(parts.empty());
    EXPECT_EQ(bin.keep_out.size(), parts.size());
    for (const PolygonWithHoles& h : bin.keep_out) EXPECT_TRUE(h.holes.empty());
    const double expected = s.width_mm * s.height_mm - rings_area(parts);
    EXPECT_NEAR(free_area(bin), expected, 0.005 * expected);
    // Every part's outline (just inside it) is in a hole of the leftover; the midpoints of the
    // margins between the parts and the sheet's edge are not.
    for (const Ring& r : parts) {
      const std::vector<Vec2> inner = inside_points(r);
      ASSERT_FALSE(inner.empty());
      std::size_t in = 0;
      for (Vec2 p : inner) in += in_keep_out(bin, p);
      EXPECT_EQ(in, inner.size());
    }
    EXPECT_FALSE(in_keep_out(bin, {2.5, 2.5}));
    EXPECT_FALSE(in_keep_out(bin, {s.width_mm - 2.5, s.height_mm - 2.5}));
  }
  // No more leftover files than sheets.
  EXPECT_FALSE(fs::exists(dir / ("leftover-" + std::to_string(L.sheets.size() + 1) + ".svg")));
}

TEST(LeftoverJob, ASecondJobOnTheLeftoverKeepsTheMarginFromTheFirstJobsParts) {
  if (test_support::data_file("elephant.off").empty() || test_support::data_file("cow.off").empty())
    GTEST_SKIP() << "set CRDBRD_TEST_DATA";
  const Layout& first = layout_test::real_layout("elephant.off", "A4", false);
  const fs::path dir = scratch_dir("round-trip");
  write_job(first, layout_test::planned_design("elephant.off"), dir.string());
  // The last sheet has the most room left.
  const int k = static_cast<int>(first.sheets.size()) - 1;
  const Sheet& used = first.sheets[static_cast<std::size_t>(k)];
  NestBin remnant = read_remnant((dir / detail::leftover_file(k)).string());
  // Its frame is the sheet's (the board left is the whole rectangle): the first job's parts can
  // be compared with the second's without a shift.
  ASSERT_NEAR(remnant.width_mm, used.width_mm, 1e-3);
  ASSERT_NEAR(remnant.height_mm, used.height_mm, 1e-3);

  LayoutOptions o;
  o.stock = {remnant, parse_stock("600x400")[0]};  // the remnant (one) and as many large sheets as needed
  o.rotations_deg = {0, 90, 180, 270};
  o.max_evaluations = 30;
  o.time_limit_s = 20;
  const Layout second = make_layout(layout_test::planned_design("cow.off"), o);

  // The independent check, with the first job's parts on the remnant as the regions to keep out
  // of (their outlines from the first job's tiles, not from the leftover file).
  const std::vector<Ring> first_parts = outer_rings(first, k);
  nesting::CheckSpec spec;
  spec.margin_mm = o.margin_mm;
  spec.spacing_mm = o.spacing_mm;
  spec.tolerance_mm = 0.01;  // the file's 0.001 mm numbers, the nester's grid
  int on_remnant = 0;
  for (const Sheet& s : second.sheets) {
    nesting::CheckSheet cs{s.width_mm, s.height_mm, {}};
    if (s.stock_name == remnant.name) {
      for (const Ring& r : first_parts) cs.keep_out.push_back({r, {}});
      ++on_remnant;
    }
    spec.sheets.push_back(std::move(cs));
  }
  ASSERT_EQ(on_remnant, 1) << "the second job did not use the leftover: the test proves nothing";
  std::vector<PolygonWithHoles> shapes;
  for (const Tile& t : second.tiles) shapes.push_back(t.cut);
  std::vector<nesting::CheckPlacement> placements;
  int parts_on_remnant = 0;
  for (const PlacedTile& pt : second.placements) {
    placements.push_back({pt.tile, pt.sheet, pt.placement.rotation_deg, pt.placement.translation_mm});
    parts_on_remnant += second.sheets[static_cast<std::size_t>(pt.sheet)].stock_name == remnant.name;
  }
  EXPECT_GT(parts_on_remnant, 0);
  const nesting::CheckReport report = nesting::check_nesting(shapes, placements, spec);
  EXPECT_TRUE(report.ok()) << nesting::describe(report);
  EXPECT_GT(report.keep_out_checked, 0) << "no part came near the first job's parts: the check saw nothing";

  // The same check does see the first job's parts: placed on their own outlines they fail.
  nesting::CheckSpec self = spec;
  self.sheets = {nesting::CheckSheet{used.width_mm, used.height_mm, {}}};
  for (const Ring& r : first_parts) self.sheets[0].keep_out.push_back({r, {}});
  std::vector<PolygonWithHoles> first_shapes;
  std::vector<nesting::CheckPlacement> first_placements;
  for (const PlacedTile& pt : first.placements)
    if (pt.sheet == k) {
      first_placements.push_back({static_cast<int>(first_shapes.size()), 0, pt.placement.rotation_deg,
                                  pt.placement.translation_mm});
      first_shapes.push_back(first.tiles[static_cast<std::size_t>(pt.tile)].cut);
    }
  EXPECT_FALSE(nesting::check_nesting(first_shapes, first_placements, self).ok());

  // The second job's leftover of the remnant keeps both jobs' parts out.
  int r = 0;
  while (second.sheets[static_cast<std::size_t>(r)].stock_name != remnant.name) ++r;
  const NestBin again = read_remnant(write_leftover(second, r, dir).string());
  const double expected = used.width_mm * used.height_mm - rings_area(first_parts) - rings_area(outer_rings(second, r));
  EXPECT_NEAR(free_area(again), expected, 0.005 * expected);
  for (const Ring& ring : first_parts) EXPECT_TRUE(in_keep_out(again, inside_points(ring).front()));
  for (const Ring& ring : outer_rings(second, r)) EXPECT_TRUE(in_keep_out(again, inside_points(ring).front()));
}

TEST(LeftoverJob, AJobOnARemnantKeepsTheRemnantsEarlierHoles) {
  if (test_support::data_file("elephant.off").empty()) GTEST_SKIP() << "set CRDBRD_TEST_DATA";
  // A 297 x 210 mm remnant with a 100 x 100 mm hole at x 100..200, y 50..150 (sheet frame, y up).
  const fs::path dir = scratch_dir("holed-remnant");
  const fs::path holed = dir / "holed-a4.svg";
  std::ofstream(holed, std::ios::binary)
      << "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"297mm\" height=\"210mm\" viewBox=\"0 0 297 210\">"
         "<rect x=\"0\" y=\"0\" width=\"297\" height=\"210\"/><rect x=\"100\" y=\"60\" width=\"100\" height=\"100\"/></svg>\n";
  LayoutOptions o;
  o.stock = parse_stock(holed.string() + ",A5*1");  // one A5 cannot hold the elephant: the remnant is used
  o.rotations_deg = {0, 90, 180, 270};
  o.max_evaluations = 30;
  o.time_limit_s = 20;
  const Layout L = make_layout(layout_test::planned_design("elephant.off"), o);
  const fs::path job = dir / "job";
  write_job(L, layout_test::planned_design("elephant.off"), job.string());
  int on_remnant = 0;
  for (int k = 0; k < static_cast<int>(L.sheets.size()); ++k) {
    const Sheet& s = L.sheets[static_cast<std::size_t>(k)];
    if (s.stock_name != "holed-a4.svg") continue;
    ++on_remnant;
    ASSERT_EQ(s.keep_out.size(), 1u);
    const NestBin bin = read_remnant((job / detail::leftover_file(k)).string());
    EXPECT_TRUE(in_keep_out(bin, {150, 100})) << "the remnant's earlier hole is board again";
    EXPECT_TRUE(in_keep_out(bin, {101, 51}));
    EXPECT_TRUE(in_keep_out(bin, {199, 149}));
    const std::vector<Ring> parts = outer_rings(L, k);
    EXPECT_EQ(bin.keep_out.size(), parts.size() + 1);
    const double expected = s.width_mm * s.height_mm - 100 * 100 - rings_area(parts);
    EXPECT_NEAR(free_area(bin), expected, 0.005 * expected);
  }
  EXPECT_EQ(on_remnant, 1);
}

// ------------------------------------------------------------------------------------------------
// Hand-made sheets: exact figures

/// One 300 x 200 mm sheet of a layout made by hand (no tiles: the leftover reads the sheet's paths).
Layout hand_sheet() {
  Layout L;
  L.design_name = "hand";
  L.sheets.resize(1);
  L.sheets[0].width_mm = 300;
  L.sheets[0].height_mm = 200;
  L.sheets[0].stock_name = "hand.svg";
  return L;
}

TEST(LeftoverSheet, AnLShapedRemnantKeepsItsOutlineItsHoleAndLosesWholeParts) {
  Layout L = hand_sheet();
  Sheet& s = L.sheets[0];
  // The board is an L (the top right 180 x 120 mm is not there) with a 20 x 20 mm hole.
  const Ring ell = {{0, 0}, {300, 0}, {300, 80}, {120, 80}, {120, 200}, {0, 200}};
  s.keep_out.push_back({box(0, 0, 300, 200), {Ring(ell.rbegin(), ell.rend())}});
  s.keep_out.push_back({box(20, 20, 40, 40), {}});
  // Part A with a hole, part C cut from A's hole, part B: A and C leave as one hole, B as another.
  s.paths.push_back({Operation::cut_inner, 1, Polyline{box(170, 20, 230, 50), true}});
  s.paths.push_back({Operation::score, 1, Polyline{{{175, 22}, {180, 22}}, false}});
  s.paths.push_back(outer_path(3, box(180, 25, 220, 45)));
  s.paths.push_back(outer_path(1, box(150, 10, 250, 60)));
  s.paths.push_back(outer_path(2, box(10, 100, 60, 150)));

  const Region free = detail::leftover_region(L, 0);
  ASSERT_EQ(free.size(), 1u);
  EXPECT_NEAR(area(free), 300 * 80 + 120 * 120 - 400 - 5000 - 2500, 1e-3);

  const fs::path dir = scratch_dir("ell");
  const std::string text = detail::leftover_svg(L, 0);
  EXPECT_FALSE(contains(text, "pieces"));
  const NestBin bin = read_remnant(write_leftover(L, 0, dir).string());
  EXPECT_NEAR(bin.width_mm, 300, 1e-6);
  EXPECT_NEAR(bin.height_mm, 200, 1e-6);
  // The outside of the L, the hole, A and B.
  EXPECT_EQ(bin.keep_out.size(), 4u);
  EXPECT_NEAR(free_area(bin), 300 * 80 + 120 * 120 - 400 - 5000 - 2500, 1e-2);
  EXPECT_TRUE(in_keep_out(bin, {250, 150}));  // outside the L
  EXPECT_TRUE(in_keep_out(bin, {30, 30}));    // the remnant's hole
  EXPECT_TRUE(in_keep_out(bin, {200, 35}));   // C, in A's hole
  EXPECT_TRUE(in_keep_out(bin, {175, 55}));   // A
  EXPECT_TRUE(in_keep_out(bin, {30, 120}));   // B
  EXPECT_FALSE(in_keep_out(bin, {100, 40}));
  EXPECT_FALSE(in_keep_out(bin, {60, 180}));
}

TEST(LeftoverSheet, ASheetCutInTwoKeepsTheLargerPieceAndSaysSo) {
  Layout L = hand_sheet();
  Sheet& s = L.sheets[0];
  s.keep_out.push_back({box(100, 0, 120, 200), {}});  // a strip across the whole sheet
  s.paths.push_back(outer_path(1, box(200, 50, 250, 100)));
  const Region free = detail::leftover_region(L, 0);
  ASSERT_EQ(free.size(), 2u);
  EXPECT_NEAR(area(free[0]), 180 * 200 - 2500, 1e-3);
  EXPECT_NEAR(area(free[1]), 100 * 200, 1e-3);
  const std::string text = detail::leftover_svg(L, 0);
  EXPECT_TRUE(contains(text, "2 pieces")) << text;
  EXPECT_TRUE(contains(text, "largest"));
  const NestBin bin = read_remnant(write_leftover(L, 0, scratch_dir("cut-in-two")).string());
  // The remnant's frame is the piece's box: x 120..300 of the sheet.
  EXPECT_NEAR(bin.width_mm, 180, 1e-6);
  EXPECT_NEAR(bin.height_mm, 200, 1e-6);
  ASSERT_EQ(bin.keep_out.size(), 1u);
  EXPECT_TRUE(in_keep_out(bin, {225 - 120, 75}));
  EXPECT_NEAR(free_area(bin), 180 * 200 - 2500, 1e-2);
}

TEST(LeftoverSheet, TheKerfBeyondTheCutPathIsGoneToo) {
  Layout L = hand_sheet();
  L.options.tile.kerf_mm = 1;
  L.sheets[0].paths.push_back(outer_path(1, box(100, 50, 150, 100)));
  const NestBin bin = read_remnant(write_leftover(L, 0, scratch_dir("kerf")).string());
  EXPECT_NEAR(free_area(bin), 300 * 200 - 51 * 51, 1e-2);  // mitred: 0.5 mm all round
}

TEST(LeftoverSheet, NothingLeftWritesNoBoardAndTheReaderSaysSo) {
  Layout L = hand_sheet();
  L.sheets[0].keep_out.push_back({box(0, 0, 300, 200), {}});
  EXPECT_TRUE(detail::leftover_region(L, 0).empty());
  const fs::path p = write_leftover(L, 0, scratch_dir("nothing"));
  EXPECT_TRUE(contains(read_text(p), "Nothing is left"));
  try {
    read_remnant(p.string());
    ADD_FAILURE() << "read_remnant read a leftover with no board";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ExitCode::bad_format) << e.what();
  }
}

}  // namespace
