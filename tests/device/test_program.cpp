// Programs: refusals (bed, power cap, nothing to cut), the machine frame of each origin corner,
// passes, overcut, drag-knife offset checked against a physical model of a trailing blade, and
// the time estimate against closed-form answers.
#include <gtest/gtest.h>

#include <cmath>

#include "crdbrd/device/program.hpp"
#include "crdbrd/planner/error.hpp"
#include "device_support.hpp"

namespace {

using namespace crdbrd;
using namespace crdbrd::device;
using layout::Operation;
using device_test::P;
using device_test::Seg;

using device_test::square;

layout::Sheet one_square(double x0 = 10, double y0 = 10, double side = 40) {
  layout::Sheet s;
  s.width_mm = 300, s.height_mm = 200;
  s.paths = {square(Operation::cut_outer, 1, x0, y0, x0 + side, y0 + side)};
  return s;
}

std::vector<Seg> cut_segments(const MachineProgram& prog) {
  std::vector<Seg> out;
  Vec2 at{0, 0};
  for (const Move& m : prog.moves) {
    if (m.cut) out.push_back({{at.x, at.y}, {m.to.x, m.to.y}, layout::operation_name(m.operation), 0});
    at = m.to;
  }
  return out;
}


MachineProfile laser() {
  MachineProfile p = find_profile("grbl-diode-400");
  for (Operation op : layout::kOperations) p.op(op).passes = 1;
  p.acceleration_mm_s2 = 0;
  return p;
}

TEST(Program, RefusesWhatTheMachineCannotRun) {
  MachineProfile p = laser();
  // Off the bed: the sheet's part lies beyond 400 mm.
  layout::Sheet wide = one_square(380, 10, 40);
  wide.width_mm = 600;
  Error e = device_test::thrown([&] { build_program(wide, p); });
  EXPECT_EQ(e.code(), ExitCode::program_refused);
  EXPECT_NE(std::string(e.what()).find("leaves the bed"), std::string::npos) << e.what();
  // The offset pushes it off too.
  ProgramOptions shifted;
  shifted.sheet_offset_mm = {370, 0};
  EXPECT_EQ(device_test::thrown([&] { build_program(one_square(), p, shifted); }).code(), ExitCode::program_refused);
  // Over the power cap.
  p.power_cap_percent = 50;
  e = device_test::thrown([&] { build_program(one_square(), p); });
  EXPECT_EQ(e.code(), ExitCode::program_refused);
  EXPECT_NE(std::string(e.what()).find("cap"), std::string::npos) << e.what();
  // Nothing the profile runs.
  p = laser();
  p.op(Operation::cut_outer).enabled = false;
  EXPECT_EQ(device_test::thrown([&] { build_program(one_square(), p); }).code(), ExitCode::program_refused);
}

TEST(Program, ASheetLargerThanTheBedWithPartsInsideRunsWithAWarning) {
  layout::Sheet wide = one_square();
  wide.width_mm = 600;
  const MachineProgram prog = build_program(wide, laser());
  ASSERT_EQ(prog.warnings.size(), 1u);
  EXPECT_NE(prog.warnings[0].find("larger than the bed"), std::string::npos);
}

TEST(Program, MachineFrameOfEachOriginCorner) {
  const layout::Sheet sheet = one_square(10, 20, 40);
  struct Case {
    BedCorner corner;
    bool x_right, y_up;
    Vec2 offset;
  };
  for (const Case c : {Case{BedCorner::bottom_left, true, true, {0, 0}}, Case{BedCorner::bottom_left, true, true, {5, 7}},
                       Case{BedCorner::top_left, true, false, {0, 0}}, Case{BedCorner::top_left, true, true, {3, 4}},
                       Case{BedCorner::top_right, false, false, {0, 0}}, Case{BedCorner::bottom_right, false, true, {2, 0}}}) {
    MachineProfile p = laser();
    p.origin = c.corner, p.x_right = c.x_right, p.y_up = c.y_up;
    ProgramOptions o;
    o.sheet_offset_mm = c.offset;
    const MachineProgram prog = build_program(sheet, p, o);
    // Written here: where the sheet point lands on the bed, then the machine's axes.
    const bool right = c.corner == BedCorner::bottom_right || c.corner == BedCorner::top_right;
    const bool top = c.corner == BedCorner::top_left || c.corner == BedCorner::top_right;
    auto expected = [&](Vec2 s) {
      const double bx = right ? 400 - c.offset.x - 300 + s.x : c.offset.x + s.x;
      const double by = top ? 400 - c.offset.y - 200 + s.y : c.offset.y + s.y;
      const double mx = c.x_right ? bx - (right ? 400 : 0) : (right ? 400 : 0) - bx;
      const double my = c.y_up ? by - (top ? 400 : 0) : (top ? 400 : 0) - by;
      return P{mx, my};
    };
    std::vector<Seg> want;
    const auto& pts = sheet.paths[0].line.points;
    for (std::size_t k = 0; k < 4; ++k)
      want.push_back({expected(pts[k]), expected(pts[(k + 1) % 4]), "cut-outer", 0});
    EXPECT_LT(device_test::deviation(cut_segments(prog), want), 1e-9) << bed_corner_name(c.corner);
    EXPECT_EQ(prog.moves.back().to, (Vec2{0, 0})) << "ends at the origin";
  }
}

TEST(Program, PassesRepeatEachPathInARow) {
  MachineProfile p = laser();
  p.op(Operation::cut_outer).passes = 3;
  const MachineProgram prog = build_program(one_square(), p);
  EXPECT_NEAR(prog.cut_mm, 3 * 160, 1e-9);
  int travels = 0;
  for (const Move& m : prog.moves) travels += !m.cut;
  EXPECT_EQ(travels, 2) << "to the contour and home: passes of a closed contour need no travel";
}

TEST(Program, OvercutRunsPastTheStart) {
  MachineProfile p = find_profile("hpgl-vinyl-600");
  p.blade_offset_mm = 0;
  p.overcut_mm = 1.5;
  const MachineProgram prog = build_program(one_square(), p);
  EXPECT_NEAR(prog.cut_mm, 161.5, 1e-9);
  const auto pts = with_overcut({{0, 0}, {10, 0}, {10, 10}, {0, 10}, {0, 0}}, 12);
  EXPECT_EQ(pts.back(), (Vec2{10, 2}));
}

/// A drag knife: while down, the tip trails the shaft by `d`, pulled along the line to the shaft
/// (a caster); while up, the blade keeps its heading. Returns the tip's cut segments.
std::vector<Seg> tip_trace(const MachineProgram& prog, double d, P heading) {
  std::vector<Seg> out;
  P s{0, 0};
  P t{s.x - d * heading.x, s.y - d * heading.y};
  for (const Move& m : prog.moves) {
    const P to{m.to.x, m.to.y};
    if (!m.cut) {
      t = {to.x - (s.x - t.x), to.y - (s.y - t.y)};
      s = to;
      continue;
    }
    const P from = s;
    const int n = std::max(1, static_cast<int>(device_test::dist(from, to) / 0.005));
    for (int k = 1; k <= n; ++k) {
      s = {from.x + (to.x - from.x) * k / n, from.y + (to.y - from.y) * k / n};
      const double r = device_test::dist(s, t);
      const P nt{s.x - d * (s.x - t.x) / r, s.y - d * (s.y - t.y) / r};
      out.push_back({t, nt, "cut-outer", 0});
      t = nt;
    }
  }
  return out;
}

TEST(Program, BladeOffsetMakesTheTipFollowTheContour) {
  layout::Sheet sheet;
  sheet.width_mm = 300, sheet.height_mm = 200;
  // A square and a triangle with a sharp (about 37 degree) corner.
  sheet.paths = {square(Operation::cut_outer, 1, 10, 10, 50, 50),
                 {Operation::cut_outer, 2, {{{100, 10}, {160, 10}, {100, 55}}, true}}};
  MachineProfile p = find_profile("hpgl-vinyl-600");
  p.overcut_mm = 0;
  p.blade_offset_mm = 0.5;
  p.swivel_threshold_deg = 5;
  std::vector<Seg> want;
  for (const auto& path : sheet.paths)
    for (std::size_t k = 0; k < path.line.points.size(); ++k) {
      const Vec2 a = path.line.points[k], b = path.line.points[(k + 1) % path.line.points.size()];
      want.push_back({{a.x, a.y}, {b.x, b.y}, "cut-outer", 0});
    }
  const MachineProgram comp = build_program(sheet, p);
  const std::vector<Seg> tip = tip_trace(comp, p.blade_offset_mm, {1, 0});
  EXPECT_LT(device_test::one_way_deviation(want, tip), 0.05);
  EXPECT_LT(device_test::one_way_deviation(tip, want), 0.05);

  p.blade_offset_mm = 0;  // the same knife without compensation rounds every corner
  const MachineProgram plain = build_program(sheet, p);
  const std::vector<Seg> rounded = tip_trace(plain, 0.5, {1, 0});
  EXPECT_GT(device_test::one_way_deviation(want, rounded), 0.2);
}

TEST(Program, EstimateMatchesClosedFormTimes) {
  MachineProfile p = laser();
  p.travel_speed_mm_min = 6000;
  p.op(Operation::cut_outer).speed_mm_min = 600;
  // Constant speed: the square (160 mm at 10 mm/s) plus travel there and back (2 x 10*sqrt2 mm at 100 mm/s).
  MachineProgram prog = build_program(one_square(10, 10, 40), p);
  EXPECT_NEAR(prog.estimated_s, 16 + 2 * std::sqrt(200.0) / 100, 1e-9);
  // With acceleration: slower, and a single long straight line has the trapezoid's time.
  p.acceleration_mm_s2 = 100;
  const MachineProgram slow = build_program(one_square(10, 10, 40), p);
  EXPECT_GT(slow.estimated_s, prog.estimated_s);
  layout::Sheet line;
  line.width_mm = 300, line.height_mm = 200;
  line.paths = {{Operation::cut_outer, 1, {{{0, 0}, {200, 0}}, false}}};
  const MachineProgram straight = build_program(line, p);
  // 0 -> 10 mm/s in 0.1 s over 0.5 mm, 199 mm at 10 mm/s, 0.1 s to stop; then home (200 mm of
  // travel at up to 100 mm/s: 1 s accelerating over 50 mm, 1 s cruising, 1 s stopping).
  EXPECT_NEAR(straight.estimated_s, 0.1 + 19.9 + 0.1 + 3.0, 1e-6);
}

}  // namespace
