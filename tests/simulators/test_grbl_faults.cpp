// The GRBL simulator's faults of the real firmware (issue 16): the end-of-program hang (a line
// waits unanswered while the machine reports Idle, until a cycle start), lost status reports, a
// reset during motion (ALARM:3, position lost until homed) against a reset in Hold:0.
#include <gtest/gtest.h>

#include <string>

#include "crdbrd/sim/grbl_simulator.hpp"
#include "grbl_rig.hpp"

namespace {

using namespace crdbrd::sim;
using sim_test::count;
using sim_test::Grbl;

TEST(sim_grbl_faults, HangHoldsALineUnansweredWhileIdleUntilACycleStart) {
  GrblOptions o;
  o.hang_at_line = 2;
  Grbl g(o);
  EXPECT_EQ(g.send("G1 X10 F600 M3 S500\nM5\nG0 X0\n"), "ok\r\n") << "only the line before the hang is answered";
  const std::string later = g.run(3);  // 10 mm at 10 mm/s
  EXPECT_EQ(later, "");
  EXPECT_EQ(g.sim.state_name(), "Idle");
  EXPECT_NE(g.send("?").find("<Idle|MPos:10.000,"), std::string::npos);
  EXPECT_TRUE(g.sim.hanging());
  EXPECT_EQ(g.run(60), "") << "it waits for good";
  EXPECT_EQ(g.send("~"), "ok\r\nok\r\n") << "a cycle start releases it: M5 and the G0 are answered";
  EXPECT_FALSE(g.sim.hanging());
  g.run(3);
  EXPECT_NEAR(g.sim.position()[0], 0, 1e-9);
}

TEST(sim_grbl_faults, AStuckHangIgnoresTheCycleStartAndAResetFlushesIt) {
  GrblOptions o;
  o.hang_at_line = 2;
  o.hang_ignores_cycle_start = true;
  Grbl g(o);
  g.send("G1 X10 F600 M3 S500\nM5\n");
  g.run(3);
  EXPECT_EQ(g.send("~"), "");
  EXPECT_TRUE(g.sim.hanging());
  const std::string out = g.send("\x18");
  EXPECT_EQ(count(out, "ALARM"), 0) << "a reset while Idle raises no alarm: " << out;
  EXPECT_FALSE(g.sim.hanging());
  EXPECT_EQ(g.send("G0 X0\n"), "ok\r\n");
}

TEST(sim_grbl_faults, EveryNthStatusReportIsLost) {
  GrblOptions o;
  o.drop_status_every = 3;
  Grbl g(o);
  std::string out;
  for (int i = 0; i < 9; ++i) out += g.send("?");
  EXPECT_EQ(count(out, "<Idle"), 6);
  EXPECT_EQ(g.sim.statuses_dropped(), 3);
}

TEST(sim_grbl_faults, StatusReportsAreLostInATimeWindow) {
  GrblOptions o;
  o.drop_status_from_s = 1;
  o.drop_status_until_s = 2;
  Grbl g(o);
  g.run(0.5);
  EXPECT_EQ(count(g.send("?"), "<Idle"), 1);
  g.run(1);
  EXPECT_EQ(g.send("?"), "") << "inside the window";
  EXPECT_EQ(g.send("G0 X1\n"), "ok\r\n") << "lines are still answered";
  g.run(1);
  EXPECT_EQ(count(g.send("?"), "<Idle"), 1) << "after the window";
}

TEST(sim_grbl_faults, ResetInMotionLosesThePositionUntilHomedButNotInHold0) {
  GrblOptions o;
  o.settings[22] = 1;  // homing enabled: starts in Alarm
  Grbl g(o);
  EXPECT_TRUE(g.sim.position_lost());
  EXPECT_EQ(g.send("$H\n"), "ok\r\n");
  EXPECT_FALSE(g.sim.position_lost());
  g.send("G1 X100 F600 M3 S800\n");
  g.run(1);
  EXPECT_NE(g.send("\x18").find("ALARM:3"), std::string::npos);
  EXPECT_TRUE(g.sim.position_lost());
  EXPECT_EQ(g.send("G0 X0\n"), "error:9\r\n") << "no motion before $X or $H";
  EXPECT_EQ(g.send("$X\n"), "[MSG:Caution: Unlocked]\r\nok\r\n");
  EXPECT_TRUE(g.sim.position_lost()) << "$X unlocks but does not find the position";
  EXPECT_EQ(g.send("$H\n"), "ok\r\n");
  EXPECT_FALSE(g.sim.position_lost());

  // Feed hold, Hold:1 decelerating, Hold:0, then the reset: no alarm, the position kept.
  Grbl h;
  h.send("G1 X100 F600 M3 S800\n");
  h.run(1);
  h.send("!");
  EXPECT_EQ(h.sim.state_name(), "Hold:1");
  h.run(1);
  EXPECT_EQ(h.sim.state_name(), "Hold:0");
  const double x = h.sim.position()[0];
  EXPECT_GT(x, 10);
  EXPECT_NE(h.send("?").find("|FS:0,0>"), std::string::npos) << "held in laser mode: stopped, beam off";
  const std::string out = h.send("\x18");
  EXPECT_EQ(count(out, "ALARM"), 0) << out;
  EXPECT_EQ(h.sim.state_name(), "Idle");
  EXPECT_FALSE(h.sim.position_lost());
  EXPECT_DOUBLE_EQ(h.sim.position()[0], x);
  for (const Segment& s : h.sim.trace().segments) EXPECT_LE(s.t_end_s, 2.0 + 1e-9) << "nothing moved or burnt after the reset";
}

}  // namespace
