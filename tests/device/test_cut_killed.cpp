// crdbrd itself killed (SIGKILL) in the middle of a cut, then `crdbrd cut --resume`: the job
// folder's state survives, the resume finishes the sheet, and the two runs together cut every path
// of the layout. All through the programs: `crdbrd simulate grbl --link` serves the laser on a
// pseudo-terminal, `crdbrd cut` streams to it. Also the CLI's exit codes of a cut.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <nlohmann/json.hpp>
#include <thread>

#include "process_support.hpp"

namespace {

namespace fs = std::filesystem;
using device_test::Seg;
using device_test::crdbrd_bin;
using device_test::wait_exit;
using layout_test::quote;

/// A simulated laser served by `crdbrd simulate` on a stable link; stopped with SIGINT, it
/// writes its trace into `trace_dir`.
struct Simulator {
  pid_t pid = -1;
  fs::path link, trace_dir;
  Simulator(const fs::path& dir, const std::string& name, double time_scale) {
    link = dir / (name + ".tty");
    trace_dir = dir / name;
    pid = device_test::spawn_crdbrd("simulate grbl --profile grbl-co2-600 -q --time-scale " + std::to_string(time_scale) + " --link " +
                    quote(link.string()) + " --trace " + quote(trace_dir.string()),
                dir / (name + ".log"));
    for (int i = 0; i < 200 && !fs::exists(link); ++i) std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  std::vector<Seg> stop_and_burns() {
    ::kill(pid, SIGINT);
    wait_exit(pid);
    const auto j = nlohmann::json::parse(layout_test::read_file(trace_dir / "grbl-trace.json"));
    std::vector<Seg> out;
    for (const auto& s : j.at("segments"))
      if (s.at("on").get<bool>()) out.push_back({{s["from"][0], s["from"][1]}, {s["to"][0], s["to"][1]}, "any", 0});
    return out;
  }
};

TEST(CutCli, KilledMidJobThenResumedCutsEverything) {
  const fs::path job = device_test::job_copy("killed");
  Simulator first(job, "sim-a", 30);  // about 7 s for the sheet
  ASSERT_TRUE(fs::exists(first.link));
  const pid_t cut = device_test::spawn_crdbrd("cut " + quote(job.string()) + " --profile grbl-co2-600 --device " +
                              quote("grbl:serial:" + first.link.string()),
                          job / "cut-a.log");
  // Kill crdbrd once a few contours are done (the state says so).
  int resume_at = 0;
  for (int i = 0; i < 400 && resume_at < 5; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(25));
    if (!fs::exists(job / "cut-state.json")) continue;
    try {
      resume_at = nlohmann::json::parse(layout_test::read_file(job / "cut-state.json")).value("resume_stroke", 0);
    } catch (...) {
    }
  }
  ::kill(cut, SIGKILL);
  wait_exit(cut);
  ASSERT_GE(resume_at, 5) << layout_test::read_file(job / "cut-a.log");
  const auto state = nlohmann::json::parse(layout_test::read_file(job / "cut-state.json"));
  EXPECT_EQ(state["status"], "running") << "killed: the state still says running";
  ASSERT_LT(state["resume_stroke"].get<int>(), state["strokes_total"].get<int>());
  std::this_thread::sleep_for(std::chrono::milliseconds(300));  // what was planned runs out
  const std::vector<Seg> b1 = first.stop_and_burns();

  Simulator second(job, "sim-b", 400);
  const auto resumed = layout_test::run(quote(crdbrd_bin()) + " cut " + quote(job.string()) + " --profile grbl-co2-600 --resume --device " +
                                        quote("grbl:serial:" + second.link.string()));
  EXPECT_EQ(resumed.exit_code, 0) << resumed.out;
  EXPECT_NE(resumed.out.find("from contour"), std::string::npos) << resumed.out;
  const std::vector<Seg> b2 = second.stop_and_burns();
  EXPECT_EQ(nlohmann::json::parse(layout_test::read_file(job / "cut-state.json"))["status"], "done");
  std::vector<Seg> both = b1;
  both.insert(both.end(), b2.begin(), b2.end());
  auto want = device_test::layout_segments(job);
  for (Seg& s : want) s.op = "any";
  EXPECT_LT(device_test::one_way_deviation(want, both), 0.05) << "a path of the layout was not cut";
  EXPECT_LT(device_test::one_way_deviation(both, want), 0.05) << "something else was cut";
  fs::remove_all(job);
}

TEST(CutCli, CtrlCWithStdinNotATerminalStopsGentlyWithTheBeamOffAndNoAlarm) {
  // A service or a pipe: standard input is /dev/null, nobody can answer a question. The first
  // SIGINT stops: feed hold, Hold:0, then the soft reset — GRBL keeps its position (no ALARM:3).
  const fs::path job = device_test::job_copy("ctrl_c");
  const pid_t cut = device_test::spawn_crdbrd("cut " + quote(job.string()) + " --profile grbl-co2-600 --dry-run --time-scale 5",
                          job / "cut.out");
  // Wait until it cuts (a contour done), then one SIGINT.
  for (int i = 0; i < 400; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(25));
    try {
      if (fs::exists(job / "cut-state.json") &&
          nlohmann::json::parse(layout_test::read_file(job / "cut-state.json")).value("resume_stroke", 0) > 0)
        break;
    } catch (...) {
    }
  }
  ::kill(cut, SIGINT);
  EXPECT_EQ(wait_exit(cut), 13) << layout_test::read_file(job / "cut.out");  // interrupted
  const std::string out = layout_test::read_file(job / "cut.out");
  EXPECT_EQ(out.find("paused (feed hold)"), std::string::npos) << "nobody can answer a question on /dev/null: " << out;
  EXPECT_NE(out.find("stopping: feed hold"), std::string::npos) << out;
  EXPECT_NE(out.find("stopped (Hold:0)"), std::string::npos) << out;
  EXPECT_NE(out.find("--resume"), std::string::npos) << out;
  const auto state = nlohmann::json::parse(layout_test::read_file(job / "cut-state.json"));
  EXPECT_EQ(state["status"], "aborted");
  EXPECT_GT(state["resume_stroke"].get<int>(), 0) << "the resume point is kept";
  EXPECT_NE(layout_test::read_file(job / "cut.log").find("stopped (Hold:0)"), std::string::npos);
  // The simulated laser's trace: held, then reset, no alarm, position kept, no burn after the reset.
  const auto trace = nlohmann::json::parse(layout_test::read_file(job / "sim-trace-1.json"));
  double reset_t = -1;
  for (const auto& e : trace.at("events")) {
    const std::string text = e.at("text").get<std::string>();
    if (text.find("reset") != std::string::npos) reset_t = e.at("t_s").get<double>();
    EXPECT_EQ(text.find("ALARM:3"), std::string::npos) << "a reset in motion";
    EXPECT_EQ(text.find("position lost"), std::string::npos);
  }
  EXPECT_EQ(trace.at("counters").at("alarms").get<int>(), 0);
  EXPECT_EQ(trace.at("final_state").get<std::string>(), "Idle");
  ASSERT_GE(reset_t, 0) << "the stop soft-resets the machine";
  for (const auto& sgm : trace.at("segments")) {
    if (!sgm.at("on").get<bool>()) continue;
    EXPECT_LE(sgm.at("t_end_s").get<double>(), reset_t + 1e-9) << "a burn after the reset";
  }
  fs::remove_all(job);
}

TEST(CutCli, ExitCodesAndMessages) {
  const fs::path job = device_test::job_copy("cut_cli");
  auto cut = [&](const std::string& args) { return layout_test::run(quote(crdbrd_bin()) + " cut " + quote(job.string()) + " " + args); };
  // The cut sends the program `crdbrd program` wrote, with its options (here --keep-order).
  auto r = layout_test::run(quote(crdbrd_bin()) + " program " + quote(job.string()) + " --profile grbl-co2-600 --keep-order -q");
  ASSERT_EQ(r.exit_code, 0) << r.out;
  const std::string programmed = layout_test::read_file(job / "sheet-1.gcode");
  r = cut("--dry-run --time-scale 400 -q");
  EXPECT_EQ(r.exit_code, 0) << r.out;
  EXPECT_TRUE(layout_test::read_file(job / "sheet-1.gcode") == programmed) << "cut rebuilt another program";
  EXPECT_TRUE(fs::exists(job / "sim-trace-1.png"));
  r = cut("--profile grbl-co2-600 --dry-run --time-scale 400 --json");
  EXPECT_EQ(r.exit_code, 0) << r.out;
  EXPECT_NE(r.out.find("\"event\":\"progress\""), std::string::npos);
  EXPECT_NE(r.out.find("\"outcome\":\"done\""), std::string::npos);
  r = cut("");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.out.find("no device"), std::string::npos) << r.out;
  r = cut("--device laser://here");
  EXPECT_EQ(r.exit_code, 2) << r.out;
  r = cut("--profile grbl-co2-600 --device grbl:serial:/dev/nonexistent-crdbrd");
  EXPECT_EQ(r.exit_code, 12) << r.out;
  r = cut("--profile grbl-co2-600 --dry-run --sheet 9");
  EXPECT_EQ(r.exit_code, 2) << r.out;
  r = layout_test::run(quote(crdbrd_bin()) + " cut " + quote((job / "nope").string()) + " --dry-run");
  EXPECT_EQ(r.exit_code, 3) << r.out;
  fs::remove_all(job);
}

}  // namespace
