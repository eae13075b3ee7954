// Planning cannot hurt cutting (issue 15): every job is planned in a `crdbrd station-worker`
// process of its own. A layout that runs away (many pieces in many rotations: the nester's
// no-fit-polygon cache grows with the square of pieces x rotations, before its nest-time is
// looked at) ends at the worker's memory or time limit while a cut on another machine streams on
// to done; a worker killed by a signal fails its job and the next one is planned; a job can be
// withdrawn while it is planned; a shutdown puts it back in the queue; no worker is left behind.
#include <gtest/gtest.h>
#include <signal.h>
#include <unistd.h>

#include <algorithm>
#include <fstream>
#include <mutex>
#include <sstream>

#include "crdbrd/station/station.hpp"
#include "station_support.hpp"

namespace {

using namespace crdbrd::station;
using station_test::eventually;
namespace fs = std::filesystem;

/// The processes whose parent is this test (a zombie too): a Station run here spawns its workers.
std::vector<pid_t> children() {
  std::vector<pid_t> out;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator("/proc", ec)) {
    const std::string name = e.path().filename().string();
    if (name.find_first_not_of("0123456789") != std::string::npos) continue;
    std::ifstream stat(e.path() / "stat");
    std::string line;
    std::getline(stat, line);
    const std::size_t close = line.rfind(')');  // "pid (comm) state ppid ..."
    if (close == std::string::npos) continue;
    std::istringstream rest(line.substr(close + 2));
    char state = 0;
    long ppid = 0;
    rest >> state >> ppid;
    if (ppid == ::getpid()) out.push_back(static_cast<pid_t>(std::stol(name)));
  }
  return out;
}

/// The planning workers among them: `crdbrd station-worker` in their command line.
std::vector<pid_t> workers() {
  std::vector<pid_t> out;
  for (pid_t p : children()) {
    std::string cmdline = station_test::slurp("/proc/" + std::to_string(p) + "/cmdline");
    std::replace(cmdline.begin(), cmdline.end(), '\0', ' ');
    if (cmdline.find("station-worker") != std::string::npos) out.push_back(p);
  }
  return out;
}

/// This process's open file descriptors.
std::size_t open_descriptors() {
  std::size_t n = 0;
  for (const auto& e : fs::directory_iterator("/proc/self/fd")) n += !e.path().empty();
  return n;
}

/// This process's peak resident memory (VmHWM), bytes.
std::uint64_t peak_rss_bytes() {
  std::ifstream status("/proc/self/status");
  for (std::string line; std::getline(status, line);)
    if (line.rfind("VmHWM:", 0) == 0) return std::stoull(line.substr(6)) * 1024;
  return 0;
}

Config config_in(const fs::path& dir) {
  Config c;
  c.data_dir = (dir / "data").string();
  c.worker_executable = station_test::crdbrd_bin();
  c.machines.push_back({"laser", "sim:grbl", "grbl-co2-600", 400});
  return c;
}

Submission elephant(std::map<std::string, std::string> options, const std::string& machine = "") {
  Submission s;
  s.name = "elephant.off";
  s.body = station_test::slurp(station_test::mesh_dir() / "elephant.off");
  s.options = std::move(options);
  s.machine = machine;
  return s;
}

/// A layout that runs away: 64 pieces in 72 rotations each (every option within what a station
/// takes). Without limits it holds gigabytes and takes far longer than its nest-time.
Submission runaway(const std::string& machine = "") {
  return elephant({{"grid", "8"}, {"rotations", "72"}, {"sheet", "600x400"}, {"nest-time", "1"}}, machine);
}

/// A job that stays in its layout for `nest_s` seconds, cheaply (a few MiB).
Submission slow(int nest_s) {
  return elephant({{"grid", "3"}, {"sheet", "600x400"}, {"nest-time", std::to_string(nest_s)}});
}

Submission quick() { return elephant({{"grid", "2"}, {"sheet", "600x400"}, {"nest-time", "0.5"}}); }

bool wait_state(Station& st, std::int64_t id, JobState want, double seconds) {
  return eventually([&] { return st.job(id).state == want; }, seconds);
}

bool has(const std::string& text, const std::string& part) { return text.find(part) != std::string::npos; }

/// Fails the test if a worker or a zombie is left once the station is done with its jobs.
void expect_no_child_left() {
  EXPECT_TRUE(eventually([] { return children().empty(); }, 10)) << children().size() << " child process(es) left";
}

TEST(StationIsolation, ARunawayLayoutFailsWhileACutStreamsOnToDone) {
  station_test::Scratch s;
  Config c = config_in(s.dir());
  c.machines.clear();
  // The cut lasts about 13 s (the elephant's 201 s at 15 times the speed): longer than the
  // runaway may plan.
  c.machines.push_back({"cutter", "sim:grbl", "grbl-co2-600", 15});
  c.machines.push_back({"laser", "sim:grbl", "grbl-co2-600", 400});
  c.limits.plan_memory_bytes = 512ull << 20;
  c.limits.plan_seconds = 6;
  Station st(c);
  const std::int64_t cut = st.submit(elephant({{"grid", "4"}, {"sheet", "600x400"}, {"nest-time", "1"}}, "cutter"));
  ASSERT_TRUE(wait_state(st, cut, JobState::ready, 120)) << st.job(cut).message;
  st.start(cut);
  ASSERT_TRUE(eventually([&] { return st.machines().at(0).progress > 0.01; }, 60)) << st.job(cut).message;

  const std::int64_t bad = st.submit(runaway("laser"));
  ASSERT_TRUE(eventually([&] { return !workers().empty(); }, 30)) << "the runaway is planned in a worker";
  // The station answers all along.
  int answers = 0;
  const bool ended = eventually(
      [&] {
        answers += !st.jobs().empty() && st.machines().size() == 2;
        const JobState k = st.job(bad).state;
        return k != JobState::queued && k != JobState::planning;
      },
      60);
  ASSERT_TRUE(ended) << st.job(bad).message;
  EXPECT_GT(answers, 10);
  const Job failed = st.job(bad);
  EXPECT_EQ(failed.state, JobState::failed);
  EXPECT_TRUE(has(failed.message, "limits.plan_memory_bytes") || has(failed.message, "limits.plan_seconds"))
      << failed.message;
  EXPECT_TRUE(has(failed.message, "512 MiB") || has(failed.message, "6 s")) << failed.message;
  EXPECT_FALSE(has(failed.message, st.config().data_dir)) << "no server path in " << failed.message;
  EXPECT_EQ(st.job(cut).state, JobState::cutting) << "the cut was still going when the runaway ended";
  EXPECT_LT(peak_rss_bytes(), 400ull << 20) << "the runaway's memory was the worker's, not the station's";

  ASSERT_TRUE(wait_state(st, cut, JobState::done, 120)) << st.job(cut).message;
  EXPECT_DOUBLE_EQ(st.job(cut).progress, 1.0);
  EXPECT_TRUE(eventually([&] { return st.machines().at(0).state == MachineState::idle; }, 10))
      << machine_state_name(st.machines().at(0).state);
  expect_no_child_left();
}

TEST(StationIsolation, ALayoutOverPlanSecondsIsStoppedAtTheDeadline) {
  station_test::Scratch s;
  Config c = config_in(s.dir());
  c.limits.plan_seconds = 3;
  c.limits.plan_memory_bytes = 2ull << 30;
  Station st(c);
  // 11 pieces in 72 rotations: under the memory limit, but many seconds of no-fit polygons.
  const auto t0 = std::chrono::steady_clock::now();
  const std::int64_t id = st.submit(elephant({{"grid", "4"}, {"rotations", "72"}, {"nest-time", "1"}}));
  ASSERT_TRUE(wait_state(st, id, JobState::failed, 60)) << job_state_name(st.job(id).state) << ": " << st.job(id).message;
  const double took = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_TRUE(has(st.job(id).message, "longer than the station's limit of 3 s (limits.plan_seconds)")) << st.job(id).message;
  EXPECT_GE(took, 2.5) << "not before its time";
  expect_no_child_left();
}

TEST(StationIsolation, APlanOverPlanSecondsEndsItselfBeforeTheKill) {
  station_test::Scratch s;
  Config c = config_in(s.dir());
  c.limits.plan_seconds = 4;
  Station st(c);
  // Many seconds of construction: the planner's own budget (the limit less a margin) ends it
  // with the stage it reached, before the station's wall clock would kill the worker.
  const std::int64_t id = st.submit(elephant({{"grid", "24"}, {"beam", "32"}, {"nest-time", "1"}}));
  ASSERT_TRUE(wait_state(st, id, JobState::failed, 60)) << job_state_name(st.job(id).state) << ": " << st.job(id).message;
  const std::string m = st.job(id).message;
  EXPECT_TRUE(has(m, "planning ran out of time in the construction stage")) << m;
  EXPECT_TRUE(has(m, "limits.plan_seconds")) << m;
  EXPECT_TRUE(has(m, "4 s")) << m;
  EXPECT_FALSE(has(m, "longer than the station's limit")) << "killed instead of ending itself: " << m;
  expect_no_child_left();
}

class StationWorkerSignal : public testing::TestWithParam<int> {};

TEST_P(StationWorkerSignal, AKilledWorkerFailsItsJobAndTheNextIsPlanned) {
  station_test::Scratch s;
  Station st(config_in(s.dir()));
  const std::int64_t first = st.submit(quick());
  ASSERT_TRUE(wait_state(st, first, JobState::ready, 120)) << st.job(first).message;
  const std::size_t descriptors = open_descriptors();
  const std::int64_t victim = st.submit(slow(60));
  const std::int64_t next = st.submit(quick());
  ASSERT_TRUE(eventually([&] { return workers().size() == 1; }, 60));
  ASSERT_TRUE(wait_state(st, victim, JobState::planning, 10));
  std::this_thread::sleep_for(std::chrono::milliseconds(300));  // well into its work
  ASSERT_EQ(::kill(workers().at(0), GetParam()), 0);
  ASSERT_TRUE(wait_state(st, victim, JobState::failed, 30)) << st.job(victim).message;
  const std::string why = st.job(victim).message;
  EXPECT_TRUE(has(why, "the planning worker crashed (signal " + std::to_string(GetParam()))) << why;
  EXPECT_TRUE(has(why, GetParam() == SIGSEGV ? "SIGSEGV" : "SIGKILL")) << why;
  EXPECT_TRUE(has(why, "not tried again")) << why;
  ASSERT_TRUE(wait_state(st, next, JobState::ready, 120)) << st.job(next).message;
  EXPECT_EQ(st.job(victim).state, JobState::failed) << "not tried again";
  expect_no_child_left();
  EXPECT_EQ(open_descriptors(), descriptors) << "no pipe of a worker is left open";
}

INSTANTIATE_TEST_SUITE_P(Signals, StationWorkerSignal, testing::Values(SIGKILL, SIGSEGV),
                         [](const testing::TestParamInfo<int>& p) { return p.param == SIGKILL ? "SIGKILL" : "SIGSEGV"; });

TEST(StationIsolation, AJobIsWithdrawnWhilePlanned) {
  station_test::Scratch s;
  Station st(config_in(s.dir()));
  std::mutex m;
  std::vector<std::string> states;
  std::vector<double> layout_progress;  // while the layout sends nothing: its clock
  const int sub = st.subscribe([&](const StationEvent& e) {
    std::lock_guard lock(m);
    if (e.kind == "job") states.push_back(e.data.at("state"));
    if (e.kind == "progress" && e.data.value("stage", "") == "layout") layout_progress.push_back(e.data.at("fraction"));
  });
  const std::int64_t id = st.submit(slow(60));
  ASSERT_TRUE(eventually([&] { return workers().size() == 1; }, 60));
  ASSERT_EQ(st.job(id).state, JobState::planning);
  ASSERT_TRUE(eventually([&] {
    std::lock_guard lock(m);
    return layout_progress.size() >= 4;
  }, 30)) << "the layout's progress is reported while it nests";
  {
    std::lock_guard lock(m);
    EXPECT_TRUE(std::is_sorted(layout_progress.begin(), layout_progress.end()));
    EXPECT_GT(layout_progress.back(), layout_progress.front()) << "it moves with the layout's clock";
    EXPECT_LT(layout_progress.back(), 0.5) << "a minute of nesting is not half done in seconds";
  }
  st.abort(id);
  EXPECT_EQ(st.job(id).state, JobState::aborted);
  EXPECT_EQ(st.job(id).message, "withdrawn by the operator during planning");
  EXPECT_TRUE(eventually([] { return workers().empty(); }, 10)) << "the worker is killed";
  expect_no_child_left();
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  EXPECT_EQ(st.job(id).state, JobState::aborted) << "nothing writes over the withdrawal";
  EXPECT_THROW(st.abort(id), RequestError) << "nothing left to abort";
  st.unsubscribe(sub);
  std::lock_guard lock(m);
  EXPECT_EQ(states.back(), "aborted");
}

TEST(StationIsolation, AShutdownQueuesThePlannedJobAndTheNextStationPlansIt) {
  station_test::Scratch s;
  std::int64_t id = 0;
  {
    Station st(config_in(s.dir()));
    id = st.submit(slow(3));
    ASSERT_TRUE(eventually([&] { return workers().size() == 1; }, 60));
    ASSERT_EQ(st.job(id).state, JobState::planning);
    EXPECT_EQ(st.job(id).attempts, 1);
    st.shutdown();
    EXPECT_EQ(st.job(id).state, JobState::queued) << st.job(id).message;
    EXPECT_EQ(st.job(id).attempts, 0) << "a shutdown is not an attempt";
    EXPECT_TRUE(has(st.job(id).message, "queued again")) << st.job(id).message;
    EXPECT_TRUE(workers().empty()) << "the shutdown waits for its workers";
  }
  expect_no_child_left();
  Station st(config_in(s.dir()));
  EXPECT_EQ(st.store().recovery().requeued + st.store().recovery().failed, 0) << "nothing to repair";
  ASSERT_TRUE(wait_state(st, id, JobState::ready, 120)) << st.job(id).message;
  EXPECT_TRUE(fs::exists(fs::path(st.job(id).job_dir) / "sheet-1.gcode"));
  EXPECT_EQ(st.job(id).attempts, 1);
}

TEST(StationIsolation, AFinishedJobFolderIsPreparedInAWorkerToo) {
  station_test::Scratch s;
  Station st(config_in(s.dir()));
  const std::int64_t planned = st.submit(quick());
  ASSERT_TRUE(wait_state(st, planned, JobState::ready, 120)) << st.job(planned).message;
  const fs::path dir = st.job(planned).job_dir;
  Submission folder;
  folder.name = "elephant-job";
  folder.job_folder = true;
  folder.body = nlohmann::json{{"layout", nlohmann::json::parse(station_test::slurp(dir / "layout.json"))},
                               {"design", nlohmann::json::parse(station_test::slurp(dir / "design.json"))}}
                    .dump();
  const std::int64_t id = st.submit(folder);
  ASSERT_TRUE(wait_state(st, id, JobState::ready, 120)) << st.job(id).message;
  EXPECT_TRUE(has(st.job(id).message, "a finished job: ")) << st.job(id).message;
  EXPECT_TRUE(has(st.job(id).message, "for laser (grbl-co2-600)")) << st.job(id).message;
  EXPECT_EQ(st.job(id).sheets, st.job(planned).sheets);
  EXPECT_TRUE(nlohmann::json::parse(station_test::slurp(fs::path(st.job(id).job_dir) / "layout.json")) ==
              nlohmann::json::parse(station_test::slurp(dir / "layout.json")))
      << "its layout.json as sent";
  EXPECT_TRUE(fs::exists(fs::path(st.job(id).job_dir) / "sheet-1.gcode"));
  expect_no_child_left();
}

TEST(StationIsolation, AWorkerThatCannotStartFailsTheJobWithTheReason) {
  station_test::Scratch s;
  std::int64_t id = 0;
  {
    Station st(config_in(s.dir()));
    id = st.submit(quick());
    st.shutdown();  // queued, or planning and queued again
    ASSERT_EQ(st.job(id).state, JobState::queued);
  }
  Config c = config_in(s.dir());
  c.worker_executable = (s.dir() / "no-such-program").string();
  Station st(c);
  ASSERT_TRUE(wait_state(st, id, JobState::failed, 30)) << st.job(id).message;
  const std::string why = st.job(id).message;
  EXPECT_TRUE(has(why, "cannot start the planning worker")) << why;
  EXPECT_FALSE(has(why, s.dir().string())) << "no server path in " << why;
  expect_no_child_left();
}

}  // namespace
