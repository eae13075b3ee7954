// The GRBL streamer against the faults a tester found on the real GRBL 1.1h firmware (issue 16),
// each reproduced by the simulator over a real pseudo-terminal: the end-of-program hang (Idle
// with a line unanswered: one cycle start `~` releases it, or a stall naming the line), lost
// status reports (polling goes on; progress, executed_through and cut-state.json follow the
// `ok`s), and the gentle stop (feed hold, Hold:0, then the soft reset: no ALARM:3, the position
// kept, no burn after it).
#include <gtest/gtest.h>

#include <chrono>
#include <cstdio>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>

#include "crdbrd/device/cut_job.hpp"
#include "crdbrd/device/grbl_streamer.hpp"
#include "crdbrd/sim/grbl_simulator.hpp"
#include "crdbrd/sim/host.hpp"
#include "streamer_support.hpp"

namespace {

using namespace crdbrd;
using namespace crdbrd::device;
using namespace std::chrono_literals;
using streamer_test::has_event;
using streamer_test::last_reset_time;
namespace fs = std::filesystem;

MachineProfile co2() { return find_profile("grbl-co2-600"); }

/// The simulated laser of the profile on a pty (faults in `go`), and a link to it.
struct Rig {
  explicit Rig(sim::GrblOptions go = {}, double time_scale = 1000, bool open = true) {
    const MachineProfile p = co2();
    std::map<int, double> s = {{30, p.max_s}, {110, p.travel_speed_mm_min}, {111, p.travel_speed_mm_min},
                               {130, p.bed_width_mm}, {131, p.bed_height_mm}};
    for (const auto& [k, v] : go.settings) s[k] = v;
    go.settings = s;
    sim::HostOptions ho;
    ho.time_scale = time_scale;
    host = std::make_unique<sim::Host>(std::make_unique<sim::GrblSimulator>(go), ho);
    host->start();
    if (open) link = streamer_test::open_link(host->device_path(), "grbl");
  }
  std::int64_t lines() {
    std::int64_t n = 0;
    host->with_core([&](sim::MachineCore& c) { n = c.lines_received(); });
    return n;
  }
  double sim_now() {
    double t = 0;
    host->with_core([&](sim::MachineCore& c) { t = c.now(); });
    return t;
  }
  std::unique_ptr<sim::Host> host;
  std::unique_ptr<Transport> link;
};

const MachineProgram& job() {
  static const MachineProgram prog = streamer_test::real_program(co2());
  return prog;
}
const ProgramText& job_text() {
  static const ProgramText text = gcode_text(job());
  return text;
}
const std::vector<std::string>& job_lines() {
  static const std::vector<std::string> lines = [] {
    std::vector<std::string> v;
    std::istringstream in(job_text().text);
    for (std::string l; std::getline(in, l);) v.push_back(l);
    return v;
  }();
  return lines;
}

/// The program's last `M5` (0-based line): where the firmware was seen to hang.
std::size_t last_m5() {
  const auto& l = job_lines();
  for (std::size_t i = l.size(); i-- > 0;)
    if (l[i].rfind("M5", 0) == 0) return i;
  ADD_FAILURE() << "the program has no M5";
  return 0;
}

std::vector<device_test::Seg> trace_burns(const sim::Trace& t) {
  std::vector<device_test::Seg> out;
  for (const auto& s : t.segments)
    if (s.on) out.push_back({{s.from[0], s.from[1]}, {s.to[0], s.to[1]}, "on", s.power});
  return out;
}

/// True when the machine ran program line `i` (0-based; machine line base + i + 1) to its end,
/// or the line does not move.
bool ran(const sim::Trace& trace, std::int64_t base, std::int64_t i) {
  const int m = job_text().line_move[static_cast<std::size_t>(i)];
  if (m < 0) return true;
  const Vec2 to = job().moves[static_cast<std::size_t>(m)].to;
  const Vec2 from = m > 0 ? job().moves[static_cast<std::size_t>(m - 1)].to : Vec2{0, 0};
  if (std::hypot(to.x - from.x, to.y - from.y) < 1e-4) return true;
  for (const auto& s : trace.segments)
    if (s.line == base + i + 1 && std::abs(s.to[0] - to.x) < 1e-6 && std::abs(s.to[1] - to.y) < 1e-6) return true;
  return false;
}

// ------------------------------------------------------------------------------------------------

TEST(GrblFaults, IdleWithALineUnansweredIsReleasedByOneCycleStart) {
  sim::GrblOptions go;
  const std::size_t m5 = last_m5();
  // Line numbers on the machine: connect sends `$I` and `$$` first (2 lines).
  go.hang_at_line = 2 + static_cast<std::int64_t>(m5) + 1;
  Rig hung(go, 1000);
  GrblStreamOptions so;
  so.idle_hang_timeout = 300ms;
  GrblStreamer g(*hung.link, so);
  g.connect();
  ASSERT_EQ(hung.lines(), 2) << "the test's line numbering assumes `$I` and `$$` before the program";
  StreamControl c;
  const StreamResult r = g.stream(job(), job_text(), c);
  ASSERT_EQ(r.outcome, StreamOutcome::done) << r.message;
  const sim::Trace t = hung.host->trace();
  EXPECT_TRUE(has_event(t, "hang (fault)")) << "the fault did not happen: the test proves nothing";
  EXPECT_TRUE(has_event(t, "hang released by ~"));
  bool noted = false;
  for (const std::string& n : r.notes)
    if (n.find("line " + std::to_string(m5 + 1)) != std::string::npos && n.find("cycle start (~)") != std::string::npos)
      noted = true;
  EXPECT_TRUE(noted) << "the note names the line and the cycle start";
  EXPECT_EQ(t.counters.alarms, 0);
  EXPECT_LT(device_test::deviation(trace_burns(t), streamer_test::program_burns(job())), 0.01);
}

TEST(GrblFaults, AHangThatACycleStartDoesNotReleaseIsAStallNamingTheLine) {
  sim::GrblOptions go;
  const std::size_t m5 = last_m5();
  go.hang_at_line = 2 + static_cast<std::int64_t>(m5) + 1;
  go.hang_ignores_cycle_start = true;
  Rig rig(go, 1000);
  GrblStreamOptions so;
  so.idle_hang_timeout = 300ms;
  GrblStreamer g(*rig.link, so);
  g.connect();
  ASSERT_EQ(rig.lines(), 2);
  StreamControl c;
  const StreamResult r = g.stream(job(), job_text(), c);
  ASSERT_EQ(r.outcome, StreamOutcome::timeout) << r.message;
  EXPECT_EQ(r.error_line, static_cast<std::int64_t>(m5));
  EXPECT_NE(r.message.find("line " + std::to_string(m5 + 1) + ": " + job_lines()[m5]), std::string::npos) << r.message;
  EXPECT_NE(r.message.find("cycle start (~)"), std::string::npos) << r.message;
  // Everything before the hung line ran (the machine was Idle after answering it): the resume
  // point is right after it, not at the start.
  EXPECT_EQ(r.executed_through, static_cast<std::int64_t>(m5) - 1);
  ASSERT_TRUE(rig.host->wait_idle(10s));
  const sim::Trace t = rig.host->trace();
  EXPECT_TRUE(has_event(t, "hang (fault)"));
  EXPECT_EQ(t.counters.alarms, 0) << "the reset came while Idle";
  const double reset_at = last_reset_time(t);
  ASSERT_GT(reset_at, 0) << "the unanswered lines are flushed";
  for (const auto& s : t.segments) EXPECT_FALSE(s.on && s.t_start_s >= reset_at) << "a burn after the reset";
  for (std::int64_t i = 0; i <= r.executed_through; i += 7) ASSERT_TRUE(ran(t, 2, i)) << i;
}

TEST(GrblFaults, PollingGoesOnThroughLostStatusReportsAndProgressFollowsTheOks) {
  sim::GrblOptions go;
  go.drop_status_every = 2;  // every other `?` unanswered, for the whole job
  Rig rig(go, 60);
  GrblStreamOptions so;
  so.status_loss = 300ms;
  GrblStreamer g(*rig.link, so);
  g.connect();
  StreamControl c;
  int progress_events = 0;
  const StreamResult r = g.stream(job(), job_text(), c, [&](const Progress&) { ++progress_events; });
  ASSERT_EQ(r.outcome, StreamOutcome::done) << r.message;
  std::int64_t dropped = 0;
  rig.host->with_core([&](sim::MachineCore& core) { dropped = static_cast<sim::GrblSimulator&>(core).statuses_dropped(); });
  const sim::Trace t = rig.host->trace();
  EXPECT_GT(dropped, 5) << "the fault did not happen";
  // Two misses in a row used to end the polling: now the answered reports keep coming.
  EXPECT_GT(t.counters.status_reports, dropped - 2) << "polling stopped after lost reports";
  bool noted = false;
  for (const std::string& n : r.notes) noted = noted || n.find("status report(s) did not come") != std::string::npos;
  EXPECT_TRUE(noted);
  EXPECT_GT(progress_events, 10);
}

TEST(GrblFaults, NoStatusReportsForMostOfTheJobProgressAndTheResumePointFollowTheOks) {
  const fs::path dir = device_test::job_copy("status_lost");
  // Simulated seconds of the job, for the window in which every `?` goes unanswered.
  const double total = job().estimated_s;
  ASSERT_GT(total, 50);
  sim::GrblOptions go;
  go.drop_status_from_s = 0.1 * total;
  go.drop_status_until_s = 0.85 * total;
  Rig rig(go, 30, false);
  CutOptions o;
  o.job_dir = dir.string();
  o.device_uri = "grbl:serial:" + rig.host->device_path() + "?baud=4000000";
  o.profile = "grbl-co2-600";
  StreamControl c;
  // While no status report comes, the executed line must still advance, never past what the
  // machine ran, and cut-state.json's resume point with it.
  std::int64_t first_in_window = -1, last_in_window = -1;
  int max_state_stroke_in_window = -1, state_stroke_at_start = -1;
  int checked = 0, worst_lag = 0;
  const CutReport rep = run_cut(o, c, [&](const CutEvent& e) {
    if (e.kind != CutEvent::Kind::progress) return;
    const double now = rig.sim_now();
    if (now < go.drop_status_from_s + 2 || now > go.drop_status_until_s) return;
    const std::int64_t et = e.progress.executed_through;
    if (first_in_window < 0) first_in_window = et;
    last_in_window = et;
    int stroke = -1;
    try {
      stroke = nlohmann::json::parse(layout_test::read_file(dir / "cut-state.json")).value("resume_stroke", -1);
    } catch (...) {
    }
    if (state_stroke_at_start < 0) state_stroke_at_start = stroke;
    max_state_stroke_in_window = std::max(max_state_stroke_in_window, stroke);
    {
      // The contour the machine is cutting now (its last segment's line; `$I`, `$$` came first).
      const sim::Trace t = rig.host->trace();
      const std::int64_t ml = t.segments.empty() ? -1 : t.segments.back().line - 3;
      const int mv = ml >= 0 ? job_text().line_move[static_cast<std::size_t>(ml)] : -1;
      if (mv >= 0 && stroke >= 0) worst_lag = std::max(worst_lag, job().moves[static_cast<std::size_t>(mv)].stroke - stroke);
    }
    if (et >= 0 && ++checked % 5 == 0) {
      const sim::Trace t = rig.host->trace();
      // Machine line numbers: `$I`, `$$` first.
      EXPECT_TRUE(ran(t, 2, et)) << "executed_through " << et << " claims a line the machine has not run";
    }
  });
  ASSERT_EQ(rep.result.outcome, StreamOutcome::done) << rep.result.message;
  std::int64_t dropped = 0;
  rig.host->with_core([&](sim::MachineCore& core) { dropped = static_cast<sim::GrblSimulator&>(core).statuses_dropped(); });
  // At most two `?` are outstanding, each given up after status_loss: about 2 a second go
  // unanswered while none is answered (and the job ends only on an Idle report after the window:
  // polling went on).
  EXPECT_GT(dropped, 4) << "the fault did not happen";
  ASSERT_GE(first_in_window, 0) << "no progress at all while the status reports were lost";
  const auto n = static_cast<std::int64_t>(job_text().line_move.size());
  // The window is 2/3 of the job's time; a quarter of its lines is far from standing still (with
  // the planner's coarser outlines since issue 19 a third was reached by a few lines only, under load).
  EXPECT_GT(last_in_window - first_in_window, n / 4) << "progress stood still without status reports";
  EXPECT_GT(max_state_stroke_in_window, state_stroke_at_start) << "cut-state.json stood still";
  EXPECT_LE(worst_lag, 2) << "cut-state.json fell behind the machine by " << worst_lag << " contours";
  EXPECT_GT(checked, 5);
  const std::string log = layout_test::read_file(dir / "cut.log");
  EXPECT_NE(log.find("status report(s) did not come"), std::string::npos) << log;
  fs::remove_all(dir);
}

TEST(GrblFaults, AbortHoldsWaitsForHold0ThenResetsWithoutAlarmAndKeepsThePosition) {
  Rig rig({}, 300);
  GrblStreamer g(*rig.link);
  g.connect();
  StreamControl c;
  bool cutting_seen = false;
  const StreamResult r = g.stream(job(), job_text(), c, [&](const Progress& p) {
    // Abort while the beam is on and the machine moves.
    if (p.percent > 30 && p.state == "Run" && p.operation.rfind("cut", 0) == 0) {
      cutting_seen = true;
      c.abort = true;
    }
  });
  ASSERT_TRUE(cutting_seen);
  EXPECT_EQ(r.outcome, StreamOutcome::aborted) << r.message;
  EXPECT_NE(r.message.find("feed hold, stopped (Hold:0)"), std::string::npos) << r.message;
  ASSERT_TRUE(rig.host->wait_idle(10s));
  const sim::Trace t = rig.host->trace();
  EXPECT_EQ(t.counters.alarms, 0) << "a reset in motion (ALARM:3)";
  EXPECT_FALSE(has_event(t, "position lost"));
  EXPECT_EQ(t.final_state, "Idle");
  bool lost = true;
  std::array<double, 3> pos{};
  rig.host->with_core([&](sim::MachineCore& core) {
    lost = static_cast<sim::GrblSimulator&>(core).position_lost();
    pos = static_cast<sim::GrblSimulator&>(core).position();
  });
  EXPECT_FALSE(lost);
  ASSERT_FALSE(t.segments.empty());
  EXPECT_NEAR(pos[0], t.segments.back().to[0], 1e-6) << "the machine is where its last move ended";
  EXPECT_NEAR(r.last_position_mm.x, pos[0], 0.01) << "the streamer saw the final position";
  const double reset_at = last_reset_time(t);
  ASSERT_GT(reset_at, 0);
  for (const auto& s : t.segments) EXPECT_FALSE(s.on && s.t_end_s > reset_at + 1e-9) << "a burn after the reset";
  EXPECT_GT(r.executed_through, 10);
  for (std::int64_t i = 0; i <= r.executed_through; i += 5) ASSERT_TRUE(ran(t, 2, i)) << i;
}

TEST(GrblFaults, WhenHold0DoesNotComeInTimeTheResetIsSentAnyway) {
  Rig rig({}, 300);
  GrblStreamOptions so;
  so.stop_hold_timeout = 0ms;  // no time to decelerate: the reset hits the moving machine
  GrblStreamer g(*rig.link, so);
  g.connect();
  StreamControl c;
  const StreamResult r = g.stream(job(), job_text(), c, [&](const Progress& p) {
    if (p.percent > 30 && p.state == "Run") c.abort = true;
  });
  EXPECT_EQ(r.outcome, StreamOutcome::aborted) << r.message;
  EXPECT_NE(r.message.find("Hold:0 did not come within 0 s: soft reset (beam off) anyway"), std::string::npos) << r.message;
  ASSERT_TRUE(rig.host->wait_idle(10s));
  const sim::Trace t = rig.host->trace();
  const double reset_at = last_reset_time(t);
  ASSERT_GT(reset_at, 0);
  for (const auto& s : t.segments) EXPECT_FALSE(s.on && s.t_end_s > reset_at + 1e-9) << "a burn after the reset";
}

}  // namespace
