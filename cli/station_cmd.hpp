#pragma once
// `crdbrd station --config FILE`: the fabrication station (docs/station.md) until Ctrl-C / SIGTERM;
// `crdbrd submit MESH --station URL` and `crdbrd queue --station URL`: its command-line clients.
#include <CLI/CLI.hpp>

#include <map>
#include <string>

namespace crdbrd::cli {

CLI::App* add_station_command(CLI::App& app, std::string& config_path);
int run_station(const std::string& config_path);

struct StationClientArgs {
  std::string station = "http://127.0.0.1:8040";
  std::string token;  ///< default: $CRDBRD_STATION_TOKEN
  std::string mesh, name, machine;
  std::map<std::string, std::string> values;  ///< plan/layout options by name
  std::map<std::string, bool> flags;
  bool json = false;
  CLI::App* cmd = nullptr;
};
CLI::App* add_submit_command(CLI::App& app, StationClientArgs& a);
CLI::App* add_queue_command(CLI::App& app, StationClientArgs& a);
int run_submit(const StationClientArgs& a);
int run_queue(const StationClientArgs& a);

}  // namespace crdbrd::cli
