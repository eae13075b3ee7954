#pragma once
// `crdbrd edit MESH|design.json`: the design editor (docs/editor.md) — a local HTTP server with a
// page to place planes and see the design replanned, until Ctrl-C / SIGTERM.
#include <CLI/CLI.hpp>

#include <string>

#include "plan_args.hpp"

namespace crdbrd::cli {

struct EditArgs {
  PlanArgs plan;                     ///< the mesh (or design.json) and the plan options, as `crdbrd plan`
  std::string output = "edit-out";   ///< OUT: design.json, planes.txt, job/
  std::string host = "127.0.0.1";
  int port = 0;                      ///< 0: any free port
  bool open = false;                 ///< xdg-open the URL
  std::string submit_to;             ///< a station's URL: /api/submit sends the saved design there
  std::string token_file;            ///< the station's token, for submit_to
  std::string submit_machine;        ///< the station's machine the edited job is for (empty: the station's first)
  CLI::App* command = nullptr;       ///< the subcommand (which options were given)
};

CLI::App* add_edit_command(CLI::App& app, EditArgs& a);
int run_edit(EditArgs& a);

}  // namespace crdbrd::cli
