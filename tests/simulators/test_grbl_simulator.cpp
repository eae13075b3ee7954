// Deterministic tests of the GRBL 1.1 core: bytes in, simulated time advanced by hand, bytes out.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <nlohmann/json.hpp>
#include <string>

#include "crdbrd/sim/grbl_simulator.hpp"
#include "grbl_rig.hpp"

namespace {

using namespace crdbrd::sim;
using sim_test::count;
using sim_test::Grbl;

const std::string kBanner = "\r\nGrbl 1.1h ['$' for help]\r\n";

TEST(sim_grbl, BannerOnPowerOn) {
  Grbl g;
  EXPECT_EQ(g.banner, kBanner);
  EXPECT_EQ(g.sim.state_name(), "Idle");
}

TEST(sim_grbl, OkAndErrorCodes) {
  Grbl g;
  EXPECT_EQ(g.send("G21 G90\n"), "ok\r\n");
  EXPECT_EQ(g.send("\r\n"), "ok\r\n") << "an empty line is answered ok";
  EXPECT_EQ(g.send("(just a comment)\n"), "ok\r\n");
  EXPECT_EQ(g.send("G0 X1 ; comment\r\n"), "ok\r\n");
  EXPECT_EQ(g.send("1G0\n"), "error:1\r\n") << "expected command letter";
  EXPECT_EQ(g.send("G0 X\n"), "error:2\r\n") << "bad number format";
  EXPECT_EQ(g.send("G0 X1-\n"), "error:1\r\n");
  EXPECT_EQ(g.send("$Q\n"), "error:3\r\n") << "invalid $ statement";
  EXPECT_EQ(g.send("$999=1\n"), "error:3\r\n");
  EXPECT_EQ(g.send("G5\n"), "error:20\r\n") << "unsupported command";
  EXPECT_EQ(g.send("M62\n"), "error:20\r\n");
  EXPECT_EQ(g.send("G0 G1 X1\n"), "error:21\r\n") << "modal group violation";
  EXPECT_EQ(g.send("G1 X5\n"), "error:22\r\n") << "G1 without a feed rate";
  EXPECT_EQ(g.send("G0 X1 X2\n"), "error:25\r\n") << "word repeated";
  EXPECT_EQ(g.send("G4\n"), "error:28\r\n") << "G4 without P";
  EXPECT_EQ(g.send("F-5\n"), "error:4\r\n");
  EXPECT_EQ(g.send("$H\n"), "error:5\r\n") << "homing disabled";
  EXPECT_EQ(g.sim.trace().counters.errors, 13);
  g.run(10);
  const Trace t = g.sim.trace();
  ASSERT_FALSE(t.events.empty());
  EXPECT_EQ(t.events.front().text, "error:1");
  EXPECT_EQ(t.events.front().line, 5) << "lines are counted from 1, empty ones included";
}

TEST(sim_grbl, LineOverflowIsError11) {
  Grbl g;
  const std::string line80 = "G0X1." + std::string(75, '0');  // 80 stored characters
  const std::string line81 = "G0X1." + std::string(76, '0');  // 81
  EXPECT_EQ(g.send(line80 + "\n"), "ok\r\n");
  EXPECT_EQ(g.send(line81 + "\n"), "error:11\r\n");
  EXPECT_EQ(g.send("G0 X2 (spaces and comments are not stored, so this long line is fine)\n"),
            "ok\r\n");
  // A line longer than the whole RX buffer is dropped too, and the next one still works.
  EXPECT_EQ(g.send(std::string(200, 'X') + "\nG0X3\n"), "error:11\r\nok\r\n");
  EXPECT_EQ(g.sim.trace().counters.overrun_bytes, 0) << "its bytes were taken out, not lost";
}

TEST(sim_grbl, SystemCommands) {
  Grbl g;
  EXPECT_EQ(g.send("$I\n"), "[VER:1.1h.20190825:]\r\n[OPT:V,15,128]\r\nok\r\n");
  const std::string all = g.send("$$\n");
  EXPECT_NE(all.find("$10=1\r\n"), std::string::npos) << all;
  EXPECT_NE(all.find("$30=1000\r\n"), std::string::npos);
  EXPECT_NE(all.find("$32=1\r\n"), std::string::npos);
  EXPECT_NE(all.find("$110=6000.000\r\n"), std::string::npos);
  EXPECT_NE(all.find("$130=400.000\r\n"), std::string::npos);
  EXPECT_EQ(all.substr(all.size() - 4), "ok\r\n");
  EXPECT_EQ(g.send("$30=255\n"), "ok\r\n");
  EXPECT_DOUBLE_EQ(g.sim.setting(30), 255);
  EXPECT_EQ(g.send("$30=-1\n"), "error:4\r\n");
  EXPECT_EQ(g.send("$G\n"), "[GC:G0 G54 G17 G21 G90 G94 M5 M9 T0 F0 S0]\r\nok\r\n");
  g.send("G91 G1 F1200 M4 S200\n");
  EXPECT_EQ(g.send("$G\n"), "[GC:G1 G54 G17 G21 G91 G94 M4 M9 T0 F1200 S200]\r\nok\r\n");
  EXPECT_EQ(g.send("$X\n"), "ok\r\n") << "$X when not in alarm: no effect";

  GrblOptions o;
  o.planner_blocks = 7;
  o.rx_buffer_bytes = 256;
  Grbl small(o);
  EXPECT_EQ(small.send("$I\n"), "[VER:1.1h.20190825:]\r\n[OPT:V,7,256]\r\nok\r\n");
}

TEST(sim_grbl, CheckModeParsesWithoutMotion) {
  Grbl g;
  EXPECT_EQ(g.send("$C\n"), "[MSG:Enabled]\r\nok\r\n");
  EXPECT_EQ(g.sim.state_name(), "Check");
  EXPECT_EQ(g.send("G1 X10 Y10 F600 M3 S500\n"), "ok\r\n");
  EXPECT_EQ(g.send("G1 X20\n"), "ok\r\n");
  EXPECT_EQ(g.send("G7\n"), "error:20\r\n");
  EXPECT_EQ(g.send("?"), "<Check|MPos:0.000,0.000,0.000|FS:0,500>\r\n");
  g.run(5);
  EXPECT_TRUE(g.sim.trace().segments.empty()) << "check mode moves nothing";
  EXPECT_EQ(g.send("$C\n"), "[MSG:Disabled]\r\nok\r\n" + kBanner) << "leaving it resets";
  EXPECT_EQ(g.sim.state_name(), "Idle");
  EXPECT_EQ(g.send("$G\n"), "[GC:G0 G54 G17 G21 G90 G94 M5 M9 T0 F0 S0]\r\nok\r\n");
}

TEST(sim_grbl, StatusReportAndStates) {
  GrblOptions o;
  o.settings[10] = 3;  // MPos + buffer state
  Grbl g(o);
  EXPECT_EQ(g.send("?"), "<Idle|MPos:0.000,0.000,0.000|Bf:15,128|FS:0,0>\r\n");
  EXPECT_EQ(g.send("G1 X60 F600 M3 S300\n"), "ok\r\n");  // 10 mm/s: 6 s
  g.run(1);
  EXPECT_EQ(g.send("?"), "<Run|MPos:10.000,0.000,0.000|Bf:14,128|FS:600,300>\r\n");
  g.run(10);
  EXPECT_EQ(g.send("?"), "<Idle|MPos:60.000,0.000,0.000|Bf:15,128|FS:0,300>\r\n");
  g.sim.receive("G1X");  // a partial line sits in the RX buffer
  EXPECT_EQ(g.send("?"), "<Idle|MPos:60.000,0.000,0.000|Bf:15,125|FS:0,300>\r\n");
  EXPECT_EQ(g.sim.trace().counters.status_reports, 4);

  Grbl plain;
  EXPECT_EQ(plain.send("?"), "<Idle|MPos:0.000,0.000,0.000|FS:0,0>\r\n");
}

TEST(sim_grbl, RealTimeBytesNeverEnterTheLineBuffer) {
  Grbl g;
  // '?' in the middle of a line is answered at once; the line is still whole.
  EXPECT_EQ(g.send("G0 X?1\n"), "<Idle|MPos:0.000,0.000,0.000|FS:0,0>\r\nok\r\n");
  EXPECT_EQ(g.send(std::string("G0\x91\x85 Y1\x9F\n")), "ok\r\n") << "override bytes ignored";
  g.run(1);
  EXPECT_DOUBLE_EQ(g.sim.position()[0], 1);
  EXPECT_DOUBLE_EQ(g.sim.position()[1], 1);
}

TEST(sim_grbl, FeedHoldAndResume) {
  GrblOptions o;
  o.settings[120] = 100;  // mm/s²
  Grbl g(o);
  g.send("G1 X100 F1200 M3 S1000\n");  // 20 mm/s
  g.run(1);
  EXPECT_NEAR(g.sim.position()[0], 20, 1e-6);
  g.send("!");
  EXPECT_EQ(g.sim.state_name(), "Hold:1") << "decelerating";
  g.run(0.1);
  EXPECT_EQ(g.sim.state_name(), "Hold:1");
  g.run(0.5);  // stops after 20/100 = 0.2 s, 2 mm further
  EXPECT_EQ(g.sim.state_name(), "Hold:0");
  EXPECT_NEAR(g.sim.position()[0], 22, 1e-6);
  EXPECT_NE(g.send("?").find("<Hold:0|MPos:22.000,"), std::string::npos);
  g.run(5);
  EXPECT_NEAR(g.sim.position()[0], 22, 1e-6) << "held";
  g.send("~");
  EXPECT_EQ(g.sim.state_name(), "Run");
  g.run(10);
  EXPECT_EQ(g.sim.state_name(), "Idle");
  EXPECT_NEAR(g.sim.position()[0], 100, 1e-6);
  const Trace t = g.sim.trace();
  double length = 0;
  for (const Segment& s : t.segments) {
    EXPECT_TRUE(s.on);
    EXPECT_EQ(s.line, 1);
    length += s.to[0] - s.from[0];
  }
  EXPECT_NEAR(length, 100, 1e-6);
  EXPECT_EQ(t.segments.front().to[0], t.segments[1].from[0]);

  // Hold while idle: Hold:0 at once, new lines queue but do not move.
  Grbl idle;
  idle.send("!");
  EXPECT_EQ(idle.sim.state_name(), "Hold:0");
  EXPECT_EQ(idle.send("G0 X5\n"), "ok\r\n");
  idle.run(5);
  EXPECT_DOUBLE_EQ(idle.sim.position()[0], 0);
  idle.send("~");
  idle.run(5);
  EXPECT_DOUBLE_EQ(idle.sim.position()[0], 5);
}

TEST(sim_grbl, SoftResetWhileMovingAlarms3AndStopsTheLaser) {
  Grbl g;
  g.send("G1 X100 F600 M3 S800\nG1 Y100\n");
  g.run(2);
  const std::string out = g.send("\x18");
  EXPECT_EQ(out, "ALARM:3\r\n" + kBanner + "[MSG:'$H'|'$X' to unlock]\r\n");
  EXPECT_EQ(g.sim.state_name(), "Alarm");
  EXPECT_EQ(g.sim.planner_fill(), 0);
  EXPECT_EQ(g.send("G0 X0\n"), "error:9\r\n") << "G-code locked out in alarm";
  EXPECT_NE(g.send("$G\n").find(" M5 "), std::string::npos) << "laser off after the reset";
  EXPECT_EQ(g.send("$X\n"), "[MSG:Caution: Unlocked]\r\nok\r\n");
  EXPECT_EQ(g.send("G0 X0\n"), "ok\r\n");
  const Trace t = g.sim.trace();
  ASSERT_GE(t.segments.size(), 1u);
  EXPECT_NEAR(t.segments[0].to[0], 20, 1e-6) << "the burn ends where the reset hit";
  EXPECT_EQ(t.counters.alarms, 1);
  EXPECT_EQ(t.counters.resets, 1);

  // A soft reset while idle: no alarm, just the banner.
  Grbl idle;
  EXPECT_EQ(idle.send("\x18"), kBanner);
  EXPECT_EQ(idle.sim.state_name(), "Idle");
}

TEST(sim_grbl, SoftLimitAlarms2ThenLocksOut) {
  Grbl g;
  EXPECT_EQ(g.send("G0 X100 Y100\n"), "ok\r\n");
  g.run(0.5);
  EXPECT_EQ(g.send("G0 X401\n"), "ALARM:2\r\n[MSG:Reset to continue]\r\n");
  EXPECT_EQ(g.sim.state_name(), "Alarm");
  const auto stopped = g.sim.position();
  g.run(5);
  EXPECT_EQ(g.sim.position(), stopped) << "motion stopped";
  EXPECT_EQ(g.send("G0 X0\n"), "") << "nothing but '?' and reset until a reset";
  EXPECT_NE(g.send("?").find("<Alarm|"), std::string::npos);
  EXPECT_EQ(g.send("\x18"), kBanner + "[MSG:'$H'|'$X' to unlock]\r\n");
  EXPECT_EQ(g.send("G0 X0\n"), "error:9\r\n");
  EXPECT_EQ(g.send("$X\n"), "[MSG:Caution: Unlocked]\r\nok\r\n");
  EXPECT_EQ(g.send("G0 X0 Y0\n"), "ok\r\n");
  EXPECT_EQ(g.send("G91 G0 X-1\n"), "ALARM:2\r\n[MSG:Reset to continue]\r\n") << "below 0";
  EXPECT_EQ(g.sim.trace().counters.alarms, 2);

  GrblOptions o;
  o.settings[20] = 0;
  Grbl off(o);
  EXPECT_EQ(off.send("G0 X1000\n"), "ok\r\n") << "soft limits disabled";
}

TEST(sim_grbl, RxOverrunLosesBytes) {
  Grbl g;
  // 30 motion lines of 10 bytes at once: 15 enter the planner, 128 bytes wait in the RX buffer,
  // the rest is lost — there is no flow control on the wire.
  std::string burst;
  for (int i = 0; i < 30; ++i) burst += "G1X" + std::to_string(10 + i) + "F100\n";  // 10 bytes
  ASSERT_EQ(burst.size(), 300u);
  const std::string out = g.send(burst);
  EXPECT_EQ(count(out, "ok"), 15);
  EXPECT_EQ(g.sim.rx_fill(), 128);
  EXPECT_EQ(g.sim.trace().counters.overrun_bytes, 300 - 150 - 128);
  EXPECT_EQ(g.sim.trace().counters.bytes_received, 300);
}

TEST(sim_grbl, OkWaitsWhileThePlannerIsFull) {
  GrblOptions o;
  o.settings[10] = 3;
  Grbl g(o);
  std::string out;
  for (int i = 1; i <= 16; ++i) out += g.send("G1 X" + std::to_string(i) + " F60\n");  // 1 mm/s
  EXPECT_EQ(count(out, "ok"), 15) << "the 16th line waits for a free block";
  EXPECT_EQ(g.sim.planner_fill(), 15);
  EXPECT_NE(g.send("?").find("|Bf:0,"), std::string::npos);
  EXPECT_EQ(g.run(0.5), "");
  EXPECT_EQ(g.run(0.6), "ok\r\n") << "first block done after 1 s: the 16th line goes in";
  EXPECT_EQ(g.sim.planner_fill(), 15);
  g.run(100);
  EXPECT_TRUE(g.sim.idle());
  const Trace t = g.sim.trace();
  ASSERT_EQ(t.segments.size(), 16u);
  EXPECT_EQ(t.segments.back().line, 16);
  EXPECT_NEAR(t.segments.back().t_end_s, 16, 1e-6);
}

TEST(sim_grbl, LaserSegmentsRecordedWithPower) {
  Grbl g;
  g.send("G21 G90\n");
  g.send("G0 X10 Y10\n");           // line 2: travel
  g.send("M3 S600\n");
  g.send("G1 X20 F1200\n");         // line 4: burn at 600
  g.send("S2000 G1 Y20\n");         // line 5: S clamped to $30 = 1000
  g.send("M4 S300 G1 X10\n");       // line 6: dynamic
  g.send("G0 X0 Y0\n");             // line 7: G0 never burns
  g.send("M5 G1 X5\n");             // line 8: laser off
  g.send("M3 S0 G1 X6\n");          // line 9: S0: off
  g.run(60);
  const Trace t = g.sim.trace();
  ASSERT_EQ(t.segments.size(), 7u);
  const Segment& travel = t.segments[0];
  EXPECT_FALSE(travel.on);
  EXPECT_EQ(travel.line, 2);
  EXPECT_NEAR(travel.feed_mm_min, 6000 * std::sqrt(2.0), 1e-6) << "G0 at $110/$111 on both axes";
  EXPECT_TRUE(t.segments[1].on);
  EXPECT_EQ(t.segments[1].power, 600);
  EXPECT_EQ(t.segments[1].mode, LaserMode::constant);
  EXPECT_EQ(t.segments[1].feed_mm_min, 1200);
  EXPECT_EQ(t.segments[1].from, (std::array<double, 3>{10, 10, 0}));
  EXPECT_EQ(t.segments[1].to, (std::array<double, 3>{20, 10, 0}));
  EXPECT_NEAR(t.segments[1].t_end_s - t.segments[1].t_start_s, 0.5, 1e-9);
  EXPECT_EQ(t.segments[2].power, 1000);
  EXPECT_EQ(t.segments[3].mode, LaserMode::dynamic);
  EXPECT_EQ(t.segments[3].power, 300);
  EXPECT_FALSE(t.segments[4].on) << "G0 with M4 active";
  EXPECT_EQ(t.segments[4].line, 7);
  EXPECT_FALSE(t.segments[5].on) << "M5";
  EXPECT_FALSE(t.segments[6].on) << "S0";
  EXPECT_NEAR(t.burn_length_mm(), 30, 1e-9);
  EXPECT_EQ(t.final_state, "Idle");

  const auto j = nlohmann::json::parse(t.to_json());
  EXPECT_EQ(j["machine"], "grbl");
  EXPECT_EQ(j["segments"].size(), 7u);
  EXPECT_EQ(j["segments"][1]["power"], 600);
  EXPECT_EQ(j["segments"][1]["mode"], "M3");
  EXPECT_EQ(j["segments"][1]["line"], 4);
  EXPECT_EQ(j["counters"]["lines"], 9);
}

TEST(sim_grbl, InchesRelativeAndFeedLimits) {
  Grbl g;
  g.send("G20 G91 G1 X1 F10\n");  // 25.4 mm at 254 mm/min
  g.send("G21 G1 X10 F100000\n");  // clamped to $110
  g.run(30);
  const Trace t = g.sim.trace();
  ASSERT_EQ(t.segments.size(), 2u);
  EXPECT_NEAR(t.segments[0].to[0], 25.4, 1e-9);
  EXPECT_NEAR(t.segments[0].feed_mm_min, 254, 1e-9);
  EXPECT_NEAR(t.segments[1].to[0], 35.4, 1e-9);
  EXPECT_EQ(t.segments[1].feed_mm_min, 6000);
}

TEST(sim_grbl, DwellAndProgramEndWaitForThePlanner) {
  Grbl g;
  EXPECT_EQ(g.send("G1 X10 F600\n"), "ok\r\n");  // 1 s
  EXPECT_EQ(g.send("G4 P2\n"), "") << "waits for the motion, then dwells";
  EXPECT_EQ(g.run(1.5), "");
  EXPECT_EQ(g.run(1.0), "");
  EXPECT_EQ(g.run(1.0), "ok\r\n");
  EXPECT_EQ(g.send("M2\n"), "[MSG:Pgm End]\r\nok\r\n");
  EXPECT_TRUE(g.sim.idle());
}

TEST(sim_grbl, ArcsAreCutIntoChords) {
  Grbl g;
  g.send("G0 X10 Y10\nM3 S500\n");
  // Half circle clockwise around (20,10): over the top to (30,10). 78 chords at $12=0.002:
  // more than the planner holds, so the ok waits until the last chord is queued.
  EXPECT_EQ(g.send("G2 X30 Y10 I10 J0 F600\n"), "");
  EXPECT_EQ(g.send("G1 X40\n"), "") << "the next line waits behind the arc";
  std::string out;
  for (int i = 0; i < 100 && out.empty(); ++i) out = g.run(0.1);
  EXPECT_EQ(out, "ok\r\nok\r\n") << "the arc's ok, then the next line's";
  g.run(30);
  Trace t = g.sim.trace();
  double top = 0;
  int chords = 0;
  for (const Segment& s : t.segments) {
    if (s.line != 3) continue;
    ++chords;
    EXPECT_TRUE(s.on);
    EXPECT_NEAR(std::hypot(s.to[0] - 20, s.to[1] - 10), 10, 1e-9);
    top = std::max(top, s.to[1]);
  }
  EXPECT_EQ(chords, 78);
  EXPECT_NEAR(top, 20, 0.01) << "clockwise from the left goes over the top";
  EXPECT_NEAR(t.burn_length_mm(), M_PI * 10 + 10, 0.01);
  EXPECT_EQ(g.sim.position(), (std::array<double, 3>{40, 10, 0}));

  // R form, counter-clockwise; a full circle with I/J; errors.
  Grbl r;
  r.send("G0 X10 Y10\nM3 S500\n");
  EXPECT_EQ(r.send("G3 X30 Y10 R10 F6000\n"), "");
  EXPECT_EQ(r.run(30), "ok\r\n");
  EXPECT_NEAR(r.sim.trace().burn_length_mm(), M_PI * 10, 0.01);
  EXPECT_EQ(r.send("G2 X30 Y10 I-10 J0\n"), "") << "full circle: target = start";
  EXPECT_EQ(r.run(60), "ok\r\n");
  EXPECT_NEAR(r.sim.trace().burn_length_mm(), M_PI * 30, 0.01);
  EXPECT_EQ(r.send("G2 X50 Y10 R5\n"), "error:33\r\n") << "radius too small";
  EXPECT_EQ(r.send("G2 X50 Y10 I3 J0\n"), "error:33\r\n") << "end not on the circle";
  EXPECT_EQ(r.send("G2 X50 Y10\n"), "error:35\r\n") << "no offsets";
  EXPECT_EQ(r.send("G1 X20 I5\n"), "error:36\r\n") << "offsets without an arc";
}

TEST(sim_grbl, FaultRepliesAChosenLine) {
  GrblOptions o;
  o.fault = LineFault{3, "error:24"};
  Grbl g(o);
  EXPECT_EQ(g.send("G0 X1\nG0 X2\nG0 X3\nG0 X4\n"), "ok\r\nok\r\nerror:24\r\nok\r\n");
  g.run(10);
  EXPECT_DOUBLE_EQ(g.sim.position()[0], 4);
  EXPECT_EQ(g.sim.trace().segments.size(), 3u) << "the faulted line is not executed";

  GrblOptions a;
  a.fault = LineFault{2, "ALARM:1"};
  Grbl h(a);
  EXPECT_EQ(h.send("G0 X100\nG0 X2\nG0 X3\n"), "ok\r\nALARM:1\r\nerror:9\r\n");
  EXPECT_EQ(h.sim.state_name(), "Alarm");
}

TEST(sim_grbl, HomingEnabledStartsInAlarm) {
  GrblOptions o;
  o.settings[22] = 1;
  Grbl g(o);
  EXPECT_EQ(g.banner, kBanner + "[MSG:'$H'|'$X' to unlock]\r\n");
  EXPECT_EQ(g.sim.state_name(), "Alarm");
  EXPECT_EQ(g.send("G0 X1\n"), "error:9\r\n");
  EXPECT_EQ(g.send("$$\n").substr(0, 6), "$0=10\r") << "settings are readable in alarm";
  EXPECT_EQ(g.send("$H\n"), "ok\r\n");
  EXPECT_EQ(g.sim.state_name(), "Idle");
  EXPECT_EQ(g.send("G0 X1\n"), "ok\r\n");
}

TEST(sim_grbl, SettingsNeedIdle) {
  Grbl g;
  g.send("G1 X100 F600\n");
  EXPECT_EQ(g.sim.state_name(), "Run");
  EXPECT_EQ(g.send("$$\n"), "error:8\r\n");
  EXPECT_EQ(g.send("$110=1000\n"), "error:8\r\n");
  EXPECT_EQ(g.send("$C\n"), "error:8\r\n");
  EXPECT_EQ(g.send("$G\n").substr(0, 4), "[GC:") << "$G is always answered";
  g.run(20);
  EXPECT_EQ(g.send("$110=1000\n"), "ok\r\n");
}

TEST(sim_grbl, ConnectWithResetIsAPowerOn) {
  Grbl g;
  g.send("G0 X10\n");
  g.run(5);
  g.sim.connect();
  EXPECT_EQ(g.sim.take_output(), kBanner);
  EXPECT_DOUBLE_EQ(g.sim.position()[0], 0) << "power-on: position zero";
  EXPECT_EQ(g.sim.lines_received(), 0);

  GrblOptions o;
  o.reset_on_connect = false;  // e.g. a telnet bridge that does not reboot the board
  Grbl keep(o);
  keep.send("G0 X10\n");
  keep.run(5);
  keep.sim.connect();
  EXPECT_EQ(keep.sim.take_output(), "");
  EXPECT_DOUBLE_EQ(keep.sim.position()[0], 10);
}

}  // namespace
