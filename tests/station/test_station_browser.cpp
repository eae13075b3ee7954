// The operator page in a real browser (issues 7 and 15): `crdbrd station` in a child process, a
// job planned and ready, then Debian's chromium (headless, driven by playwright-core from npm; see
// tests/station/browser/):
//  * the operator opens the page, waits for the job, clicks its Start button, accepts the
//    confirmation, sees the live progress and the cut path drawn, and waits for the end;
//  * an attacker's page from another loopback origin tries no-cors POSTs, CORS requests, form
//    posts and a DNS-rebound name: nothing changes (checked over the API), and then the station's
//    own page still starts, pauses, resumes and aborts a cut.
// The screenshots are kept in the build's test-output/station-browser/ folder and named in the
// test output.
#include <gtest/gtest.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <thread>

#include "../support/browser_harness.hpp"
#include "load_driver.hpp"

namespace fs = std::filesystem;
using crdbrd::station_load::Client;
using crdbrd::station_load::StationProcess;
using nlohmann::json;

namespace {

using crdbrd::station_load::env_or;

/// The playwright harness of these tests (tests/station/browser).
const fs::path kHarness = fs::path(CRDBRD_SOURCE_DIR) / "tests/station/browser";

/// One of the harness' scripts (tests/support/browser_harness.hpp).
json run_script(const std::string& script, const std::string& arguments, int& code) {
  return crdbrd::test_support::run_script(kHarness, script, arguments, code);
}

/// The screenshots a script took are PNG files; named in the test output.
void expect_screenshots(const json& res) {
  for (const auto& f : res.value("screenshots", json::array())) {
    std::ifstream png(f.get<std::string>(), std::ios::binary);
    char sig[8] = {};
    png.read(sig, 8);
    EXPECT_EQ(std::string(sig + 1, 3), "PNG") << f;
    std::printf("screenshot: %s\n", f.get<std::string>().c_str());
  }
}

bool saw(const json& list, const char* s) { return std::find(list.begin(), list.end(), s) != list.end(); }

/// `crdbrd station` in a child process (in a temporary folder named for the test, removed at the
/// end) with the elephant submitted, planned and ready: `id` (0 when something failed; url() of
/// the station is empty when it did not start).
struct ReadyStation {
  ReadyStation(const std::string& name, double sim_time_scale)
      : dir(fresh_dir(name)),
        station(env_or("CRDBRD_BIN", CRDBRD_BIN_DEFAULT), dir, 1, sim_time_scale),
        client(station.port()) {
    if (!station.url().empty()) id = submit_ready();
  }
  ~ReadyStation() {
    station.stop();
    fs::remove_all(dir);
  }
  std::string job() const { return "/api/jobs/" + std::to_string(id); }
  json get(const std::string& target) { return json::parse(client.request("GET", target).body); }

  fs::path dir;
  StationProcess station;
  Client client;
  long id = 0;

 private:
  static fs::path fresh_dir(const std::string& name) {
    const fs::path d = fs::temp_directory_path() / ("crdbrd_test_station_" + name + "_" + std::to_string(::getpid()));
    fs::remove_all(d);
    return d;
  }
  long submit_ready() {
    std::ifstream in(fs::path(env_or("CRDBRD_TEST_DATA", CRDBRD_TEST_DATA_DEFAULT)) / "elephant.off", std::ios::binary);
    std::stringstream mesh;
    mesh << in.rdbuf();
    const auto r = client.request("POST", "/api/jobs?name=elephant.off&grid=2&sheet=600x400&nest-time=0.3", mesh.str());
    EXPECT_EQ(r.status, 201) << r.body;
    if (r.status != 201) return 0;
    const long job_id = json::parse(r.body).at("id").get<long>();
    auto ready = [](const json& x) { return x.value("state", "") == "ready"; };
    const json j = crdbrd::station_load::wait_json(client, "/api/jobs/" + std::to_string(job_id), ready, 120);
    EXPECT_EQ(j.value("state", ""), "ready") << j.dump();
    return job_id;
  }
};

/// This test's screenshot folder under test-output/station-browser/, emptied.
fs::path screenshot_dir(const std::string& name) {
  const fs::path out = fs::path(CRDBRD_TEST_OUTPUT_DIR) / "station-browser" / name;
  fs::remove_all(out);
  return out;
}

}  // namespace

TEST(StationBrowser, OperatorClicksStartAndWatchesTheCut) {
  REQUIRE_BROWSER(kHarness);
  ReadyStation s("browser", 60);
  ASSERT_FALSE(s.station.url().empty()) << s.station.log();
  ASSERT_GT(s.id, 0) << s.station.log();

  int code = 0;
  const json res = run_script("operator_page.mjs", "--url " + s.station.url() + " --job " + std::to_string(s.id) +
                                                       " --out '" + screenshot_dir("operator").string() + "'",
                              code);
  EXPECT_EQ(code, 0) << res.dump();
  EXPECT_TRUE(res.value("ok", false)) << res.dump();
  const json states = res.value("states", json::array());
  EXPECT_TRUE(saw(states, "ready")) << states.dump();
  EXPECT_TRUE(saw(states, "cutting")) << states.dump();
  EXPECT_TRUE(saw(states, "done")) << states.dump();
  EXPECT_TRUE(res.value("progress_seen", false)) << "no live progress bar or cut path during the cut";
  EXPECT_TRUE(res.value("console_errors", json::array()).empty()) << res.dump();
  expect_screenshots(res);
  EXPECT_EQ(s.get(s.job()).at("state"), "done");
  EXPECT_EQ(s.station.stop(), 0) << s.station.log();
}

TEST(StationBrowser, AnAttackerPageChangesNothingAndTheOperatorStillControlsTheCut) {
  REQUIRE_BROWSER(kHarness);
  // A slow laser (10 times real speed: the cut takes well over 10 s), so the operator's pause,
  // resume and abort come during the cut.
  ReadyStation s("attacker", 10);
  ASSERT_FALSE(s.station.url().empty()) << s.station.log();
  ASSERT_GT(s.id, 0) << s.station.log();
  const std::string id = std::to_string(s.id);
  const fs::path out = screenshot_dir("attacker");

  // The attacker's page: every request that could change something is refused.
  int code = 0;
  const json attack = run_script(
      "attacker.mjs", "--station " + s.station.url() + " --job " + id + " --out '" + (out / "attack").string() + "'",
      code);
  EXPECT_EQ(code, 0) << attack.dump(1);
  EXPECT_TRUE(attack.value("ok", false)) << attack.dump(1);
  int refused = 0;
  for (const auto& q : attack.value("requests", json::array())) {
    if (q.at("method") == "GET" && q.at("url").get<std::string>().find("rebind.test") == std::string::npos) continue;
    ++refused;
    EXPECT_TRUE(q.at("status") == 403 || q.at("status") == 405 || q.at("status") == 421) << q.dump();
  }
  EXPECT_GE(refused, 4) << "the attacker's requests did not reach the station: " << attack.dump(1);
  EXPECT_EQ(attack.value("rebind", json::object()).value("page", 0), 421) << attack.dump(1);
  EXPECT_EQ(attack.value("rebind", json::object()).value("start", 0), 421) << attack.dump(1);
  expect_screenshots(attack);

  // Over the API: the job still waits, no job was added, the machine is idle.
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  const json jobs = s.get("/api/jobs");
  ASSERT_EQ(jobs.at("jobs").size(), 1u) << jobs.dump();
  EXPECT_EQ(jobs.at("jobs")[0].at("state"), "ready") << jobs.dump();
  EXPECT_EQ(s.get("/api/machines").at("machines")[0].at("state"), "idle");

  // The station's own page still controls the cut: start, pause, resume, abort.
  const json op = run_script("operator_page.mjs", "--url " + s.station.url() + " --job " + id +
                                                      " --steps pause,resume,abort --out '" +
                                                      (out / "operator").string() + "'",
                             code);
  EXPECT_EQ(code, 0) << op.dump();
  EXPECT_TRUE(op.value("ok", false)) << op.dump();
  const json states = op.value("states", json::array());
  for (const char* st : {"ready", "cutting", "paused", "aborted"})
    EXPECT_TRUE(saw(states, st)) << st << " in " << states.dump();
  const json machine = op.value("machine_states", json::array());
  EXPECT_TRUE(saw(machine, "cutting")) << machine.dump();
  EXPECT_TRUE(saw(machine, "paused")) << machine.dump();
  EXPECT_EQ(machine.empty() ? "" : machine.back().get<std::string>(), "idle") << machine.dump();
  EXPECT_TRUE(op.value("progress_seen", false)) << "no live progress bar or cut path during the cut";
  EXPECT_TRUE(op.value("console_errors", json::array()).empty()) << op.dump();
  expect_screenshots(op);
  EXPECT_EQ(s.get(s.job()).at("state"), "aborted");
  EXPECT_EQ(s.get("/api/machines").at("machines")[0].at("state"), "idle");
  EXPECT_EQ(s.station.stop(), 0) << s.station.log();
}
