// A cut fails safe, whatever fails on the station's side (issue 15): the descriptors run out or
// the disk fills up in the middle of a cut. The laser is a GRBL simulator in a process of its own
// (`crdbrd simulate grbl --tcp`), so its trace is a witness the failure cannot touch: the machine
// got a soft reset and burnt nothing after it. The job is `interrupted` (never `ready`: that would
// cut the sheet again from its start), keeps its resume point, and a start resumes it to `done`.
#include <gtest/gtest.h>
#include <sys/mount.h>
#include <sys/resource.h>

#include <cerrno>
#include <cstring>
#include <fstream>

#include "crdbrd/station/station.hpp"
#include "simulator_process.hpp"
#include "station_support.hpp"

namespace {

using namespace crdbrd::station;
using crdbrd::station_load::Simulator;
using station_test::crdbrd_bin;
using station_test::eventually;
namespace fs = std::filesystem;

Config config_for(const fs::path& data, int sim_port) {
  Config c;
  c.data_dir = data.string();
  c.worker_executable = crdbrd_bin();
  c.machines.push_back({"laser", "grbl:tcp://127.0.0.1:" + std::to_string(sim_port), "grbl-co2-600", 1});
  return c;
}

Submission elephant() {
  Submission s;
  s.name = "elephant.off";
  s.body = station_test::slurp(station_test::mesh_dir() / "elephant.off");
  s.options = {{"grid", "3"}, {"sheet", "600x400"}, {"nest-time", "0.5"}};
  return s;
}

double machine_progress(Station& st) { return st.machines().at(0).progress; }

/// Takes every free file descriptor of this process (the soft limit lowered to just above what
/// is open, then filled with /dev/null), and gives them back on destruction.
class DescriptorsTaken {
 public:
  DescriptorsTaken() {
    ::getrlimit(RLIMIT_NOFILE, &saved_);
    int open_now = 0;
    for (const auto& e : fs::directory_iterator("/proc/self/fd")) {
      (void)e;
      ++open_now;
    }
    rlimit low = saved_;
    low.rlim_cur = static_cast<rlim_t>(open_now + 32);
    ::setrlimit(RLIMIT_NOFILE, &low);
    for (;;) {
      const int fd = ::open("/dev/null", O_RDONLY);
      if (fd < 0) break;
      fds_.push_back(fd);
    }
  }
  ~DescriptorsTaken() { release(); }
  void release() {
    for (int fd : fds_) ::close(fd);
    fds_.clear();
    ::setrlimit(RLIMIT_NOFILE, &saved_);
  }
  std::size_t taken() const { return fds_.size(); }

 private:
  rlimit saved_{};
  std::vector<int> fds_;
};

/// A tmpfs of `megabytes` mounted at `dir` (root only), unmounted on destruction.
class SmallDisk {
 public:
  SmallDisk(const fs::path& dir, int megabytes) : dir_(dir) {
    fs::create_directories(dir);
    const std::string opts = "size=" + std::to_string(megabytes) + "m";
    mounted_ = ::mount("tmpfs", dir.c_str(), "tmpfs", 0, opts.c_str()) == 0;
    if (!mounted_) why_ = std::strerror(errno);
  }
  ~SmallDisk() {
    if (mounted_) ::umount2(dir_.c_str(), MNT_DETACH);
  }
  bool mounted() const { return mounted_; }
  const std::string& why() const { return why_; }
  /// Writes `path` until the disk says it is full.
  void fill(const fs::path& path) {
    std::FILE* f = std::fopen(path.c_str(), "wb");
    if (!f) return;
    static const std::string block(1 << 16, 'x');
    while (std::fwrite(block.data(), 1, block.size(), f) == block.size()) {
    }
    std::fclose(f);
  }

 private:
  fs::path dir_;
  bool mounted_ = false;
  std::string why_;
};

/// Plans the elephant, starts its cut, and returns once the cut is under way.
std::int64_t start_cutting(Station& st) {
  const std::int64_t id = st.submit(elephant());
  EXPECT_TRUE(eventually([&] { return st.job(id).state == JobState::ready; }, 180)) << st.job(id).message;
  st.start(id);
  EXPECT_TRUE(eventually([&] { return machine_progress(st) > 0.03; }, 60)) << st.job(id).message;
  return id;
}

/// The interrupted job's resume point, and the simulator's word that the beam went off.
void expect_stopped_safely(Station& st, std::int64_t id, Simulator& sim) {
  const Job j = st.job(id);
  EXPECT_EQ(j.state, JobState::interrupted) << j.message;
  EXPECT_NE(j.message.find("start resumes"), std::string::npos) << j.message;
  EXPECT_NE(j.message.find("soft reset"), std::string::npos) << j.message;
  EXPECT_EQ(j.message.find(j.job_dir), std::string::npos) << "no server paths in messages: " << j.message;
  EXPECT_LT(j.progress, 1.0);
  sim.stop();
  station_test::expect_no_burn_after_reset_in(sim.trace_file());
  const auto state = nlohmann::json::parse(station_test::slurp(fs::path(j.job_dir) / "cut-state.json"));
  EXPECT_GT(state.at("resume_stroke").get<int>(), 0) << "contours done before the failure are kept";
  EXPECT_LT(state.at("resume_stroke").get<int>(), state.at("strokes_total").get<int>());
}

/// A new station on the same data folder, with a new laser, resumes the job to the end.
void expect_resumes_to_done(const fs::path& dir, std::int64_t id) {
  Simulator sim(crdbrd_bin(), dir / "sim-2" / "simulator.log", 0, 0, 200);
  ASSERT_GT(sim.port(), 0) << sim.log();
  Station st(config_for(dir / "data", sim.port()));
  ASSERT_EQ(st.job(id).state, JobState::interrupted);
  st.start(id);
  ASSERT_TRUE(eventually([&] { return st.job(id).state != JobState::cutting; }, 120)) << st.job(id).message;
  EXPECT_EQ(st.job(id).state, JobState::done) << st.job(id).message;
}

}  // namespace

TEST(StationFailSafe, DescriptorsRunOutDuringACut) {
  station_test::Scratch s;
  std::int64_t id = 0;
  {
    Simulator sim(crdbrd_bin(), s.dir() / "sim-1" / "simulator.log", 0, 0, 4);
    ASSERT_GT(sim.port(), 0) << sim.log();
    Station st(config_for(s.dir() / "data", sim.port()));
    ASSERT_NO_FATAL_FAILURE(id = start_cutting(st));
    {
      DescriptorsTaken taken;
      ASSERT_GT(taken.taken(), 0u);
      // The next contour's state cannot be written: the streamer stops the machine.
      ASSERT_TRUE(eventually([&] { return st.machines().at(0).job == 0; }, 60)) << st.job(id).message;
    }
    expect_stopped_safely(st, id, sim);
  }
  expect_resumes_to_done(s.dir(), id);
}

TEST(StationFailSafe, DiskFullDuringACut) {
  station_test::Scratch s;
  SmallDisk disk(s.dir() / "data" / "jobs", 24);
  if (!disk.mounted()) GTEST_SKIP() << "cannot mount a small tmpfs here (" << disk.why() << "; needs root)";
  std::int64_t id = 0;
  {
    Simulator sim(crdbrd_bin(), s.dir() / "sim-1" / "simulator.log", 0, 0, 4);
    ASSERT_GT(sim.port(), 0) << sim.log();
    Station st(config_for(s.dir() / "data", sim.port()));
    ASSERT_NO_FATAL_FAILURE(id = start_cutting(st));
    disk.fill(s.dir() / "data" / "jobs" / "filler");
    ASSERT_TRUE(eventually([&] { return st.machines().at(0).job == 0; }, 60)) << st.job(id).message;
    EXPECT_NE(st.job(id).message.find("No space left"), std::string::npos) << st.job(id).message;
    fs::remove(s.dir() / "data" / "jobs" / "filler");
    expect_stopped_safely(st, id, sim);
  }
  expect_resumes_to_done(s.dir(), id);
}
