// `crdbrd station`: the service in the foreground. SIGINT and SIGTERM are taken by sigwait on
// this thread (blocked before any thread starts, so no other thread sees them): then the HTTP
// server stops, a running cut is held and aborted with the beam off (the job: interrupted).
#include "station_cmd.hpp"

#include <pthread.h>
#include <sys/resource.h>

#include <algorithm>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "crdbrd/http/request_checks.hpp"
#include "crdbrd/planner/error.hpp"
#include "crdbrd/station/config.hpp"
#include "crdbrd/station/http.hpp"
#include "crdbrd/station/station.hpp"

namespace crdbrd::cli {

CLI::App* add_station_command(CLI::App& app, std::string& config_path) {
  CLI::App* cmd = app.add_subcommand("station", "Run the fabrication station: job queue, machines, HTTP API (docs/station.md)");
  cmd->add_option("--config", config_path, "Station config file (JSON: listen, data_dir, machines, hosts, limits, workers); without it: loopback, ./station-data, one simulated laser");
  return cmd;
}

namespace {

/// The station without a config: on loopback, with one simulated laser, so a newcomer can submit,
/// preview and "cut" at once. Nothing real moves.
station::Config default_config() {
  station::Config c;
  station::MachineConfig m;
  m.name = "simulated-laser";
  m.device = "sim:grbl";
  m.profile = "grbl-co2-600";
  m.sim_time_scale = 10;
  c.machines.push_back(m);
  return c;
}

/// Descriptors: up to the hard limit (the connection cap leaves a reserve under it for the
/// machines, the store and the planning workers).
void raise_descriptor_limit() {
  rlimit r{};
  if (::getrlimit(RLIMIT_NOFILE, &r) == 0 && r.rlim_cur < r.rlim_max) {
    r.rlim_cur = std::min<rlim_t>(r.rlim_max, 65536);
    ::setrlimit(RLIMIT_NOFILE, &r);
  }
}

}  // namespace

int run_station(const std::string& config_path) {
  const bool defaults = config_path.empty();
  station::Config config = defaults ? default_config() : station::load_config(config_path);
  raise_descriptor_limit();
  sigset_t signals, old;
  sigemptyset(&signals);
  sigaddset(&signals, SIGINT);
  sigaddset(&signals, SIGTERM);
  pthread_sigmask(SIG_BLOCK, &signals, &old);
  int code = 0;
  {
    station::Station st(config);
    const auto& rec = st.store().recovery();
    if (rec.requeued || rec.interrupted || rec.failed)
      std::printf("recovered   %d job(s) queued again, %d interrupted cut(s) to resume, %d job(s) failed (planning "
                  "interrupted twice)\n",
                  rec.requeued, rec.interrupted, rec.failed);
    station::HttpServer server(st, station::http_options(config));
    std::printf("station     %s (data in %s, %zu machine(s))\n", server.url().c_str(),
                std::filesystem::absolute(config.data_dir).lexically_normal().string().c_str(), config.machines.size());
    if (defaults)
      std::printf("machine     simulated-laser: a simulated GRBL laser (sim:grbl, 10x speed), nothing is cut;\n"
                  "            give --config station.json for real machines (docs/station.md)\n");
    if (config.token_required())
      std::printf("token       required: Authorization: Bearer $(cat %s/token)\n", config.data_dir.c_str());
    std::printf("stop with   Ctrl-C\n");
    std::fflush(stdout);
    int sig = 0;
    sigwait(&signals, &sig);
    std::printf("stopping    (signal %d): a running cut is held, then stopped with the beam off\n", sig);
    std::fflush(stdout);
    server.stop();
    st.shutdown();
  }
  pthread_sigmask(SIG_SETMASK, &old, nullptr);
  std::printf("stopped\n");
  return code;
}

namespace {

void add_client_options(CLI::App& cmd, StationClientArgs& a) {
  cmd.add_option("--station", a.station, "The station's URL")->capture_default_str();
  cmd.add_option("--token", a.token, "The station's token (default: $CRDBRD_STATION_TOKEN)");
  cmd.add_flag("--json", a.json, "Print the station's JSON answer");
}

std::string token_of(const StationClientArgs& a) {
  if (!a.token.empty()) return a.token;
  const char* t = std::getenv("CRDBRD_STATION_TOKEN");
  return t ? t : "";
}

/// The answer as JSON; a refusal becomes an Error with the station's reason.
nlohmann::json answer(const station::HttpReply& r) {
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(r.body);
  } catch (const nlohmann::json::exception&) {
    throw Error(ExitCode::device_error, "the station answered " + std::to_string(r.status) + " without JSON");
  }
  if (r.status >= 200 && r.status < 300) return j;
  const std::string why = j.value("error", std::string("status ") + std::to_string(r.status));
  throw Error(r.status >= 500 ? ExitCode::device_error : ExitCode::usage, "the station refused: " + why);
}

}  // namespace

CLI::App* add_submit_command(CLI::App& app, StationClientArgs& a) {
  CLI::App* cmd = app.add_subcommand("submit", "Send a mesh to a station's queue (it waits there for the operator's start)");
  cmd->add_option("mesh", a.mesh, "Closed triangle mesh (OFF, STL, OBJ, PLY, 3MF), or a job folder from crdbrd make / layout")
      ->required();
  add_client_options(*cmd, a);
  cmd->add_option("--name", a.name, "Name in the queue (default: the mesh's file name)");
  cmd->add_option("--machine", a.machine, "The station's machine (default: its first)");
  for (const auto& o : station::job_option_names()) {
    if (o.flag) cmd->add_flag("--" + o.name, a.flags[o.name], "As for crdbrd make");
    else cmd->add_option("--" + o.name, a.values[o.name], "As for crdbrd make");
  }
  a.cmd = cmd;
  return cmd;
}

CLI::App* add_queue_command(CLI::App& app, StationClientArgs& a) {
  CLI::App* cmd = app.add_subcommand("queue", "List a station's machines and jobs");
  add_client_options(*cmd, a);
  return cmd;
}

/// A file's bytes; Error(file_unreadable) naming it and what it is.
std::string read_whole(const std::filesystem::path& p, const std::string& what) {
  std::ifstream in(p, std::ios::binary);
  if (!in) throw Error(ExitCode::file_unreadable, p.string() + ": cannot read the " + what);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

int run_submit(const StationClientArgs& a) {
  // A job folder (crdbrd make / layout) goes as it is: its layout and design, not planned again.
  const bool folder = std::filesystem::is_directory(a.mesh);
  std::string body;
  if (folder) {
    const std::filesystem::path dir(a.mesh);
    if (!std::filesystem::exists(dir / "layout.json") || !std::filesystem::exists(dir / "design.json"))
      throw Error(ExitCode::file_unreadable, a.mesh + ": not a job folder (no layout.json and design.json); give a mesh or the folder crdbrd make wrote");
    for (const auto& o : station::job_option_names())
      if (a.cmd && a.cmd->count("--" + o.name))
        throw Error(ExitCode::usage, "--" + o.name + ": a finished job folder is sent as it is; plan and layout options are for meshes");
    nlohmann::json upload;
    try {
      upload["layout"] = nlohmann::json::parse(read_whole(dir / "layout.json", "layout"));
      upload["design"] = nlohmann::json::parse(read_whole(dir / "design.json", "design"));
    } catch (const nlohmann::json::exception&) {
      throw Error(ExitCode::bad_format, a.mesh + ": layout.json or design.json is not JSON");
    }
    body = upload.dump();
  } else {
    body = read_whole(a.mesh, "mesh");
  }
  const std::string shown = std::filesystem::path(a.mesh).lexically_normal().filename().string();
  std::string target = "/api/jobs?name=" + http::url_encode(a.name.empty() ? (shown.empty() ? "job" : shown) : a.name);
  if (folder) target += "&source=job";
  if (!a.machine.empty()) target += "&machine=" + http::url_encode(a.machine);
  for (const auto& o : station::job_option_names()) {
    if (!a.cmd || a.cmd->count("--" + o.name) == 0) continue;
    target += "&" + o.name + "=" + (o.flag ? std::string("true") : http::url_encode(a.values.at(o.name)));
  }
  const nlohmann::json j = answer(station::http_request(a.station, "POST", target, body, token_of(a)));
  if (a.json) {
    std::cout << j.dump(1) << "\n";
    return 0;
  }
  std::printf("job %lld queued for %s: %s/api/jobs/%lld (start it at the station when the sheet is in place)\n",
              static_cast<long long>(j.value("id", 0)), j.value("machine", std::string("?")).c_str(),
              a.station.substr(0, a.station.find_last_not_of('/') + 1).c_str(), static_cast<long long>(j.value("id", 0)));
  return 0;
}

int run_queue(const StationClientArgs& a) {
  const std::string token = token_of(a);
  const nlohmann::json ms = answer(station::http_request(a.station, "GET", "/api/machines", "", token));
  const nlohmann::json js = answer(station::http_request(a.station, "GET", "/api/jobs", "", token));
  if (a.json) {
    std::cout << nlohmann::json{{"machines", ms["machines"]}, {"jobs", js["jobs"]}}.dump(1) << "\n";
    return 0;
  }
  for (const auto& m : ms["machines"]) {
    const long long job = m.value("job", 0LL);
    std::printf("machine %-12s %-8s %s%s\n", m.value("name", std::string()).c_str(), m.value("state", std::string()).c_str(),
                job ? ("job " + std::to_string(job) + " ").c_str() : "", m.value("message", std::string()).c_str());
  }
  if (js["jobs"].empty()) std::printf("no jobs\n");
  for (const auto& j : js["jobs"])
    std::printf("%5lld  %-11s %5.1f %%  %-12s sheet %d/%d  %s  %s\n", static_cast<long long>(j.value("id", 0)),
                j.value("state", std::string()).c_str(), 100 * j.value("progress", 0.0),
                j.value("machine", std::string()).c_str(), j.value("sheet", 0), j.value("sheets", 0),
                j.value("name", std::string()).c_str(), j.value("message", std::string()).c_str());
  return 0;
}

}  // namespace crdbrd::cli
