// The runner on the simulated laser (sim:grbl, an in-process GRBL simulator on a pty): a mesh
// job goes queued → planning → ready, waits for the operator's start, cuts to done; pause,
// resume and abort (the laser off after it); a shutdown mid-cut leaves it interrupted and a new
// station resumes it; uploads and requests it must refuse.
#include <gtest/gtest.h>

#include <atomic>
#include <mutex>
#include <nlohmann/json.hpp>

#include "crdbrd/station/station.hpp"
#include "station_support.hpp"

namespace {

using namespace crdbrd::station;
using station_test::eventually;
using station_test::expect_no_burn_after_reset;
namespace fs = std::filesystem;

Config config_in(const fs::path& dir, double time_scale) {
  Config c;
  c.data_dir = (dir / "data").string();
  c.worker_executable = station_test::crdbrd_bin();
  c.machines.push_back({"laser", "sim:grbl", "grbl-co2-600", time_scale});
  return c;
}

Submission elephant() {
  Submission s;
  s.name = "elephant.off";
  s.body = station_test::slurp(station_test::mesh_dir() / "elephant.off");
  s.options = {{"grid", "4"}, {"sheet", "600x400"}, {"nest-time", "1"}};
  return s;
}

JobState state_of(Station& st, std::int64_t id) { return st.job(id).state; }

bool wait_state(Station& st, std::int64_t id, JobState want, double seconds) {
  return eventually([&] { return state_of(st, id) == want; }, seconds);
}

MachineState machine_state(Station& st) { return st.machines().at(0).state; }

TEST(StationRunner, PlansWaitsForTheOperatorThenCutsToDone) {
  station_test::Scratch s;
  Station st(config_in(s.dir(), 400));
  std::mutex m;
  std::vector<std::string> kinds;
  std::vector<std::string> job_states;
  const int sub = st.subscribe([&](const StationEvent& e) {
    std::lock_guard lock(m);
    kinds.push_back(e.kind);
    if (e.kind == "job") job_states.push_back(e.data.at("state"));
  });
  const std::int64_t id = st.submit(elephant());
  ASSERT_TRUE(wait_state(st, id, JobState::ready, 120)) << st.job(id).message;
  const Job ready = st.job(id);
  EXPECT_EQ(ready.sheets, 1);
  EXPECT_EQ(ready.machine, "laser");
  EXPECT_NE(ready.message.find("waiting for the operator"), std::string::npos) << ready.message;
  for (const char* f : {"preview.pdf", "layout.json", "sheet-1.svg", "sheet-1.png", "sheet-1.gcode", "design.json"})
    EXPECT_TRUE(fs::exists(fs::path(ready.job_dir) / f)) << f;
  EXPECT_EQ(fs::path(ready.job_dir), fs::path(st.config().data_dir) / "jobs" / std::to_string(id));
  EXPECT_EQ(fs::path(ready.mesh_path), fs::path(st.config().data_dir) / "uploads" / (std::to_string(id) + ".off"));
  // A laser never starts on its own.
  std::this_thread::sleep_for(std::chrono::milliseconds(1500));
  EXPECT_EQ(state_of(st, id), JobState::ready);
  EXPECT_EQ(machine_state(st), MachineState::idle);
  EXPECT_FALSE(fs::exists(fs::path(ready.job_dir) / "cut-state.json"));

  st.start(id);
  EXPECT_EQ(state_of(st, id), JobState::cutting);
  EXPECT_THROW(st.start(id), RequestError) << "already cutting";
  ASSERT_TRUE(wait_state(st, id, JobState::done, 120)) << st.job(id).message;
  EXPECT_DOUBLE_EQ(st.job(id).progress, 1.0);
  EXPECT_EQ(machine_state(st), MachineState::idle);
  EXPECT_EQ(st.machines().at(0).job, 0);
  EXPECT_TRUE(fs::exists(fs::path(ready.job_dir) / "sim-trace-1.png"));
  EXPECT_EQ(st.job_file(id, "sim-trace-1.png"), (fs::path(ready.job_dir) / "sim-trace-1.png").string());
  // The event of the outcome follows the store's change.
  EXPECT_TRUE(eventually(
      [&] {
        std::lock_guard lock(m);
        return std::find(job_states.begin(), job_states.end(), "done") != job_states.end();
      },
      10));
  st.unsubscribe(sub);
  std::lock_guard lock(m);
  EXPECT_NE(std::find(kinds.begin(), kinds.end(), "progress"), kinds.end());
  for (const char* want : {"queued", "planning", "ready", "cutting", "done"})
    EXPECT_NE(std::find(job_states.begin(), job_states.end(), want), job_states.end()) << want;
  // The store kept the history.
  const auto ev = st.store().events(id);
  ASSERT_FALSE(ev.empty());
  EXPECT_EQ(ev.front().text, "submitted: queued");
  EXPECT_EQ(ev.back().text.rfind("cutting -> done", 0), 0u) << ev.back().text;
}

TEST(StationRunner, EverySheetWaitsForItsOwnStart) {
  station_test::Scratch s;
  Station st(config_in(s.dir(), 400));
  Submission sub = elephant();
  sub.options["sheet"] = "A5";
  const std::int64_t id = st.submit(sub);
  ASSERT_TRUE(wait_state(st, id, JobState::ready, 120)) << st.job(id).message;
  const int sheets = st.job(id).sheets;
  ASSERT_GE(sheets, 2) << "the elephant on A5 takes more than one sheet";
  for (int sheet = 1; sheet <= sheets; ++sheet) {
    ASSERT_EQ(st.job(id).sheet, sheet);
    st.start(id);
    const JobState after = sheet < sheets ? JobState::ready : JobState::done;
    ASSERT_TRUE(wait_state(st, id, after, 120)) << st.job(id).message;
    if (sheet < sheets) {
      EXPECT_NEAR(st.job(id).progress, static_cast<double>(sheet) / sheets, 1e-9);
      EXPECT_NE(st.job(id).message.find("load the next board"), std::string::npos) << st.job(id).message;
      std::this_thread::sleep_for(std::chrono::milliseconds(300));
      EXPECT_EQ(state_of(st, id), JobState::ready) << "the next sheet does not start on its own";
    }
    EXPECT_TRUE(fs::exists(fs::path(st.job(id).job_dir) / ("sim-trace-" + std::to_string(sheet) + ".png")));
  }
  EXPECT_DOUBLE_EQ(st.job(id).progress, 1.0);
}

TEST(StationRunner, PauseResumeAndAbortWithTheLaserOff) {
  station_test::Scratch s;
  Station st(config_in(s.dir(), 20));
  const std::int64_t id = st.submit(elephant());
  ASSERT_TRUE(wait_state(st, id, JobState::ready, 120)) << st.job(id).message;
  EXPECT_THROW(st.pause(id), RequestError) << "not cutting";
  st.start(id);
  ASSERT_TRUE(eventually([&] { return st.machines().at(0).progress > 0.05; }, 60));
  st.pause(id);
  EXPECT_EQ(state_of(st, id), JobState::paused);
  EXPECT_EQ(machine_state(st), MachineState::paused);
  EXPECT_THROW(st.pause(id), RequestError);
  std::this_thread::sleep_for(std::chrono::milliseconds(800));  // the hold has decelerated
  const double held = st.machines().at(0).progress;
  std::this_thread::sleep_for(std::chrono::milliseconds(800));
  EXPECT_NEAR(st.machines().at(0).progress, held, 0.01) << "it moved on in a feed hold";
  st.resume(id);
  EXPECT_EQ(state_of(st, id), JobState::cutting);
  ASSERT_TRUE(eventually([&] { return st.machines().at(0).progress > held + 0.02; }, 60)) << "no progress after resume";
  st.abort(id);
  ASSERT_TRUE(wait_state(st, id, JobState::aborted, 30)) << st.job(id).message;
  EXPECT_EQ(machine_state(st), MachineState::idle);
  EXPECT_NE(st.job(id).message.find("beam off"), std::string::npos) << st.job(id).message;
  EXPECT_THROW(st.start(id), RequestError) << "an aborted job stays aborted";
  expect_no_burn_after_reset(st.job(id).job_dir);
}

TEST(StationRunner, ShutdownMidCutLeavesItInterruptedAndANewStationResumesIt) {
  station_test::Scratch s;
  std::int64_t id = 0;
  std::string job_dir;
  {
    Station st(config_in(s.dir(), 20));
    id = st.submit(elephant());
    ASSERT_TRUE(wait_state(st, id, JobState::ready, 120)) << st.job(id).message;
    st.start(id);
    ASSERT_TRUE(eventually([&] { return st.machines().at(0).progress > 0.05; }, 60));
    st.shutdown();
    EXPECT_EQ(state_of(st, id), JobState::interrupted) << st.job(id).message;
    job_dir = st.job(id).job_dir;
    expect_no_burn_after_reset(job_dir);
    EXPECT_THROW(st.start(id), RequestError) << "a stopped station starts nothing";
  }
  Station st(config_in(s.dir(), 400));
  EXPECT_EQ(state_of(st, id), JobState::interrupted);
  EXPECT_THROW(st.resume(id), RequestError) << "an interrupted job resumes with start";
  st.start(id);
  ASSERT_TRUE(wait_state(st, id, JobState::done, 120)) << st.job(id).message;
  EXPECT_TRUE(fs::exists(fs::path(job_dir) / "sheet-1.resume.gcode")) << "it resumed rather than restarted";
}

TEST(StationRunner, RefusesWhatItMustRefuse) {
  station_test::Scratch s;
  Config c = config_in(s.dir(), 400);
  c.limits.triangles = 100;
  c.limits.upload_bytes = 4096;
  Station st(c);
  auto status_of = [&](const Submission& sub) {
    try {
      st.submit(sub);
    } catch (const RequestError& e) {
      return std::make_pair(e.status(), std::string(e.what()));
    }
    return std::make_pair(0, std::string());
  };
  Submission tetra;
  tetra.name = "../../etc/tetra.off";
  tetra.body = "OFF\n4 4 0\n0 0 0\n10 0 0\n0 10 0\n0 0 10\n3 0 2 1\n3 0 1 3\n3 0 3 2\n3 1 2 3\n";
  Submission x = tetra;
  x.name = "tetra.exe";
  EXPECT_EQ(status_of(x).first, 400);
  x = tetra;
  x.body.clear();
  EXPECT_EQ(status_of(x).first, 400);
  x = tetra;
  x.body = "OFF\ngarbage";
  const auto garbage = status_of(x);
  EXPECT_EQ(garbage.first, 400);
  EXPECT_EQ(garbage.second.find(st.config().data_dir), std::string::npos) << "no server path in " << garbage.second;
  x = tetra;
  x.options["gird"] = "4";
  EXPECT_EQ(status_of(x).first, 400);
  x = tetra;
  x.options["grid"] = "many";
  EXPECT_EQ(status_of(x).first, 400);
  x = tetra;
  x.options["thickness"] = "-3";
  EXPECT_NE(status_of(x).second.find("thickness"), std::string::npos);
  x = tetra;
  x.machine = "cutter-9";
  EXPECT_EQ(status_of(x).first, 404);
  const auto big = status_of(elephant());
  EXPECT_EQ(big.first, 413);
  EXPECT_NE(big.second.find("limits.upload_bytes"), std::string::npos) << big.second;
  Submission many = tetra;  // under the byte limit, over the triangle limit
  many.body = "OFF\n4 104 0\n0 0 0\n10 0 0\n0 10 0\n0 0 10\n";
  for (int i = 0; i < 26; ++i) many.body += "3 0 2 1\n3 0 1 3\n3 0 3 2\n3 1 2 3\n";
  const auto tri = status_of(many);
  EXPECT_EQ(tri.first, 413) << tri.second;
  EXPECT_NE(tri.second.find("limits.triangles"), std::string::npos) << tri.second;
  EXPECT_TRUE(fs::is_empty(fs::path(st.config().data_dir) / "uploads")) << "refused uploads are not kept";
  EXPECT_TRUE(st.jobs().empty());

  // A small mesh is taken; its name is sanitized and never a path.
  const std::int64_t id = st.submit(tetra);
  EXPECT_EQ(st.job(id).name, "tetra.off");
  EXPECT_EQ(fs::path(st.job(id).mesh_path).parent_path(), fs::path(st.config().data_dir) / "uploads");
  EXPECT_EQ(sanitize_name("../../a b/..c?.stl"), "c_.stl");
  EXPECT_EQ(sanitize_name(".."), "upload");
  try {
    st.start(987654);
    ADD_FAILURE();
  } catch (const RequestError& e) {
    EXPECT_EQ(e.status(), 404);
  }
  for (const char* f : {"../station.db", "station.db", "/etc/passwd", "sheet-1.gcode/../../x", ""}) {
    try {
      st.job_file(id, f);
      ADD_FAILURE() << f;
    } catch (const RequestError& e) {
      EXPECT_EQ(e.status(), 404) << f;
    }
  }
  // A tetrahedron either fails to plan (a message) or becomes ready; either way no cut starts.
  ASSERT_TRUE(eventually([&] { auto k = state_of(st, id); return k == JobState::ready || k == JobState::failed; }, 60));
  if (state_of(st, id) == JobState::failed) {
    EXPECT_FALSE(st.job(id).message.empty());
  }
  if (state_of(st, id) == JobState::ready) {
    st.abort(id);
    EXPECT_EQ(state_of(st, id), JobState::aborted);
  }
}

}  // namespace
