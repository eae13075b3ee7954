// The cut order: score first, everything inside a closed cut before it (a part nested in a hole
// before that hole), every path run exactly once, short travel, shared edges cut once. Checked
// with geometry written here, on hand-made sheets and on the real job.
#include <gtest/gtest.h>

#include <algorithm>
#include <random>
#include <set>

#include "crdbrd/device/toolpath.hpp"
#include "crdbrd/layout/job.hpp"
#include "device_support.hpp"

namespace {

using namespace crdbrd;
using namespace crdbrd::device;
using layout::Operation;

using device_test::square;
layout::SheetPath label(int piece, double x, double y) {
  return {Operation::score, piece, {{{x, y}, {x + 3, y + 4}, {x + 6, y}}, false}};
}

/// A part with a hole, a part nested in that hole (with a hole of its own), a plain part, labels.
layout::Sheet nested_sheet() {
  layout::Sheet s;
  s.width_mm = 300, s.height_mm = 200;
  s.paths = {label(1, 5, 5), label(2, 32, 32), label(3, 160, 10), square(Operation::cut_inner, 1, 20, 20, 80, 80),
             square(Operation::cut_inner, 2, 45, 45, 55, 55), square(Operation::cut_outer, 1, 0, 0, 100, 100),
             square(Operation::cut_outer, 2, 30, 30, 70, 70), square(Operation::cut_outer, 3, 150, 0, 200, 50)};
  return s;
}

bool inside(device_test::P p, const std::vector<Vec2>& ring) {
  bool in = false;
  for (std::size_t i = 0, j = ring.size() - 1; i < ring.size(); j = i++)
    if ((ring[i].y > p.y) != (ring[j].y > p.y) &&
        p.x < (ring[j].x - ring[i].x) * (p.y - ring[i].y) / (ring[j].y - ring[i].y) + ring[i].x)
      in = !in;
  return in;
}

/// Rules 1 and 2, checked on the output strokes only.
void expect_cut_order(const std::vector<Stroke>& strokes) {
  bool cutting = false;
  for (const Stroke& s : strokes) {
    if (s.operation != Operation::score) {
      cutting = true;
    } else {
      EXPECT_FALSE(cutting) << "a score path after a cut";
    }
  }
  for (std::size_t b = 0; b < strokes.size(); ++b) {
    if (!strokes[b].closed || strokes[b].operation == Operation::score) continue;
    for (std::size_t a = 0; a < strokes.size(); ++a) {
      if (a == b || strokes[a].operation == Operation::score) continue;
      const Vec2 q = strokes[a].points[strokes[a].points.size() / 2];
      if (inside({q.x, q.y}, strokes[b].points)) {
        EXPECT_LT(a, b) << "piece " << strokes[a].piece_id << "'s path inside piece " << strokes[b].piece_id
                        << "'s closed cut runs after it";
      }
    }
  }
}

/// Every path of the sheet is run exactly once (as a set of points; start and direction free).
void expect_each_path_once(const layout::Sheet& sheet, const std::vector<Stroke>& strokes) {
  auto key = [](std::vector<Vec2> pts, bool closed) {
    if (closed && pts.size() > 1 && pts.front() == pts.back()) pts.pop_back();
    std::vector<std::pair<double, double>> k;
    for (Vec2 p : pts) k.emplace_back(std::round(p.x * 1000), std::round(p.y * 1000));
    std::sort(k.begin(), k.end());
    return k;
  };
  std::multiset<std::vector<std::pair<double, double>>> want, got;
  for (const auto& p : sheet.paths) want.insert(key(p.line.points, p.line.closed));
  for (const auto& s : strokes) {
    if (s.closed) {
      EXPECT_EQ(s.points.front(), s.points.back()) << "a closed stroke ends where it starts";
    }
    got.insert(key(s.points, s.closed));
  }
  EXPECT_TRUE(want == got) << "paths lost, doubled or changed";
}

TEST(Toolpath, ScoreFirstAndInsidesBeforeTheirContour) {
  const layout::Sheet sheet = nested_sheet();
  for (bool optimize : {true, false}) {
    ToolpathOptions o;
    o.optimize = optimize;
    const SheetToolpath t = plan_toolpath(sheet, o);
    ASSERT_EQ(t.strokes.size(), sheet.paths.size());
    expect_cut_order(t.strokes);
    expect_each_path_once(sheet, t.strokes);
  }
  // The layout's own order cuts the big part's hole before the part nested in it: the kept
  // order must still move the nested part (its hole and contour) ahead of that hole.
  ToolpathOptions keep;
  keep.optimize = false;
  const SheetToolpath t = plan_toolpath(nested_sheet(), keep);
  auto index = [&](int piece, Operation op) {
    for (std::size_t i = 0; i < t.strokes.size(); ++i)
      if (t.strokes[i].piece_id == piece && t.strokes[i].operation == op) return static_cast<int>(i);
    return -1;
  };
  EXPECT_LT(index(2, Operation::cut_outer), index(1, Operation::cut_inner));
}

TEST(Toolpath, OptimizedTravelIsMuchShorterThanTheLayoutOrder) {
  layout::Sheet sheet;
  sheet.width_mm = 600, sheet.height_mm = 400;
  std::mt19937 rng(7);
  std::vector<std::pair<int, int>> cells;
  for (int i = 0; i < 10; ++i)
    for (int j = 0; j < 6; ++j) cells.emplace_back(i, j);
  std::shuffle(cells.begin(), cells.end(), rng);
  int id = 0;
  for (auto [i, j] : cells) {
    const double x = 10 + 55 * i, y = 10 + 60 * j;
    ++id;
    sheet.paths.push_back(label(id, x + 5, y + 5));
    sheet.paths.push_back(square(Operation::cut_inner, id, x + 15, y + 15, x + 30, y + 30));
    sheet.paths.push_back(square(Operation::cut_outer, id, x, y, x + 45, y + 45));
  }
  std::stable_sort(sheet.paths.begin(), sheet.paths.end(),
                   [](const auto& a, const auto& b) { return a.operation < b.operation; });
  ToolpathOptions keep;
  keep.optimize = false;
  const SheetToolpath naive = plan_toolpath(sheet, keep), best = plan_toolpath(sheet);
  expect_cut_order(best.strokes);
  expect_each_path_once(sheet, best.strokes);
  EXPECT_NEAR(best.travel_mm, travel_length_mm(best.strokes, {0, 0}), 1e-6);
  EXPECT_LT(best.travel_mm, 0.4 * naive.travel_mm) << best.travel_mm << " vs " << naive.travel_mm;
  EXPECT_NEAR(best.cut_mm, naive.cut_mm, 1e-6);
}

TEST(Toolpath, SharedEdgesAreCutOnce) {
  layout::Sheet sheet;
  sheet.width_mm = 100, sheet.height_mm = 100;
  sheet.paths = {square(Operation::cut_outer, 1, 0, 0, 10, 10), square(Operation::cut_outer, 2, 10, 0, 20, 10),
                 square(Operation::cut_outer, 3, 0, 10, 20, 20)};
  const SheetToolpath plain = plan_toolpath(sheet);
  EXPECT_NEAR(plain.cut_mm, 40 + 40 + 60, 1e-6);
  ToolpathOptions o;
  o.merge_shared_edges = true;
  const SheetToolpath merged = plan_toolpath(sheet, o);
  // Shared: x = 10 (10 mm) and y = 10 (20 mm): the union of the three outlines is 110 mm long.
  EXPECT_NEAR(merged.cut_mm, 110, 1e-6);
  EXPECT_GT(merged.merged_segments, 0);
  // The cuts still cover every edge of every part.
  std::vector<device_test::Seg> want, got;
  for (const auto& p : sheet.paths)
    for (std::size_t k = 0; k < 4; ++k) {
      const Vec2 a = p.line.points[k], b = p.line.points[(k + 1) % 4];
      want.push_back({{a.x, a.y}, {b.x, b.y}, "cut", 0});
    }
  for (const auto& s : merged.strokes)
    for (std::size_t k = 1; k < s.points.size(); ++k)
      got.push_back({{s.points[k - 1].x, s.points[k - 1].y}, {s.points[k].x, s.points[k].y}, "cut", 0});
  EXPECT_LT(device_test::deviation(want, got), 1e-6);
}

TEST(Toolpath, RealJobKeepsTheRulesAndShortensTravel) {
  const crdbrd::layout::Layout lay = crdbrd::layout::read_layout((device_test::real_job() / "layout.json").string());
  ASSERT_FALSE(lay.sheets.empty());
  for (const auto& sheet : lay.sheets) {
    const SheetToolpath best = plan_toolpath(sheet);
    ToolpathOptions keep;
    keep.optimize = false;
    const SheetToolpath naive = plan_toolpath(sheet, keep);
    expect_cut_order(best.strokes);
    expect_each_path_once(sheet, best.strokes);
    EXPECT_LT(best.travel_mm, naive.travel_mm);
    std::printf("real job sheet: %zu strokes, travel %.0f mm (layout order %.0f mm)\n", best.strokes.size(),
                best.travel_mm, naive.travel_mm);
  }
}

}  // namespace
