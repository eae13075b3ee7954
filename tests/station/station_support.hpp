#pragma once
// What the station tests share: a scratch folder, the test meshes, waiting for a job's state.
#include <gtest/gtest.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <thread>

namespace station_test {

namespace fs = std::filesystem;

inline fs::path mesh_dir() {
  const char* d = std::getenv("CRDBRD_TEST_DATA");
  return d && *d ? fs::path(d) : fs::path(CRDBRD_TEST_DATA_DEFAULT);
}

/// The crdbrd program (CTest's CRDBRD_BIN, else the build's): a Station run inside a test binary
/// plans its jobs in `crdbrd station-worker` processes (Config::worker_executable).
inline std::string crdbrd_bin() {
  const char* b = std::getenv("CRDBRD_BIN");
  return b && *b ? b : CRDBRD_BIN_DEFAULT;
}

inline std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

/// A fresh folder under the temp dir, removed at the end of the test.
class Scratch {
 public:
  Scratch() {
    std::string t = (fs::temp_directory_path() / "crdbrd_station_XXXXXX").string();
    if (!::mkdtemp(t.data())) throw std::runtime_error("mkdtemp");
    dir_ = t;
  }
  ~Scratch() {
    std::error_code ec;
    fs::remove_all(dir_, ec);
  }
  const fs::path& dir() const { return dir_; }

 private:
  fs::path dir_;
};

/// Polls `done` every 20 ms for up to `seconds`; true when it held.
inline bool eventually(const std::function<bool()>& done, double seconds) {
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
  while (std::chrono::steady_clock::now() < end) {
    if (done()) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return done();
}

/// A simulated laser's trace: it burnt something, and no burn starts after the soft reset of the
/// abort (the laser is off). expect_no_burn_after_reset: the trace of sheet 1 in `job_dir`.
inline void expect_no_burn_after_reset_in(const fs::path& trace_file) {
  const auto trace = nlohmann::json::parse(slurp(trace_file));
  double reset_t = -1;
  for (const auto& e : trace.at("events"))
    if (e.at("text").get<std::string>().find("reset") != std::string::npos) reset_t = e.at("t_s").get<double>();
  ASSERT_GE(reset_t, 0) << "the abort soft-resets the machine";
  int burns = 0;
  for (const auto& s : trace.at("segments")) {
    if (!s.at("on").get<bool>()) continue;
    ++burns;
    EXPECT_LE(s.at("t_start_s").get<double>(), reset_t) << "a burn after the reset";
  }
  EXPECT_GT(burns, 0) << "it had cut something before the abort";
}

inline void expect_no_burn_after_reset(const fs::path& job_dir) { expect_no_burn_after_reset_in(job_dir / "sim-trace-1.json"); }

}  // namespace station_test
