// Tests of tiles (layout/include/crdbrd/layout/tile.hpp): kerf compensation and slit mouth
// flares measured on the output geometry, degenerate pieces, the fit-test parts, and labels
// placed inside the material (clear of every edge and slit) on designs planned in-test from the
// elephant and the bunny at --grid 4.
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <map>
#include <string>
#include <vector>

#include "crdbrd/layout/tile.hpp"
#include "crdbrd/planner/error.hpp"
#include "crdbrd/planner/mesh.hpp"
#include "crdbrd/planner/planner.hpp"
#include "crdbrd/planner/polygon.hpp"
#include "test_support.hpp"

namespace crdbrd::layout {
namespace {

using namespace test_support;

Region region_of(const PolygonWithHoles& p) { return {p}; }

/// A design planned in-test from a test-data mesh at 200 mm, --grid 4 (cached).
const Design& planned(const char* mesh);

double perimeter(const PolygonWithHoles& p) {
  auto ring = [](const Ring& r) {
    double l = 0;
    for (std::size_t i = 0, j = r.size() - 1; i < r.size(); j = i++) l += norm(r[i] - r[j]);
    return l;
  };
  double l = ring(p.outer);
  for (const auto& h : p.holes) l += ring(h);
  return l;
}

struct Extent {
  double x0 = 1e300, x1 = -1e300, y0 = 1e300, y1 = -1e300;
};
Extent extent(const PolygonWithHoles& p) {
  Extent e;
  for (Vec2 v : p.outer) e.x0 = std::min(e.x0, v.x), e.x1 = std::max(e.x1, v.x), e.y0 = std::min(e.y0, v.y), e.y1 = std::max(e.y1, v.y);
  return e;
}

/// The width of the gap around x = x_mid on the horizontal line at height y (the empty interval
/// between the material intervals either side of x_mid); -1 if the line has material at x_mid.
double gap_at(const PolygonWithHoles& p, double y, double x_mid) {
  const auto ivs = line_intervals(region_of(p), {-1000, y}, {1, 0});
  double left = -1e300, right = 1e300;
  for (auto [a, b] : ivs) {
    const double xa = a - 1000, xb = b - 1000;
    if (xa <= x_mid && x_mid <= xb) return -1;
    if (xb < x_mid) left = std::max(left, xb);
    if (xa > x_mid) right = std::min(right, xa);
  }
  return right - left;
}

/// 100 x 50 mm with a slit of width 3 from the top edge's middle down to half the height.
Piece slit_piece(double width = 3.0) {
  Piece p;
  p.id = 7;
  p.step = 2;
  const double h = width / 2;
  p.outline = {{0, 0}, {100, 0}, {100, 50}, {50 + h, 50}, {50 + h, 25}, {50 - h, 25}, {50 - h, 50}, {0, 50}};
  p.slits.push_back({3, {50, 50}, {50, 25}, width});
  return p;
}

Design design_of(std::vector<Piece> pieces) {
  Design d;
  d.thickness_mm = 3;
  d.pieces = std::move(pieces);
  return d;
}

TileOptions plain(double kerf = 0, double flare = 0) {
  TileOptions o;
  o.kerf_mm = kerf;
  o.flare_mm = flare;
  o.labels = false;
  return o;
}

// ------------------------------------------------------------------------------------------------
// Kerf

TEST(Tiles, ZeroKerfCutsTheMaterial) {
  const auto tiles = make_tiles(design_of({slit_piece()}), plain());
  ASSERT_EQ(tiles.size(), 1u);
  const Tile& t = tiles[0];
  EXPECT_EQ(t.piece_id, 7);
  EXPECT_EQ(t.step, 2);
  EXPECT_EQ(t.name, "piece 7");
  EXPECT_EQ(t.cut.outer, t.material.outer);
  EXPECT_EQ(t.cut.holes, t.material.holes);
  EXPECT_NEAR(t.area_mm2(), 5000 - 75, 1e-6);
  EXPECT_NEAR(gap_at(t.cut, 40, 50), 3.0, 1e-6);
}

TEST(Tiles, KerfGrowsTheOutlineAndNarrowsTheSlit) {
  const double kerf = 0.3, d = kerf / 2;
  const Tile t = make_tiles(design_of({slit_piece()}), plain(kerf))[0];
  // The finished part keeps the design's size.
  EXPECT_NEAR(area(t.material), 5000 - 75, 1e-6);
  // Mitred offset of a rectilinear outline by d: area grows by d * perimeter + d^2 * (convex -
  // concave corners) = d * P + d^2 * (6 - 2).
  const double P = perimeter(t.material);
  EXPECT_NEAR(area(t.cut) - area(t.material), d * P + 4 * d * d, 1e-3);
  EXPECT_NEAR(perimeter(t.cut) - P, 2 * d * (6 - 2), 1e-3);  // each convex corner +2d, concave -2d
  // The slit: its width in the cut is the design's width less the kerf, all along it.
  for (double y : {26.0, 35.0, 49.0}) EXPECT_NEAR(gap_at(t.cut, y, 50), 3.0 - kerf, 1e-3) << "y = " << y;
  // ... and it is shorter by d at its closed end.
  const auto along = line_intervals(region_of(t.cut), {50, -10}, {0, 1});
  ASSERT_EQ(along.size(), 1u);
  EXPECT_NEAR(along[0].first - 10, -d, 1e-3);
  EXPECT_NEAR(along[0].second - 10, 25 + d, 1e-3);
  // The outer extent grows by the kerf.
  const Extent e = extent(t.cut);
  EXPECT_NEAR(e.x1 - e.x0, 100 + kerf, 1e-3);
  EXPECT_NEAR(e.y1 - e.y0, 50 + kerf, 1e-3);
  EXPECT_NEAR(e.x0, -d, 1e-3);
}

TEST(Tiles, KerfShrinksHoles) {
  Piece p;
  p.id = 1;
  p.step = 1;
  p.outline = rect(0, 0, 60, 40);
  Ring hole = rect(20, 10, 40, 30);
  std::reverse(hole.begin(), hole.end());
  p.holes.push_back(hole);
  const Tile t = make_tiles(design_of({p}), plain(0.4))[0];
  ASSERT_EQ(t.cut.holes.size(), 1u);
  EXPECT_NEAR(gap_at(t.cut, 20, 30), 20 - 0.4, 1e-3);
  EXPECT_NEAR(-signed_area(t.cut.holes[0]), (20 - 0.4) * (20 - 0.4), 1e-2);
  EXPECT_NEAR(area(t.material), 60 * 40 - 400, 1e-6);
}

TEST(Tiles, AcceptsRingsOfEitherOrientation) {
  Piece p = slit_piece();
  std::reverse(p.outline.begin(), p.outline.end());
  const Tile t = make_tiles(design_of({p}), plain(0.2))[0];
  EXPECT_NEAR(area(t.material), 5000 - 75, 1e-6);
  EXPECT_NEAR(gap_at(t.cut, 40, 50), 2.8, 1e-3);
}

// ------------------------------------------------------------------------------------------------
// Flares

TEST(Tiles, FlareChamfersBothMouthCornersOnly) {
  const double f = 1.0;
  const Tile t = make_tiles(design_of({slit_piece()}), plain(0, f))[0];
  // Two right triangles with legs f.
  EXPECT_NEAR((5000 - 75) - area(t.material), f * f, 1e-3);
  // At the mouth the slit opens by the chamfers; below them it keeps its width.
  EXPECT_NEAR(gap_at(t.material, 49.5, 50), 3.0 + 2 * 0.5, 1e-3);
  EXPECT_NEAR(gap_at(t.material, 50 - f - 0.01, 50), 3.0, 1e-6);
  for (double y : {26.0, 40.0, 48.9}) EXPECT_NEAR(gap_at(t.material, y, 50), 3.0, 1e-6) << "y = " << y;
  // The far walls and the contour beyond the chamfers are untouched.
  EXPECT_TRUE(contains(t.material, {50 + 1.5 + f + 0.05, 49.99}));
  EXPECT_TRUE(contains(t.material, {50 - 1.5 - f - 0.05, 49.99}));
  EXPECT_FALSE(contains(t.material, {50 + 1.5 + 0.2, 49.9}));
}

TEST(Tiles, FlareAndKerfTogether) {
  const Tile t = make_tiles(design_of({slit_piece()}), plain(0.2, 0.8))[0];
  EXPECT_NEAR((5000 - 75) - area(t.material), 0.64, 1e-3);
  EXPECT_NEAR(gap_at(t.cut, 40, 50), 2.8, 1e-3);
  // On the 45 degree chamfers the kerf's d = 0.1 moves the edge d * sqrt(2) across the slit.
  EXPECT_NEAR(gap_at(t.cut, 49.6, 50), 3.0 + 2 * 0.4 - 2 * 0.1 * std::sqrt(2.0), 1e-2);
}

TEST(Tiles, FlareAtTheRealCornerWhereTheContourStepsBack) {
  // The contour left of the slit steps down 10 mm below the mouth (as where clipping removed
  // material at the design's mouth): that wall's corner is where the partner first meets it, so
  // it is chamfered there, 10 mm inside the mouth line, like the right one at the mouth.
  Piece p;
  p.id = 1;
  p.step = 1;
  p.outline = {{0, 0}, {100, 0}, {100, 50}, {51.5, 50}, {51.5, 25}, {48.5, 25}, {48.5, 40}, {0, 40}};
  p.slits.push_back({2, {50, 50}, {50, 25}, 3.0});
  const double before = area(region_from_rings({p.outline}));
  const Tile t = make_tiles(design_of({p}), plain(0, 1.0))[0];
  EXPECT_NEAR(before - area(t.material), 1.0, 1e-3);
  EXPECT_FALSE(contains(t.material, {48.4, 39.9}));  // the left corner chamfered
  EXPECT_TRUE(contains(t.material, {48.4, 38.8}));   // by the flare, no more
  EXPECT_FALSE(contains(t.material, {51.6, 49.9}));  // the right corner chamfered
  EXPECT_TRUE(contains(t.material, {51.6, 48.8}));
}

TEST(Tiles, FlareLeavesTheSlitOnAPlannedPieceItsWidth) {
  if (!elephant()) GTEST_SKIP() << "no test data";
  PlanOptions o;
  o.grid = {4, 4, 4};
  const Design d = plan(*elephant(), o).design;
  const double f = 0.6;
  const auto plain_tiles = make_tiles(d, plain());
  const auto flared = make_tiles(d, plain(0, f));
  ASSERT_EQ(flared.size(), d.pieces.size());
  int corners = 0, slits = 0, measured = 0;
  for (std::size_t i = 0; i < flared.size(); ++i) {
    const Piece& p = d.pieces[i];
    const double removed = area(plain_tiles[i].material) - area(flared[i].material);
    EXPECT_GE(removed, -1e-6);
    // At most two chamfers per slit (a little more where the contour meets the wall obliquely).
    EXPECT_LE(removed, 1.5 * p.slits.size() * f * f + 1e-3) << "piece " << p.id;
    corners += static_cast<int>(std::lround(removed / (0.5 * f * f)));
    for (const Slit& s : p.slits) {
      ++slits;
      const Vec2 dir = normalized(s.end - s.mouth);
      const double len = norm(s.end - s.mouth);
      // Across the slit, below the flares, the gap is what it was without them.
      auto gap = [&](const Tile& t, Vec2 mid) {
        const auto ivs = line_intervals(region_of(t.material), mid - 50.0 * perp(dir), perp(dir));
        double left = -1e300, right = 1e300;
        for (auto [a, b] : ivs) {
          if (b < 50 - 1e-9) left = std::max(left, b);
          if (a > 50 + 1e-9) right = std::min(right, a);
        }
        return right - left;
      };
      for (double tau : {3 * f + 0.3, len / 2, len - 0.3}) {
        if (tau >= len) continue;
        const Vec2 mid = s.mouth + tau * dir;
        // Only where both walls already stand f before this point (the chamfers, f deep along the
        // walls from where the contour meets them, end before it).
        const Vec2 above = s.mouth + (tau - f - 0.05) * dir;
        if (std::fabs(gap(plain_tiles[i], mid) - s.width_mm) > 1e-3 ||
            std::fabs(gap(plain_tiles[i], above) - s.width_mm) > 1e-3)
          continue;
        ++measured;
        EXPECT_NEAR(gap(flared[i], mid), s.width_mm, 1e-3) << "piece " << p.id << " slit for " << s.partner << " at " << tau;
      }
    }
  }
  EXPECT_GE(measured, 2 * slits);
  EXPECT_GE(corners, slits) << corners << " chamfers on " << slits << " slits";  // most mouth corners get theirs
}

TEST(Tiles, LargeFlaresNeverSplitAPiece) {
  // Chamfers larger than the bridges beside some slits: those are left out, the part stays whole.
  for (const char* mesh : {"elephant.off", "bunny00.off"}) {
    if (data_file(mesh).empty()) GTEST_SKIP() << "no test data";
    const Design& d = planned(mesh);
    for (double f : {2.0, 4.0}) {
      std::vector<Tile> tiles;
      ASSERT_NO_THROW(tiles = make_tiles(d, plain(0.2, f))) << mesh << " flare " << f;
      for (std::size_t i = 0; i < tiles.size(); ++i) {
        EXPECT_LE(area(tiles[i].material), area(region_from_rings({d.pieces[i].outline})) + 1e-6);
        EXPECT_GT(area(tiles[i].material), 0.5 * d.pieces[i].area_mm2) << mesh << " piece " << d.pieces[i].id;
      }
    }
  }
}

// ------------------------------------------------------------------------------------------------
// Degenerate pieces

TEST(Tiles, DegeneratePiecesAreBadDesigns) {
  Piece p;
  p.id = 4;
  p.step = 1;
  p.outline = {{0, 0}, {10, 0}};
  EXPECT_EQ(code_of([&] { make_tiles(design_of({p}), plain()); }), ExitCode::bad_design);
  p.outline = {{0, 0}, {10, 0}, {20, 0}};  // no area
  EXPECT_EQ(code_of([&] { make_tiles(design_of({p}), plain()); }), ExitCode::bad_design);
  EXPECT_NE(message_of([&] { make_tiles(design_of({p}), plain()); }).find("piece 4"), std::string::npos);
  p.outline = {{0, 0}, {10, 10}, {10, 0}, {0, 10}};  // a bow tie: two parts
  EXPECT_EQ(code_of([&] { make_tiles(design_of({p}), plain()); }), ExitCode::bad_design);
  p.outline = rect(0, 0, 10, 10);
  p.holes = {{{0, 0}, {0, 10}, {10, 10}, {10, 0}}};  // a hole eating everything
  EXPECT_EQ(code_of([&] { make_tiles(design_of({p}), plain()); }), ExitCode::bad_design);
  p.holes.clear();
  p.outline[1].x = std::nan("");
  EXPECT_EQ(code_of([&] { make_tiles(design_of({p}), plain()); }), ExitCode::bad_design);
  // A kerf as wide as the slit would close it.
  EXPECT_EQ(code_of([&] { make_tiles(design_of({slit_piece()}), plain(3.0)); }), ExitCode::bad_design);
  EXPECT_EQ(code_of([&] { make_tiles(design_of({slit_piece()}), plain(-0.1)); }), ExitCode::usage);
}

// ------------------------------------------------------------------------------------------------
// Labels

double boundary_distance(const Region& r, Vec2 p) {
  double d = 1e300;
  auto ring = [&](const Ring& g) {
    for (std::size_t i = 0, j = g.size() - 1; i < g.size(); j = i++) {
      const Vec2 a = g[j], ab = g[i] - g[j];
      const double t = std::clamp(dot(p - a, ab) / dot(ab, ab), 0.0, 1.0);
      d = std::min(d, norm(p - (a + t * ab)));
    }
  };
  for (const auto& poly : r) {
    ring(poly.outer);
    for (const auto& h : poly.holes) ring(h);
  }
  return d;
}

/// The material minus the slit rectangles (from just outside the mouth to the end).
Region free_region(const Tile& t, const std::vector<Slit>& slits) {
  Region rects;
  for (const Slit& s : slits) {
    const Region r = strip_region(s.mouth, normalized(s.end - s.mouth), s.width_mm / 2, -1, norm(s.end - s.mouth));
    rects.insert(rects.end(), r.begin(), r.end());
  }
  return rects.empty() ? region_of(t.material) : difference(region_of(t.material), rects);
}

/// Every stroke point of every label inside the free region, at least the margin from its edges
/// (max(1 mm, 0.15 x cap height)); labels have strokes and a sane height.
void expect_labels_inside(const Tile& t, const std::vector<Slit>& slits, const TileOptions& o) {
  const Region free = free_region(t, slits);
  for (const Label& l : t.labels) {
    EXPECT_FALSE(l.strokes.empty()) << t.name << " '" << l.text << "'";
    EXPECT_LE(l.cap_height_mm, o.label_height_mm + 1e-9);
    EXPECT_GE(l.cap_height_mm, o.min_label_height_mm - 1e-9);
    const double margin = std::max(1.0, 0.15 * l.cap_height_mm);
    for (const Polyline& line : l.strokes)
      for (Vec2 p : line.points) {
        ASSERT_TRUE(contains(free, p)) << t.name << " label '" << l.text << "' point " << p.x << "," << p.y;
        ASSERT_GE(boundary_distance(free, p), margin - 1e-6) << t.name << " label '" << l.text << "'";
      }
  }
}

/// Labels do not overlap: no stroke point of one lies in the stroke box of another (in its frame).
void expect_labels_apart(const Tile& t) {
  for (std::size_t i = 0; i < t.labels.size(); ++i)
    for (std::size_t j = 0; j < t.labels.size(); ++j) {
      if (i == j) continue;
      const Label& a = t.labels[i];
      const double c = std::cos(a.angle_deg * M_PI / 180), s = std::sin(a.angle_deg * M_PI / 180);
      double x0 = 1e300, x1 = -1e300, y0 = 1e300, y1 = -1e300;
      auto local = [&](Vec2 p) { const Vec2 q = p - a.position; return Vec2{c * q.x + s * q.y, -s * q.x + c * q.y}; };
      for (const auto& line : a.strokes)
        for (Vec2 p : line.points) {
          const Vec2 q = local(p);
          x0 = std::min(x0, q.x), x1 = std::max(x1, q.x), y0 = std::min(y0, q.y), y1 = std::max(y1, q.y);
        }
      for (const auto& line : t.labels[j].strokes)
        for (Vec2 p : line.points) {
          const Vec2 q = local(p);
          EXPECT_FALSE(q.x > x0 && q.x < x1 && q.y > y0 && q.y < y1)
              << t.name << ": '" << t.labels[j].text << "' inside '" << a.text << "'";
        }
    }
}

double segment_distance(Vec2 p, Vec2 a, Vec2 b) {
  const Vec2 ab = b - a;
  const double t = std::clamp(dot(p - a, ab) / dot(ab, ab), 0.0, 1.0);
  return norm(p - (a + t * ab));
}

/// The farthest stroke point from the label's centre.
double label_radius(const Label& l) {
  double r = 0;
  for (const auto& line : l.strokes)
    for (Vec2 p : line.points) r = std::max(r, norm(p - l.position));
  return r;
}

const Design& planned(const char* mesh) {
  static std::map<std::string, Design> cache;
  auto it = cache.find(mesh);
  if (it == cache.end()) {
    MeshLoadOptions lo;
    lo.size_mm = 200;
    PlanOptions o;
    o.grid = {4, 4, 4};
    it = cache.emplace(mesh, plan(load_mesh(data_file(mesh), lo), o).design).first;
  }
  return it->second;
}

class LabelsOnPlannedDesigns : public ::testing::TestWithParam<const char*> {};

TEST_P(LabelsOnPlannedDesigns, LieInsideTheMaterialClearOfSlits) {
  if (data_file(GetParam()).empty()) GTEST_SKIP() << "no test data";
  const Design& d = planned(GetParam());
  TileOptions o;
  o.kerf_mm = 0.2;
  o.flare_mm = 0.5;
  const auto t0 = std::chrono::steady_clock::now();
  const auto tiles = make_tiles(d, o);
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::printf("make_tiles: %.3f s\n", seconds);  // measured, not asserted (about 0.01 s)
  ASSERT_EQ(tiles.size(), d.pieces.size());
  int wanted = 0, placed = 0, ids = 0;
  for (std::size_t i = 0; i < tiles.size(); ++i) {
    const Tile& t = tiles[i];
    const Piece& p = d.pieces[i];
    ASSERT_EQ(t.piece_id, p.id);
    expect_labels_inside(t, p.slits, o);
    expect_labels_apart(t);
    wanted += 2 + static_cast<int>(p.slits.size());
    placed += static_cast<int>(t.labels.size());
    EXPECT_EQ(static_cast<int>(t.labels.size()) + t.labels_left_out, 2 + static_cast<int>(p.slits.size())) << t.name;
    bool has_id = false;
    for (const Label& l : t.labels) {
      if (l.text == std::to_string(p.id)) {
        has_id = true;
        continue;
      }
      if (l.text.rfind("step ", 0) == 0) {
        EXPECT_EQ(l.text, "step " + std::to_string(p.step));
        continue;
      }
      // A partner label sits next to a slit for that partner.
      double nearest = 1e300;
      for (const Slit& s : p.slits)
        if (std::to_string(s.partner) == l.text) nearest = std::min(nearest, segment_distance(l.position, s.mouth, s.end));
      EXPECT_LT(nearest, 2 * label_radius(l) + 2 * std::max(1.0, 0.15 * l.cap_height_mm) + d.thickness_mm + 1)
          << t.name << " label '" << l.text << "'";
    }
    ids += has_id;
  }
  EXPECT_GE(placed, 0.85 * wanted) << placed << " of " << wanted;
  EXPECT_GE(ids, 0.8 * static_cast<double>(tiles.size()));
}

INSTANTIATE_TEST_SUITE_P(Meshes, LabelsOnPlannedDesigns, ::testing::Values("elephant.off", "bunny00.off"));

TEST(Labels, OffMeansNone) {
  const Tile t = make_tiles(design_of({slit_piece()}), plain())[0];
  EXPECT_TRUE(t.labels.empty());
  EXPECT_EQ(t.labels_left_out, 0);
}

TEST(Labels, IdStepAndPartnerOnASimplePiece) {
  TileOptions o;
  const Tile t = make_tiles(design_of({slit_piece()}), o)[0];
  ASSERT_EQ(t.labels.size(), 3u);
  EXPECT_EQ(t.labels_left_out, 0);
  EXPECT_EQ(t.labels[0].text, "7");
  EXPECT_DOUBLE_EQ(t.labels[0].cap_height_mm, o.label_height_mm);  // plenty of room
  EXPECT_DOUBLE_EQ(t.labels[0].angle_deg, 0);
  EXPECT_EQ(t.labels[1].text, "step 2");
  EXPECT_EQ(t.labels[2].text, "3");
  EXPECT_LT(segment_distance(t.labels[2].position, {50, 50}, {50, 25}), 6.0);
  expect_labels_inside(t, slit_piece().slits, o);
  expect_labels_apart(t);
}

TEST(Labels, ShrinkOrTurnToFitAndLeaveOutWhatCannot) {
  TileOptions o;
  Piece strip;
  strip.id = 12;
  strip.step = 3;
  strip.outline = rect(0, 0, 6, 80);  // tall and thin: the text turns along it and shrinks
  Tile t = make_tiles(design_of({strip}), o)[0];
  ASSERT_FALSE(t.labels.empty());
  EXPECT_EQ(t.labels[0].text, "12");
  EXPECT_NEAR(std::fabs(t.labels[0].angle_deg), 90, 1e-6);
  EXPECT_LT(t.labels[0].cap_height_mm, o.label_height_mm);
  expect_labels_inside(t, {}, o);
  Piece tiny = strip;
  tiny.outline = rect(0, 0, 3, 3);  // nothing fits
  t = make_tiles(design_of({tiny}), o)[0];
  EXPECT_TRUE(t.labels.empty());
  EXPECT_EQ(t.labels_left_out, 2);
}

// ------------------------------------------------------------------------------------------------
// Fit-test parts

TEST(FitTest, CouponsAndBar) {
  Design d;
  d.thickness_mm = 3;
  d.clearance_mm = 0.2;
  TileOptions o;
  o.kerf_mm = 0.1;
  const auto tiles = fit_test_tiles(d, o);
  ASSERT_EQ(tiles.size(), 3u);
  EXPECT_EQ(tiles[0].piece_id, 0);
  EXPECT_EQ(tiles[1].piece_id, -1);
  EXPECT_EQ(tiles[2].piece_id, -2);
  for (const Tile& t : tiles) EXPECT_EQ(t.step, 0);
  // Both coupons: a slit of width thickness + clearance (less the kerf in the cut) to half height.
  EXPECT_NEAR(gap_at(tiles[0].material, 20, 20), 3.2, 1e-6);
  EXPECT_NEAR(gap_at(tiles[0].cut, 20, 20), 3.1, 1e-3);
  EXPECT_NEAR(gap_at(tiles[1].material, 5, 20), 3.2, 1e-6);
  EXPECT_NEAR(gap_at(tiles[1].cut, 5, 20), 3.1, 1e-3);
  const auto below = line_intervals(region_of(tiles[0].material), {20, -10}, {0, 1});
  ASSERT_EQ(below.size(), 1u);
  EXPECT_NEAR(below[0].second - below[0].first, 12.5, 1e-6);
  const auto above = line_intervals(region_of(tiles[1].material), {20, -10}, {0, 1});
  ASSERT_EQ(above.size(), 1u);
  EXPECT_NEAR(above[0].first - 10, 12.5, 1e-6);
  // The bar: 100 x 10 mm finished, cut 100 + kerf.
  const Extent bar = extent(tiles[2].material), bar_cut = extent(tiles[2].cut);
  EXPECT_NEAR(bar.x1 - bar.x0, 100, 1e-9);
  EXPECT_NEAR(bar.y1 - bar.y0, 10, 1e-9);
  EXPECT_NEAR(bar_cut.x1 - bar_cut.x0, 100.1, 1e-3);
  // Labels: the width on the coupons, "100 mm" on the bar, all inside.
  auto has = [](const Tile& t, const std::string& text) {
    return std::any_of(t.labels.begin(), t.labels.end(), [&](const Label& l) { return l.text == text; });
  };
  EXPECT_TRUE(has(tiles[0], "3.20 mm"));
  EXPECT_TRUE(has(tiles[1], "3.20 mm"));
  EXPECT_TRUE(has(tiles[2], "100 mm"));
  for (const Tile& t : tiles) EXPECT_EQ(t.labels_left_out, 0) << t.name;
  expect_labels_inside(tiles[0], {{-1, {20, 25}, {20, 12.5}, 3.2}}, o);
  expect_labels_inside(tiles[1], {{0, {20, 0}, {20, 12.5}, 3.2}}, o);
  expect_labels_inside(tiles[2], {}, o);
  // A zero-width slit is a bad design.
  d.clearance_mm = -3;
  EXPECT_EQ(code_of([&] { fit_test_tiles(d, o); }), ExitCode::bad_design);
}

}  // namespace
}  // namespace crdbrd::layout
