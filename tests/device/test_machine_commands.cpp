// The operator's commands to a GRBL machine, through the programs: `crdbrd unlock` / `crdbrd home`
// ($X / $H after a confirmation, the answer decoded, refused without one and while a cut runs on
// the machine), and the laser-mode refusal of `crdbrd cut` (names --force, is in cut.log).
// `crdbrd simulate grbl --link` serves the machine on a pseudo-terminal.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <nlohmann/json.hpp>
#include <thread>

#include "process_support.hpp"

namespace {

namespace fs = std::filesystem;
using device_test::crdbrd_bin;
using device_test::wait_exit;
using layout_test::quote;

/// `crdbrd ARGS` with standard input /dev/null (not a terminal).
layout_test::RunResult crdbrd(const std::string& args) { return layout_test::run(quote(crdbrd_bin()) + " " + args + " </dev/null"); }

/// `crdbrd simulate grbl` on a link in `dir`; stop() ends it and reads its trace.
struct Simulator {
  pid_t pid = -1;
  fs::path link, trace_dir;
  Simulator(const fs::path& dir, const std::string& name, const std::string& extra, double time_scale = 400) {
    link = dir / (name + ".tty");
    trace_dir = dir / name;
    pid = device_test::spawn_crdbrd("simulate grbl --profile grbl-co2-600 -q --time-scale " + std::to_string(time_scale) + " --link " +
                    quote(link.string()) + " --trace " + quote(trace_dir.string()) + " " + extra,
                dir / (name + ".log"));
    for (int i = 0; i < 300 && !fs::exists(link); ++i) std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  std::string device() const { return "grbl:serial:" + link.string(); }
  nlohmann::json stop() {
    ::kill(pid, SIGINT);
    wait_exit(pid);
    pid = -1;
    return nlohmann::json::parse(layout_test::read_file(trace_dir / "grbl-trace.json"));
  }
  ~Simulator() {
    if (pid > 0) {
      ::kill(pid, SIGINT);
      wait_exit(pid);
    }
  }
};

int connects(const nlohmann::json& trace) {
  int n = 0;
  for (const auto& e : trace.at("events"))
    if (e.at("text").get<std::string>().rfind("connect", 0) == 0) ++n;
  return n;
}

/// Each test's own lock folder (device_lock.hpp), inherited by the programs it runs.
void own_lock_dir(const fs::path& dir) { ::setenv("CRDBRD_LOCK_DIR", (dir / "locks").c_str(), 1); }

TEST(MachineCommands, LaserModeRefusalNamesForceAndGoesToCutLog) {
  const fs::path job = device_test::job_copy("refuse_force");
  own_lock_dir(job);
  Simulator sim(job, "sim", "--setting 32=0");
  ASSERT_TRUE(fs::exists(sim.link));
  auto r = crdbrd("cut " + quote(job.string()) + " --profile grbl-co2-600 --device " + quote(sim.device()));
  EXPECT_EQ(r.exit_code, 10) << r.out;
  EXPECT_NE(r.out.find("$32=0"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("--force"), std::string::npos) << "the refusal names the flag: " << r.out;
  const std::string log = layout_test::read_file(job / "cut.log");
  EXPECT_NE(log.find("refused: "), std::string::npos) << log;
  EXPECT_NE(log.find("--force"), std::string::npos) << log;
  // A cut that cannot start for another reason is in cut.log too.
  r = crdbrd("cut " + quote(job.string()) + " --profile grbl-co2-600 --device grbl:serial:/dev/nonexistent-crdbrd");
  EXPECT_EQ(r.exit_code, 12) << r.out;
  EXPECT_NE(layout_test::read_file(job / "cut.log").find("not started (device): "), std::string::npos);
  // --force runs it.
  r = crdbrd("cut " + quote(job.string()) + " --profile grbl-co2-600 -q --force --device " + quote(sim.device()));
  EXPECT_EQ(r.exit_code, 0) << r.out;
  fs::remove_all(job);
}

TEST(MachineCommands, UnlockAndHomeSendXAndHWithYesAndDecodeTheAnswer) {
  const fs::path dir = device_test::job_copy("unlock_home");
  own_lock_dir(dir);
  {
    Simulator sim(dir, "homing", "--setting 22=1");  // homing enabled: it starts in Alarm
    ASSERT_TRUE(fs::exists(sim.link));
    auto r = crdbrd("unlock --device " + quote(sim.device()) + " --yes");
    EXPECT_EQ(r.exit_code, 0) << r.out;
    EXPECT_NE(r.out.find("$X (unlock)"), std::string::npos) << r.out;
    EXPECT_NE(r.out.find("[MSG:Caution: Unlocked]"), std::string::npos) << "the machine's answer is shown: " << r.out;
    r = crdbrd("home --device " + quote(sim.device()) + " -y");
    EXPECT_EQ(r.exit_code, 0) << r.out;
    EXPECT_NE(r.out.find("$H (home)"), std::string::npos) << r.out;
    EXPECT_NE(r.out.find("ok"), std::string::npos) << r.out;
    EXPECT_NE(r.out.find("the machine is Idle"), std::string::npos) << r.out;
  }
  {
    Simulator sim(dir, "no-homing", "");  // $22=0
    auto r = crdbrd("home --device " + quote(sim.device()) + " --yes");
    EXPECT_EQ(r.exit_code, 11) << r.out;
    EXPECT_NE(r.out.find("error:5 (setting disabled: homing is not enabled"), std::string::npos) << r.out;
    EXPECT_NE(r.out.find("$22=1"), std::string::npos) << "says how to enable it: " << r.out;
  }
  fs::remove_all(dir);
}

TEST(MachineCommands, RefusedWithoutConfirmationWhenStdinIsNotATerminal) {
  const fs::path dir = device_test::job_copy("unlock_confirm");
  own_lock_dir(dir);
  Simulator sim(dir, "sim", "--setting 22=1");
  ASSERT_TRUE(fs::exists(sim.link));
  for (const char* cmd : {"unlock", "home"}) {
    const auto r = crdbrd(std::string(cmd) + " --device " + quote(sim.device()));
    EXPECT_EQ(r.exit_code, 2) << r.out;
    EXPECT_NE(r.out.find("not a terminal"), std::string::npos) << r.out;
    EXPECT_NE(r.out.find("--yes"), std::string::npos) << r.out;
  }
  const auto trace = sim.stop();
  EXPECT_EQ(connects(trace), 0) << "nothing may reach the machine without a confirmation";
  EXPECT_EQ(trace.at("final_state").get<std::string>(), "Alarm") << "still locked";
  // Usage errors: neither a job nor a device, a plotter.
  EXPECT_EQ(crdbrd("unlock --yes").exit_code, 2);
  EXPECT_EQ(crdbrd("unlock --device hpgl:serial:/dev/null --yes").exit_code, 2);
  fs::remove_all(dir);
}

TEST(MachineCommands, RefusedWhileACutRunsOnTheMachineThenAllowed) {
  const fs::path job = device_test::job_copy("unlock_busy");
  own_lock_dir(job);
  Simulator sim(job, "sim", "", 5);  // slow: the sheet takes about a minute
  ASSERT_TRUE(fs::exists(sim.link));
  const pid_t cut = device_test::spawn_crdbrd("cut " + quote(job.string()) + " --profile grbl-co2-600 --device " + quote(sim.device()),
                          job / "cut.out");
  bool running = false;
  for (int i = 0; i < 400 && !running; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(25));
    try {
      running = fs::exists(job / "cut-state.json") &&
                nlohmann::json::parse(layout_test::read_file(job / "cut-state.json")).value("status", "") == "running";
    } catch (...) {
    }
  }
  ASSERT_TRUE(running) << layout_test::read_file(job / "cut.out");
  auto r = crdbrd("unlock --device " + quote(sim.device()) + " --yes");
  EXPECT_EQ(r.exit_code, 12) << r.out;
  EXPECT_NE(r.out.find("busy: a job is running on this machine"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("crdbrd cut"), std::string::npos) << "names who holds it: " << r.out;
  r = crdbrd("home " + quote(job.string()) + " --yes");  // the device of the job's cut
  EXPECT_EQ(r.exit_code, 12) << r.out;
  EXPECT_NE(layout_test::read_file(job / "cut.log").find("$H (home) not done"), std::string::npos);
  ::kill(cut, SIGINT);
  EXPECT_EQ(wait_exit(cut), 13) << layout_test::read_file(job / "cut.out");
  // The cut is over: the lock is free.
  r = crdbrd("unlock " + quote(job.string()) + " --yes");
  EXPECT_EQ(r.exit_code, 0) << r.out;
  EXPECT_NE(layout_test::read_file(job / "cut.log").find("$X (unlock) on"), std::string::npos);
  fs::remove_all(job);
}

}  // namespace
