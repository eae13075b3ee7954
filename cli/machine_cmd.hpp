#pragma once
// `crdbrd unlock` and `crdbrd home`: the operator's `$X` and `$H` to a GRBL machine after an
// alarm, confirmed first, never while a job runs on that machine (device_lock.hpp).
#include <CLI/CLI.hpp>

#include <string>

namespace crdbrd::cli {

struct MachineCommandArgs {
  std::string command;     // "$X" or "$H"
  std::string job;         // a job folder: its cut-state.json names the device
  std::string device_uri;  // or the device itself
  std::string profile;     // sim: devices only (the simulated machine's profile)
  bool yes = false;        // confirmed on the command line
};

CLI::App* add_unlock_command(CLI::App& app, MachineCommandArgs& a);
CLI::App* add_home_command(CLI::App& app, MachineCommandArgs& a);
int run_machine_command(const MachineCommandArgs& a);

}  // namespace crdbrd::cli
