// The station under load (issue 7): 50 clients on their own connections submit jobs and poll for
// a bounded time against `crdbrd station` in a child process. Every request is answered (no 5xx,
// no dropped connection), every job the station accepted is in its list afterwards with a known
// state, and it still stops cleanly. Figures are printed; times are not asserted (the benchmark,
// crdbrd_bench_station_load, measures them).
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include "load_driver.hpp"

namespace fs = std::filesystem;

namespace {

using crdbrd::station_load::env_or;

}  // namespace

TEST(StationLoad, FiftyClientsEveryJobAccountedFor) {
  const std::string bin = env_or("CRDBRD_BIN", CRDBRD_BIN_DEFAULT);
  ASSERT_FALSE(bin.empty()) << "CRDBRD_BIN is not set (run through ctest)";
  std::ifstream in(fs::path(env_or("CRDBRD_TEST_DATA", CRDBRD_TEST_DATA_DEFAULT)) / "elephant.off", std::ios::binary);
  std::stringstream mesh;
  mesh << in.rdbuf();
  ASSERT_GT(mesh.str().size(), 1000u);
  const fs::path dir = fs::temp_directory_path() / ("crdbrd_test_station_load_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  // Every submission is taken (the queue quota is not what this measures).
  crdbrd::station_load::StationProcess station(bin, dir, 1, 100, "sim:grbl", {{"limits", {{"queued_jobs", 10000}}}});
  ASSERT_FALSE(station.url().empty()) << station.log();

  const auto rep = crdbrd::station_load::run_load(station.port(), 50, 5.0, mesh.str(),
                                                  "name=elephant.off&grid=2&sheet=600x400&nest-time=0.1", 10);
  std::printf("%s", rep.table().c_str());
  EXPECT_EQ(rep.statuses.count(0), 0u) << "requests without a response";
  for (const auto& [status, count] : rep.statuses) {
    EXPECT_GE(status, 200) << count << " requests got status " << status;
    EXPECT_LT(status, 300) << count << " requests got status " << status;
  }
  EXPECT_GE(rep.submitted.size(), 50u);  // every client got at least one job in
  for (long id : rep.submitted) EXPECT_TRUE(rep.listed.count(id)) << "job " << id << " is missing from the list";
  const std::set<std::string> known = {"queued", "planning", "ready", "cutting", "paused",
                                       "done",   "failed",   "aborted", "interrupted"};
  for (const auto& [state, n] : rep.final_states) EXPECT_TRUE(known.count(state)) << n << " jobs in state " << state;
  EXPECT_EQ(rep.final_states.count("failed"), 0u) << station.log();
  EXPECT_EQ(station.stop(), 0) << station.log();
  fs::remove_all(dir);
}
