/// \file test_nester.cpp
/// crdbrd's nester (layout/nest.hpp) judged by the independent check (nesting_check.hpp): strip
/// packing on the 7 ESICUP instances with a small budget, sheet nesting of planner tile sets
/// (bunny00 and elephant at grid 4, planned here), parts in holes, and an item too large for the
/// sheet. The tests assert validity (no density or time targets: they print the figures), plus one
/// density floor that only a working overlap minimisation reaches, and its determinism.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <string>
#include <vector>

#include "crdbrd/layout/nest.hpp"
#include "crdbrd/planner/error.hpp"
#include "crdbrd/planner/mesh.hpp"
#include "crdbrd/planner/planner.hpp"
#include "esicup.hpp"
#include "nest_support.hpp"
#include "test_support.hpp"

namespace crdbrd::nesting {
namespace {

layout::NestOptions small_budget() {
  layout::NestOptions o;
  o.time_limit_s = 2;
  o.max_evaluations = 200;
  o.threads = 2;
  return o;
}

class EsicupStrip : public ::testing::TestWithParam<std::string> {};

TEST_P(EsicupStrip, NestStripPassesTheCheck) {
  const EsicupInstance inst = read_esicup(std::string(CRDBRD_ESICUP_DIR) + "/" + GetParam() + ".json");
  const std::vector<layout::NestItem> items = esicup_nest_items(inst);
  const layout::NestOptions o = small_budget();
  const layout::StripNestResult r = layout::nest_strip(items, inst.strip_height, o);
  // ESICUP coordinates reach a few thousand units: allow 1e-3 of a unit of grid rounding.
  const CheckReport report = check_strip(items, r, inst.strip_height, o, 1e-3);
  EXPECT_TRUE(report.ok()) << describe(report);
  EXPECT_EQ(static_cast<int>(r.placements.size()), inst.part_count());
  EXPECT_GE(r.length_mm, report.max_x_mm - 1e-3);
  std::printf("%-9s %3d parts: length %.3f, density %.2f %%, %ld evaluations\n", inst.name.c_str(),
              inst.part_count(), r.length_mm, 100 * inst.part_area() / (r.length_mm * inst.strip_height),
              r.evaluations);
}

INSTANTIATE_TEST_SUITE_P(Instances, EsicupStrip,
                         ::testing::Values("albano", "dagli", "jakobs1", "marques", "shirts", "swim",
                                           "trousers"));

// The overlap minimisation gets most of a strip budget: with 20,000 evaluations (about 2 s) it
// takes marques and jakobs1 from the low 80s of the bottom-left layouts to above 87 %, its layout
// passes the check, and it is the same on one thread and on two (its separation workers have their
// own seeds and the best of a pass is kept, whatever runs them).
TEST(EsicupStripOverlapMinimisation, DenserCheckedAndTheSameOnOneOrTwoThreads) {
  for (const char* name : {"marques", "jakobs1"}) {
    const EsicupInstance inst = read_esicup(std::string(CRDBRD_ESICUP_DIR) + "/" + name + ".json");
    const std::vector<layout::NestItem> items = esicup_nest_items(inst);
    layout::NestOptions o;
    o.time_limit_s = 600;  // the evaluations end it, not the clock
    o.max_evaluations = 20000;
    o.threads = 2;
    const layout::StripNestResult two = layout::nest_strip(items, inst.strip_height, o);
    o.threads = 1;
    const layout::StripNestResult one = layout::nest_strip(items, inst.strip_height, o);
    const CheckReport report = check_strip(items, two, inst.strip_height, o, 1e-3);
    EXPECT_TRUE(report.ok()) << name << ": " << describe(report);
    const double density = inst.part_area() / (two.length_mm * inst.strip_height);
    EXPECT_GT(density, 0.87) << name;
    EXPECT_EQ(one.length_mm, two.length_mm) << name;
    EXPECT_EQ(one.evaluations, two.evaluations) << name;
    ASSERT_EQ(one.placements.size(), two.placements.size());
    for (std::size_t i = 0; i < one.placements.size(); ++i) {
      EXPECT_EQ(one.placements[i].item, two.placements[i].item);
      EXPECT_EQ(one.placements[i].placement.rotation_deg, two.placements[i].placement.rotation_deg);
      EXPECT_EQ(one.placements[i].placement.translation_mm, two.placements[i].placement.translation_mm);
    }
    std::printf("%-9s overlap minimisation: density %.2f %%, %ld evaluations\n", name, 100 * density,
                two.evaluations);
  }
}

/// A planner design at grid 4, 200 mm, 3 mm board, or nothing without the test data.
std::optional<Design> design_of(const char* mesh_file) {
  const std::string path = test_support::data_file(mesh_file);
  if (path.empty()) return std::nullopt;
  MeshLoadOptions lo;
  lo.size_mm = 200;
  const Mesh mesh = load_mesh(path, lo);
  PlanOptions po;
  po.grid = {4, 4, 4};
  po.thickness_mm = 3;
  return plan(mesh, po).design;
}

constexpr double kSimplify_mm = 0.3;

class TileSet : public ::testing::TestWithParam<std::string> {};

TEST_P(TileSet, NestSheetsPassesTheCheck) {
  const std::optional<Design> design = design_of((GetParam() + ".off").c_str());
  if (!design) GTEST_SKIP() << "no test data (CRDBRD_TEST_DATA)";
  ASSERT_FALSE(design->pieces.empty());
  std::vector<layout::NestItem> items = design_nest_items(*design, {0, 90, 180, 270});
  // The planner's outlines have 100-400 vertices; the test nests them simplified (Douglas-Peucker,
  // kSimplify_mm; slits and holes survive) to keep the binary quick on 2 cores whatever the
  // nester's set-up costs. bench_nesting nests the full outlines.
  for (auto& item : items) item.shape = simplified(item.shape, kSimplify_mm);
  layout::NestOptions o = small_budget();
  o.margin_mm = 5;
  o.spacing_mm = 2;
  const layout::SheetNestResult r = layout::nest_sheets(items, 600, 400, o);
  const CheckReport report = check_sheets(items, r, 600, 400, o);
  EXPECT_TRUE(report.ok()) << describe(report);
  EXPECT_GE(r.sheet_count, 1);
  std::printf("%s: %zu pieces on %d sheet(s) of 600 x 400, utilisation %.1f %%, %ld evaluations\n",
              GetParam().c_str(), items.size(), r.sheet_count,
              100 * report.placed_area_mm2 / (r.sheet_count * 600.0 * 400.0), r.evaluations);
}

INSTANTIATE_TEST_SUITE_P(Meshes, TileSet, ::testing::Values("bunny00", "elephant"));

using test_support::rect;

TEST(Nester, SmallPartsGoIntoAHoleWithTheSpacing) {
  // A 300 mm frame with a 200 mm hole and sixteen 40 mm squares on a 320 mm sheet: the frame
  // fills the sheet, so the squares fit on sheet 0 only inside the hole (4 x 4 x 42 mm < 200).
  std::vector<layout::NestItem> items;
  Ring hole = rect(50, 50, 250, 250);
  std::reverse(hole.begin(), hole.end());
  items.push_back({{rect(0, 0, 300, 300), {hole}}, {0}});
  for (int k = 0; k < 16; ++k) items.push_back({{rect(0, 0, 40, 40), {}}, {0, 90}});
  layout::NestOptions o = small_budget();
  o.margin_mm = 5;
  o.spacing_mm = 2;
  const layout::SheetNestResult r = layout::nest_sheets(items, 320, 320, o);
  const CheckReport report = check_sheets(items, r, 320, 320, o);
  EXPECT_TRUE(report.ok()) << describe(report);
  EXPECT_EQ(r.sheet_count, 1) << "the squares should go into the frame's hole";
}

TEST(Nester, HolesUnusedWhenSwitchedOff) {
  std::vector<layout::NestItem> items;
  Ring hole = rect(50, 50, 250, 250);
  std::reverse(hole.begin(), hole.end());
  items.push_back({{rect(0, 0, 300, 300), {hole}}, {0}});
  for (int k = 0; k < 4; ++k) items.push_back({{rect(0, 0, 40, 40), {}}, {0}});
  layout::NestOptions o = small_budget();
  o.margin_mm = 5;
  o.spacing_mm = 2;
  o.use_holes = false;
  const layout::SheetNestResult r = layout::nest_sheets(items, 320, 320, o);
  const CheckReport report = check_sheets(items, r, 320, 320, o);
  EXPECT_TRUE(report.ok()) << describe(report);
  EXPECT_EQ(r.sheet_count, 2);
}

TEST(Nester, ItemTooLargeForTheSheetThrows) {
  const std::vector<layout::NestItem> items = {{{rect(0, 0, 700, 10), {}}, {0}}};
  EXPECT_THROW(layout::nest_sheets(items, 600, 400, small_budget()), Error);
}

}  // namespace
}  // namespace crdbrd::nesting
