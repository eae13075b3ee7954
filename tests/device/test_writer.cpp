// The program writers, read back by readers written apart from them: the tests' own G-code and
// HPGL readers (device_support.hpp), cncjs' gcode-toolpath (npm) and Debian's hp2xx on the real
// job. What the machine runs must be the layout's paths, with the right power or pen.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "crdbrd/device/program.hpp"
#include "crdbrd/device/writer.hpp"
#include "device_support.hpp"

namespace {

using namespace crdbrd;
using namespace crdbrd::device;
using layout::Operation;
using device_test::P;
using device_test::Seg;
namespace fs = std::filesystem;

layout::Sheet mixed_sheet() {
  layout::Sheet s;
  s.width_mm = 300, s.height_mm = 200;
  const auto sq = device_test::square;
  s.paths = {{Operation::score, 1, {{{12.3456, 15}, {14, 18.5}, {16.25, 15}}, false}},
             sq(Operation::cut_inner, 1, 20, 20, 40, 40), sq(Operation::cut_outer, 1, 5.5, 5.5, 60.125, 60),
             sq(Operation::cut_outer, 2, 100, 10, 180.333, 90)};
  return s;
}

std::vector<Seg> sheet_segments(const layout::Sheet& s, bool merge_cuts) {
  std::vector<Seg> out;
  for (const auto& p : s.paths) {
    auto pts = p.line.points;
    if (p.line.closed) pts.push_back(pts.front());
    const std::string op = merge_cuts && p.operation != Operation::score ? "cut" : layout::operation_name(p.operation);
    for (std::size_t k = 1; k < pts.size(); ++k) out.push_back({{pts[k - 1].x, pts[k - 1].y}, {pts[k].x, pts[k].y}, op, 0});
  }
  return out;
}

/// Burns tagged by power: the score power is "score", the cut power "cut".
std::vector<Seg> tag_by_power(std::vector<Seg> burns, double score_s, double cut_s) {
  for (Seg& b : burns) b.op = std::abs(b.power - score_s) < 1e-6 ? "score" : std::abs(b.power - cut_s) < 1e-6 ? "cut" : "?";
  return burns;
}

TEST(Gcode, FollowsGrblLaserModeRules) {
  MachineProfile p = find_profile("grbl-diode-400");
  ProgramOptions o;
  o.title = "job ?!~ caf\xc3\xa9 (x) ; y";
  const MachineProgram prog = build_program(mixed_sheet(), p, o);
  const std::string g = to_gcode(prog);
  const device_test::GcodeRun r = device_test::read_gcode(g, p.max_s);
  EXPECT_TRUE(r.problems.empty()) << r.problems.front();
  EXPECT_TRUE(r.g21 && r.g90);
  EXPECT_EQ(r.m4, 1) << "dynamic power once";
  EXPECT_EQ(r.m3, 0);
  EXPECT_EQ(r.m5, 1);
  EXPECT_LT(r.longest_line, 80u);
  // M4 comes before the first move, M5 is the last command.
  EXPECT_LT(g.find("M4"), g.find("G0"));
  std::string last;
  std::istringstream in(g);
  for (std::string l; std::getline(in, l);)
    if (!l.empty() && l[0] != ';') last = l;
  EXPECT_EQ(last, "M5");
  // Air assist on for the cuts only, and off again before the end.
  EXPECT_EQ(r.m8, 1);
  EXPECT_EQ(r.m9, 1);
  // What burns is the sheet's paths (3-decimal rounding), at each operation's power.
  const double score_s = p.op(Operation::score).power_percent / 100 * p.max_s;
  const double cut_s = p.op(Operation::cut_outer).power_percent / 100 * p.max_s;
  const auto burns = tag_by_power(r.burns, score_s, cut_s);
  EXPECT_LT(device_test::deviation(burns, sheet_segments(mixed_sheet(), true)), 0.001);
  // Two passes of every cut, one of the score.
  EXPECT_NEAR(device_test::total_length(burns, "cut"), 2 * device_test::total_length(sheet_segments(mixed_sheet(), true), "cut"), 0.01);
}

TEST(Hpgl, FollowsThePlotterConventions) {
  MachineProfile p = find_profile("hpgl-vinyl-600");
  p.blade_offset_mm = 0, p.overcut_mm = 0;
  const MachineProgram prog = build_program(mixed_sheet(), p);
  const std::string h = to_hpgl(prog);
  EXPECT_EQ(h.rfind("IN;", 0), 0u);
  EXPECT_EQ(h.substr(h.size() - 8), "PU;SP0;\n");
  EXPECT_NE(h.find("VS10;"), std::string::npos) << "6000 mm/min is 10 cm/s";
  EXPECT_NE(h.find("FS120;"), std::string::npos);
  const device_test::HpglRun r = device_test::read_hpgl(h);
  std::vector<Seg> mm;
  for (Seg s : r.down) {
    s.a = {s.a.x / 40, s.a.y / 40}, s.b = {s.b.x / 40, s.b.y / 40};
    s.op = s.op == "pen 2" ? "score" : s.op == "pen 1" ? "cut" : "?";
    mm.push_back(s);
  }
  EXPECT_LT(device_test::deviation(mm, sheet_segments(mixed_sheet(), true)), 0.0125 + 1e-9) << "half a plotter unit";
}

TEST(Hpgl, OvercutAndBladeOffsetChangeOnlyWhatTheyShould) {
  const MachineProfile p = find_profile("hpgl-vinyl-600");  // 1 mm overcut, 0.25 mm blade offset
  const MachineProgram prog = build_program(mixed_sheet(), p);
  const device_test::HpglRun r = device_test::read_hpgl(to_hpgl(prog));
  std::vector<Seg> mm;
  for (Seg s : r.down) {
    s.a = {s.a.x / 40, s.a.y / 40}, s.b = {s.b.x / 40, s.b.y / 40};
    s.op = s.op == "pen 2" ? "score" : "cut";
    mm.push_back(s);
  }
  // The shaft stays within the blade offset of the contour (plus rounding) and covers it.
  const auto want = sheet_segments(mixed_sheet(), true);
  EXPECT_LT(device_test::one_way_deviation(mm, want), 0.25 + 0.02);
  EXPECT_LT(device_test::one_way_deviation(want, mm), 0.25 + 0.02);
  EXPECT_GT(device_test::total_length(mm, "cut"), device_test::total_length(want, "cut") + 3 * 1.0);
}

// ------------------------------------------------------------------------------------------------
// The real job, through the crdbrd program, read by independent interpreters.

layout_test::RunResult crdbrd(const std::string& args) {
  const char* bin = std::getenv("CRDBRD_BIN");
  const std::string b = bin && *bin ? bin : CRDBRD_BIN_DEFAULT;
  return layout_test::run(layout_test::quote(b) + " " + args);
}

TEST(RealJob, GcodeReadByGcodeToolpathIsTheLayout) {
  const fs::path job = device_test::job_copy("gcode");
  const auto made = crdbrd("program " + layout_test::quote(job.string()) + " --profile grbl-co2-600");
  ASSERT_EQ(made.exit_code, 0) << made.out;
  const fs::path script = fs::path(CRDBRD_GCODE_TOOLPATH_DIR) / "toolpath.js";
  ASSERT_TRUE(fs::exists(fs::path(CRDBRD_GCODE_TOOLPATH_DIR) / "node_modules" / "gcode-toolpath"))
      << "run scripts/setup.sh (npm ci in tests/device/gcode)";
  const auto read = layout_test::run("node " + layout_test::quote(script.string()) + " " +
                                     layout_test::quote((job / "sheet-1.gcode").string()));
  ASSERT_EQ(read.exit_code, 0) << read.out;
  std::vector<Seg> burns;
  std::istringstream in(read.out);
  for (std::string l; std::getline(in, l);) {
    if (l.empty()) continue;
    const auto j = nlohmann::json::parse(l);
    ASSERT_FALSE(j.contains("arc")) << "no arcs in a laser program";
    EXPECT_EQ(j["units"], "G21");
    EXPECT_EQ(j["distance"], "G90");
    if (j["motion"] == "G1" && j["spindle"] == "M4")
      burns.push_back({{j["x1"], j["y1"]}, {j["x2"], j["y2"]}, "any", 0});
  }
  std::vector<Seg> want = device_test::layout_segments(job);
  for (Seg& s : want) s.op = "any";
  ASSERT_GT(want.size(), 100u);
  EXPECT_LT(device_test::deviation(burns, want), 0.05);

  // And by the tests' own reader, with power: score at the score power, cuts at the cut power.
  const MachineProfile p = find_profile("grbl-co2-600");
  const device_test::GcodeRun r = device_test::read_gcode(layout_test::read_file(job / "sheet-1.gcode"), p.max_s);
  EXPECT_TRUE(r.problems.empty()) << r.problems.front();
  EXPECT_LT(r.longest_line, 80u);
  const auto tagged = tag_by_power(r.burns, p.op(Operation::score).power_percent / 100 * p.max_s,
                                   p.op(Operation::cut_outer).power_percent / 100 * p.max_s);
  std::vector<Seg> by_op = device_test::layout_segments(job);
  for (Seg& s : by_op) s.op = s.op == "score" ? "score" : "cut";
  EXPECT_LT(device_test::deviation(tagged, by_op), 0.05);
  // program.json reports the travel next to the layout's own order.
  const auto pj = nlohmann::json::parse(layout_test::read_file(job / "program.json"));
  EXPECT_LT(pj["sheets"][0]["travel_mm"].get<double>(), pj["sheets"][0]["naive_travel_mm"].get<double>());
  EXPECT_GT(pj["sheets"][0]["estimated_s"].get<double>(), 0);
  fs::remove_all(job);
}

TEST(RealJob, HpglReadByHp2xxIsTheLayout) {
  ASSERT_TRUE(layout_test::have_program("hp2xx")) << "run scripts/setup.sh (package hp2xx)";
  const fs::path job = device_test::job_copy("hpgl");
  // Without blade offset and overcut the knife's path is the layout's (hp2xx draws a pen).
  nlohmann::json prof = nlohmann::json::parse(crdbrd("profiles --show hpgl-vinyl-600").out);
  prof["name"] = "pen-plotter";
  prof["plotter"]["blade_offset_mm"] = 0;
  prof["plotter"]["overcut_mm"] = 0;
  std::ofstream(job / "pen.json") << prof.dump();
  const auto made = crdbrd("program " + layout_test::quote(job.string()) + " --profile " +
                           layout_test::quote((job / "pen.json").string()));
  ASSERT_EQ(made.exit_code, 0) << made.out;
  const auto read = layout_test::run("hp2xx -q -t -m hpgl -f - " + layout_test::quote((job / "sheet-1.hpgl").string()));
  ASSERT_EQ(read.exit_code, 0) << read.out;
  const device_test::HpglRun r = device_test::read_hpgl(read.out);
  ASSERT_GT(r.down.size(), 100u);
  // hp2xx moves the drawing to its own origin: align the lower-left corners of the two drawings.
  std::vector<Seg> want = device_test::layout_segments(job);
  auto lower_left = [](const std::vector<Seg>& s) {
    P m{1e18, 1e18};
    for (const Seg& g : s)
      for (P q : {g.a, g.b}) m = {std::min(m.x, q.x), std::min(m.y, q.y)};
    return m;
  };
  std::vector<Seg> got;
  for (Seg s : r.down) {
    s.a = {s.a.x / 40, s.a.y / 40}, s.b = {s.b.x / 40, s.b.y / 40};
    s.op = s.op == "pen 2" ? "score" : "cut";
    got.push_back(s);
  }
  for (Seg& s : want) s.op = s.op == "score" ? "score" : "cut";
  const P g0 = lower_left(got), w0 = lower_left(want);
  for (Seg& s : got) {
    s.a = {s.a.x - g0.x + w0.x, s.a.y - g0.y + w0.y};
    s.b = {s.b.x - g0.x + w0.x, s.b.y - g0.y + w0.y};
  }
  EXPECT_LT(device_test::deviation(got, want), 0.05);
  fs::remove_all(job);
}

}  // namespace

namespace {

TEST(ProgramLines, EveryMoveHasItsLineAndResumeStartsAtAContour) {
  const MachineProfile p = find_profile("grbl-diode-400");
  const MachineProgram prog = build_program(mixed_sheet(), p);
  const ProgramText t = gcode_text(prog);
  EXPECT_EQ(t.text, to_gcode(prog));
  std::size_t lines = 0;
  for (char c : t.text) lines += c == '\n';
  ASSERT_EQ(t.line_move.size(), lines);
  // Each move appears on exactly one line, in order.
  int last = -1;
  for (int m : t.line_move) {
    if (m < 0) continue;
    EXPECT_EQ(m, last + 1);
    last = m;
  }
  EXPECT_EQ(last + 1, static_cast<int>(prog.moves.size()));
  const ProgramText h = hpgl_text(prog);
  std::size_t hl = 0;
  for (char c : h.text) hl += c == '\n';
  EXPECT_EQ(h.line_move.size(), hl);

  // Resuming at contour 2: travel there with the beam off, then exactly the moves from there on.
  const int strokes = static_cast<int>(prog.toolpath.strokes.size());
  ASSERT_GE(strokes, 3);
  const MachineProgram r = resume_from(prog, 2);
  ASSERT_FALSE(r.moves.empty());
  EXPECT_FALSE(r.moves.front().cut);
  std::vector<Seg> want, got;
  Vec2 at{0, 0};
  for (const Move& m : prog.moves) {
    if (m.cut && m.stroke >= 2) want.push_back({{at.x, at.y}, {m.to.x, m.to.y}, "cut", 0});
    at = m.to;
  }
  at = {0, 0};
  for (const Move& m : r.moves) {
    if (m.cut) {
      EXPECT_GE(m.stroke, 2);
      got.push_back({{at.x, at.y}, {m.to.x, m.to.y}, "cut", 0});
    }
    at = m.to;
  }
  EXPECT_LT(device_test::deviation(got, want), 1e-9);
  EXPECT_NEAR(device_test::total_length(got), device_test::total_length(want), 1e-9);
  EXPECT_EQ(r.moves.back().to, (Vec2{0, 0}));
  // Past the last contour only the way home is left.
  const MachineProgram done = resume_from(prog, strokes);
  ASSERT_EQ(done.moves.size(), 1u);
  EXPECT_FALSE(done.moves[0].cut);
  const device_test::GcodeRun run = device_test::read_gcode(to_gcode(r), p.max_s);
  EXPECT_TRUE(run.problems.empty());
  EXPECT_EQ(run.m4, 1) << "a resumed program has the preamble";
}

}  // namespace
