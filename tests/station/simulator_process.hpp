#pragma once
// `crdbrd simulate grbl --tcp PORT ...` in a child process: a GRBL laser of its own, outside the
// process under test, that keeps its own trace (DIR/grbl-trace.json, written when it is stopped).
#include <signal.h>

#include <cstdlib>
#include <filesystem>
#include <string>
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
    child_.start(std::move(args), log);
    port_ = std::atoi(child_.await_line(log, "on 127.0.0.1:", 10).c_str());
  }
  ~Simulator() { stop(); }
  Simulator(const Simulator&) = delete;
  Simulator& operator=(const Simulator&) = delete;

  int port() const { return port_; }
  std::string log() const { return slurp_file(log_); }
  /// Ctrl-C: the simulator writes its trace and exits.
  void stop() { child_.stop(SIGINT, 120); }
  std::filesystem::path trace_file() const { return log_.parent_path() / "grbl-trace.json"; }

 private:
  std::filesystem::path log_;
  test_support::ChildProcess child_;
  int port_ = 0;
};

}  // namespace crdbrd::station_load
