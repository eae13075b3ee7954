// `crdbrd station --config FILE` as a process: config errors, the URL it prints, SIGTERM during a
// cut (held, aborted with the beam off, job interrupted, exit 0), and kill -9 during a cut: on
// restart the queue is intact, the job is interrupted and resumes to done.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <fcntl.h>

#include <regex>

#include "crdbrd/station/store.hpp"
#include "http_client.hpp"
#include "station_support.hpp"

namespace {

using namespace station_test;
namespace fs = std::filesystem;

std::string bin() {
  const char* b = std::getenv("CRDBRD_BIN");
  return b && *b ? b : CRDBRD_BIN_DEFAULT;
}

struct Process {
  pid_t pid = -1;
  fs::path out;
};

Process spawn(const std::vector<std::string>& args, const fs::path& out) {
  Process p;
  p.out = out;
  p.pid = ::fork();
  if (p.pid == 0) {
    const int fd = ::open(out.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    ::dup2(fd, 1);
    ::dup2(fd, 2);
    std::vector<char*> argv;
    std::string b = bin();
    argv.push_back(b.data());
    std::vector<std::string> copy = args;
    for (auto& a : copy) argv.push_back(a.data());
    argv.push_back(nullptr);
    ::execv(b.c_str(), argv.data());
    _exit(127);
  }
  return p;
}

int wait_exit(pid_t pid, double seconds) {
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
  int status = 0;
  while (std::chrono::steady_clock::now() < end) {
    if (::waitpid(pid, &status, WNOHANG) == pid) return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  ::kill(pid, SIGKILL);
  ::waitpid(pid, &status, 0);
  return -1;
}

/// Starts the station and returns its port (from the URL it prints).
unsigned short start_station(const fs::path& config, const fs::path& out, Process& p) {
  p = spawn({"station", "--config", config.string()}, out);
  unsigned short port = 0;
  eventually(
      [&] {
        std::smatch m;
        const std::string text = slurp(out);
        if (std::regex_search(text, m, std::regex("http://127\\.0\\.0\\.1:([0-9]+)/"))) port = static_cast<unsigned short>(std::stoi(m[1]));
        return port != 0;
      },
      20);
  return port;
}

fs::path write_config(const fs::path& dir, double time_scale) {
  const fs::path c = dir / "station.json";
  std::ofstream(c) << R"({"listen": "127.0.0.1:0", "data_dir": "data", "machines": [
      {"name": "laser", "device": "sim:grbl", "profile": "grbl-co2-600", "sim_time_scale": )"
                   << time_scale << "}]}";
  return c;
}

std::int64_t submit_and_start(unsigned short port) {
  Reply r = post(port, "/api/jobs?name=elephant.off&grid=4&sheet=600x400&nest-time=1", slurp(mesh_dir() / "elephant.off"));
  EXPECT_EQ(r.status, 201) << r.body;
  const std::int64_t id = r.json().value("id", 0);
  const std::string job = "/api/jobs/" + std::to_string(id);
  EXPECT_TRUE(eventually([&] { return get(port, job).json()["state"] == "ready"; }, 120)) << get(port, job).body;
  EXPECT_EQ(post(port, job + "/start").status, 200);
  EXPECT_TRUE(eventually([&] { return get(port, "/api/machines").json()["machines"][0]["progress"].get<double>() > 0.05; }, 60));
  return id;
}

/// A scratch folder and a station process in it.
class StationCli : public ::testing::Test {
 protected:
  /// Writes the config (the simulated laser at `time_scale`) and starts the station; `port` is
  /// where it listens.
  void launch(double time_scale, const std::string& out) {
    port = start_station(write_config(s.dir(), time_scale), s.dir() / out, p);
    ASSERT_GT(port, 0) << slurp(s.dir() / out);
  }
  void TearDown() override {
    // A station a failed assertion left running.
    if (p.pid > 0 && ::waitpid(p.pid, nullptr, WNOHANG) == 0) {
      ::kill(p.pid, SIGKILL);
      ::waitpid(p.pid, nullptr, 0);
    }
  }
  Scratch s;
  Process p;
  unsigned short port = 0;
};

crdbrd::station::Job stored_job(const fs::path& dir, std::int64_t id) {
  crdbrd::station::Store store((dir / "data" / "station.db").string());
  EXPECT_EQ(store.integrity_check(), "ok");
  return store.job(id).value_or(crdbrd::station::Job{});
}

TEST_F(StationCli, ConfigErrorsNameTheFileAndTheField) {
  const fs::path c = s.dir() / "bad.json";
  std::ofstream(c) << R"({"machines": [{"name": "laser", "device": "sim:grbl", "profil": "x"}]})";
  p = spawn({"station", "--config", c.string()}, s.dir() / "out.txt");
  EXPECT_EQ(wait_exit(p.pid, 20), 4);
  const std::string out = slurp(p.out);
  EXPECT_NE(out.find("bad.json"), std::string::npos) << out;
  EXPECT_NE(out.find("machines[0].profil: unknown field"), std::string::npos) << out;
  p = spawn({"station", "--config", (s.dir() / "missing.json").string()}, s.dir() / "out2.txt");
  EXPECT_EQ(wait_exit(p.pid, 20), 3);
}

TEST_F(StationCli, SigtermDuringACutStopsTheLaserAndLeavesTheJobInterrupted) {
  ASSERT_NO_FATAL_FAILURE(launch(20, "out.txt"));
  const std::int64_t id = submit_and_start(port);
  ASSERT_EQ(::kill(p.pid, SIGTERM), 0);
  EXPECT_EQ(wait_exit(p.pid, 20), 0) << slurp(p.out);
  const std::string out = slurp(p.out);
  EXPECT_NE(out.find("stopped"), std::string::npos) << out;
  const auto job = stored_job(s.dir(), id);
  EXPECT_EQ(job.state, crdbrd::station::JobState::interrupted) << job.message;
  expect_no_burn_after_reset(job.job_dir);
}

TEST_F(StationCli, KillDashNineDuringACutThenRestartResumesTheJob) {
  ASSERT_NO_FATAL_FAILURE(launch(20, "out1.txt"));
  // A second job queued behind the first: it must survive too.
  const std::int64_t id = submit_and_start(port);
  Reply r = post(port, "/api/jobs?name=second.off&grid=3&sheet=600x400&nest-time=1", slurp(mesh_dir() / "elephant.off"));
  ASSERT_EQ(r.status, 201);
  const std::int64_t second = r.json()["id"];
  ASSERT_EQ(::kill(p.pid, SIGKILL), 0);
  EXPECT_EQ(wait_exit(p.pid, 10), 128 + SIGKILL);

  // The restarted station: the cut is interrupted, the other job is there, nothing is corrupt.
  ASSERT_NO_FATAL_FAILURE(launch(20, "out2.txt"));
  const std::string out = slurp(s.dir() / "out2.txt");
  EXPECT_NE(out.find("interrupted cut(s) to resume"), std::string::npos) << out;
  const std::string job = "/api/jobs/" + std::to_string(id);
  EXPECT_EQ(get(port, job).json()["state"], "interrupted") << get(port, job).body;
  r = get(port, "/api/jobs/" + std::to_string(second));
  ASSERT_EQ(r.status, 200);
  EXPECT_NE(r.json()["state"], "failed") << r.body;
  ASSERT_EQ(post(port, job + "/start").status, 200);
  EXPECT_TRUE(eventually([&] { return get(port, job).json()["state"] == "done"; }, 120)) << get(port, job).body;
  const auto events = get(port, job).json()["events"];
  bool resumed = false;
  for (const auto& e : events) resumed = resumed || e["text"].get<std::string>().find("resuming sheet 1") != std::string::npos;
  EXPECT_TRUE(resumed) << events.dump(1);
  ::kill(p.pid, SIGTERM);
  EXPECT_EQ(wait_exit(p.pid, 20), 0);
}

TEST_F(StationCli, SubmitAndQueueClients) {
  ASSERT_NO_FATAL_FAILURE(launch(400, "out.txt"));
  const std::string url = "http://127.0.0.1:" + std::to_string(port);
  const std::string mesh = (mesh_dir() / "elephant.off").string();
  Process c = spawn({"submit", mesh, "--station", url, "--grid", "3", "--nest-time", "1", "--no-labels"}, s.dir() / "c1.txt");
  ASSERT_EQ(wait_exit(c.pid, 30), 0) << slurp(c.out);
  EXPECT_NE(slurp(c.out).find("job 1 queued for laser"), std::string::npos) << slurp(c.out);
  const auto job = get(port, "/api/jobs/1").json();
  EXPECT_EQ(job["options"]["grid"], "3");
  EXPECT_EQ(job["options"]["no-labels"], "true");
  c = spawn({"submit", mesh, "--station", url, "--beam", "0"}, s.dir() / "c2.txt");
  EXPECT_EQ(wait_exit(c.pid, 30), 2);
  EXPECT_NE(slurp(c.out).find("option beam"), std::string::npos) << slurp(c.out);
  ASSERT_TRUE(eventually([&] { return get(port, "/api/jobs/1").json()["state"] == "ready"; }, 60));
  c = spawn({"queue", "--station", url + "/"}, s.dir() / "q.txt");
  ASSERT_EQ(wait_exit(c.pid, 30), 0) << slurp(c.out);
  const std::string q = slurp(c.out);
  EXPECT_NE(q.find("machine laser"), std::string::npos) << q;
  EXPECT_NE(q.find("ready"), std::string::npos) << q;
  EXPECT_NE(q.find("elephant.off"), std::string::npos) << q;
  c = spawn({"queue", "--station", url, "--json"}, s.dir() / "q2.txt");
  ASSERT_EQ(wait_exit(c.pid, 30), 0);
  EXPECT_EQ(nlohmann::json::parse(slurp(c.out))["jobs"].size(), 1u);
  ::kill(p.pid, SIGTERM);
  EXPECT_EQ(wait_exit(p.pid, 20), 0);
  c = spawn({"queue", "--station", url}, s.dir() / "q3.txt");
  EXPECT_EQ(wait_exit(c.pid, 30), 12) << "no station there any more: " << slurp(c.out);
}

}  // namespace
