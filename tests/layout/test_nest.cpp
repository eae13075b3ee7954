// Tests of the nester (crdbrd/layout/nest.hpp): exact fits, interlocking concave parts, parts in
// holes, errors, spacing and margin, determinism, and ESICUP instances with a small budget.
#include <gtest/gtest.h>
#include <polyclipping/clipper.hpp>

#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "crdbrd/layout/nest.hpp"
#include "crdbrd/planner/error.hpp"
#include "test_support.hpp"

using namespace crdbrd;
using namespace crdbrd::layout;

namespace {

constexpr double kScale = 1e4;  // 0.1 micrometre grid for the checks
constexpr double kTol = 1e-3;  // mm: what the checks forgive (the nester's tolerance: 4 grid units,
                               // 4e-4 mm on sheets; coarser on a long strip of large parts)

using test_support::rect;

NestItem item(Ring outer, std::vector<double> rotations = {0}, std::vector<Ring> holes = {}) {
  NestItem it;
  it.shape.outer = std::move(outer);
  it.shape.holes = std::move(holes);
  it.rotations_deg = std::move(rotations);
  return it;
}

ClipperLib::Paths to_paths(const PolygonWithHoles& p) {
  ClipperLib::Paths out;
  auto conv = [](const Ring& r, bool outer) {
    ClipperLib::Path q;
    for (Vec2 v : r) q.push_back({ClipperLib::cInt(std::llround(v.x * kScale)), ClipperLib::cInt(std::llround(v.y * kScale))});
    if (ClipperLib::Orientation(q) != outer) std::reverse(q.begin(), q.end());
    return q;
  };
  out.push_back(conv(p.outer, true));
  for (const Ring& h : p.holes) out.push_back(conv(h, false));
  return out;
}

ClipperLib::Paths grown(const ClipperLib::Paths& p, double delta_mm) {
  ClipperLib::ClipperOffset co;
  co.AddPaths(p, ClipperLib::jtRound, ClipperLib::etClosedPolygon);
  co.ArcTolerance = 0.25;
  ClipperLib::Paths out;
  co.Execute(out, delta_mm * kScale);
  return out;
}

double overlap_area(const ClipperLib::Paths& a, const ClipperLib::Paths& b) {
  ClipperLib::Clipper c;
  c.AddPaths(a, ClipperLib::ptSubject, true);
  c.AddPaths(b, ClipperLib::ptClip, true);
  ClipperLib::Paths s;
  c.Execute(ClipperLib::ctIntersection, s, ClipperLib::pftNonZero, ClipperLib::pftNonZero);
  double area = 0;
  for (const auto& q : s) area += ClipperLib::Area(q);
  return area / kScale / kScale;
}

// Euclidean distance between two segments (0 if they cross).
double seg_point(Vec2 p, Vec2 a, Vec2 b) {
  const Vec2 d = b - a;
  const double l2 = dot(d, d);
  const double t = l2 > 0 ? std::clamp(dot(p - a, d) / l2, 0.0, 1.0) : 0.0;
  return norm(p - (a + t * d));
}
double seg_seg(Vec2 a, Vec2 b, Vec2 c, Vec2 d) {
  const double d1 = cross(b - a, c - a), d2 = cross(b - a, d - a);
  const double d3 = cross(d - c, a - c), d4 = cross(d - c, b - c);
  if (((d1 > 0 && d2 < 0) || (d1 < 0 && d2 > 0)) && ((d3 > 0 && d4 < 0) || (d3 < 0 && d4 > 0))) return 0;
  return std::min({seg_point(a, c, d), seg_point(b, c, d), seg_point(c, a, b), seg_point(d, a, b)});
}
std::vector<Ring> rings(const PolygonWithHoles& p) {
  std::vector<Ring> r{p.outer};
  r.insert(r.end(), p.holes.begin(), p.holes.end());
  return r;
}
// Distance between the boundaries of two polygons (with holes).
double boundary_distance(const PolygonWithHoles& a, const PolygonWithHoles& b) {
  double best = 1e300;
  for (const Ring& ra : rings(a))
    for (const Ring& rb : rings(b))
      for (std::size_t i = 0; i < ra.size(); ++i)
        for (std::size_t j = 0; j < rb.size(); ++j)
          best = std::min(best, seg_seg(ra[i], ra[(i + 1) % ra.size()], rb[j], rb[(j + 1) % rb.size()]));
  return best;
}

struct Check {
  int sheets = 0;
};

// Every item exactly once; inside its sheet with the margin; no overlap deeper than kTol; and,
// with spacing > 0, boundaries at least spacing apart and neither inside the other's material.
void check_layout(const std::vector<NestItem>& items, const std::vector<NestPlacement>& placements,
                  double width, double height, const NestOptions& opt, bool explicit_distance = false,
                  double tol = kTol) {
  ASSERT_EQ(placements.size(), items.size());
  std::vector<int> seen(items.size(), 0);
  for (const NestPlacement& p : placements) {
    ASSERT_GE(p.item, 0);
    ASSERT_LT(p.item, int(items.size()));
    ++seen[p.item];
  }
  for (int s : seen) EXPECT_EQ(s, 1);
  std::vector<PolygonWithHoles> shapes;
  std::vector<ClipperLib::Paths> shrunk;
  for (const NestPlacement& p : placements) {
    shapes.push_back(placed(items[p.item].shape, p.placement));
    for (Vec2 v : shapes.back().outer) {
      EXPECT_GE(v.x, opt.margin_mm - tol) << "item " << p.item;
      EXPECT_GE(v.y, opt.margin_mm - tol) << "item " << p.item;
      if (width > 0) {
        EXPECT_LE(v.x, width - opt.margin_mm + tol) << "item " << p.item;
      }
      EXPECT_LE(v.y, height - opt.margin_mm + tol) << "item " << p.item;
    }
    // Grown by (spacing - tol) / 2 each, two parts must not overlap at all.
    shrunk.push_back(grown(to_paths(shapes.back()), (opt.spacing_mm - tol) / 2));
  }
  for (std::size_t a = 0; a < placements.size(); ++a)
    for (std::size_t b = a + 1; b < placements.size(); ++b) {
      if (placements[a].sheet != placements[b].sheet) continue;
      EXPECT_LE(overlap_area(shrunk[a], shrunk[b]), 0.0)
          << "items " << placements[a].item << " and " << placements[b].item << " overlap";
      if (explicit_distance && opt.spacing_mm > 0) {
        EXPECT_GE(boundary_distance(shapes[a], shapes[b]), opt.spacing_mm - tol)
            << "items " << placements[a].item << " and " << placements[b].item;
      }
    }
}

NestOptions quick(long evaluations = 60) {
  NestOptions o;
  o.max_evaluations = evaluations;
  o.time_limit_s = 30;
  o.threads = 2;
  return o;
}

// A board tile: a w x h rectangle with `slits` slit notches of 3 mm from the top edge.
Ring slit_tile(double w, double h, int slits, double depth) {
  Ring r{{0, 0}, {w, 0}, {w, h}};
  for (int k = slits; k >= 1; --k) {
    const double x = w * k / (slits + 1);
    r.push_back({x + 1.5, h});
    r.push_back({x + 1.5, h - depth});
    r.push_back({x - 1.5, h - depth});
    r.push_back({x - 1.5, h});
  }
  r.push_back({0, h});
  return r;
}

std::vector<NestItem> read_esicup(const std::string& name, double& strip_height) {
  std::ifstream in(std::string(CRDBRD_ESICUP_DIR) + "/" + name + ".json");
  nlohmann::json j;
  in >> j;
  strip_height = j["strip_height"].get<double>();
  std::vector<NestItem> items;
  for (const auto& it : j["items"]) {
    NestItem ni;
    for (const auto& p : it["shape"]["data"]) ni.shape.outer.push_back({p[0].get<double>(), p[1].get<double>()});
    if (ni.shape.outer.front() == ni.shape.outer.back()) ni.shape.outer.pop_back();
    for (const auto& r : it["allowed_orientations"]) ni.rotations_deg.push_back(r.get<double>());
    for (int k = 0; k < it["demand"].get<int>(); ++k) items.push_back(ni);
  }
  return items;
}

}  // namespace

TEST(Nest, RectanglesExactlyFillASheet) {
  // 100 x 60 cut into 6 rectangles of different sizes: only an exact fill puts them on one sheet.
  const std::vector<NestItem> items{item(rect(0, 0, 60, 40), {0, 90}), item(rect(0, 0, 40, 40), {0, 90}),
                                    item(rect(0, 0, 60, 20), {0, 90}), item(rect(0, 0, 40, 10), {0, 90}),
                                    item(rect(0, 0, 40, 10), {0, 90})};
  const auto r = nest_sheets(items, 100, 60, quick(200));
  EXPECT_EQ(r.sheet_count, 1);
  check_layout(items, r.placements, 100, 60, quick());
}

TEST(Nest, LShapesInterlock) {
  // Two L frames that only fit one 100 x 60 sheet together, and a bar that fills what is left.
  const Ring l1{{0, 0}, {80, 0}, {80, 20}, {20, 20}, {20, 60}, {0, 60}};
  const std::vector<NestItem> items{item(l1, {0, 180}), item(l1, {0, 180}), item(rect(0, 0, 60, 20), {0, 90})};
  const auto r = nest_sheets(items, 100, 60, quick(100));
  EXPECT_EQ(r.sheet_count, 1);
  check_layout(items, r.placements, 100, 60, quick());
}

TEST(Nest, CombsInterlockTeethIntoSlots) {
  // Two combs whose 10 mm teeth go exactly into each other's 10 mm slots: together 100 x 70.
  Ring comb{{0, 0}, {100, 0}, {100, 10}};
  for (int k = 4; k >= 0; --k) {
    const double x = 20.0 * k;
    comb.push_back({x + 10, 10});
    comb.push_back({x + 10, 60});
    comb.push_back({x, 60});
    comb.push_back({x, 10});
  }
  comb.pop_back();  // (0, 10) lies on the edge (0, 60) -> (0, 0)
  const std::vector<NestItem> items{item(comb, {0, 180}), item(comb, {0, 180})};
  const auto r = nest_sheets(items, 100, 70, quick(20));
  EXPECT_EQ(r.sheet_count, 1);
  check_layout(items, r.placements, 100, 70, quick());
}

TEST(Nest, SmallPartGoesIntoAHole) {
  const std::vector<NestItem> items{item(rect(0, 0, 100, 100), {0}, {rect(20, 20, 80, 80)}),
                                    item(rect(0, 0, 55, 50), {0, 90})};
  NestOptions opt = quick(20);
  opt.spacing_mm = 2;
  const auto r = nest_sheets(items, 100, 100, opt);
  EXPECT_EQ(r.sheet_count, 1);
  check_layout(items, r.placements, 100, 100, opt, true);
  opt.use_holes = false;
  EXPECT_EQ(nest_sheets(items, 100, 100, opt).sheet_count, 2);
}

TEST(Nest, BigPartInHoleAfterSmallOnePlacedFirst) {
  // The frame has less area than the block: area order places the block first (in a corner),
  // where the frame cannot go around it; the search must find the order frame-then-block.
  const std::vector<NestItem> items{item(rect(0, 0, 100, 100), {0}, {rect(5, 5, 95, 95)}),
                                    item(rect(0, 0, 80, 80), {0})};
  const auto r = nest_sheets(items, 100, 100, quick(10));
  EXPECT_EQ(r.sheet_count, 1);
  check_layout(items, r.placements, 100, 100, quick());
}

TEST(Nest, PartTooLargeIsAnError) {
  const std::vector<NestItem> items{item(rect(0, 0, 50, 50)), item(rect(0, 0, 700, 30), {0, 90})};
  try {
    nest_sheets(items, 600, 400, quick(10));
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ExitCode::layout_failed);
    const std::string m = e.what();
    EXPECT_NE(m.find("part 1"), std::string::npos) << m;
    EXPECT_NE(m.find("700.0 x 30.0"), std::string::npos) << m;
    EXPECT_NE(m.find("600.0 x 400.0"), std::string::npos) << m;
  }
  // Fits only when rotated: fine.
  const std::vector<NestItem> tall{item(rect(0, 0, 30, 500), {0, 90})};
  EXPECT_EQ(nest_sheets(tall, 600, 400, quick(5)).sheet_count, 1);
  // The margin counts.
  NestOptions opt = quick(5);
  opt.margin_mm = 10;
  const std::vector<NestItem> wide{item(rect(0, 0, 590, 30))};
  EXPECT_THROW(nest_sheets(wide, 600, 400, opt), Error);
  EXPECT_THROW(nest_strip(std::vector<NestItem>{item(rect(0, 0, 30, 390))}, 400, opt), Error);
}

TEST(Nest, SpacingAndMarginHeldForSlitTiles) {
  std::vector<NestItem> items;
  for (int k = 0; k < 14; ++k) {
    const double w = 40 + 11 * (k % 5), h = 25 + 9 * (k % 4);
    items.push_back(item(slit_tile(w, h, 1 + k % 3, h * 0.6), {0, 90, 180, 270}));
  }
  items.push_back(item(rect(0, 0, 90, 70), {0, 90}, {rect(10, 10, 80, 60)}));
  NestOptions opt = quick(40);
  opt.spacing_mm = 3;
  opt.margin_mm = 5;
  const auto r = nest_sheets(items, 200, 150, opt);
  EXPECT_GE(r.sheet_count, 1);
  check_layout(items, r.placements, 200, 150, opt, true);
  for (const auto& p : r.placements) {
    EXPECT_GE(p.sheet, 0);
    EXPECT_LT(p.sheet, r.sheet_count);
  }
}

TEST(Nest, DeterministicWhateverTheThreadCount) {
  double h = 0;
  const auto items = read_esicup("jakobs1", h);
  NestOptions opt = quick(48);
  opt.seed = 7;
  opt.threads = 1;
  const auto a = nest_strip(items, h, opt);
  opt.threads = 2;
  const auto b = nest_strip(items, h, opt);
  ASSERT_EQ(a.placements.size(), b.placements.size());
  EXPECT_EQ(a.length_mm, b.length_mm);
  EXPECT_EQ(a.evaluations, b.evaluations);
  for (std::size_t i = 0; i < a.placements.size(); ++i) {
    EXPECT_EQ(a.placements[i].item, b.placements[i].item);
    EXPECT_EQ(a.placements[i].placement.rotation_deg, b.placements[i].placement.rotation_deg);
    EXPECT_EQ(a.placements[i].placement.translation_mm, b.placements[i].placement.translation_mm);
  }
  // Sheets too.
  std::vector<NestItem> tiles;
  for (int k = 0; k < 10; ++k) tiles.push_back(item(slit_tile(60 + 7 * k, 40, 2, 20), {0, 90, 180, 270}));
  opt.threads = 1;
  const auto c = nest_sheets(tiles, 200, 150, opt);
  opt.threads = 2;
  const auto d = nest_sheets(tiles, 200, 150, opt);
  EXPECT_EQ(c.sheet_count, d.sheet_count);
  for (std::size_t i = 0; i < c.placements.size(); ++i)
    EXPECT_EQ(c.placements[i].placement.translation_mm, d.placements[i].placement.translation_mm);
}

TEST(Nest, EsicupStripSmallBudget) {
  // Real concave parts, quick budget: a valid strip and a reasonable density.
  for (const char* name : {"albano", "jakobs1", "dagli"}) {
    double h = 0;
    const auto items = read_esicup(name, h);
    const auto r = nest_strip(items, h, quick(40));
    double total = 0, right = 0;
    for (const auto& it : items) total += area(it.shape);
    for (const auto& p : r.placements)
      for (Vec2 v : placed(items[p.item].shape, p.placement).outer) right = std::max(right, v.x);
    EXPECT_NEAR(right, r.length_mm, 1e-6) << name;
    const double density = total / (r.length_mm * h);
    EXPECT_GT(density, 0.74) << name;
    check_layout(items, r.placements, 0, h, quick(), false, std::max(kTol, 2e-5 * h));
  }
}

TEST(Nest, PlacedAppliesRotationThenTranslation) {
  PolygonWithHoles p{rect(0, 0, 2, 1), {rect(0.5, 0.25, 1, 0.75)}};
  const auto q = placed(p, Placement2{90, {10, 0}});
  EXPECT_NEAR(q.outer[1].x, 10, 1e-12);
  EXPECT_NEAR(q.outer[1].y, 2, 1e-12);
  ASSERT_EQ(q.holes.size(), 1u);
}
