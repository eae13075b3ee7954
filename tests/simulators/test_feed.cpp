// feed_program (feed.hpp, the dry run's in-process sender) against the two cores.
#include <gtest/gtest.h>

#include <string>

#include "crdbrd/sim/feed.hpp"
#include "crdbrd/sim/grbl_simulator.hpp"
#include "crdbrd/sim/hpgl_simulator.hpp"

namespace {

using namespace crdbrd::sim;

std::string square_gcode(int repeats) {
  std::string g = "; a comment line\nG21 G90 G94\nM4 S0\n";
  for (int i = 0; i < repeats; ++i) {
    g += "G0 X10 Y10\nG1 X60 F3000 S800\nX60 Y60\nX10\nY10\n";
  }
  return g + "M5\nG0 X0 Y0\n";
}

TEST(sim_feed, GrblProgramRunsWithoutOverrun) {
  GrblSimulator core;
  const FeedResult r = feed_program(core, square_gcode(50));
  EXPECT_TRUE(r.errors.empty()) << r.errors.front();
  EXPECT_FALSE(r.stalled);
  EXPECT_FALSE(r.alarm);
  EXPECT_EQ(r.lines_sent, 3 + 50 * 5 + 2);
  EXPECT_EQ(r.oks, r.lines_sent);
  const Trace t = core.trace();
  EXPECT_EQ(t.counters.overrun_bytes, 0);
  EXPECT_NEAR(t.burn_length_mm(), 50 * 200, 1e-6);
  EXPECT_EQ(t.final_state, "Idle");
  EXPECT_NEAR(r.seconds, t.segments.back().t_end_s, 0.05);
}

TEST(sim_feed, GrblErrorsAndAlarmsAreReported) {
  GrblSimulator core;
  const FeedResult r = feed_program(core, "G21\nG1 X10\nG0 X5\n");
  ASSERT_EQ(r.errors.size(), 1u);
  EXPECT_NE(r.errors[0].find("line 2: error:22"), std::string::npos) << r.errors[0];

  GrblSimulator limited;
  const FeedResult a = feed_program(limited, "G0 X10\nG0 X500\nG0 X20\n");
  EXPECT_TRUE(a.alarm);
  ASSERT_FALSE(a.errors.empty());
  EXPECT_NE(a.errors.back().find("ALARM:2"), std::string::npos) << a.errors.back();
}

TEST(sim_feed, HpglProgramHonoursXoff) {
  HpglSimulator core;
  std::string h = "IN;SP1;";
  for (int i = 0; i < 400; ++i) h += "PU0,0;PD4000,0,4000,4000;\n";
  h += "PU;SP0;";
  FeedOptions o;
  o.protocol = FeedOptions::Protocol::hpgl;
  const FeedResult r = feed_program(core, h, o);
  EXPECT_FALSE(r.stalled);
  const Trace t = core.trace();
  EXPECT_EQ(t.counters.overrun_bytes, 0);
  EXPECT_GT(t.counters.xoff_sent, 0);
  EXPECT_EQ(t.pen_paths.size(), 400u);
  EXPECT_NEAR(t.burn_length_mm(), 400 * 200, 1e-6);
}

}  // namespace
