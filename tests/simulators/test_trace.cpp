// Trace files: JSON read back with nlohmann, SVG checked for its frame and colours (and read by
// rsvg-convert when it is installed), PNG by its header.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>

#include "crdbrd/sim/grbl_simulator.hpp"
#include "crdbrd/sim/hpgl_simulator.hpp"
#include "crdbrd/sim/trace.hpp"

namespace {

using namespace crdbrd::sim;
namespace fs = std::filesystem;

std::string read_file(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

Trace sample_trace() {
  GrblSimulator g;
  g.receive("G0 X10 Y10\nM3 S1000\nG1 X50 F3000\nS250 G1 Y50\nG0 X0 Y0\nG1X\n");
  g.advance(60);
  return g.trace();
}

TEST(sim_trace, JsonHasEverything) {
  const Trace t = sample_trace();
  const auto j = nlohmann::json::parse(t.to_json());
  EXPECT_EQ(j["machine"], "grbl");
  EXPECT_EQ(j["final_state"], "Idle");
  EXPECT_EQ(j["max_power"], 1000);
  EXPECT_EQ(j["burn_length_mm"], 80);
  EXPECT_EQ(j["counters"]["lines"], 6);
  EXPECT_EQ(j["counters"]["errors"], 1);
  EXPECT_EQ(j["counters"]["oks"], 5);
  ASSERT_EQ(j["segments"].size(), 4u);
  EXPECT_EQ(j["segments"][1]["from"], nlohmann::json::parse("[10,10,0]"));
  EXPECT_EQ(j["segments"][1]["to"], nlohmann::json::parse("[50,10,0]"));
  EXPECT_EQ(j["segments"][1]["on"], true);
  EXPECT_EQ(j["segments"][2]["power"], 250);
  EXPECT_EQ(j["segments"][3]["on"], false);
  ASSERT_EQ(j["events"].size(), 1u);
  EXPECT_EQ(j["events"][0]["text"], "error:2");
  EXPECT_EQ(j["events"][0]["line"], 6);
}

TEST(sim_trace, SvgFrameAndColours) {
  const std::string svg = trace_svg(sample_trace(), 400, 300);
  EXPECT_NE(svg.find("width=\"400.000mm\" height=\"300.000mm\" viewBox=\"0 0 400.000 300.000\""),
            std::string::npos);
  EXPECT_NE(svg.find("stroke-dasharray"), std::string::npos) << "travel dashed";
  EXPECT_NE(svg.find("stroke=\"#FF0000\""), std::string::npos) << "full power: full red";
  EXPECT_NE(svg.find("stroke=\"#FF9595\""), std::string::npos) << "quarter power: light red";
  // y up: the burn from (10,10) to (50,10) is drawn at y = 300 - 10.
  EXPECT_NE(svg.find("x1=\"10.000\" y1=\"290.000\" x2=\"50.000\" y2=\"290.000\""),
            std::string::npos);
}

TEST(sim_trace, WriteTraceFiles) {
  const fs::path dir = fs::temp_directory_path() / ("crdbrd_sim_trace_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  HpglSimulator p;
  p.receive("IN;SP1;PU400,400;PD4000,400,4000,4000;PU;");
  p.advance(10);
  write_trace_files(p.trace(), dir.string(), "cut", 200, 150);
  const auto j = nlohmann::json::parse(read_file(dir / "cut.json"));
  EXPECT_EQ(j["machine"], "hpgl");
  ASSERT_EQ(j["pen_paths"].size(), 1u);
  EXPECT_EQ(j["pen_paths"][0]["points_mm"][2], nlohmann::json::parse("[100,100]"));
  const std::string png = read_file(dir / "cut.png");
  ASSERT_GT(png.size(), 24u);
  EXPECT_EQ(png.substr(1, 3), "PNG");
  // IHDR: 800 x 600 (the longer side 800 px)
  const auto be32 = [&](std::size_t at) {
    return (static_cast<unsigned char>(png[at]) << 24) | (static_cast<unsigned char>(png[at + 1]) << 16) |
           (static_cast<unsigned char>(png[at + 2]) << 8) | static_cast<unsigned char>(png[at + 3]);
  };
  EXPECT_EQ(be32(16), 800u);
  EXPECT_EQ(be32(20), 600u);
  const std::string svg = read_file(dir / "cut.svg");
  EXPECT_NE(svg.find("</svg>"), std::string::npos);
  if (std::system("command -v rsvg-convert > /dev/null 2>&1") == 0) {
    const std::string cmd = "rsvg-convert -o " + (dir / "rsvg.png").string() + " " +
                            (dir / "cut.svg").string();
    EXPECT_EQ(std::system(cmd.c_str()), 0) << "rsvg-convert reads the SVG";
  }
  fs::remove_all(dir);
}

}  // namespace
