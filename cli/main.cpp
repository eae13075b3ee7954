// crdbrd — plan a slide-together cardboard sculpture from a mesh.
// Errors from the libraries arrive as crdbrd::Error and leave here as a message and an exit code.
#include <CLI/CLI.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <unistd.h>

#include "crdbrd/device/job_program.hpp"
#include "crdbrd/device/profile.hpp"
#include "crdbrd/layout/job.hpp"
#include "crdbrd/layout/layout.hpp"
#include "crdbrd/layout/render.hpp"
#include "crdbrd/layout/sheet.hpp"
#include "crdbrd/planner/design.hpp"
#include "crdbrd/planner/error.hpp"
#include "crdbrd/planner/mesh.hpp"
#include "crdbrd/planner/planner.hpp"
#include "crdbrd/planner/sampling.hpp"
#include "crdbrd/station/worker.hpp"
#include "cut.hpp"
#include "edit_cmd.hpp"
#include "machine_cmd.hpp"
#include "plan_args.hpp"
#include "render.hpp"
#include "simulate.hpp"
#include "station_cmd.hpp"

namespace {

using namespace crdbrd;
using cli::LayoutArgs;
using cli::PlanArgs;

/// Plans the mesh; writes the design file when `design_path` is not empty.
Design plan_design(PlanArgs& a, const std::string& design_path) {
  MeshReport report;
  Mesh mesh = cli::load_plan_mesh(a, report);
  PlanOptions o = cli::plan_options(a);

  // On a terminal, the stage and how far it is (plane quality takes seconds on large meshes).
  const bool tty = !a.quiet && ::isatty(STDERR_FILENO);
  if (tty)
    o.progress = [](const std::string& stage, double f) {
      std::fprintf(stderr, "\rplanning: %s %3.0f %%   ", stage.c_str(), 100 * f);
      return true;
    };
  if (a.time_limit_s > 0) o.budget = Budget(a.time_limit_s, "--time-limit");
  PlanResult r = [&] {
    try {
      return plan(mesh, o);
    } catch (const Error&) {
      if (tty) std::fprintf(stderr, "\r%60s\r", "");  // the progress line, before the message
      throw;
    }
  }();
  if (tty) std::fprintf(stderr, "\r%60s\r", "");
  r.design.source.mesh = a.mesh;
  r.design.source.triangles = mesh.triangles.size();
  r.design.source.transform = report.transform;
  if (!design_path.empty()) write_design(r.design, design_path);
  if (r.design.pieces.size() == 1)
    std::cerr << "crdbrd: warning: only one piece: no other slice could join it (try more planes, a smaller "
                 "--min-connection or a larger --size)\n";
  if (!a.quiet) {
    const BBox3 b = mesh.bounds();
    std::printf("mesh        %s: %zu triangles, %.1f x %.1f x %.1f mm\n", a.mesh.c_str(), mesh.triangles.size(),
                b.size().x, b.size().y, b.size().z);
    if (o.quality_planes > 0)
      std::printf("quality     %zu skeleton planes from %zu candidates (%.1f s, %.0f candidates/s)\n",
                  r.quality.planes.size(), r.quality.candidates, r.quality.total_s, r.quality.candidates_per_s());
    std::printf("planes      %zu sampled, %zu candidate polygons\n", r.planes, r.candidates);
    std::printf("pieces      %zu, thickness %.2f mm\n", r.design.pieces.size(), r.design.thickness_mm);
    std::printf("area        %.0f of %.0f mm² inserted (%.1f %%)\n", r.design.inserted_area_mm2,
                r.design.candidate_area_mm2, r.inserted_area_percent());
    std::printf("time        sampling %.3f s, slicing %.3f s, construction %.3f s, total %.3f s\n",
                r.timings.sampling_s, r.timings.slicing_s, r.timings.construction_s, r.timings.total_s);
    if (!design_path.empty()) std::printf("design      %s\n", design_path.c_str());
  }
  return std::move(r.design);
}

int run_plan(PlanArgs& a) {
  plan_design(a, a.output);
  return 0;
}

int run_layout(const LayoutArgs& a, bool quiet) {
  const layout::LayoutOptions options = cli::layout_options(a);  // option errors before any work
  const Design design = read_design(a.design);
  cli::lay_out(design, options, a.output, quiet);
  return 0;
}

int run_make(PlanArgs& p, const LayoutArgs& a, cli::CutArgs& cut) {
  const layout::LayoutOptions options = cli::layout_options(a);
  // The profile is checked before the planning, so a typo does not cost the wait.
  if (!cut.cut.profile.empty()) device::find_profile(cut.cut.profile);
  const Design design = plan_design(p, "");
  cli::lay_out(design, options, a.output, p.quiet);
  if (cut.cut.device_uri.empty() && !cut.cut.dry_run) return 0;
  // --device / --dry-run: program every sheet and cut them, one after the other.
  device::ProgramOptions po;
  const std::string profile_name = !cut.cut.profile.empty() ? cut.cut.profile
                                   : cut.cut.device_uri.rfind("hpgl", 0) == 0 || cut.cut.device_uri == "sim:hpgl"
                                       ? "hpgl-vinyl-600"
                                       : "grbl-diode-400";
  const auto infos = device::write_job_programs(a.output, device::find_profile(profile_name), po);
  cut.cut.job_dir = a.output;
  cut.cut.profile = profile_name;
  for (const auto& i : infos) {
    cut.cut.sheet = i.sheet;
    const int code = cli::run_cut_command(cut);
    if (code != 0) return code;
  }
  return 0;
}

struct ProgramArgs {
  std::string job;
  std::string profile = "grbl-diode-400";
  int sheet = 0;
  std::vector<double> offset_mm{0, 0};
  bool keep_order = false;
  bool merge_shared = false;
  double blade_offset_mm = -1;  // < 0: the profile's
  double overcut_mm = -1;
  bool quiet = false;
};

std::string duration(double s) {
  char buf[64];
  const long t = std::lround(s);
  if (t >= 3600) std::snprintf(buf, sizeof buf, "%ld h %02ld min", t / 3600, (t / 60) % 60);
  else std::snprintf(buf, sizeof buf, "%ld min %02ld s", t / 60, t % 60);
  return buf;
}

int run_program(const ProgramArgs& a) {
  device::MachineProfile profile = device::find_profile(a.profile);
  if (a.blade_offset_mm >= 0 || a.overcut_mm >= 0) {
    if (device::is_laser(profile.kind))
      throw Error(ExitCode::usage, "--blade-offset and --overcut are for cut plotters; profile " + profile.name +
                                       " is a " + device::machine_kind_name(profile.kind));
    if (a.blade_offset_mm >= 0) profile.blade_offset_mm = a.blade_offset_mm;
    if (a.overcut_mm >= 0) profile.overcut_mm = a.overcut_mm;
  }
  device::ProgramOptions o;
  o.sheet_offset_mm = {a.offset_mm.at(0), a.offset_mm.at(1)};
  o.toolpath.optimize = !a.keep_order;
  o.toolpath.merge_shared_edges = a.merge_shared;
  const auto infos = device::write_job_programs(a.job, profile, o, a.sheet);
  for (const auto& i : infos)
    for (const auto& w : i.warnings) std::cerr << "crdbrd: warning: sheet " << i.sheet << ": " << w << "\n";
  if (a.quiet) return 0;
  double total = 0;
  std::printf("profile     %s (%s, %.0f x %.0f mm bed)\n", profile.name.c_str(), device::machine_kind_name(profile.kind),
              profile.bed_width_mm, profile.bed_height_mm);
  for (const auto& i : infos) {
    std::printf("sheet %-5d %s: about %s, cut %.2f m, travel %.2f m (layout order %.2f m), %zu lines\n", i.sheet,
                i.file.c_str(), duration(i.estimated_s).c_str(), i.cut_mm / 1000, i.travel_mm / 1000,
                i.naive_travel_mm / 1000, i.lines);
    total += i.estimated_s;
  }
  std::printf("total       about %s for %zu sheet(s)\n", duration(total).c_str(), infos.size());
  std::printf("job         %s/ (program.json, profile.json)\n", a.job.c_str());
  return 0;
}

int run_profiles(const std::string& show) {
  if (!show.empty()) {
    std::cout << device::profile_to_json(device::find_profile(show));
    return 0;
  }
  int width = 0;
  for (const auto& p : device::builtin_profiles()) width = std::max(width, static_cast<int>(p.name.size()));
  for (const auto& p : device::builtin_profiles())
    std::printf("%-*s %-14s %5.0f x %-5.0f mm  %s\n", width, p.name.c_str(), device::machine_kind_name(p.kind),
                p.bed_width_mm, p.bed_height_mm, p.description.c_str());
  std::printf("\nA profile file (JSON, docs/machine-profiles.md) works wherever a name does: "
              "`crdbrd profiles --show NAME > mine.json`, edit, then --profile mine.json\n");
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"crdbrd — slide-together cardboard sculptures from 3D meshes"};
  app.set_version_flag("--version", CRDBRD_VERSION);
  app.require_subcommand(1);
  PlanArgs plan_args;
  CLI::App* plan_cmd = app.add_subcommand("plan", "Plan a constructible slice set from a mesh and write the design file");
  cli::add_plan_options(*plan_cmd, plan_args, true);

  LayoutArgs layout_args;
  bool layout_quiet = false;
  CLI::App* layout_cmd = app.add_subcommand("layout", "Lay a design out on sheets and write the job folder");
  layout_cmd->add_option("design", layout_args.design, "Design file written by crdbrd plan")->required();
  cli::add_layout_options(*layout_cmd, layout_args);
  layout_cmd->add_flag("-q,--quiet", layout_quiet, "Print only errors");

  PlanArgs make_plan_args;
  LayoutArgs make_layout_args;
  CLI::App* make_cmd = app.add_subcommand("make", "Plan a mesh and lay it out in one go: the job folder");
  cli::add_plan_options(*make_cmd, make_plan_args, false);
  cli::add_layout_options(*make_cmd, make_layout_args);
  cli::CutArgs make_cut_args;
  make_cmd->add_option("--device", make_cut_args.cut.device_uri, "Then cut every sheet on this machine (see crdbrd cut)");
  make_cmd->add_option("--profile", make_cut_args.cut.profile, "Machine profile for --device / --dry-run");
  make_cmd->add_flag("--dry-run", make_cut_args.cut.dry_run, "Then cut every sheet on a simulator of the machine");
  make_cmd->add_option("--time-scale", make_cut_args.cut.sim_time_scale, "Simulated devices: motion this many times faster")
      ->check(CLI::Range(0.001, 1e7));
  ProgramArgs program_args;
  CLI::App* program_cmd =
      app.add_subcommand("program", "Write a machine program per sheet of a job folder (G-code or HPGL)");
  program_cmd->add_option("job", program_args.job, "Job folder written by crdbrd layout or crdbrd make")->required();
  program_cmd->add_option("--profile", program_args.profile, "Machine profile: a built-in name or a profile file")
      ->capture_default_str();
  program_cmd->add_option("--sheet", program_args.sheet, "Only this sheet (1-based)")->check(CLI::PositiveNumber);
  program_cmd->add_option("--offset", program_args.offset_mm,
                          "Where the sheet lies: X,Y mm from the machine's origin corner")
      ->delimiter(',')->expected(2);
  program_cmd->add_flag("--keep-order", program_args.keep_order,
                        "Cut in the layout's order (still insides first) instead of minimizing travel");
  program_cmd->add_flag("--merge-shared", program_args.merge_shared,
                        "Cut edges shared by touching parts once (parts laid out with --spacing 0)");
  program_cmd->add_option("--blade-offset", program_args.blade_offset_mm,
                          "Cut plotters: drag-knife blade offset in mm (0: no compensation; default: the profile's)")
      ->check(CLI::Range(0.0, 5.0));
  program_cmd->add_option("--overcut", program_args.overcut_mm,
                          "Cut plotters: run closed contours on past their start by this many mm (default: the profile's)")
      ->check(CLI::Range(0.0, 20.0));
  program_cmd->add_flag("-q,--quiet", program_args.quiet, "Print only errors");

  std::string profiles_show;
  CLI::App* profiles_cmd = app.add_subcommand("profiles", "List the built-in machine profiles");
  profiles_cmd->add_option("--show", profiles_show, "Print this profile as a profile file (JSON)");
  cli::CutArgs cut_args, frame_args;
  CLI::App* cut_cmd = cli::add_cut_command(app, cut_args);
  CLI::App* frame_cmd = cli::add_frame_command(app, frame_args);
  cli::DevicesArgs devices_args;
  CLI::App* devices_cmd = cli::add_devices_command(app, devices_args);
  cli::MachineCommandArgs unlock_args, home_args;
  CLI::App* unlock_cmd = cli::add_unlock_command(app, unlock_args);
  CLI::App* home_cmd = cli::add_home_command(app, home_args);
  cli::SimulateArgs simulate_args;
  CLI::App* simulate_cmd = cli::add_simulate_command(app, simulate_args);
  cli::RenderArgs render_args;
  CLI::App* render_cmd = cli::add_render_command(app, render_args);
  cli::EditArgs edit_args;
  CLI::App* edit_cmd = cli::add_edit_command(app, edit_args);
  std::string station_config;
  CLI::App* station_cmd = cli::add_station_command(app, station_config);
  cli::StationClientArgs submit_args, queue_args;
  CLI::App* submit_cmd = cli::add_submit_command(app, submit_args);
  CLI::App* queue_cmd = cli::add_queue_command(app, queue_args);
  // The station's planning worker (one process per job, crdbrd/station/worker.hpp): started by
  // `crdbrd station` itself, so not listed in --help (an empty group hides it).
  long worker_station_pid = 0;
  CLI::App* worker_cmd = app.add_subcommand("station-worker", "The station's planning worker (started by the station)");
  worker_cmd->group("");
  worker_cmd->add_option("--station-pid", worker_station_pid, "The station's process id")->required();
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int code = app.exit(e);
    return code == 0 ? 0 : static_cast<int>(ExitCode::usage);
  }
  try {
    if (*plan_cmd) return run_plan(plan_args);
    if (*layout_cmd) return run_layout(layout_args, layout_quiet);
    if (*make_cmd) return run_make(make_plan_args, make_layout_args, make_cut_args);
    if (*cut_cmd) return cli::run_cut_command(cut_args);
    if (*frame_cmd) return cli::run_cut_command(frame_args);
    if (*devices_cmd) return cli::run_devices(devices_args);
    if (*unlock_cmd) return cli::run_machine_command(unlock_args);
    if (*home_cmd) return cli::run_machine_command(home_args);
    if (*program_cmd) return run_program(program_args);
    if (*profiles_cmd) return run_profiles(profiles_show);
    if (*simulate_cmd) return cli::run_simulate(simulate_args);
    if (*render_cmd) return cli::run_render(render_args);
    if (*edit_cmd) return cli::run_edit(edit_args);
    if (*station_cmd) return cli::run_station(station_config);
    if (*submit_cmd) return cli::run_submit(submit_args);
    if (*queue_cmd) return cli::run_queue(queue_args);
    if (*worker_cmd) return station::run_station_worker(worker_station_pid);
  } catch (const Error& e) {
    std::cerr << "crdbrd: error: " << e.what() << "\n";
    return e.exit_code();
  } catch (const std::bad_alloc&) {
    std::cerr << "crdbrd: error: out of memory; try fewer planes or a smaller mesh\n";
    return 1;
  } catch (const std::exception& e) {
    std::cerr << "crdbrd: internal error: " << e.what() << " (please report this with the input file)\n";
    return 1;
  }
  return 0;
}
