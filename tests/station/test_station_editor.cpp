// The design editor of a station's job (issue 19), from the outside: `crdbrd station` as a child
// process with a simulated laser plans the elephant; POST /api/jobs/ID/edit starts `crdbrd edit`
// in a process of the station's and answers its URL; the test talks to that editor as its page
// does (session, plan, submit), and the edited job arrives in the station's queue as a new job
// that waits for the operator like any other. The editor child is one per job, is forgotten when
// it dies, and does not outlive the station.
#include <gtest/gtest.h>

#include <signal.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <filesystem>
#include <string>
#include <thread>

#include "load_driver.hpp"

namespace fs = std::filesystem;
using crdbrd::station_load::Client;
using crdbrd::station_load::env_or;
using crdbrd::station_load::Response;
using crdbrd::station_load::slurp_file;
using crdbrd::station_load::StationProcess;
using crdbrd::station_load::wait_json;
using nlohmann::json;

namespace {

/// The port of http://127.0.0.1:PORT/ (0 when the URL is not a loopback one of that form).
int port_of(const std::string& url) {
  const std::string prefix = "http://127.0.0.1:";
  if (url.rfind(prefix, 0) != 0) return 0;
  return std::atoi(url.c_str() + prefix.size());
}

/// Whether process `pid` exists (a zombie counts: it has not been reaped).
bool process_exists(long pid) { return pid > 0 && (::kill(static_cast<pid_t>(pid), 0) == 0 || errno != ESRCH); }

/// Whether process `pid` runs (a zombie does not: it has ended, whoever reaps it).
bool process_runs(long pid) {
  if (!process_exists(pid)) return false;
  const std::string stat = slurp_file("/proc/" + std::to_string(pid) + "/stat");
  const std::size_t paren = stat.rfind(')');
  return paren != std::string::npos && paren + 2 < stat.size() && stat[paren + 2] != 'Z';
}

/// The station's answer to a request until `pred(status)` or `timeout_s`; the last one.
template <class Pred>
Response wait_status(Client& c, const std::string& target, Pred pred, double timeout_s) {
  const auto until = std::chrono::steady_clock::now() + std::chrono::milliseconds(static_cast<long>(timeout_s * 1000));
  Response r;
  do {
    r = c.request("GET", target);
    if (pred(r.status)) return r;
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  } while (std::chrono::steady_clock::now() < until);
  return r;
}

struct Dir {
  fs::path path;
  explicit Dir(const std::string& name)
      : path(fs::temp_directory_path() / ("crdbrd_test_station_editor_" + name + "_" + std::to_string(::getpid()))) {
    fs::remove_all(path);
    fs::create_directories(path);
  }
  ~Dir() {
    std::error_code ec;
    fs::remove_all(path, ec);
  }
};

std::string elephant() {
  return slurp_file(fs::path(env_or("CRDBRD_TEST_DATA", CRDBRD_TEST_DATA_DEFAULT)) / "elephant.off");
}

/// Submits the elephant (grid 4) and waits until it is planned; its id (0 on failure).
long planned_elephant(Client& c, const StationProcess& station, const std::string& machine = "") {
  const Response r = c.request("POST",
                               "/api/jobs?name=elephant.off&grid=4&sheet=600x400&nest-time=0.5" +
                                   (machine.empty() ? std::string() : "&machine=" + machine),
                               elephant());
  EXPECT_EQ(r.status, 201) << r.body;
  if (r.status != 201) return 0;
  const long id = json::parse(r.body).at("id").get<long>();
  const json j = wait_json(
      c, "/api/jobs/" + std::to_string(id),
      [](const json& x) { return x.at("state") != "queued" && x.at("state") != "planning"; }, 60);
  EXPECT_EQ(j.value("state", ""), "ready") << j.dump() << "\n" << station.log();
  return j.value("state", "") == "ready" ? id : 0;
}

/// Talks to the editor at `url` as its page does: the session's planes are planned, then the
/// design is laid out and submitted to the station. The editor's answer to the submit.
json edit_and_submit(const std::string& url) {
  const int port = port_of(url);
  EXPECT_GT(port, 0) << url;
  Client e(port);
  e.set_client_header("editor");
  const Response session = e.request("GET", "/api/session");
  EXPECT_EQ(session.status, 200) << session.body;
  if (session.status != 200) return {};
  const json s = json::parse(session.body);
  EXPECT_TRUE(s.at("station").get<bool>()) << s.dump();  // it was given --submit-to
  const json planes = s.at("planes");
  EXPECT_TRUE(planes.is_array() && !planes.empty()) << s.dump();
  const Response plan =
      e.request("POST", "/api/plan", json{{"revision", 1}, {"planes", planes}}.dump(), "application/json");
  EXPECT_EQ(plan.status, 200) << plan.body;
  if (plan.status != 200) return {};
  EXPECT_FALSE(json::parse(plan.body).at("pieces").empty()) << plan.body.substr(0, 500);
  const Response submit = e.request("POST", "/api/submit", R"({"sheet":"600x400"})", "application/json");
  EXPECT_EQ(submit.status, 200) << submit.body;
  if (submit.status != 200) return {};
  return json::parse(submit.body);
}

/// The job in the station's list whose name is the elephant's, edited (0: none).
long edited_job(Client& c) {
  const Response r = c.request("GET", "/api/jobs");
  if (r.status != 200) return 0;
  const json list = json::parse(r.body);
  for (const json& j : list.at("jobs")) {
    const std::string name = j.at("name").get<std::string>();
    if (name.find("elephant") != std::string::npos && name.find("-edited") != std::string::npos)
      return j.at("id").get<long>();
  }
  return 0;
}

}  // namespace

TEST(StationEditor, EditsAPlannedJobIntoANewJobThatWaitsForTheOperator) {
  const std::string bin = env_or("CRDBRD_BIN", CRDBRD_BIN_DEFAULT);
  Dir dir("flow");
  long editor_pid = 0;
  {
    // Two machines; the job is for the second: the edited job must be for it too, not for the
    // station's first (its programs are made for the machine's profile).
    const json two_machines = {
        {"machines",
         {{{"name", "laser"}, {"device", "sim:grbl"}, {"profile", "grbl-co2-600"}, {"sim_time_scale", 100}},
          {{"name", "big-laser"}, {"device", "sim:grbl"}, {"profile", "grbl-co2-600"}, {"sim_time_scale", 100}}}}};
    StationProcess station(bin, dir.path / "station", 1, 100, "sim:grbl", two_machines);
    ASSERT_FALSE(station.url().empty()) << station.log();
    Client c(station.port());
    const long id = planned_elephant(c, station, "big-laser");
    ASSERT_GT(id, 0);
    const std::string job = "/api/jobs/" + std::to_string(id);
    EXPECT_TRUE(json::parse(c.request("GET", job).body).at("editable").get<bool>());

    // No editor yet; one is started on request, and a second request gets the same one.
    EXPECT_EQ(c.request("GET", job + "/edit").status, 404);
    Response r = c.request("POST", job + "/edit");
    ASSERT_EQ(r.status, 200) << r.body << "\n" << station.log();
    const json opened = json::parse(r.body);
    const std::string url = opened.at("url").get<std::string>();
    editor_pid = opened.at("pid").get<long>();
    EXPECT_TRUE(opened.at("started").get<bool>());
    EXPECT_GT(port_of(url), 0) << url;
    EXPECT_NE(port_of(url), station.port());
    EXPECT_TRUE(process_exists(editor_pid));
    r = c.request("POST", job + "/edit");
    ASSERT_EQ(r.status, 200) << r.body;
    EXPECT_EQ(json::parse(r.body).at("url"), url);
    EXPECT_EQ(json::parse(r.body).at("pid"), editor_pid);
    EXPECT_FALSE(json::parse(r.body).at("started").get<bool>());
    r = c.request("GET", job + "/edit");
    ASSERT_EQ(r.status, 200) << r.body;
    EXPECT_EQ(json::parse(r.body).at("url"), url);
    EXPECT_EQ(json::parse(c.request("GET", job).body).at("editor").at("url"), url);

    // The changing request follows the station's rules: without X-Crdbrd-Client, a 403.
    c.set_client_header("");
    EXPECT_EQ(c.request("POST", job + "/edit").status, 403);
    c.set_client_header("crdbrd-test");
    EXPECT_EQ(c.request("POST", "/api/jobs/9999/edit").status, 404);

    // The operator edits and submits; the station gets a new job, planned from the editor's job
    // folder, which waits for the operator's start: nothing cuts.
    const json submitted = edit_and_submit(url);
    ASSERT_TRUE(submitted.is_object() && submitted.contains("job")) << submitted.dump();
    const long edited = edited_job(c);
    ASSERT_GT(edited, 0) << c.request("GET", "/api/jobs").body;
    EXPECT_NE(edited, id);
    const json e = wait_json(
        c, "/api/jobs/" + std::to_string(edited),
        [](const json& x) { return x.at("state") != "queued" && x.at("state") != "planning"; }, 60);
    EXPECT_EQ(e.value("state", ""), "ready") << e.dump() << "\n" << station.log();
    EXPECT_EQ(e.value("source", ""), "job") << e.dump();
    EXPECT_EQ(e.value("machine", ""), "big-laser") << "the edited job is for the job's machine: " << e.dump();
    for (const json& ev : e.at("events"))
      EXPECT_EQ(ev.at("text").get<std::string>().find("cutting"), std::string::npos) << e.dump();
    const json ms = json::parse(c.request("GET", "/api/machines").body);
    for (const json& m : ms.at("machines")) {
      EXPECT_EQ(m.at("state"), "idle") << ms.dump();
      EXPECT_EQ(m.at("job"), 0) << ms.dump();
    }
    EXPECT_EQ(json::parse(c.request("GET", job).body).at("state"), "ready");
    // A finished job sent as it is has no mesh at the station: not editable.
    EXPECT_FALSE(e.at("editable").get<bool>()) << e.dump();
    EXPECT_EQ(c.request("POST", "/api/jobs/" + std::to_string(edited) + "/edit").status, 409);

    // The editor's copies and output live in DATA_DIR/edits/ID while it is open, and go with it.
    const fs::path folder = dir.path / "station" / "data" / "edits" / std::to_string(id);
    EXPECT_TRUE(fs::exists(folder / "design.json")) << folder;

    // The editor killed: the station forgets it and serves on; the next request starts another.
    ASSERT_EQ(::kill(static_cast<pid_t>(editor_pid), SIGKILL), 0);
    r = wait_status(c, job + "/edit", [](int s) { return s == 404; }, 10);
    EXPECT_EQ(r.status, 404) << r.body;
    EXPECT_FALSE(process_exists(editor_pid));  // reaped by the station
    EXPECT_FALSE(fs::exists(folder)) << "a dead editor's folder is removed";
    EXPECT_EQ(c.request("GET", "/api/machines").status, 200);
    r = c.request("POST", job + "/edit");
    ASSERT_EQ(r.status, 200) << r.body << "\n" << station.log();
    const long second_pid = json::parse(r.body).at("pid").get<long>();
    EXPECT_NE(second_pid, editor_pid);
    EXPECT_TRUE(json::parse(r.body).at("started").get<bool>());
    Client second(port_of(json::parse(r.body).at("url").get<std::string>()));
    EXPECT_EQ(second.request("GET", "/api/session").status, 200);

    // Closed by the operator: gone.
    r = c.request("POST", job + "/edit/close");
    EXPECT_EQ(r.status, 200) << r.body;
    EXPECT_FALSE(process_exists(second_pid));
    EXPECT_FALSE(fs::exists(folder)) << "a closed editor's folder is removed";
    EXPECT_EQ(c.request("GET", job + "/edit").status, 404);
    EXPECT_EQ(c.request("POST", job + "/edit/close").status, 404);

    // One more, then the station stops: the editor goes with it.
    r = c.request("POST", job + "/edit");
    ASSERT_EQ(r.status, 200) << r.body;
    editor_pid = json::parse(r.body).at("pid").get<long>();
    EXPECT_TRUE(process_exists(editor_pid));
    EXPECT_TRUE(fs::exists(folder / "design.json")) << folder;
    EXPECT_EQ(station.stop(), 0) << station.log();
    EXPECT_FALSE(fs::exists(folder)) << "the station's stop removes its editors' folders";
  }
  EXPECT_FALSE(process_exists(editor_pid));
}

TEST(StationEditor, ATokenStationsEditorSubmitsWithTheToken) {
  const std::string bin = env_or("CRDBRD_BIN", CRDBRD_BIN_DEFAULT);
  Dir dir("token");
  StationProcess station(bin, dir.path / "station", 1, 100, "sim:grbl", json{{"require_token", true}});
  ASSERT_FALSE(station.url().empty()) << station.log();
  const std::string token = slurp_file(dir.path / "station" / "data" / "token");
  ASSERT_FALSE(token.empty());
  Client anonymous(station.port());
  EXPECT_EQ(anonymous.request("POST", "/api/jobs/1/edit").status, 401);
  Client c(station.port(), token.substr(0, token.find_first_of("\r\n")));
  const long id = planned_elephant(c, station);
  ASSERT_GT(id, 0);
  const Response r = c.request("POST", "/api/jobs/" + std::to_string(id) + "/edit");
  ASSERT_EQ(r.status, 200) << r.body << "\n" << station.log();
  const json submitted = edit_and_submit(json::parse(r.body).at("url").get<std::string>());
  ASSERT_TRUE(submitted.is_object() && submitted.contains("job")) << submitted.dump();
  EXPECT_GT(edited_job(c), 0) << c.request("GET", "/api/jobs").body;
  // A station that is killed outright (a crash, an OOM kill) takes its editor with it too: the
  // child dies with the thread that started it (PR_SET_PDEATHSIG, kept across the execv).
  const long pid = json::parse(r.body).at("pid").get<long>();
  ASSERT_TRUE(process_runs(pid));
  station.kill9();
  for (int i = 0; i < 100 && process_runs(pid); ++i) std::this_thread::sleep_for(std::chrono::milliseconds(100));
  EXPECT_FALSE(process_runs(pid));
}
