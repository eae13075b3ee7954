// The operator page in a real browser (issue 7): `crdbrd station` in a child process, a job
// planned and ready, then Debian's chromium (headless, driven by playwright-core from npm; see
// tests/station/browser/) opens the page, waits for the job, clicks its Start button, accepts the
// confirmation, sees the live progress and the cut path drawn, and waits for the end. The
// screenshots are kept in the build's test-output/ folder and named in the test output.
#include <gtest/gtest.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <thread>

#include "load_driver.hpp"

namespace fs = std::filesystem;
using crdbrd::station_load::Client;
using crdbrd::station_load::StationProcess;
using nlohmann::json;

namespace {

using crdbrd::station_load::env_or;

std::string run_capture(const std::string& cmd, int& code) {
  std::string out;
  FILE* p = ::popen(cmd.c_str(), "r");
  if (!p) return out;
  char buf[4096];
  while (std::fgets(buf, sizeof buf, p)) out += buf;
  const int st = ::pclose(p);
  code = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
  return out;
}

}  // namespace

TEST(StationBrowser, OperatorClicksStartAndWatchesTheCut) {
  const fs::path harness = fs::path(CRDBRD_SOURCE_DIR) / "tests/station/browser";
  const std::string chromium = env_or("CHROMIUM", "/usr/bin/chromium");
  int code = 0;
  run_capture("command -v node >/dev/null 2>&1", code);
  const bool have = code == 0 && fs::exists(chromium) && fs::exists(harness / "node_modules/playwright-core");
  // In CI (scripts/setup.sh ran) a missing browser is a failure, not a skip.
  if (!have && std::getenv("CI")) FAIL() << "CI: node, chromium or playwright-core missing: scripts/setup.sh should install them";
  if (!have)
    GTEST_SKIP() << "needs node, " << chromium << " and " << (harness / "node_modules/playwright-core")
                 << ": run scripts/setup.sh (installs chromium and runs npm ci there)";

  const fs::path dir = fs::temp_directory_path() / ("crdbrd_test_station_browser_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  StationProcess station(env_or("CRDBRD_BIN", CRDBRD_BIN_DEFAULT), dir, 1, 60);
  ASSERT_FALSE(station.url().empty()) << station.log();
  Client c(station.port());
  std::ifstream in(fs::path(env_or("CRDBRD_TEST_DATA", CRDBRD_TEST_DATA_DEFAULT)) / "elephant.off", std::ios::binary);
  std::stringstream mesh;
  mesh << in.rdbuf();
  const auto r = c.request("POST", "/api/jobs?name=elephant.off&grid=2&sheet=600x400&nest-time=0.3", mesh.str());
  ASSERT_EQ(r.status, 201) << r.body;
  const long id = json::parse(r.body).at("id").get<long>();

  const fs::path out = fs::path(CRDBRD_TEST_OUTPUT_DIR) / "station-browser";
  fs::remove_all(out);
  const std::string cmd = "cd '" + harness.string() + "' && CHROMIUM='" + chromium + "' node operator_page.mjs --url " +
                          station.url() + " --job " + std::to_string(id) + " --out '" + out.string() + "' 2>&1";
  const std::string text = run_capture(cmd, code);
  std::printf("%s", text.c_str());
  const std::size_t brace = text.rfind("\n{") == std::string::npos ? text.find('{') : text.rfind("\n{") + 1;
  ASSERT_NE(brace, std::string::npos) << text;
  const json res = json::parse(text.substr(brace));
  EXPECT_EQ(code, 0) << text;
  EXPECT_TRUE(res.at("ok").get<bool>()) << res.dump();
  const auto states = res.at("states");
  auto saw = [&](const char* s) { return std::find(states.begin(), states.end(), s) != states.end(); };
  EXPECT_TRUE(saw("ready")) << states.dump();
  EXPECT_TRUE(saw("cutting")) << states.dump();
  EXPECT_TRUE(saw("done")) << states.dump();
  EXPECT_TRUE(res.at("progress_seen").get<bool>()) << "no live progress bar or cut path during the cut";
  EXPECT_TRUE(res.at("console_errors").empty()) << res.at("console_errors").dump();
  for (const auto& f : res.at("screenshots")) {
    std::ifstream png(f.get<std::string>(), std::ios::binary);
    char sig[8] = {};
    png.read(sig, 8);
    EXPECT_EQ(std::string(sig + 1, 3), "PNG") << f;
    std::printf("screenshot: %s\n", f.get<std::string>().c_str());
  }
  const json job = json::parse(c.request("GET", "/api/jobs/" + std::to_string(id)).body);
  EXPECT_EQ(job.at("state"), "done") << job.dump();
  EXPECT_EQ(station.stop(), 0) << station.log();
  fs::remove_all(dir);
}
