// The GRBL streamer against the GRBL 1.1 simulator over real pseudo-terminals (and once over
// TCP): connect (banner first, `$I`, `$$`), the checks, the real job streamed with character
// counting and send-response (the trace burns exactly the program's cuts), status polling,
// pause/resume, abort, error, alarm, a lost link and a stall — and executed_through, which a
// resume relies on, never claims a line the machine did not run.
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <set>
#include <sstream>
#include <string>

#include "crdbrd/device/grbl_streamer.hpp"
#include "crdbrd/sim/grbl_simulator.hpp"
#include "crdbrd/sim/host.hpp"
#include "crdbrd/sim/hpgl_simulator.hpp"
#include "streamer_support.hpp"

namespace {

using namespace crdbrd;
using namespace crdbrd::device;
using namespace std::chrono_literals;
using streamer_test::has_event;
using streamer_test::last_reset_time;
using streamer_test::Clock;

/// The simulated laser the profile describes, on a pty, and a link to it.
struct Rig {
  explicit Rig(const MachineProfile& profile, sim::GrblOptions go = {}, sim::HostOptions ho = {},
               double time_scale = 1000) {
    std::map<int, double> s = {{30, profile.max_s},
                               {110, profile.travel_speed_mm_min},
                               {111, profile.travel_speed_mm_min},
                               {130, profile.bed_width_mm},
                               {131, profile.bed_height_mm}};
    for (const auto& [k, v] : go.settings) s[k] = v;
    go.settings = s;
    ho.time_scale = time_scale;
    host = std::make_unique<sim::Host>(std::make_unique<sim::GrblSimulator>(go), ho);
    host->start();
    link = ho.endpoint == sim::EndpointKind::tcp ? streamer_test::open_tcp_link(host->tcp_port(), "grbl")
                                                 : streamer_test::open_link(host->device_path(), "grbl");
  }
  /// Lines the machine has received so far (the program's line k is then machine line base + k + 1).
  std::int64_t lines() {
    std::int64_t n = 0;
    host->with_core([&](sim::MachineCore& c) { n = c.lines_received(); });
    return n;
  }
  std::unique_ptr<sim::Host> host;
  std::unique_ptr<Transport> link;
};

MachineProfile co2() { return find_profile("grbl-co2-600"); }

const MachineProgram& job() {
  static const MachineProgram prog = streamer_test::real_program(co2());
  return prog;
}
const ProgramText& job_text() {
  static const ProgramText text = gcode_text(job());
  return text;
}

/// Burn segments of a trace, op "on".
std::vector<device_test::Seg> trace_burns(const sim::Trace& t) {
  std::vector<device_test::Seg> out;
  for (const auto& s : t.segments)
    if (s.on) out.push_back({{s.from[0], s.from[1]}, {s.to[0], s.to[1]}, "on", s.power});
  return out;
}

/// Every program line up to `through` that moves was run to its end by the machine.
void expect_executed(const sim::Trace& trace, const MachineProgram& prog, const ProgramText& text, std::int64_t base,
                     std::int64_t through) {
  for (std::int64_t i = 0; i <= through; ++i) {
    const int m = text.line_move[static_cast<std::size_t>(i)];
    if (m < 0) continue;
    const Vec2 to = prog.moves[static_cast<std::size_t>(m)].to;
    const Vec2 from = m > 0 ? prog.moves[static_cast<std::size_t>(m - 1)].to : Vec2{0, 0};
    if (std::hypot(to.x - from.x, to.y - from.y) < 1e-4) continue;  // no steps: the planner drops it
    bool done = false;
    for (const auto& s : trace.segments)
      if (s.line == base + i + 1 && std::abs(s.to[0] - to.x) < 1e-6 && std::abs(s.to[1] - to.y) < 1e-6) done = true;
    ASSERT_TRUE(done) << "line " << i << " (" << i + base + 1 << " on the machine) counted executed, but the trace did not run it; executed_through "
                      << through;
  }
}

/// Program line `i` (0-based) as sent.
std::string detail_line(std::size_t i) {
  static const std::vector<std::string> lines = [] {
    std::vector<std::string> v;
    std::istringstream in(job_text().text);
    for (std::string l; std::getline(in, l);) v.push_back(l);
    return v;
  }();
  return lines.at(i);
}

// ------------------------------------------------------------------------------------------------

TEST(GrblStreamer, ConnectWaitsForTheBannerAndReadsInfoAndSettings) {
  sim::GrblOptions go;
  go.settings = {{32, 1}, {30, 1000}};
  Rig rig(co2(), go);
  GrblStreamer g(*rig.link);
  const GrblInfo& info = g.connect();
  EXPECT_EQ(info.version, "1.1h.20190825");
  EXPECT_EQ(info.rx_buffer_bytes, 128);
  EXPECT_EQ(info.planner_blocks, 15);
  EXPECT_DOUBLE_EQ(info.max_s(), 1000);
  EXPECT_TRUE(info.laser_mode());
  EXPECT_DOUBLE_EQ(info.travel_mm().x, co2().bed_width_mm);
  EXPECT_DOUBLE_EQ(info.travel_mm().y, co2().bed_height_mm);
  const sim::Trace t = rig.host->trace();
  // Only `$I` and `$$` were sent, after the banner (a byte before it would be in the count:
  // the reset on connect clears the RX buffer, not the counter).
  EXPECT_EQ(t.counters.bytes_received, 6);
  EXPECT_EQ(t.counters.lines, 2);
  EXPECT_EQ(t.counters.overrun_bytes, 0);
}

TEST(GrblStreamer, ConnectWithoutABannerSoftResetsOnce) {
  sim::GrblOptions go;
  go.reset_on_connect = false;  // a board without auto-reset says nothing when the port opens
  Rig rig(co2(), go);
  GrblStreamOptions so;
  so.banner_timeout = 400ms;
  GrblStreamer g(*rig.link, so);
  g.connect();
  const sim::Trace t = rig.host->trace();
  EXPECT_EQ(t.counters.resets, 1);
  EXPECT_EQ(t.counters.bytes_received, 1 + 6);  // 0x18, then $I and $$
}

TEST(GrblStreamer, ConnectToSomethingSilentThrowsDeviceError) {
  // Not a GRBL: a plotter says nothing, not even after the soft reset.
  sim::Host host(std::make_unique<sim::HpglSimulator>(), sim::HostOptions{});
  host.start();
  auto link = streamer_test::open_link(host.device_path(), "grbl");
  GrblStreamOptions so;
  so.banner_timeout = 300ms;
  GrblStreamer g(*link, so);
  const Error e = device_test::thrown([&] { g.connect(); });
  EXPECT_EQ(e.code(), ExitCode::device_error) << e.what();
  EXPECT_NE(std::string(e.what()).find("banner"), std::string::npos) << e.what();
}

TEST(GrblStreamer, GrblHalLikeRxBufferOf1024IsUsed) {
  sim::GrblOptions go;
  go.rx_buffer_bytes = 1024;
  go.planner_blocks = 35;
  go.version = "1.1f.20230126";
  Rig rig(co2(), go, {}, 500);
  GrblStreamer g(*rig.link);
  const GrblInfo& info = g.connect();
  EXPECT_EQ(info.rx_buffer_bytes, 1024);
  EXPECT_EQ(info.planner_blocks, 35);
  EXPECT_EQ(info.version, "1.1f.20230126");
  StreamControl c;
  int max_rx = 0;
  const StreamResult r = g.stream(job(), job_text(), c, [&](const Progress&) {
    rig.host->with_core([&](sim::MachineCore& core) { max_rx = std::max(max_rx, static_cast<sim::GrblSimulator&>(core).rx_fill()); });
  });
  EXPECT_EQ(r.outcome, StreamOutcome::done) << r.message;
  const sim::Trace t = rig.host->trace();
  EXPECT_EQ(t.counters.overrun_bytes, 0);
  EXPECT_GT(max_rx, 128) << "more than a Grbl buffer's worth in flight";
  EXPECT_LT(device_test::deviation(trace_burns(t), streamer_test::program_burns(job())), 0.01);
}

TEST(GrblStreamer, CheckRefusesTravelPowerAndNonLaserMode) {
  {
    sim::GrblOptions go;
    go.settings = {{130, 300}, {131, 300}};
    Rig rig(co2(), go);
    GrblStreamer g(*rig.link);
    g.connect();
    const Error e = device_test::thrown([&] { g.check(job()); });
    EXPECT_EQ(e.code(), ExitCode::program_refused);
    EXPECT_NE(std::string(e.what()).find("$130"), std::string::npos) << e.what();
  }
  {
    sim::GrblOptions go;
    go.settings = {{30, co2().max_s / 4}};
    Rig rig(co2(), go);
    GrblStreamer g(*rig.link);
    g.connect();
    const Error e = device_test::thrown([&] { g.check(job()); });
    EXPECT_EQ(e.code(), ExitCode::program_refused);
    EXPECT_NE(std::string(e.what()).find("$30"), std::string::npos) << e.what();
  }
  {
    sim::GrblOptions go;
    go.settings = {{32, 0}};
    Rig rig(co2(), go);
    GrblStreamer g(*rig.link);
    g.connect();
    const Error e = device_test::thrown([&] { g.check(job()); });
    EXPECT_EQ(e.code(), ExitCode::program_refused);
    EXPECT_NE(std::string(e.what()).find("$32"), std::string::npos) << e.what();
    GrblStreamOptions forced;
    forced.force = true;
    forced.banner_timeout = 300ms;
    GrblStreamer f(*rig.link, forced);
    f.connect();  // no banner now: it soft-resets once
    EXPECT_NO_THROW(f.check(job()));
  }
  {
    Rig rig(co2());
    GrblStreamer g(*rig.link);
    g.connect();
    EXPECT_NO_THROW(g.check(job()));
  }
}

void full_job(bool character_counting) {
  Rig rig(co2(), {}, {}, 3000);
  GrblStreamOptions so;
  so.character_counting = character_counting;
  GrblStreamer g(*rig.link, so);
  g.connect();
  g.check(job());
  StreamControl c;
  int reports = 0;
  double last_percent = 0;
  bool monotone = true;
  std::set<std::string> ops;
  const auto t0 = Clock::now();
  const StreamResult r = g.stream(job(), job_text(), c, [&](const Progress& p) {
    ++reports;
    monotone = monotone && p.percent + 1e-9 >= last_percent;
    last_percent = p.percent;
    if (p.executing_line >= 0) ops.insert(p.operation);
    EXPECT_EQ(p.lines_total, job_text().line_move.size());
  });
  const double elapsed = std::chrono::duration<double>(Clock::now() - t0).count();
  ASSERT_EQ(r.outcome, StreamOutcome::done) << r.message;
  EXPECT_EQ(r.executed_through, static_cast<std::int64_t>(job_text().line_move.size()) - 1);
  EXPECT_EQ(r.lines_acked, job_text().line_move.size());
  EXPECT_NEAR(r.last_position_mm.x, 0, 1e-3);
  EXPECT_NEAR(r.last_position_mm.y, 0, 1e-3);
  ASSERT_TRUE(rig.host->wait_idle(10s));
  const sim::Trace t = rig.host->trace();
  EXPECT_EQ(t.counters.overrun_bytes, 0);
  EXPECT_EQ(t.counters.errors, 0);
  EXPECT_EQ(t.final_state, "Idle");
  const auto burns = trace_burns(t);
  ASSERT_GT(burns.size(), 100u);
  EXPECT_LT(device_test::deviation(burns, streamer_test::program_burns(job())), 0.01);
  // Polling: at most 5 Hz (loose: the count over the real time, plus the ones around the job).
  EXPECT_GT(reports, 0);
  EXPECT_LE(t.counters.status_reports, 5.0 * elapsed + 4) << elapsed << " s";
  EXPECT_TRUE(monotone);
  EXPECT_TRUE(ops.count("travel") || ops.count("cut-outer") || ops.count("cut-inner") || ops.count("score"));
  std::printf("%s: %zu lines in %.2f s, %d progress reports, %lld status reports\n",
              character_counting ? "character counting" : "send-response", job_text().line_move.size(), elapsed,
              reports, static_cast<long long>(t.counters.status_reports));
}

TEST(GrblStreamer, RealJobWithCharacterCountingBurnsTheProgram) { full_job(true); }
TEST(GrblStreamer, RealJobWithSendResponseBurnsTheProgram) { full_job(false); }

TEST(GrblStreamer, StatusPollingStaysAtOrBelow5Hz) {
  // A slow machine (real time): the job takes seconds, the polls are counted.
  Rig rig(co2(), {}, {}, 40);
  GrblStreamer g(*rig.link);
  g.connect();
  StreamControl c;
  const auto t0 = Clock::now();
  std::int64_t before = rig.host->trace().counters.status_reports;
  int reports = 0;
  g.stream(job(), job_text(), c, [&](const Progress& p) {
    if (++reports == 1) before = rig.host->trace().counters.status_reports - 1;
    if (std::chrono::duration<double>(Clock::now() - t0).count() > 2.0) c.abort = true;
    (void)p;
  });
  const double elapsed = std::chrono::duration<double>(Clock::now() - t0).count();
  const std::int64_t polls = rig.host->trace().counters.status_reports - before;
  EXPECT_GE(polls, 5) << elapsed;
  EXPECT_LE(polls, 5.0 * elapsed + 3) << elapsed;
}

TEST(GrblStreamer, PauseHoldsThenResumesAndCompletes) {
  Rig rig(co2(), {}, {}, 300);
  GrblStreamer g(*rig.link);
  g.connect();
  StreamControl c;
  std::vector<std::string> states;
  int held_reports = 0;
  bool resumed = false;
  const StreamResult r = g.stream(job(), job_text(), c, [&](const Progress& p) {
    if (states.empty() || states.back() != p.state) states.push_back(p.state);
    if (!resumed && !c.hold && p.percent > 10) c.hold = true;
    if (c.hold && p.state == "Hold:0" && ++held_reports >= 3) {
      c.hold = false;
      resumed = true;
    }
  });
  ASSERT_EQ(r.outcome, StreamOutcome::done) << r.message;
  const auto hold = std::find(states.begin(), states.end(), "Hold:0");
  ASSERT_NE(hold, states.end());
  EXPECT_NE(std::find(hold, states.end(), "Run"), states.end()) << "Run again after the hold";
  ASSERT_TRUE(rig.host->wait_idle(10s));
  const sim::Trace t = rig.host->trace();
  EXPECT_EQ(t.counters.overrun_bytes, 0);
  EXPECT_LT(device_test::deviation(trace_burns(t), streamer_test::program_burns(job())), 0.01);
}

TEST(GrblStreamer, AbortResetsWithTheBeamOffAndReportsWhereItStopped) {
  Rig rig(co2(), {}, {}, 300);
  GrblStreamer g(*rig.link);
  g.connect();
  const std::int64_t base = rig.lines();
  StreamControl c;
  const StreamResult r = g.stream(job(), job_text(), c, [&](const Progress& p) {
    if (p.percent > 30) c.abort = true;
  });
  EXPECT_EQ(r.outcome, StreamOutcome::aborted) << r.message;
  ASSERT_TRUE(rig.host->wait_idle(10s));
  const sim::Trace t = rig.host->trace();
  const double reset_at = last_reset_time(t);
  ASSERT_GT(reset_at, 0);
  for (const auto& s : t.segments) EXPECT_FALSE(s.on && s.t_start_s >= reset_at) << "a burn after the reset";
  EXPECT_GT(r.executed_through, 10);
  EXPECT_LT(r.executed_through, static_cast<std::int64_t>(job_text().line_move.size()) - 1);
  expect_executed(t, job(), job_text(), base, r.executed_through);
  std::printf("aborted: executed through line %lld of %zu\n", static_cast<long long>(r.executed_through),
              job_text().line_move.size());
}

/// A motion line well inside the job (0-based program line).
std::size_t cut_line_at(double fraction) {
  const auto& lm = job_text().line_move;
  std::size_t i = static_cast<std::size_t>(fraction * static_cast<double>(lm.size()));
  while (i < lm.size() && (lm[i] < 0 || !job().moves[static_cast<std::size_t>(lm[i])].cut)) ++i;
  return i;
}

TEST(GrblStreamer, ErrorStopsTheJobDecodedAtItsLine) {
  for (const bool cc : {true, false}) {
    const std::size_t bad = cut_line_at(0.4);
    sim::GrblOptions go;
    go.fault = sim::LineFault{static_cast<std::int64_t>(bad) + 3, "error:22"};  // after $I and $$
    Rig rig(co2(), go, {}, 100);
    GrblStreamOptions so;
    so.character_counting = cc;
    GrblStreamer g(*rig.link, so);
    g.connect();
    const std::int64_t base = rig.lines();
    ASSERT_EQ(base, 2);
    StreamControl c;
    const StreamResult r = g.stream(job(), job_text(), c);
    EXPECT_EQ(r.outcome, StreamOutcome::error);
    EXPECT_EQ(r.error_line, static_cast<std::int64_t>(bad));
    EXPECT_NE(r.message.find("error:22"), std::string::npos) << r.message;
    EXPECT_NE(r.message.find("undefined feed rate"), std::string::npos) << r.message;
    EXPECT_NE(r.message.find("line " + std::to_string(bad + 1)), std::string::npos) << r.message;
    EXPECT_LT(r.executed_through, static_cast<std::int64_t>(bad));
    ASSERT_TRUE(rig.host->wait_idle(10s));
    const sim::Trace t = rig.host->trace();
    // The beam is off from the reset on; the lines after the bad one that GRBL ran before the
    // reset reached it (its RX buffer had them: the reason for the reset) are few.
    // With character counting the streamer resets only when lines after the bad one were in
    // flight at the error; under load it may have had only the bad line out (then it is the
    // send-response case: nothing after it was sent, the planned moves finish).
    const bool reset_on_error = t.counters.resets > 1;  // the first is the reset on connect
    const double reset_at = last_reset_time(t);
    int spilled = 0;
    for (const auto& s : t.segments) {
      if (cc && reset_on_error) {
        EXPECT_FALSE(s.on && s.t_start_s >= reset_at) << "a burn after the reset";
      }
      if (s.line > base + static_cast<std::int64_t>(bad) + 1) ++spilled;
    }
    if (cc && !reset_on_error) {
      EXPECT_EQ(spilled, 0) << "no reset: then nothing after the bad line was sent";
    } else if (cc) {
      EXPECT_GT(reset_at, 0);
      // At most what fitted in the RX buffer after the bad line.
      int fit = 0;
      for (std::size_t i = bad + 1, bytes = 0; i < job_text().line_move.size(); ++i, ++fit) {
        bytes += detail_line(i).size() + 1;
        if (bytes > 127) break;
      }
      EXPECT_LE(spilled, fit);
      std::printf("error with character counting: %d lines after the bad one ran before the reset (at most %d)\n", spilled, fit);
    } else {
      EXPECT_EQ(spilled, 0) << "send-response: nothing after the bad line was sent";
    }
    expect_executed(t, job(), job_text(), base, r.executed_through);
    if (!cc) {
      // One line in flight: the planned moves were let finish, no reset.
      EXPECT_EQ(t.counters.resets, 1);  // the reset on connect only
      EXPECT_EQ(r.executed_through, static_cast<std::int64_t>(bad) - 1);
    }
  }
}

TEST(GrblStreamer, AlarmStopsAndIsNeverUnlocked) {
  const std::size_t bad = cut_line_at(0.3);
  sim::GrblOptions go;
  go.fault = sim::LineFault{static_cast<std::int64_t>(bad) + 3, "ALARM:1"};
  Rig rig(co2(), go, {}, 1000);
  GrblStreamer g(*rig.link);
  g.connect();
  const std::int64_t base = rig.lines();
  StreamControl c;
  const StreamResult r = g.stream(job(), job_text(), c);
  EXPECT_EQ(r.outcome, StreamOutcome::alarm) << r.message;
  EXPECT_NE(r.message.find("hard limit"), std::string::npos) << r.message;
  EXPECT_EQ(r.error_line, static_cast<std::int64_t>(bad));
  ASSERT_TRUE(rig.host->wait_idle(10s));
  const sim::Trace t = rig.host->trace();
  EXPECT_EQ(t.final_state, "Alarm") << "never unlocked ($X)";
  EXPECT_LT(r.executed_through, static_cast<std::int64_t>(bad));
  expect_executed(t, job(), job_text(), base, r.executed_through);
  for (const auto& s : t.segments) EXPECT_LE(s.line, base + static_cast<std::int64_t>(bad));
  // Only the operator unlocks.
  g.unlock();
  ASSERT_TRUE(rig.host->wait_idle(10s));
  EXPECT_EQ(rig.host->trace().final_state, "Idle");
}

TEST(GrblStreamer, MachineInAlarmBeforeTheJobGetsNothing) {
  sim::GrblOptions go;
  go.settings = {{22, 1}};  // homing enabled: Alarm at power-on until $H or $X
  Rig rig(co2(), go);
  GrblStreamer g(*rig.link);
  g.connect();
  const std::int64_t before = rig.lines();
  StreamControl c;
  const StreamResult r = g.stream(job(), job_text(), c);
  EXPECT_EQ(r.outcome, StreamOutcome::alarm);
  EXPECT_NE(r.message.find("Alarm"), std::string::npos) << r.message;
  EXPECT_EQ(r.executed_through, -1);
  EXPECT_EQ(rig.lines(), before) << "no line was sent";
}

TEST(GrblStreamer, LostLinkMidJobIsOutcomeLostWithAConservativeExecutedThrough) {
  sim::HostOptions ho;
  ho.faults.drop_after_bytes = static_cast<std::int64_t>(job_text().text.size() / 2);
  Rig rig(co2(), {}, ho, 20);
  GrblStreamer g(*rig.link);
  g.connect();
  const std::int64_t base = rig.lines();
  StreamControl c;
  const StreamResult r = g.stream(job(), job_text(), c, [&](const Progress& p) {
    if (std::getenv("CRDBRD_TEST_VERBOSE"))
      std::printf("%s line %lld %.1f%% at %.3f,%.3f\n", p.state.c_str(), static_cast<long long>(p.executing_line), p.percent,
                  p.position_mm.x, p.position_mm.y);
  });
  EXPECT_EQ(r.outcome, StreamOutcome::lost) << r.message;
  ASSERT_TRUE(rig.host->wait_idle(10s));
  const sim::Trace t = rig.host->trace();
  EXPECT_GT(r.executed_through, 0);
  expect_executed(t, job(), job_text(), base, r.executed_through);
  std::printf("lost: executed through line %lld, the machine ran through line %lld\n",
              static_cast<long long>(r.executed_through), static_cast<long long>(t.segments.back().line - base - 1));
}

TEST(GrblStreamer, StalledMachineTimesOut) {
  sim::HostOptions ho;
  ho.faults.stall_at_line = static_cast<std::int64_t>(cut_line_at(0.2)) + 3;
  ho.faults.stall_s = -1;
  Rig rig(co2(), {}, ho, 1000);
  GrblStreamOptions so;
  so.stall_timeout = 1000ms;
  GrblStreamer g(*rig.link, so);
  g.connect();
  StreamControl c;
  const auto t0 = Clock::now();
  const StreamResult r = g.stream(job(), job_text(), c);
  EXPECT_EQ(r.outcome, StreamOutcome::timeout) << r.message;
  EXPECT_GE(Clock::now() - t0, 1000ms);
  EXPECT_LT(r.executed_through, static_cast<std::int64_t>(cut_line_at(0.2)));
}

TEST(GrblStreamer, FrameTracesTheBoundingBoxWithTheBeamOff) {
  Rig rig(co2(), {}, {}, 1000);
  GrblStreamer g(*rig.link);
  g.connect();
  StreamControl c;
  const StreamResult r = g.frame(job(), c);
  ASSERT_EQ(r.outcome, StreamOutcome::done) << r.message;
  ASSERT_TRUE(rig.host->wait_idle(10s));
  const sim::Trace t = rig.host->trace();
  ASSERT_GE(t.segments.size(), 4u);
  double x0 = 1e9, y0 = 1e9, x1 = -1e9, y1 = -1e9;
  for (std::size_t k = 0; k + 1 < t.segments.size(); ++k) {  // the last one returns to the start
    const auto& s = t.segments[k];
    EXPECT_FALSE(s.on);
    x0 = std::min(x0, s.to[0]), y0 = std::min(y0, s.to[1]), x1 = std::max(x1, s.to[0]), y1 = std::max(y1, s.to[1]);
  }
  // The box of the burns.
  double bx0 = 1e9, by0 = 1e9, bx1 = -1e9, by1 = -1e9;
  for (const auto& s : streamer_test::program_burns(job()))
    for (const auto& p : {s.a, s.b}) bx0 = std::min(bx0, p.x), by0 = std::min(by0, p.y), bx1 = std::max(bx1, p.x), by1 = std::max(by1, p.y);
  EXPECT_NEAR(x0, bx0, 1e-3);
  EXPECT_NEAR(y0, by0, 1e-3);
  EXPECT_NEAR(x1, bx1, 1e-3);
  EXPECT_NEAR(y1, by1, 1e-3);
  EXPECT_GT(bx0, 0.5) << "the sheet is not at the origin: the box is the cut's, not the travel's";
  EXPECT_FALSE(t.segments.back().on);
  EXPECT_NEAR(t.segments.back().to[0], 0, 1e-6);  // back where it started
  EXPECT_NEAR(t.segments.back().to[1], 0, 1e-6);
}

TEST(GrblStreamer, RealJobOverTcp) {
  sim::HostOptions ho;
  ho.endpoint = sim::EndpointKind::tcp;
  sim::GrblOptions go;
  go.reset_on_connect = false;  // a telnet bridge: no reset when a client connects
  Rig rig(co2(), go, ho, 3000);
  GrblStreamOptions so;
  so.banner_timeout = 500ms;
  GrblStreamer g(*rig.link, so);
  g.connect();
  StreamControl c;
  const StreamResult r = g.stream(job(), job_text(), c);
  ASSERT_EQ(r.outcome, StreamOutcome::done) << r.message;
  ASSERT_TRUE(rig.host->wait_idle(10s));
  const sim::Trace t = rig.host->trace();
  EXPECT_EQ(t.counters.overrun_bytes, 0);
  EXPECT_LT(device_test::deviation(trace_burns(t), streamer_test::program_burns(job())), 0.01);
}

TEST(GrblStreamer, MessagesOfErrorAndAlarmCodes) {
  EXPECT_NE(std::string(grbl_error_message(22)).find("feed rate"), std::string::npos);
  EXPECT_NE(std::string(grbl_error_message(9)).find("lock"), std::string::npos);
  EXPECT_STREQ(grbl_error_message(0), "unknown");
  EXPECT_STREQ(grbl_error_message(39), "unknown");
  for (int i = 1; i <= 38; ++i)
    if (i != 18 && i != 19) {
      EXPECT_STRNE(grbl_error_message(i), "unknown") << i;
    }
  for (int i = 1; i <= 10; ++i) EXPECT_STRNE(grbl_alarm_message(i), "unknown") << i;
  EXPECT_STREQ(grbl_alarm_message(11), "unknown");
  EXPECT_STREQ(stream_outcome_name(StreamOutcome::lost), "lost");
}

}  // namespace

// This side fails mid-job (the progress handler throws, as a state file that cannot be written
// does): the streamer never lets it escape past the machine; it soft-resets (beam off) and says
// how far the job got.
TEST(GrblStreamer, AFailureOnThisSideMidJobResetsWithTheBeamOff) {
  Rig rig(co2(), {}, {}, 300);
  GrblStreamer g(*rig.link);
  g.connect();
  const std::int64_t base = rig.lines();
  StreamControl c;
  StreamResult r;
  ASSERT_NO_THROW(r = g.stream(job(), job_text(), c, [&](const Progress& p) {
    if (p.percent > 30) throw Error(ExitCode::write_failed, "cut-state.json: cannot write (No space left on device)");
  }));
  EXPECT_EQ(r.outcome, StreamOutcome::host_error) << r.message;
  EXPECT_NE(r.message.find("No space left"), std::string::npos) << r.message;
  EXPECT_NE(r.message.find("soft reset (beam off)"), std::string::npos) << r.message;
  ASSERT_TRUE(rig.host->wait_idle(10s));
  const sim::Trace t = rig.host->trace();
  const double reset_at = last_reset_time(t);
  ASSERT_GT(reset_at, 0) << "the machine got a soft reset";
  for (const auto& s : t.segments) EXPECT_FALSE(s.on && s.t_start_s >= reset_at) << "a burn after the reset";
  EXPECT_GT(r.executed_through, 10);
  EXPECT_LT(r.executed_through, static_cast<std::int64_t>(job_text().line_move.size()) - 1);
  expect_executed(t, job(), job_text(), base, r.executed_through);
  // Any exception, not only crdbrd's own.
  Rig rig2(co2(), {}, {}, 300);
  GrblStreamer g2(*rig2.link);
  g2.connect();
  StreamControl c2;
  ASSERT_NO_THROW(r = g2.stream(job(), job_text(), c2, [&](const Progress& p) {
    if (p.percent > 10) throw std::bad_alloc();
  }));
  EXPECT_EQ(r.outcome, StreamOutcome::host_error) << r.message;
  ASSERT_TRUE(rig2.host->wait_idle(10s));
  EXPECT_GT(last_reset_time(rig2.host->trace()), 0);
}
