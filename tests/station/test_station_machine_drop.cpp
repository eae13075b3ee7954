// A machine that drops off mid-job (issue 7): the station's laser is a GRBL simulator on TCP
// (`crdbrd simulate grbl --tcp 0 --drop-after N`, a child process) that hangs up after N bytes.
// The job becomes interrupted, the station reconnects to the machine, and a start resumes the job
// to the end.
#include <gtest/gtest.h>

#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <thread>

#include "load_driver.hpp"
#include "simulator_process.hpp"

namespace fs = std::filesystem;
using crdbrd::station_load::Client;
using crdbrd::station_load::Simulator;
using crdbrd::station_load::StationProcess;
using nlohmann::json;

namespace {

using crdbrd::station_load::env_or;
using crdbrd::station_load::slurp_file;
using crdbrd::station_load::wait_json;

}  // namespace

TEST(StationMachineDrop, InterruptedThenReconnectedAndResumed) {
  const std::string bin = env_or("CRDBRD_BIN", CRDBRD_BIN_DEFAULT);
  const fs::path dir = fs::temp_directory_path() / ("crdbrd_test_station_drop_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  Simulator sim(bin, dir / "simulator.log", 12000);
  ASSERT_GT(sim.port(), 0) << sim.log();
  StationProcess station(bin, dir / "station", 1, 1, "grbl:tcp://127.0.0.1:" + std::to_string(sim.port()));
  ASSERT_FALSE(station.url().empty()) << station.log();
  Client c(station.port());
  auto r = c.request("POST", "/api/jobs?name=elephant.off&grid=3&sheet=600x400&nest-time=0.3",
                     slurp_file(fs::path(env_or("CRDBRD_TEST_DATA", CRDBRD_TEST_DATA_DEFAULT)) / "elephant.off"));
  ASSERT_EQ(r.status, 201) << r.body;
  const std::string job = "/api/jobs/" + json::parse(r.body).at("id").dump();
  json j = wait_json(c, job, [](const json& x) { return x.at("state") == "ready" || x.at("state") == "failed"; }, 120);
  ASSERT_EQ(j.at("state"), "ready") << j.dump() << "\n" << station.log();
  ASSERT_EQ(c.request("POST", job + "/start").status, 200);
  // The simulator hangs up after 12000 bytes: the job is interrupted, not failed or done.
  j = wait_json(c, job, [](const json& x) { return x.at("state") != "cutting" && x.at("state") != "ready"; }, 120);
  EXPECT_EQ(j.at("state"), "interrupted") << j.dump() << "\n" << station.log() << "\n" << sim.log();
  EXPECT_LT(j.at("progress").get<double>(), 1.0) << j.dump();
  EXPECT_NE(j.at("message").get<std::string>().find("resume"), std::string::npos) << j.dump();
  // The station reconnects: the machine is idle again.
  const json ms = wait_json(c, "/api/machines", [](const json& x) { return x.at("machines").at(0).at("state") == "idle"; }, 60);
  EXPECT_EQ(ms.at("machines").at(0).at("state"), "idle") << ms.dump() << "\n" << station.log();
  // Start resumes it, and the simulator (dropping only once) takes it to the end.
  ASSERT_EQ(c.request("POST", job + "/start").status, 200);
  j = wait_json(c, job, [](const json& x) { return x.at("state") != "cutting"; }, 180);
  EXPECT_EQ(j.at("state"), "done") << j.dump() << "\n" << station.log() << "\n" << sim.log();
  EXPECT_EQ(station.stop(), 0) << station.log();
  fs::remove_all(dir);
}
