// A finished job folder submitted to the station (issue 7): `crdbrd make` writes it, `crdbrd
// submit JOBDIR` sends its layout and design, the station renders and programs it for its machine
// without planning again, it waits for the start and cuts. Malformed job uploads are 400s.
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>

#include "load_driver.hpp"

namespace fs = std::filesystem;
using crdbrd::station_load::Client;
using crdbrd::station_load::env_or;
using crdbrd::station_load::slurp_file;
using crdbrd::station_load::StationProcess;
using crdbrd::station_load::wait_json;
using nlohmann::json;

TEST(StationJobFolder, SubmitAFinishedJobAndCutIt) {
  const std::string bin = env_or("CRDBRD_BIN", CRDBRD_BIN_DEFAULT);
  const fs::path dir = fs::temp_directory_path() / ("crdbrd_test_station_jobdir_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  const fs::path mesh = fs::path(env_or("CRDBRD_TEST_DATA", CRDBRD_TEST_DATA_DEFAULT)) / "elephant.off";
  const fs::path job = dir / "elephant-job";
  const std::string make = "'" + bin + "' make '" + mesh.string() + "' --grid 3 --sheet 600x400 --nest-time 0.5 -q -o '" +
                           job.string() + "' > '" + (dir / "make.log").string() + "' 2>&1";
  ASSERT_EQ(std::system(make.c_str()), 0) << slurp_file(dir / "make.log");
  const json layout = json::parse(slurp_file(job / "layout.json"));

  StationProcess station(bin, dir / "station", 1, 100);
  ASSERT_FALSE(station.url().empty()) << station.log();
  const std::string submit = "'" + bin + "' submit '" + job.string() + "' --station " + station.url() + " > '" +
                             (dir / "submit.log").string() + "' 2>&1";
  ASSERT_EQ(std::system(submit.c_str()), 0) << slurp_file(dir / "submit.log");
  EXPECT_NE(slurp_file(dir / "submit.log").find("job 1 queued"), std::string::npos) << slurp_file(dir / "submit.log");

  Client c(station.port());
  json j = wait_json(c, "/api/jobs/1", [](const json& x) { return x.at("state") == "ready" || x.at("state") == "failed"; }, 60);
  ASSERT_EQ(j.at("state"), "ready") << j.dump() << "\n" << station.log();
  EXPECT_EQ(j.at("source"), "job");
  EXPECT_NE(j.at("message").get<std::string>().find("a finished job"), std::string::npos) << j.dump();
  EXPECT_EQ(j.at("sheets").get<int>(), static_cast<int>(layout.at("sheets").size()));
  // Its layout is the one sent, not a new one.
  const auto lr = c.request("GET", "/api/jobs/1/files/layout.json");
  ASSERT_EQ(lr.status, 200);
  EXPECT_EQ(json::parse(lr.body).at("placements"), layout.at("placements"));
  EXPECT_EQ(c.request("GET", "/api/jobs/1/files/preview.pdf").status, 200);
  ASSERT_EQ(c.request("POST", "/api/jobs/1/start").status, 200);
  j = wait_json(c, "/api/jobs/1", [](const json& x) { return x.at("state") != "ready" && x.at("state") != "cutting"; }, 120);
  EXPECT_TRUE(j.at("state") == "done" || (j.at("state") == "ready" && j.at("sheet").get<int>() == 2)) << j.dump();

  // Not a job: 400 with the reason, and nothing queued.
  auto r = c.request("POST", "/api/jobs?name=x&source=job", "{\"layout\": 1}");
  EXPECT_EQ(r.status, 400) << r.body;
  EXPECT_NE(r.body.find("design"), std::string::npos) << r.body;
  r = c.request("POST", "/api/jobs?name=x&source=job", "not json");
  EXPECT_EQ(r.status, 400) << r.body;
  r = c.request("POST", "/api/jobs?name=x&source=job&grid=4",
                json{{"layout", layout}, {"design", json::parse(slurp_file(job / "design.json"))}}.dump());
  EXPECT_EQ(r.status, 400) << r.body;
  EXPECT_NE(r.body.find("options"), std::string::npos) << r.body;
  r = c.request("POST", "/api/jobs?name=x&source=folder", "{}");
  EXPECT_EQ(r.status, 400) << r.body;
  const json list = json::parse(c.request("GET", "/api/jobs").body);
  EXPECT_EQ(list.at("jobs").size(), 1u) << list.dump();
  EXPECT_EQ(station.stop(), 0) << station.log();
  fs::remove_all(dir);
}
