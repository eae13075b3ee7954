#pragma once
// The plan and layout options as the commands take them (`crdbrd plan`, `make`, `layout`, `edit`):
// the options' fields, their CLI11 declarations, and what they become for the libraries (how the
// mesh is loaded, the PlanOptions, the LayoutOptions), so that every command reads them alike.
#include <CLI/CLI.hpp>

#include <string>
#include <vector>

#include "crdbrd/layout/layout.hpp"
#include "crdbrd/planner/design.hpp"
#include "crdbrd/planner/mesh.hpp"
#include "crdbrd/planner/planner.hpp"

namespace crdbrd::cli {

struct PlanArgs {
  std::string mesh;
  std::string output = "design.json";
  double size_mm = 200;
  double scale = 0;
  std::string grid = "4";
  std::string plane_spec;  // --planes quality:N+grid:M
  int quality_normals = 4000, quality_offsets = 100, quality_resolution = 160;
  std::vector<std::string> planes;
  std::string planes_file;
  int first_plane = 0;  // 1-based manual plane whose largest slice is the first piece, 0 = none
  double gather_mm = 0;
  double thickness_mm = 3;
  double clearance_mm = 0;
  double min_connection_mm = 0;
  int beam = 3;
  std::string clip = "exact";
  bool no_refill = false;
  bool allow_self_intersections = false;
  double time_limit_s = 0;  // seconds of planning, 0 = no limit
  bool quiet = false;
};

/// A finite number above zero (or at least zero): CLI11's own range validators print the whole
/// double range in their message; these say what is wanted.
CLI::Validator positive();
CLI::Validator non_negative();

/// Plan options; `make` shares them but has its own -o (the job folder), `edit` its own -o (the
/// editor's output folder): design_output false leaves -o out.
void add_plan_options(CLI::App& cmd, PlanArgs& a, bool design_output);

/// The mesh of `a` (the bundled default when none is given, said on stdout unless quiet), loaded
/// as `crdbrd plan` loads it; its warnings printed on stderr. Throws crdbrd::Error.
Mesh load_plan_mesh(PlanArgs& a, MeshReport& report);

/// The PlanOptions of `a` (planes, thickness, ...; --planes-file read here); no progress, no budget.
PlanOptions plan_options(const PlanArgs& a);

struct LayoutArgs {
  std::string design;
  std::string output = "job";
  std::string sheet = "600x400";
  bool sheet_given = false;  // --sheet was on the command line (it excludes --sheets)
  std::string sheets;        // --sheets: a stock list (parse_stock)
  bool sheets_given = false;
  bool group_steps = false;
  double margin_mm = 5;
  double spacing_mm = 2;
  std::string rotations = "4";
  bool grain_lock = false;
  bool no_holes = false;
  double kerf_mm = 0;
  double flare_mm = 0;
  bool no_labels = false;
  double label_height_mm = 6;
  bool fit_test = false;
  std::string print;
  double nest_time_s = 5;
  long nest_evaluations = 0;  ///< 0: the layout's default budget
  unsigned seed = 1;
};

void add_layout_options(CLI::App& cmd, LayoutArgs& a);
/// Throws Error(usage) for a bad sheet or stock list (or both --sheet and --sheets), rotation
/// list or print paper.
layout::LayoutOptions layout_options(const LayoutArgs& a);

/// Lays the design out and writes the job folder `dir` (as `crdbrd layout`); prints the summary
/// unless quiet, and a warning for labels left out. Returns the summary.
layout::LayoutSummary lay_out(const Design& design, const layout::LayoutOptions& options, const std::string& dir, bool quiet);

}  // namespace crdbrd::cli
