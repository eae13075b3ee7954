#pragma once
// `crdbrd simulate grbl|hpgl`: a simulated machine for senders and tests, or a dry run of a
// program file on it.
#include <CLI/CLI.hpp>

#include <string>
#include <vector>

namespace crdbrd::cli {

struct SimulateArgs {
  std::string machine;             // grbl | hpgl
  std::string profile;             // default: the kind's built-in
  std::string program;             // dry run of this file instead of serving a port
  bool tcp = false;
  int tcp_port = 0;
  std::string link;
  int baud = 0;
  double time_scale = 1;
  long long drop_after = 0;
  double reopen_after_s = -1;
  std::string reply;               // LINE:ANSWER
  std::string stall;               // LINE[:SECONDS]
  std::string hang;                // LINE[:stuck]  (grbl)
  int drop_status_every = 0;       // every Nth `?` unanswered (grbl)
  std::string drop_status_window;  // FROM:UNTIL simulated seconds (grbl)
  std::vector<std::string> settings;  // N=V (grbl)
  std::string trace_dir = ".";
  bool quiet = false;
};

CLI::App* add_simulate_command(CLI::App& app, SimulateArgs& a);
int run_simulate(const SimulateArgs& a);

}  // namespace crdbrd::cli
