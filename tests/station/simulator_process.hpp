#pragma once
// `crdbrd simulate grbl --tcp PORT ...` in a child process: a GRBL laser of its own, outside the
// process under test, that keeps its own trace (DIR/grbl-trace.json, written when it is stopped).
#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <thread>
#include <vector>

#include "load_driver.hpp"

namespace crdbrd::station_load {

class Simulator {
 public:
  /// `log`'s folder also takes the trace. `port` 0: any free port; `drop_after` 0: never drops.
  Simulator(const std::string& bin, const std::filesystem::path& log, long drop_after = 0, int port = 0,
            double time_scale = 40)
      : log_(log) {
    std::filesystem::create_directories(log.parent_path());
    std::vector<std::string> args = {bin, "simulate", "grbl", "--profile", "grbl-co2-600", "--tcp", std::to_string(port),
                                      "--time-scale", std::to_string(time_scale), "--trace", log.parent_path().string()};
    if (drop_after > 0) args.insert(args.end(), {"--drop-after", std::to_string(drop_after)});
    pid_ = ::fork();
    if (pid_ == 0) {
      const int fd = ::open(log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
      ::dup2(fd, 1);
      ::dup2(fd, 2);
      std::vector<char*> argv;
      for (auto& a : args) argv.push_back(a.data());
      argv.push_back(nullptr);
      ::execv(bin.c_str(), argv.data());
      ::_exit(127);
    }
    for (int i = 0; i < 100 && port_ == 0; ++i) {
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
      const std::string text = slurp_file(log_);
      const std::size_t at = text.find("on 127.0.0.1:");
      if (at != std::string::npos) port_ = std::atoi(text.c_str() + at + 13);
    }
  }
  ~Simulator() { stop(); }
  Simulator(const Simulator&) = delete;
  Simulator& operator=(const Simulator&) = delete;

  int port() const { return port_; }
  std::string log() const { return slurp_file(log_); }
  /// Ctrl-C: the simulator writes its trace and exits.
  void stop() {
    if (pid_ <= 0) return;
    ::kill(pid_, SIGINT);
    int st = 0;
    ::waitpid(pid_, &st, 0);
    pid_ = -1;
  }
  std::filesystem::path trace_file() const { return log_.parent_path() / "grbl-trace.json"; }

 private:
  std::filesystem::path log_;
  pid_t pid_ = -1;
  int port_ = 0;
};

}  // namespace crdbrd::station_load
