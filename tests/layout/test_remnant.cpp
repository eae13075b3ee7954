// Tests of the remnant readers (remnant.hpp): SVGs written by hand here, DXFs written by ezdxf
// (python3-ezdxf), and the sheet SVG/DXF crdbrd writes for a real job, read back into a NestBin.
// Areas are checked against figures computed here from the shapes' own formulas, not from the
// reader's flattening.
#include <cairo-svg.h>
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "crdbrd/layout/layout.hpp"
#include "crdbrd/layout/remnant.hpp"
#include "crdbrd/layout/render.hpp"
#include "crdbrd/planner/error.hpp"
#include "readers.hpp"
#include "real_job.hpp"

namespace {

namespace fs = std::filesystem;
using namespace crdbrd;
using namespace crdbrd::layout;
using layout_test::python_with_ezdxf;
using layout_test::quote;
using layout_test::run;

constexpr double kPi = 3.14159265358979323846;

/// build/test-output/remnant/<Suite.Test>/, emptied when a test first asks for it (kept after
/// the test, to look at).
fs::path scratch_dir() {
  static std::string prepared;
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  const std::string test = std::string(info->test_suite_name()) + "." + info->name();
  const fs::path dir = fs::path(CRDBRD_TEST_OUTPUT_DIR) / "remnant" / test;
  if (prepared != test) {
    fs::remove_all(dir);
    fs::create_directories(dir);
    prepared = test;
  }
  return dir;
}

fs::path write_text(const std::string& name, const std::string& text) {
  const fs::path p = scratch_dir() / name;
  std::ofstream out(p, std::ios::binary);
  out << text;
  return p;
}

double keep_out_area(const NestBin& bin) {
  double a = 0;
  for (const PolygonWithHoles& k : bin.keep_out) a += area(k);
  return a;
}

double free_area(const NestBin& bin) { return bin.width_mm * bin.height_mm - keep_out_area(bin); }

/// The keep-out regions without holes of their own (the cut-out holes), as opposed to the
/// outside of a non-rectangular outline.
std::vector<const PolygonWithHoles*> holes_of(const NestBin& bin) {
  std::vector<const PolygonWithHoles*> out;
  for (const PolygonWithHoles& k : bin.keep_out)
    if (k.holes.empty()) out.push_back(&k);
  return out;
}

Vec2 box_centre(const Ring& r) {
  double x0 = 1e300, y0 = 1e300, x1 = -1e300, y1 = -1e300;
  for (const Vec2& p : r)
    x0 = std::min(x0, p.x), y0 = std::min(y0, p.y), x1 = std::max(x1, p.x), y1 = std::max(y1, p.y);
  return {(x0 + x1) / 2, (y0 + y1) / 2};
}

/// Runs f, expects an Error with this code whose message names `file` and contains `words`.
template <class F>
void expect_error(F f, ExitCode code, const std::string& file, const std::string& words) {
  try {
    f();
    ADD_FAILURE() << "no error for " << file;
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), code) << e.what();
    EXPECT_NE(std::string(e.what()).find(file), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find(words), std::string::npos) << e.what();
  }
}

// ------------------------------------------------------------------------------------------------
// SVG written by hand

// 300 x 200 mm page, viewBox 600 x 400: one user unit is 0.5 mm. The board's outline (in a group
// moved by translate(20,10)): a 500 x 300 rectangle whose top-left corner is rounded by a
// relative arc of radius 40 and whose bottom edge bulges down by a cubic between x = 500 and 300.
// Inside it: a circle, a rotated rect, a skewed polygon and a path hole written with relative
// lines and quadratic curves; inside the circle a deeper outline (ignored); an open label stroke,
// a line and text (ignored).
const char* kHandSvg = R"svg(<?xml version="1.0" encoding="UTF-8"?>
<svg xmlns="http://www.w3.org/2000/svg" xmlns:inkscape="http://www.inkscape.org/namespaces/inkscape"
     width="300mm" height="200mm" viewBox="0 0 600 400">
  <title>offcut</title>
  <defs><rect id="ghost" x="-1000" y="-1000" width="10" height="10"/></defs>
  <g transform="translate(20,10)" inkscape:groupmode="layer" style="stroke:#000; fill:none">
    <path d="M0,40 a40 40 0 0 1 40-40 h460 v300 c-50,60 -150,60 -200,0 L0,300 z"/>
    <circle cx="150" cy="80" r="30"/>
    <circle cx="150" cy="80" r="10"/>
    <g transform="rotate(30 200 200)">
      <rect x="170" y="180" width="60" height="40"/>
    </g>
    <polygon points="300,150 360,150 360,200 300,200" transform="skewX(20)"/>
    <path d="m400 30 l40 0 q20 20 0 40 t-40 0 z"/>
    <polyline points="60,250 80,260 100,250"/>
    <line x1="10" y1="10" x2="100" y2="10"/>
    <text x="10" y="280">offcut 3</text>
  </g>
  <g style="display:none"><rect x="-500" y="-500" width="50" height="50"/></g>
</svg>
)svg";

/// The area of a closed polygon of dense samples (shoelace).
double dense_area(const std::vector<Vec2>& pts) {
  double a = 0;
  for (std::size_t i = 0; i < pts.size(); ++i) a += cross(pts[i], pts[(i + 1) % pts.size()]);
  return std::fabs(a) / 2;
}

TEST(RemnantSvg, HandWrittenFileReadsWithUnitsTransformsCurvesAndHoles) {
  const fs::path file = write_text("offcut.svg", kHandSvg);
  const NestBin bin = read_remnant(file.string());
  EXPECT_EQ(bin.name, "offcut.svg");
  EXPECT_EQ(bin.count, 1);

  // The cubic's lowest point: 3/4 of the control points' 60 units below the edge.
  const double u = 0.5;  // mm per user unit
  EXPECT_NEAR(bin.width_mm, 500 * u, 0.01);
  EXPECT_NEAR(bin.height_mm, (300 + 45) * u, 0.05);  // flattened within 0.05 mm

  // Four holes (circle, rect, polygon, path) and the outside of the outline (not a rectangle).
  ASSERT_EQ(bin.keep_out.size(), 5u);
  const auto holes = holes_of(bin);
  ASSERT_EQ(holes.size(), 4u);
  for (const PolygonWithHoles& k : bin.keep_out) EXPECT_GT(signed_area(k.outer), 0);  // CCW
  for (const PolygonWithHoles& k : bin.keep_out)
    for (const Ring& h : k.holes) EXPECT_LT(signed_area(h), 0);  // CW

  // The outline's area: rectangle - rounded corner + the cubic's bulge (sampled densely here).
  std::vector<Vec2> bulge;
  const Vec2 p0{500, 300}, p1{450, 360}, p2{350, 360}, p3{300, 300};
  for (int i = 0; i <= 20000; ++i) {
    const double t = i / 20000.0, s = 1 - t;
    bulge.push_back(s * s * s * p0 + 3 * s * s * t * p1 + 3 * s * t * t * p2 + t * t * t * p3);
  }
  const double outline = 500 * 300 - (40 * 40 - kPi * 40 * 40 / 4) + dense_area(bulge);
  // Holes: circle, rect, polygon (skew keeps area), the path: a 40 x 40 square with two
  // parabolic caps outward, q20 20 0 40 and the t after it (its control reflected); a cap over a
  // chord c whose control point is h from it has area c h / 3.
  const double hole_areas = kPi * 30 * 30 + 60 * 40 + 60 * 50 + (40 * 40 + 2 * 40 * 20 / 3.0);
  const double expected_free = (outline - hole_areas) * u * u;
  EXPECT_NEAR(free_area(bin), expected_free, 0.005 * expected_free);
  double sum_holes = 0;
  for (const auto* h : holes) sum_holes += area(*h);
  EXPECT_NEAR(sum_holes, hole_areas * u * u, 0.005 * hole_areas * u * u);

  // y is flipped: the circle (SVG centre (150, 80) + (20, 10) user units, near the top of the
  // picture) is near the top of the bin. Page y up: 200 - 45 = 155 mm; the bin starts at x 10 mm,
  // y 200 - 177.5 = 22.5 mm.
  const PolygonWithHoles* circle = nullptr;
  for (const auto* h : holes)
    if (std::fabs(area(*h) - kPi * 15 * 15) < 0.01 * kPi * 15 * 15) circle = h;
  ASSERT_NE(circle, nullptr);
  const Vec2 c = box_centre(circle->outer);
  EXPECT_NEAR(c.x, 85 - 10, 0.05);
  EXPECT_NEAR(c.y, 155 - 22.5, 0.05);
}

TEST(RemnantSvg, CurvesAreFlattenedWithinTolerance) {
  // A 100 mm circle hole in a 300 x 300 mm sheet (1 user unit = 1 mm).
  const fs::path file = write_text("circle.svg", R"(<svg xmlns="http://www.w3.org/2000/svg"
      width="300mm" height="300mm" viewBox="0 0 300 300">
    <rect width="300" height="300"/><circle cx="150" cy="150" r="100"/></svg>)");
  const NestBin bin = read_remnant(file.string());
  ASSERT_EQ(bin.keep_out.size(), 1u);  // the outline is the rectangle: no outside region
  const Ring& ring = bin.keep_out[0].outer;
  double worst = 0;
  for (std::size_t i = 0; i < ring.size(); ++i) {
    const Vec2 a = ring[i], b = ring[(i + 1) % ring.size()];
    EXPECT_NEAR(norm(a - Vec2{150, 150}), 100, 1e-6);
    worst = std::max(worst, 100 - norm((a + b) / 2 - Vec2{150, 150}));
  }
  EXPECT_LE(worst, 0.05 + 1e-9);
  EXPECT_GT(worst, 0.02);  // not flattened far finer than asked
}

TEST(RemnantSvg, UnitsFromWidthHeightAndViewBox) {
  // No width/height, no viewBox: user units are px (1/96 in).
  NestBin px = read_remnant(
      write_text("px.svg", R"(<svg xmlns="http://www.w3.org/2000/svg"><rect width="96" height="48"/></svg>)")
          .string());
  EXPECT_NEAR(px.width_mm, 25.4, 1e-9);
  EXPECT_NEAR(px.height_mm, 12.7, 1e-9);
  // Inches with a viewBox in inches.
  NestBin in = read_remnant(write_text("in.SVG", R"(<svg xmlns="http://www.w3.org/2000/svg"
      width="12in" height="24in" viewBox="0 0 12 24"><path d="M0 0H12V24H0Z"/></svg>)")
                                .string());
  EXPECT_NEAR(in.width_mm, 304.8, 1e-9);
  EXPECT_NEAR(in.height_mm, 609.6, 1e-9);
  EXPECT_TRUE(in.keep_out.empty());
  // A page in points, user units still px; a polyline whose ends meet is closed.
  NestBin pt = read_remnant(write_text("pt.svg", R"(<svg xmlns="http://www.w3.org/2000/svg"
      width="72pt" height="72pt"><polyline points="0,0 96,0 96,96 0,96 0,0"/></svg>)")
                                .string());
  EXPECT_NEAR(pt.width_mm, 25.4, 1e-9);
}

TEST(RemnantSvg, CairoWrittenFileReads) {
  // Another program's SVG: cairo writes in pt, curves as cubic Beziers. A 200 x 100 pt board
  // with a circle (r 20 pt) and a square (30 pt) cut out of it, and an open stroke.
  const fs::path file = scratch_dir() / "cairo.svg";
  cairo_surface_t* surface = cairo_svg_surface_create(file.c_str(), 200, 100);
  cairo_t* cr = cairo_create(surface);
  cairo_set_line_width(cr, 0.2);
  cairo_rectangle(cr, 0, 0, 200, 100);
  cairo_stroke(cr);
  cairo_new_sub_path(cr);
  cairo_arc(cr, 50, 50, 20, 0, 2 * kPi);
  cairo_close_path(cr);
  cairo_stroke(cr);
  cairo_save(cr);
  cairo_translate(cr, 120, 30);
  cairo_rotate(cr, 0.3);
  cairo_rectangle(cr, 0, 0, 30, 30);
  cairo_restore(cr);
  cairo_stroke(cr);
  cairo_move_to(cr, 10, 90);
  cairo_line_to(cr, 60, 95);
  cairo_stroke(cr);
  cairo_destroy(cr);
  cairo_surface_destroy(surface);

  const NestBin bin = read_remnant(file.string());
  const double pt = 25.4 / 72;
  EXPECT_NEAR(bin.width_mm, 200 * pt, 0.01);
  EXPECT_NEAR(bin.height_mm, 100 * pt, 0.01);
  ASSERT_EQ(bin.keep_out.size(), 2u);
  const double holes = (kPi * 20 * 20 + 30 * 30) * pt * pt;
  EXPECT_NEAR(keep_out_area(bin), holes, 0.005 * holes);
}

// ------------------------------------------------------------------------------------------------
// remnant_from_rings

TEST(RemnantRings, BoundaryHolesDeeperOutlinesAndDuplicates) {
  // An L-shaped board (clockwise on purpose), a hole in it, an outline inside the hole (ignored),
  // the board's outline drawn twice.
  const Ring l_shape{{0, 0}, {0, 200}, {100, 200}, {100, 100}, {300, 100}, {300, 0}};
  const Ring hole{{20, 20}, {80, 20}, {80, 80}, {20, 80}};
  const Ring deeper{{40, 40}, {60, 40}, {60, 60}, {40, 60}};
  const NestBin bin = remnant_from_rings({hole, l_shape, deeper, l_shape}, "l.svg");
  EXPECT_EQ(bin.width_mm, 300);
  EXPECT_EQ(bin.height_mm, 200);
  ASSERT_EQ(bin.keep_out.size(), 2u);
  EXPECT_NEAR(free_area(bin), 300 * 100 + 100 * 100 - 60 * 60, 1e-6);
}

TEST(RemnantRings, MovedToTheOrigin) {
  const NestBin bin = remnant_from_rings(
      {{{-50, 30}, {50, 30}, {50, 90}, {-50, 90}}, {{0, 40}, {10, 40}, {10, 50}, {0, 50}}}, "r");
  EXPECT_EQ(bin.width_mm, 100);
  EXPECT_EQ(bin.height_mm, 60);
  ASSERT_EQ(bin.keep_out.size(), 1u);
  EXPECT_NEAR(box_centre(bin.keep_out[0].outer).x, 55, 1e-9);
  EXPECT_NEAR(box_centre(bin.keep_out[0].outer).y, 15, 1e-9);
}

TEST(RemnantRings, OutlinesOutsideTheBoundaryAreAnError) {
  expect_error(
      [] {
        remnant_from_rings({{{0, 0}, {100, 0}, {100, 100}, {0, 100}},
                            {{200, 0}, {250, 0}, {250, 50}, {200, 50}},
                            {{300, 0}, {310, 0}, {310, 10}}},
                           "two.svg");
      },
      ExitCode::bad_format, "two.svg", "2 closed outline(s)");
  expect_error([] { remnant_from_rings({}, "none.dxf"); }, ExitCode::bad_format, "none.dxf",
               "no closed outline");
  expect_error([] { remnant_from_rings({{{0, 0}, {1, 1}, {2, 2}}}, "flat.dxf"); },
               ExitCode::bad_format, "flat.dxf", "no area");
}

// ------------------------------------------------------------------------------------------------
// DXF written by ezdxf

TEST(RemnantDxf, EzdxfFileReadsWithChainsBulgesCirclesEllipses) {
  const std::string python = python_with_ezdxf();
  if (python.empty()) GTEST_SKIP() << "python3-ezdxf not installed";
  const fs::path file = scratch_dir() / "offcut.dxf";
  // A 400 x 300 mm board whose top-right corner is an arc of radius 50, drawn as LINEs and an
  // ARC in a shuffled order; holes: a circle, a slot (closed LWPOLYLINE with bulges), a triangle
  // (closed 2D POLYLINE), a full ellipse; inside the circle a smaller circle (ignored); an open
  // LWPOLYLINE label and a SPLINE (ignored).
  const std::string script = R"(
import sys, ezdxf
doc = ezdxf.new('R2010')
doc.header['$INSUNITS'] = 4
m = doc.modelspace()
m.add_line((400, 0), (400, 250))
m.add_line((0, 300), (0, 0))
m.add_arc((350, 250), 50, 0, 90)
m.add_line((0, 0), (400, 0))
m.add_line((350, 300), (0, 300))
m.add_circle((100, 200), 20)
m.add_circle((100, 200), 5)
m.add_lwpolyline([(200, 85, 0), (260, 85, 1), (260, 115, 0), (200, 115, 1)], format='xyb', close=True)
m.add_polyline2d([(50, 50), (150, 50), (100, 120)], close=True)
m.add_ellipse((300, 200), major_axis=(0, 40), ratio=0.5)
m.add_lwpolyline([(20, 280), (40, 290), (60, 280)])
m.add_spline([(250, 20), (270, 40), (290, 20), (310, 40)])
doc.saveas(sys.argv[1])
)";
  const fs::path py = write_text("make_offcut.py", script);
  const auto r = run(quote(python) + " " + quote(py.string()) + " " + quote(file.string()));
  ASSERT_EQ(r.exit_code, 0) << r.out;

  const NestBin bin = read_remnant(file.string());
  EXPECT_EQ(bin.name, "offcut.dxf");
  EXPECT_NEAR(bin.width_mm, 400, 1e-6);
  EXPECT_NEAR(bin.height_mm, 300, 1e-6);
  EXPECT_EQ(holes_of(bin).size(), 4u);
  EXPECT_EQ(bin.keep_out.size(), 5u);  // + the rounded corner's outside
  const double outline = 400 * 300 - (50 * 50 - kPi * 50 * 50 / 4);
  const double holes = kPi * 20 * 20 + (60 * 30 + kPi * 15 * 15) + 100 * 70 / 2.0 + kPi * 40 * 20;
  EXPECT_NEAR(free_area(bin), outline - holes, 0.005 * (outline - holes));
  double sum_holes = 0;
  for (const auto* h : holes_of(bin)) sum_holes += area(*h);
  EXPECT_NEAR(sum_holes, holes, 0.005 * holes);
}

TEST(RemnantDxf, InchUnits) {
  const std::string python = python_with_ezdxf();
  if (python.empty()) GTEST_SKIP() << "python3-ezdxf not installed";
  const fs::path file = scratch_dir() / "inches.dxf";
  const fs::path py = write_text("make_inches.py", R"(
import sys, ezdxf
doc = ezdxf.new('R2000')
doc.header['$INSUNITS'] = 1
doc.modelspace().add_lwpolyline([(0, 0), (12, 0), (12, 24), (0, 24)], close=True)
doc.saveas(sys.argv[1])
)");
  const auto r = run(quote(python) + " " + quote(py.string()) + " " + quote(file.string()));
  ASSERT_EQ(r.exit_code, 0) << r.out;
  const NestBin bin = read_remnant(file.string());
  EXPECT_NEAR(bin.width_mm, 304.8, 1e-6);
  EXPECT_NEAR(bin.height_mm, 609.6, 1e-6);
  EXPECT_TRUE(bin.keep_out.empty());
}

// ------------------------------------------------------------------------------------------------
// crdbrd's own sheet files, for a real job

/// The cut-outer outlines of a sheet that lie in no other part (the parts that were cut out;
/// a part nested in another's hole went with it), and their total area.
std::pair<int, double> top_level_parts(const Sheet& s) {
  std::vector<const Ring*> outers;
  for (const SheetPath& p : s.paths)
    if (p.operation == Operation::cut_outer && p.line.closed && p.line.points.size() >= 3)
      outers.push_back(&p.line.points);
  int n = 0;
  double a = 0;
  for (const Ring* r : outers) {
    bool nested = false;
    for (const Ring* o : outers)
      if (o != r && std::fabs(signed_area(*o)) > std::fabs(signed_area(*r)) &&
          contains(PolygonWithHoles{*o, {}}, (*r)[0]))
        nested = true;
    if (!nested) ++n, a += std::fabs(signed_area(*r));
  }
  return {n, a};
}

TEST(RemnantCrdbrdFiles, UsedSheetReadsBackWithOneHolePerCutPart) {
  if (crdbrd::test_support::data_file("elephant.off").empty()) GTEST_SKIP() << "no test data";
  const Layout& layout = layout_test::real_layout("elephant.off", "A4", false);
  ASSERT_FALSE(layout.sheets.empty());
  for (int i = 0; i < static_cast<int>(layout.sheets.size()); ++i) {
    const Sheet& s = layout.sheets[static_cast<std::size_t>(i)];
    const auto [parts, parts_area] = top_level_parts(s);
    ASSERT_GT(parts, 0);
    for (const std::string ext : {".svg", ".dxf"}) {
      const std::string name = "sheet-" + std::to_string(i + 1) + ext;
      const fs::path file =
          write_text(name, ext == ".svg" ? sheet_svg(layout, i) : sheet_dxf(layout, i));
      const NestBin bin = read_remnant(file.string());
      SCOPED_TRACE(name);
      EXPECT_EQ(bin.name, name);
      EXPECT_NEAR(bin.width_mm, s.width_mm, 1e-6);
      EXPECT_NEAR(bin.height_mm, s.height_mm, 1e-6);
      EXPECT_EQ(static_cast<int>(bin.keep_out.size()), parts);  // the sheet is its rectangle
      EXPECT_EQ(holes_of(bin).size(), bin.keep_out.size());
      EXPECT_NEAR(keep_out_area(bin), parts_area, 0.005 * parts_area);
      EXPECT_NEAR(free_area(bin), s.width_mm * s.height_mm - parts_area, 0.005 * parts_area);
    }
    // Should the writer draw the sheet's edge one day, the file reads the same.
    std::string svg = sheet_svg(layout, i);
    svg.insert(svg.rfind("</svg>"), "<rect width=\"" + std::to_string(s.width_mm) + "\" height=\"" +
                                        std::to_string(s.height_mm) + "\"/>\n");
    const NestBin drawn = read_remnant(write_text("drawn-edge.svg", svg).string());
    EXPECT_EQ(static_cast<int>(drawn.keep_out.size()), parts);
    EXPECT_NEAR(keep_out_area(drawn), parts_area, 0.005 * parts_area);
  }
}

// ------------------------------------------------------------------------------------------------
// Bad inputs

TEST(RemnantErrors, EachNamesTheFileAndTheProblem) {
  const std::string missing = (scratch_dir() / "nope.svg").string();
  expect_error([&] { read_remnant(missing); }, ExitCode::file_unreadable, missing, "no such file");

  const std::string not_xml = write_text("garbage.svg", "this is <not xml").string();
  expect_error([&] { read_remnant(not_xml); }, ExitCode::bad_format, not_xml, "not well-formed XML");

  const std::string html = write_text("page.svg", "<html><body/></html>").string();
  expect_error([&] { read_remnant(html); }, ExitCode::bad_format, html, "<html>");

  const std::string open_only =
      write_text("open.svg", R"(<svg xmlns="http://www.w3.org/2000/svg" width="10mm" height="10mm">
        <polyline points="0,0 10,0 10,10"/><line x1="0" y1="0" x2="5" y2="5"/><path d="M0 0 L5 5"/></svg>)")
          .string();
  expect_error([&] { read_remnant(open_only); }, ExitCode::bad_format, open_only,
               "no closed outline found");

  const std::string png = write_text("photo.PNG", "x").string();
  expect_error([&] { read_remnant(png); }, ExitCode::usage, png, ".svg or a .dxf");

  const std::string dxf_garbage = write_text("garbage.dxf", "hello\nworld\n").string();
  expect_error([&] { read_remnant(dxf_garbage); }, ExitCode::bad_format, dxf_garbage,
               "no DXF drawing");

  const std::string binary =
      write_text("binary.dxf", std::string("AutoCAD Binary DXF\r\n\x1a\0", 22)).string();
  expect_error([&] { read_remnant(binary); }, ExitCode::bad_format, binary, "binary DXF");

  const std::string empty = write_text("empty.dxf", "").string();
  expect_error([&] { read_remnant(empty); }, ExitCode::file_unreadable, empty, "empty");

  const std::string two = write_text("two.svg", R"(<svg xmlns="http://www.w3.org/2000/svg">
      <rect width="100" height="100"/><rect x="200" width="50" height="50"/></svg>)")
                              .string();
  expect_error([&] { read_remnant(two); }, ExitCode::bad_format, two, "is this one remnant?");
}

}  // namespace
