// Deterministic tests of the HP-GL plotter core.
#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "crdbrd/sim/hpgl_simulator.hpp"

namespace {

using namespace crdbrd::sim;

const char kXon = 0x11, kXoff = 0x13;

TEST(sim_hpgl, ParsesPenUpDownAbsoluteRelativeLists) {
  HpglSimulator p;
  p.receive("IN;SP1;PU0,0;PD400,0,400,400;PU;PR 40 40;PD0,400 -400,0\nPA0,0;PU;");
  p.advance(100);
  EXPECT_TRUE(p.idle());
  const Trace t = p.trace();
  EXPECT_EQ(t.machine, "hpgl");
  ASSERT_EQ(t.pen_paths.size(), 2u);
  const PenPath& a = t.pen_paths[0];
  EXPECT_EQ(a.pen, 1);
  ASSERT_EQ(a.points_units.size(), 3u);
  EXPECT_EQ(a.points_units[0], (std::array<double, 2>{0, 0}));
  EXPECT_EQ(a.points_units[2], (std::array<double, 2>{400, 400}));
  EXPECT_EQ(a.points_mm[2], (std::array<double, 2>{10, 10})) << "40 units per mm";
  const PenPath& b = t.pen_paths[1];
  ASSERT_EQ(b.points_units.size(), 4u) << "relative moves, then PA with the pen still down";
  EXPECT_EQ(b.points_units[0], (std::array<double, 2>{440, 440}));
  EXPECT_EQ(b.points_units[1], (std::array<double, 2>{440, 840}));
  EXPECT_EQ(b.points_units[2], (std::array<double, 2>{40, 840}));
  EXPECT_EQ(b.points_units[3], (std::array<double, 2>{0, 0}));
  EXPECT_EQ(p.position_units(), (std::array<double, 2>{0, 0}));
  EXPECT_FALSE(p.pen_down());
  EXPECT_EQ(t.counters.errors, 0);
  EXPECT_NEAR(t.burn_length_mm(), 20 + 10 + 10 + std::hypot(1.0, 21.0), 1e-9);
}

TEST(sim_hpgl, DecimalsSpacesAndMnemonicsWithoutSeparators) {
  HpglSimulator p;
  p.receive("in;sp2;pu0.5,0.5pd 80.5 0.5;VS10;FS120;PD80.5,80.5;PU;DF;LT;XX1;");
  p.advance(100);
  const Trace t = p.trace();
  ASSERT_EQ(t.pen_paths.size(), 2u);
  EXPECT_EQ(t.pen_paths[0].points_units[1], (std::array<double, 2>{80.5, 0.5}));
  EXPECT_EQ(t.pen_paths[0].pen, 2);
  EXPECT_EQ(t.pen_paths[0].velocity_cm_s, 20) << "default VS";
  EXPECT_EQ(t.pen_paths[1].velocity_cm_s, 10);
  EXPECT_EQ(t.pen_paths[1].force, 120);
  EXPECT_EQ(t.counters.errors, 1) << "XX is unknown";
  ASSERT_FALSE(t.events.empty());
  EXPECT_NE(t.events.back().text.find("error 1"), std::string::npos);
  p.receive("\x1b.E");
  EXPECT_EQ(p.take_output(), "1\r");
}

TEST(sim_hpgl, MovesTakeTimeAtVelocity) {
  HpglSimulator p;
  p.receive("IN;VS10;PD4000,0;");  // 100 mm at 10 cm/s = 1 s
  p.advance(0.5);
  EXPECT_FALSE(p.idle());
  p.advance(0.6);
  EXPECT_TRUE(p.idle());
  const Trace t = p.trace();
  ASSERT_EQ(t.segments.size(), 1u);
  EXPECT_NEAR(t.segments[0].t_end_s - t.segments[0].t_start_s, 1.0, 1e-9);
  EXPECT_EQ(t.segments[0].feed_mm_min, 6000);
  EXPECT_EQ(t.segments[0].to[0], 100);
}

TEST(sim_hpgl, EscBReportsFreeSpace) {
  HpglOptions o;
  o.buffer_bytes = 1024;
  HpglSimulator p(o);
  p.receive("\x1b.B");
  EXPECT_EQ(p.take_output(), "1024\r");
  p.receive("PD100,100");  // 9 bytes, no terminator yet: they stay in the buffer
  p.receive("\x1b.B");
  EXPECT_EQ(p.take_output(), "1015\r");
  p.receive("\x1b.L\x1b.O");
  EXPECT_EQ(p.take_output(), "1024\r0\r");
  p.receive(";");
  p.advance(10);
  p.receive("\x1b.O\x1b.B");
  EXPECT_EQ(p.take_output(), "8\r1024\r");
}

std::string long_program(int moves) {
  std::string s = "IN;SP1;";
  for (int i = 0; i < moves; ++i) s += "PD" + std::to_string(i % 2 * 4000) + ",0;";
  return s;
}

TEST(sim_hpgl, XoffAboveHighWaterXonBelowLowWater) {
  HpglOptions o;
  o.buffer_bytes = 1024;
  o.high_water = 768;
  o.low_water = 256;
  HpglSimulator p(o);
  const std::string prog = long_program(200);  // each PD moves 100 mm: 0.5 s at 20 cm/s
  // A host that honours flow control: sends while XON, stops at XOFF.
  std::size_t sent = 0;
  bool stopped = false;
  int xoffs = 0, xons = 0;
  int max_fill = 0;
  while (sent < prog.size() || !p.idle()) {
    while (!stopped && sent < prog.size()) {
      p.receive(std::string_view(prog).substr(sent, 1));
      ++sent;
      const std::string out = p.take_output();
      if (out.find(kXoff) != std::string::npos) {
        stopped = true;
        ++xoffs;
        max_fill = std::max(max_fill, p.buffer_fill());
      }
    }
    p.advance(0.25);
    const std::string out = p.take_output();
    if (out.find(kXon) != std::string::npos) {
      EXPECT_LE(p.buffer_fill(), 256);
      stopped = false;
      ++xons;
    }
    ASSERT_LT(p.now(), 1000) << "stuck";
  }
  EXPECT_GE(xoffs, 1);
  EXPECT_EQ(xons, xoffs);
  EXPECT_EQ(max_fill, 768) << "XOFF when the fill reaches the high-water mark";
  const Trace t = p.trace();
  EXPECT_EQ(t.counters.overrun_bytes, 0);
  EXPECT_EQ(t.counters.xoff_sent, xoffs);
  EXPECT_EQ(t.pen_paths.size(), 1u);
  EXPECT_EQ(t.pen_paths[0].points_units.size(), 201u);
}

TEST(sim_hpgl, HostIgnoringXoffLosesBytes) {
  HpglSimulator p;
  const std::string prog = long_program(300);
  p.receive(prog);  // all at once
  EXPECT_TRUE(p.xoff_active());
  const Trace t = p.trace();
  EXPECT_GT(t.counters.overrun_bytes, 0);
  EXPECT_EQ(t.counters.bytes_received, static_cast<std::int64_t>(prog.size()));
  EXPECT_GE(p.buffer_fill(), 1000) << "the buffer is full, the first instructions run";
}

TEST(sim_hpgl, PenDownPathsInMillimetres) {
  HpglOptions o;
  o.units_per_mm = 1016.0 / 25.4;  // HP's 1016 units per inch is also 40/mm
  HpglSimulator p(o);
  p.receive("IN;SP1;PU800,800;PD1600,800,1600,1600,800,1600,800,800;PU0,0;");
  p.advance(100);
  const Trace t = p.trace();
  ASSERT_EQ(t.pen_paths.size(), 1u);
  const auto& mm = t.pen_paths[0].points_mm;
  ASSERT_EQ(mm.size(), 5u);
  EXPECT_NEAR(mm[0][0], 20, 1e-9);
  EXPECT_NEAR(mm[2][1], 40, 1e-9);
  EXPECT_EQ(mm.front(), mm.back()) << "closed square";
  EXPECT_NEAR(t.burn_length_mm(), 80, 1e-9);
  int travel = 0;
  for (const Segment& s : t.segments) travel += s.on ? 0 : 1;
  EXPECT_EQ(travel, 2);
}

}  // namespace
