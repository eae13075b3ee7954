// End-to-end: `crdbrd simulate` — the dry run of a real job's programs on both simulated machines,
// a program the machine rejects, the served pseudo-terminal (a sender connects, Ctrl-C writes the
// trace), and every bad option with its exit code and message.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <poll.h>
#include <signal.h>
#include <termios.h>
#include <unistd.h>

#include <nlohmann/json.hpp>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <string>
#include <thread>

#include "cli_support.hpp"

namespace {

namespace fs = std::filesystem;
using cli_support::Result;
using cli_support::shell_quote;
using cli_support::slurp;

constexpr int kUsage = 2, kFileUnreadable = 3, kMachineError = 11;

using CliSimulate = cli_support::CliTest;

TEST_F(CliSimulate, DryRunsARealJobOnBothMachines) {
  const std::string j = elephant_job();
  ASSERT_EQ(run("program " + shell_quote(j) + " --profile grbl-co2-600 -q").exit_code, 0);
  Result r = run("simulate grbl --profile grbl-co2-600 --program " + shell_quote(j + "/sheet-1.gcode") + " --trace " +
                 shell_quote(j + "/sim"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("no error"), std::string::npos) << r.out;
  const nlohmann::json t = nlohmann::json::parse(slurp(fs::path(j) / "sim" / "grbl-trace.json"));
  EXPECT_EQ(t["machine"], "grbl");
  EXPECT_EQ(t["counters"]["errors"], 0);
  EXPECT_EQ(t["counters"]["overrun_bytes"], 0);
  EXPECT_GT(t["segments"].size(), 100u);
  for (const char* ext : {"svg", "png"}) EXPECT_TRUE(fs::exists(fs::path(j) / "sim" / ("grbl-trace." + std::string(ext))));

  ASSERT_EQ(run("program " + shell_quote(j) + " --profile hpgl-vinyl-600 -q").exit_code, 0);
  r = run("simulate hpgl --program " + shell_quote(j + "/sheet-1.hpgl") + " --trace " + shell_quote(j + "/sim"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(nlohmann::json::parse(slurp(fs::path(j) / "sim" / "hpgl-trace.json"))["counters"]["overrun_bytes"], 0);
}

TEST_F(CliSimulate, AProgramTheMachineRejectsFailsWithTheLine) {
  const std::string bad = write("bad.gcode", "G21 G90\nM4 S0\nG1 X10 Y10 S500\nM5\n");  // G1 without a feed
  Result r = run("simulate grbl --program " + shell_quote(bad) + " --trace " + shell_quote(dir_.string()));
  expect_error(r, kMachineError, "line 3: error:22");
  const std::string wide = write("wide.gcode", "G21 G90\nG0 X500 Y10\n");  // beyond the 400 mm bed
  expect_error(run("simulate grbl --program " + shell_quote(wide) + " --trace " + shell_quote(dir_.string())),
               kMachineError, "ALARM:2");
  const std::string fault = write("ok.gcode", "G21 G90\nM4 S0\nG1 X10 Y10 F600 S500\nM5\n");
  expect_error(run("simulate grbl --reply 3:error:9 --program " + shell_quote(fault) + " --trace " +
                   shell_quote(dir_.string())),
               kMachineError, "line 3: error:9");
}

TEST_F(CliSimulate, BadOptionsAreClearErrors) {
  expect_error(run("simulate cnc"), kUsage, "machine");
  expect_error(run("simulate grbl --profile hpgl-vinyl-600 --program x.gcode"), kUsage, "not a GRBL laser");
  expect_error(run("simulate grbl --profile nope"), kUsage, "unknown profile");
  expect_error(run("simulate grbl --program " + shell_quote((dir_ / "none.gcode").string())), kFileUnreadable,
               "cannot open the program");
  expect_error(run("simulate grbl --reply 3:nothing"), kUsage, "--reply");
  expect_error(run("simulate grbl --reply x:error:1"), kUsage, "line number");
  expect_error(run("simulate hpgl --reply 3:error:1"), kUsage, "GRBL fault");
  expect_error(run("simulate grbl --stall 5:soon"), kUsage, "--stall");
  expect_error(run("simulate grbl --hang 5:sometimes"), kUsage, "LINE:stuck");
  expect_error(run("simulate grbl --hang 0"), kUsage, "line number");
  expect_error(run("simulate grbl --drop-status-window 9:2"), kUsage, "FROM < UNTIL");
  expect_error(run("simulate grbl --drop-status-window 2"), kUsage, "--drop-status-window");
  expect_error(run("simulate grbl --setting 999=1"), kUsage, "GRBL setting number");
  expect_error(run("simulate grbl --setting 22"), kUsage, "N=V");
  expect_error(run("simulate hpgl --hang 3"), kUsage, "GRBL fault");
  expect_error(run("simulate grbl --baud -5"), kUsage, "baud");
}

TEST_F(CliSimulate, ServesAPseudoTerminalUntilInterrupted) {
  const fs::path out = dir_ / "served.txt";
  const std::string cmd = shell_quote(bin_) + " simulate grbl -q --trace " + shell_quote(dir_.string()) + " >" +
                          shell_quote(out.string()) + " 2>&1 & echo $!";
  FILE* p = ::popen(cmd.c_str(), "r");
  ASSERT_NE(p, nullptr);
  int pid = 0;
  ASSERT_EQ(std::fscanf(p, "%d", &pid), 1);
  ::pclose(p);
  std::string path;
  for (int i = 0; i < 100 && path.empty(); ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    path = slurp(out);
    if (!path.empty() && path.back() != '\n') path.clear();
  }
  ASSERT_FALSE(path.empty());
  path.pop_back();
  ASSERT_EQ(path.rfind("/dev/pts/", 0), 0u) << path;
  const int fd = ::open(path.c_str(), O_RDWR | O_NOCTTY);
  ASSERT_GE(fd, 0) << path;
  termios t{};
  ::tcgetattr(fd, &t);
  ::cfmakeraw(&t);
  ::tcsetattr(fd, TCSANOW, &t);
  std::string got;
  auto read_until = [&](const std::string& what) {
    for (int i = 0; i < 100 && got.find(what) == std::string::npos; ++i) {
      pollfd pf{fd, POLLIN, 0};
      if (::poll(&pf, 1, 20) > 0) {
        char buf[512];
        const ssize_t n = ::read(fd, buf, sizeof buf);
        if (n > 0) got.append(buf, static_cast<std::size_t>(n));
      }
    }
    return got.find(what) != std::string::npos;
  };
  EXPECT_TRUE(read_until("Grbl 1.1")) << got;
  const std::string line = "G1 X5 Y5 F6000 S100\n";
  ASSERT_EQ(::write(fd, line.data(), line.size()), static_cast<ssize_t>(line.size()));
  EXPECT_TRUE(read_until("ok")) << got;
  std::this_thread::sleep_for(std::chrono::milliseconds(200));  // 7 mm at 100 mm/s
  ::close(fd);
  ::kill(pid, SIGINT);
  for (int i = 0; i < 100 && !fs::exists(dir_ / "grbl-trace.json"); ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  for (int i = 0; i < 50 && ::kill(pid, 0) == 0; ++i) std::this_thread::sleep_for(std::chrono::milliseconds(20));
  ASSERT_TRUE(fs::exists(dir_ / "grbl-trace.json")) << slurp(out);
  const nlohmann::json tr = nlohmann::json::parse(slurp(dir_ / "grbl-trace.json"));
  ASSERT_GE(tr["segments"].size(), 1u);
  EXPECT_NEAR(tr["segments"][0]["to"][0].get<double>(), 5, 1e-6);
}

}  // namespace
