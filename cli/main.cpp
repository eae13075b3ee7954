// crdbrd — plan a slide-together cardboard sculpture from a mesh.
// Errors from the libraries arrive as crdbrd::Error and leave here as a message and an exit code.
#include <CLI/CLI.hpp>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>

#include "crdbrd/planner/design.hpp"
#include "crdbrd/planner/error.hpp"
#include "crdbrd/planner/mesh.hpp"
#include "crdbrd/planner/planner.hpp"
#include "crdbrd/planner/sampling.hpp"

namespace {

using namespace crdbrd;

struct PlanArgs {
  std::string mesh;
  std::string output = "design.json";
  double size_mm = 200;
  double scale = 0;
  std::string grid = "4";
  std::vector<std::string> planes;
  std::string planes_file;
  double gather_mm = 0;
  double thickness_mm = 3;
  double clearance_mm = 0;
  double min_connection_mm = 0;
  int beam = 3;
  std::string clip = "exact";
  bool no_refill = false;
  bool quiet = false;
};

/// A finite number above zero (or at least zero): CLI11's own range validators print the whole
/// double range in their message; this one says what is wanted.
CLI::Validator number_above_zero(bool zero_allowed) {
  const std::string want = zero_allowed ? "zero or a positive number" : "a positive number";
  return CLI::Validator(
      [=](std::string& v) -> std::string {
        double x = NAN;
        try {
          x = std::stod(v);
        } catch (...) {
        }
        const bool ok = std::isfinite(x) && (x > 0 || (zero_allowed && x == 0));
        return ok ? std::string() : "must be " + want + ", got " + v;
      },
      zero_allowed ? "NON-NEGATIVE" : "POSITIVE");
}
CLI::Validator positive() { return number_above_zero(false); }
CLI::Validator non_negative() { return number_above_zero(true); }

void add_plan_options(CLI::App& cmd, PlanArgs& a) {
  cmd.add_option("mesh", a.mesh, "Closed triangle mesh: OFF, STL (ASCII/binary), OBJ or PLY")
      ->default_str(CRDBRD_DEFAULT_MESH);
  cmd.add_option("-o,--output", a.output, "Design file to write (JSON, written atomically)")->capture_default_str();
  auto* size = cmd.add_option("--size", a.size_mm, "Scale so the largest bounding-box side is MM millimetres")
                   ->capture_default_str()->check(positive());
  cmd.add_option("--scale", a.scale, "Multiply the mesh coordinates by F instead of --size (file units -> mm)")
      ->excludes(size)->check(positive());
  cmd.add_option("--grid", a.grid, "Axis-aligned planes per axis: N or NxMxK (§6.1); 0 for none")->capture_default_str();
  cmd.add_option("--plane", a.planes, "A manual plane nx,ny,nz,d (mm, design coordinates: centred mesh); repeatable");
  cmd.add_option("--planes-file", a.planes_file, "File of manual planes, one 'nx,ny,nz,d' per line");
  cmd.add_option("--gather", a.gather_mm, "Project the surface within MM of each plane into its slice (§4.4)")
      ->check(non_negative());
  cmd.add_option("--thickness", a.thickness_mm, "Board thickness in mm")->capture_default_str()->check(positive());
  cmd.add_option("--clearance", a.clearance_mm, "Added to every slit width in mm (negative: press fit)")->capture_default_str();
  cmd.add_option("--min-connection", a.min_connection_mm, "Minimal joint overlap in mm (default 2 x thickness)")
      ->check(non_negative());
  cmd.add_option("--beam", a.beam, "Intermediate models kept by the insertion-order search (§5)")
      ->capture_default_str()->check(CLI::Range(1, 64));
  cmd.add_option("--clip", a.clip, "exact: remove only what the sliding path needs; half-space: the paper's rule")
      ->capture_default_str()->check(CLI::IsMember({"exact", "half-space"}));
  cmd.add_flag("--no-refill", a.no_refill,
               "Do not try what clipping removed from a piece as pieces of their own (§4.2)");
  cmd.add_flag("-q,--quiet", a.quiet, "Print only errors");
}

int run_plan(PlanArgs& a) {
  if (a.mesh.empty()) {
    a.mesh = CRDBRD_DEFAULT_MESH;
    if (!a.quiet) std::cout << "no mesh given: planning the bundled default " << a.mesh << "\n";
  }
  MeshLoadOptions lo;
  if (a.scale > 0) lo.scale = a.scale;
  else lo.size_mm = a.size_mm;
  MeshReport report;
  Mesh mesh = load_mesh(a.mesh, lo, &report);
  for (const auto& w : report.warnings) std::cerr << "crdbrd: warning: " << a.mesh << ": " << w << "\n";

  PlanOptions o;
  o.grid = parse_grid_spec(a.grid);
  for (const auto& p : a.planes) o.manual_planes.push_back(parse_plane(p));
  if (!a.planes_file.empty())
    for (const auto& p : read_planes_file(a.planes_file)) o.manual_planes.push_back(p);
  o.gather_mm = a.gather_mm;
  o.thickness_mm = a.thickness_mm;
  o.clearance_mm = a.clearance_mm;
  o.min_connection_mm = a.min_connection_mm;
  o.beam = a.beam;
  o.clip = a.clip == "exact" ? ClipMode::exact : ClipMode::half_space;
  o.refill = !a.no_refill;

  PlanResult r = plan(mesh, o);
  r.design.source.mesh = a.mesh;
  r.design.source.triangles = mesh.triangles.size();
  r.design.source.transform = report.transform;
  write_design(r.design, a.output);
  if (r.design.pieces.size() == 1)
    std::cerr << "crdbrd: warning: only one piece: no other slice could join it (try more planes, a smaller "
                 "--min-connection or a larger --size)\n";
  if (!a.quiet) {
    const BBox3 b = mesh.bounds();
    std::printf("mesh        %s: %zu triangles, %.1f x %.1f x %.1f mm\n", a.mesh.c_str(), mesh.triangles.size(),
                b.size().x, b.size().y, b.size().z);
    std::printf("planes      %zu sampled, %zu candidate polygons\n", r.planes, r.candidates);
    std::printf("pieces      %zu, thickness %.2f mm\n", r.design.pieces.size(), r.design.thickness_mm);
    std::printf("area        %.0f of %.0f mm² inserted (%.1f %%)\n", r.design.inserted_area_mm2,
                r.design.candidate_area_mm2, r.inserted_area_percent());
    std::printf("time        sampling %.3f s, slicing %.3f s, construction %.3f s, total %.3f s\n",
                r.timings.sampling_s, r.timings.slicing_s, r.timings.construction_s, r.timings.total_s);
    std::printf("design      %s\n", a.output.c_str());
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"crdbrd — slide-together cardboard sculptures from 3D meshes"};
  app.set_version_flag("--version", CRDBRD_VERSION);
  app.require_subcommand(1);
  PlanArgs plan_args;
  CLI::App* plan_cmd = app.add_subcommand("plan", "Plan a constructible slice set from a mesh and write the design file");
  add_plan_options(*plan_cmd, plan_args);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int code = app.exit(e);
    return code == 0 ? 0 : static_cast<int>(ExitCode::usage);
  }
  try {
    if (*plan_cmd) return run_plan(plan_args);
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
