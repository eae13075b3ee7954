// Cutting the real job through run_cut: end to end on the simulated laser over a pseudo-terminal
// (the trace is the layout's paths), and the faults a workshop meets — an abort, a lost link —
// each followed by a resume: together the runs cut every path of the layout, and at most one
// contour twice. The state file is read as the operator's tools would read it (JSON).
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <nlohmann/json.hpp>
#include <thread>

#include "crdbrd/device/cut_job.hpp"
#include "crdbrd/device/program.hpp"
#include "crdbrd/layout/job.hpp"
#include "crdbrd/sim/grbl_simulator.hpp"
#include "crdbrd/sim/host.hpp"
#include "crdbrd/device/writer.hpp"
#include "crdbrd/device/profile.hpp"
#include "streamer_support.hpp"
#include "device_support.hpp"

namespace {

using namespace crdbrd;
using namespace crdbrd::device;
using device_test::Seg;
namespace fs = std::filesystem;

std::vector<Seg> burns_of(const fs::path& trace_json) {
  const auto j = nlohmann::json::parse(layout_test::read_file(trace_json));
  std::vector<Seg> out;
  for (const auto& s : j.at("segments"))
    if (s.at("on").get<bool>())
      out.push_back({{s["from"][0], s["from"][1]}, {s["to"][0], s["to"][1]}, "any", s["power"].get<double>()});
  return out;
}

std::vector<Seg> layout_any(const fs::path& job) {
  auto v = device_test::layout_segments(job);
  for (Seg& s : v) s.op = "any";
  return v;
}

nlohmann::json state_of(const fs::path& job) {
  return nlohmann::json::parse(layout_test::read_file(job / "cut-state.json"));
}

/// A simulated laser on a pty with the job's bed (600 x 400) and the given faults.
std::unique_ptr<sim::Host> laser(sim::Faults faults = {}, double time_scale = 400) {
  sim::GrblOptions go;
  go.settings = {{110, 12000}, {111, 12000}, {130, 600}, {131, 400}};
  sim::HostOptions ho;
  ho.time_scale = time_scale;
  ho.faults = faults;
  auto h = std::make_unique<sim::Host>(std::make_unique<sim::GrblSimulator>(go), ho);
  h->start();
  return h;
}

TEST(CutJob, RealJobOnTheSimulatedLaserEndToEnd) {
  const fs::path job = device_test::job_copy("cut_e2e");
  CutOptions o;
  o.job_dir = job.string();
  o.device_uri = "sim:grbl";
  o.profile = "grbl-co2-600";
  o.sim_time_scale = 400;
  StreamControl control;
  int progress_events = 0;
  const CutReport r = run_cut(o, control, [&](const CutEvent& e) { progress_events += e.kind == CutEvent::Kind::progress; });
  ASSERT_EQ(r.result.outcome, StreamOutcome::done) << r.result.message;
  EXPECT_GT(progress_events, 0);
  EXPECT_EQ(state_of(job)["status"], "done");
  EXPECT_EQ(state_of(job)["resume_stroke"], r.strokes_total);
  ASSERT_FALSE(r.trace_stem.empty());
  EXPECT_LT(device_test::deviation(burns_of(r.trace_stem + ".json"), layout_any(job)), 0.05);
  EXPECT_TRUE(fs::exists(job / "cut.log"));
  EXPECT_TRUE(fs::exists(job / "sheet-1.gcode"));
  // Nothing to resume after a complete cut.
  o.resume = true;
  EXPECT_EQ(device_test::thrown([&] { run_cut(o, control); }).code(), ExitCode::usage);
  fs::remove_all(job);
}

/// Runs the first cut with `first` (a device URI) until it ends (or `abort_after` passes and the
/// operator aborts), then resumes on a fresh simulated laser; checks that the two runs together
/// cut the layout and overlap in at most one contour — plus, when the link was lost, what the
/// machine still ran from its queue after the loss (`queued_moves` moves: GRBL's 15 planner
/// blocks and the lines in its 128-byte RX buffer), which nobody could see.
void interrupt_and_resume(const std::string& name, sim::Faults faults, double abort_after_s, int queued_moves) {
  const fs::path job = device_test::job_copy(name);
  auto first = laser(faults, 60);
  CutOptions o;
  o.job_dir = job.string();
  o.device_uri = "grbl:serial:" + first->device_path();
  o.profile = "grbl-co2-600";
  StreamControl control;
  std::thread aborter;
  if (abort_after_s > 0)
    aborter = std::thread([&] {
      // The operator aborts once some contours are done (the state says so), at the latest
      // after abort_after_s more seconds.
      std::this_thread::sleep_for(std::chrono::duration<double>(abort_after_s));
      for (int i = 0; i < 400; ++i) {
        try {
          if (fs::exists(job / "cut-state.json") && state_of(job).value("resume_stroke", 0) >= 3) break;
        } catch (...) {
        }
        std::this_thread::sleep_for(std::chrono::milliseconds(25));
      }
      control.abort = true;
    });
  const CutReport r1 = run_cut(o, control);
  if (aborter.joinable()) aborter.join();
  ASSERT_NE(r1.result.outcome, StreamOutcome::done) << "the fault came too late: the job was done";
  first->wait_idle(std::chrono::seconds(10));
  const sim::Trace t1 = first->trace();
  first->stop();
  const auto st = state_of(job);
  EXPECT_NE(st["status"], "done");
  EXPECT_EQ(st["resume_stroke"], r1.resume_stroke);
  EXPECT_GT(r1.resume_stroke, 0) << "some contours were cut before the fault";
  // After an abort the beam is off: no burn starts after the reset.
  std::vector<Seg> b1;
  for (const auto& s : t1.segments)
    if (s.on) b1.push_back({{s.from[0], s.from[1]}, {s.to[0], s.to[1]}, "any", s.power});

  auto second = laser({}, 400);
  o.device_uri = "grbl:serial:" + second->device_path();
  o.resume = true;
  StreamControl control2;
  const CutReport r2 = run_cut(o, control2);
  ASSERT_EQ(r2.result.outcome, StreamOutcome::done) << r2.result.message;
  second->wait_idle(std::chrono::seconds(10));
  const sim::Trace t2 = second->trace();
  second->stop();
  std::vector<Seg> b2;
  for (const auto& s : t2.segments)
    if (s.on) b2.push_back({{s.from[0], s.from[1]}, {s.to[0], s.to[1]}, "any", s.power});
  // Together: every path of the layout is cut, nothing else.
  std::vector<Seg> both = b1;
  both.insert(both.end(), b2.begin(), b2.end());
  const auto want = layout_any(job);
  EXPECT_LT(device_test::deviation(both, want), 0.05);
  // Cut twice: what the second run burnt on top of the first. At most one contour: no more than
  // the longest contour's length (passes of the profile: 1).
  std::vector<Seg> again;
  for (const Seg& s : b2)
    if (device_test::one_way_deviation({s}, b1) < 0.05) again.push_back(s);
  const auto lay = crdbrd::layout::read_layout((job / "layout.json").string());
  double longest = 0;
  for (const auto& p : lay.sheets[0].paths) {
    double l = 0;
    for (std::size_t k = 1; k < p.line.points.size(); ++k) l += norm(p.line.points[k] - p.line.points[k - 1]);
    if (p.line.closed) l += norm(p.line.points.front() - p.line.points.back());
    longest = std::max(longest, l);
  }
  // The longest run of `queued_moves` consecutive cut moves of the program.
  double queued = 0;
  if (queued_moves > 0) {
    const MachineProgram prog = build_program(lay.sheets[0], find_profile("grbl-co2-600"));
    std::vector<double> cut_lengths;
    Vec2 at{0, 0};
    for (const Move& m : prog.moves) {
      if (m.cut) cut_lengths.push_back(norm(m.to - at));
      at = m.to;
    }
    for (std::size_t i = 0; i + static_cast<std::size_t>(queued_moves) <= cut_lengths.size(); ++i) {
      double sum = 0;
      for (int k = 0; k < queued_moves; ++k) sum += cut_lengths[i + static_cast<std::size_t>(k)];
      queued = std::max(queued, sum);
    }
  }
  EXPECT_LE(device_test::total_length(again), longest + queued + 1.0)
      << "cut twice: " << device_test::total_length(again) << " mm; longest contour " << longest
      << " mm, longest run of " << queued_moves << " queued moves " << queued << " mm";
  EXPECT_EQ(state_of(job)["status"], "done");
  fs::remove_all(job);
}

TEST(CutJob, AbortThenResumeCutsEverythingAtMostOneContourTwice) {
  interrupt_and_resume("cut_abort", {}, 0.2, 0);
}

TEST(CutJob, LostLinkThenResumeCutsEverythingAtMostOneContourAndTheQueueTwice) {
  sim::Faults f;
  // A third of the program the cut sends (sheet 1 for this profile): the link drops mid-job
  // whatever the planner's outlines come to.
  const std::size_t program_bytes = gcode_text(streamer_test::real_program(find_profile("grbl-co2-600"))).text.size();
  ASSERT_GT(program_bytes, 6000u) << "the test job is too small to drop the link in its middle";
  f.drop_after_bytes = program_bytes / 3;
  interrupt_and_resume("cut_lost", f, 0, 15 + 127 / 5);
}

TEST(CutJob, RefusalsComeBeforeAnythingMoves) {
  const fs::path job = device_test::job_copy("cut_refuse");
  CutOptions o;
  o.job_dir = job.string();
  StreamControl control;
  EXPECT_EQ(device_test::thrown([&] { run_cut(o, control); }).code(), ExitCode::usage) << "no device";
  o.device_uri = "sim:hpgl";
  o.profile = "grbl-co2-600";
  EXPECT_EQ(device_test::thrown([&] { run_cut(o, control); }).code(), ExitCode::usage) << "dialect mismatch";
  o.device_uri = "sim:grbl";
  o.sheet = 5;
  EXPECT_EQ(device_test::thrown([&] { run_cut(o, control); }).code(), ExitCode::usage) << "no such sheet";
  o.sheet = 1;
  o.resume = true;
  EXPECT_EQ(device_test::thrown([&] { run_cut(o, control); }).code(), ExitCode::usage) << "nothing to resume";
  o.resume = false;
  o.profile = "grbl-co2-600";
  o.device_uri = "grbl:serial:/dev/nonexistent-tty";
  EXPECT_EQ(device_test::thrown([&] { run_cut(o, control); }).code(), ExitCode::device_error);
  fs::remove_all(job);
}

}  // namespace
