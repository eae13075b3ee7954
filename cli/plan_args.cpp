// The plan and layout options of the commands (plan_args.hpp).
#include "plan_args.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <iostream>

#include "crdbrd/layout/job.hpp"
#include "crdbrd/layout/render.hpp"
#include "crdbrd/layout/sheet.hpp"
#include "crdbrd/planner/error.hpp"
#include "crdbrd/planner/sampling.hpp"

namespace crdbrd::cli {

namespace {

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

std::string format(const char* f, double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, f, v);
  return buf;
}

/// "3 of A4 (297 x 210 mm), lower bound 3" for sheets of one kind; for mixed stock (or a choice
/// of stock) the area too: "3 (2 x 600x400, 1 x A4) = 0.54 m², lower bound 2 sheets / 0.41 m²".
std::string sheets_text(const layout::LayoutSummary& s, const layout::LayoutOptions& o) {
  std::string out = std::to_string(s.sheets);
  const bool one_kind = s.stock_used.size() == 1 && !s.stock_used.front().remnant;
  if (one_kind) {
    const layout::StockUse& u = s.stock_used.front();
    out += " of " + u.name + " (" + format("%.0f", u.width_mm) + " x " + format("%.0f", u.height_mm) + " mm)";
  } else {
    std::string kinds;
    for (const layout::StockUse& u : s.stock_used)
      kinds += (kinds.empty() ? "" : ", ") + std::to_string(u.sheets) + " x " + u.name;
    out += " (" + kinds + ") = " + format("%.3g", s.sheets_area_mm2 / 1e6) + " m²";
  }
  out += ", lower bound " + std::to_string(s.lower_bound_sheets);
  if (!one_kind || o.stock.size() > 1)
    out += " sheet" + std::string(s.lower_bound_sheets == 1 ? "" : "s") + " / " +
           format("%.3g", s.lower_bound_area_mm2 / 1e6) + " m²";
  return out;
}

}  // namespace

CLI::Validator positive() { return number_above_zero(false); }
CLI::Validator non_negative() { return number_above_zero(true); }

void add_plan_options(CLI::App& cmd, PlanArgs& a, bool design_output) {
  cmd.add_option("mesh", a.mesh, "Closed triangle mesh: OFF, STL (ASCII/binary), OBJ, PLY or 3MF")
      ->default_str(CRDBRD_DEFAULT_MESH);
  if (design_output)
    cmd.add_option("-o,--output", a.output, "Design file to write (JSON, written atomically)")->capture_default_str();
  auto* size = cmd.add_option("--size", a.size_mm, "Scale so the largest bounding-box side is MM millimetres")
                   ->capture_default_str()->check(positive());
  cmd.add_option("--scale", a.scale, "Multiply the mesh coordinates by F instead of --size (file units -> mm)")
      ->excludes(size)->check(positive());
  auto* grid = cmd.add_option("--grid", a.grid, "Axis-aligned planes per axis: N or NxMxK (§6.1); 0 for none")
                   ->capture_default_str();
  cmd.add_option("--planes", a.plane_spec,
                 "Plane sampling: quality:N (N skeleton planes by plane quality, §6.2), grid:N|NxMxK, or "
                 "both joined by '+', e.g. quality:6+grid:4 (instead of --grid)")
      ->excludes(grid);
  cmd.add_option("--quality-normals", a.quality_normals, "Plane quality: normal directions sampled on the sphere")
      ->capture_default_str()->check(CLI::Range(2, 200000));
  cmd.add_option("--quality-offsets", a.quality_offsets, "Plane quality: offsets per direction")
      ->capture_default_str()->check(CLI::Range(1, 10000));
  cmd.add_option("--quality-resolution", a.quality_resolution,
                 "Plane quality: image pixels across the bounding sphere per direction")
      ->capture_default_str()->check(CLI::Range(8, 1024));
  cmd.add_option("--plane", a.planes, "A manual plane nx,ny,nz,d (mm, design coordinates: centred mesh); repeatable");
  cmd.add_option("--planes-file", a.planes_file, "File of manual planes, one 'nx,ny,nz,d' per line");
  cmd.add_option("--first-plane", a.first_plane,
                 "The N-th manual plane (--plane, then --planes-file order) gives the first piece: its largest "
                 "slice, always inserted")
      ->check(CLI::PositiveNumber);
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
  cmd.add_option("--time-limit", a.time_limit_s,
                 "Stop planning after S seconds (wall clock), in whichever stage, with exit code 14")
      ->check(positive());
  cmd.add_flag("--allow-self-intersections", a.allow_self_intersections,
               "Plan even a crumpled surface (crossing itself on 5 % or more of its triangles; refused by "
               "default), with a warning; a few local self-intersections are planned with a warning anyway");
  cmd.add_flag("-q,--quiet", a.quiet, "Print only errors");
}

Mesh load_plan_mesh(PlanArgs& a, MeshReport& report) {
  if (a.mesh.empty()) {
    a.mesh = CRDBRD_DEFAULT_MESH;
    if (!a.quiet) std::cout << "no mesh given: planning the bundled default " << a.mesh << "\n";
  }
  MeshLoadOptions lo;
  if (a.scale > 0) lo.scale = a.scale;
  else lo.size_mm = a.size_mm;
  lo.allow_self_intersections = a.allow_self_intersections;
  Mesh mesh = load_mesh(a.mesh, lo, &report);
  for (const auto& w : report.warnings) std::cerr << "crdbrd: warning: " << a.mesh << ": " << w << "\n";
  return mesh;
}

PlanOptions plan_options(const PlanArgs& a) {
  PlanOptions o;
  if (!a.plane_spec.empty()) {
    const PlaneSpec spec = parse_plane_spec(a.plane_spec);
    o.grid = spec.grid;
    o.quality_planes = spec.quality;
  } else {
    o.grid = parse_grid_spec(a.grid);
  }
  o.quality.normals = a.quality_normals;
  o.quality.offsets = a.quality_offsets;
  o.quality.resolution = a.quality_resolution;
  for (const auto& p : a.planes) o.manual_planes.push_back(parse_plane(p));
  if (!a.planes_file.empty())
    for (const auto& p : read_planes_file(a.planes_file)) o.manual_planes.push_back(p);
  o.first_plane = a.first_plane - 1;
  o.gather_mm = a.gather_mm;
  o.thickness_mm = a.thickness_mm;
  o.clearance_mm = a.clearance_mm;
  o.min_connection_mm = a.min_connection_mm;
  o.beam = a.beam;
  o.clip = a.clip == "exact" ? ClipMode::exact : ClipMode::half_space;
  o.refill = !a.no_refill;
  return o;
}

void add_layout_options(CLI::App& cmd, LayoutArgs& a) {
  std::string presets;
  for (const auto& p : layout::sheet_presets()) presets += (presets.empty() ? "" : ", ") + p.name;
  cmd.add_option("-o,--output", a.output, "Job folder to write (created if missing)")->capture_default_str();
  cmd.add_option("--sheet", a.sheet, "Sheet size WxH in mm (or WxHin), or a preset: " + presets)
      ->capture_default_str()
      ->each([&a](const std::string&) { a.sheet_given = true; });
  cmd.add_option("--sheets", a.sheets,
                 "Stock to use instead of --sheet: sizes with optional counts and remnant files (the SVG or DXF "
                 "of an offcut), comma-separated, e.g. 600x400*2,A4*10,offcut.svg (no count: as many as needed); "
                 "the sheets that use the least board area are chosen")
      ->each([&a](const std::string&) { a.sheets_given = true; });
  cmd.add_flag("--group-steps", a.group_steps,
               "Keep the parts of one assembly step on few sheets, when that costs no sheet");
  cmd.add_option("--margin", a.margin_mm, "Distance of every part from the sheet's edge, mm")
      ->capture_default_str()->check(non_negative());
  cmd.add_option("--spacing", a.spacing_mm, "Distance between parts, mm")->capture_default_str()->check(non_negative());
  cmd.add_option("--rotations", a.rotations,
                 "Part rotations: N steps over 360 degrees, a list of degrees (0,90), or free (every 10 degrees)")
      ->capture_default_str();
  cmd.add_flag("--grain-lock", a.grain_lock, "Keep the sheet's grain direction: rotate parts by 0 or 180 degrees only");
  cmd.add_flag("--no-holes", a.no_holes, "Do not nest small parts inside the holes of larger ones");
  cmd.add_option("--kerf", a.kerf_mm, "Kerf compensation, mm: contours grow and slits shrink by kerf/2 (off by default)")
      ->capture_default_str()->check(non_negative());
  cmd.add_option("--flare", a.flare_mm, "Chamfer of this size, mm, at slit mouths so boards slide in easily")
      ->capture_default_str()->check(non_negative());
  cmd.add_flag("--no-labels", a.no_labels, "Do not score part ids, assembly steps and slit partners");
  cmd.add_option("--label-height", a.label_height_mm, "Largest label capital height, mm")
      ->capture_default_str()->check(positive());
  cmd.add_flag("--fit-test", a.fit_test, "Add a slit fit-test coupon and a 100 mm calibration bar to the first sheet");
  cmd.add_option("--print", a.print,
                 "Also write print-PAPER.pdf: every sheet at 1:1 tiled onto A4, Letter or A3 pages (overlap, "
                 "crop and registration marks, a 100 mm check square per page) for a home printer");
  cmd.add_option("--nest-time", a.nest_time_s, "Time for the nesting search, seconds")
      ->capture_default_str()->check(positive());
  cmd.add_option("--nest-evaluations", a.nest_evaluations,
                 "Stop the nesting search after N layouts and moves (with a long --nest-time, the same layout on any machine)")
      ->check(CLI::PositiveNumber);
  cmd.add_option("--seed", a.seed, "Seed of the nesting search")->capture_default_str();
}

layout::LayoutOptions layout_options(const LayoutArgs& a) {
  layout::LayoutOptions o;
  if (a.sheets_given && a.sheet_given)
    throw Error(ExitCode::usage, "--sheet " + a.sheet + " and --sheets " + a.sheets +
                                     ": give one of them; --sheets takes the sizes with counts (e.g. --sheets " +
                                     a.sheet + " for as many as needed, " + a.sheet + "*3 for three)");
  if (a.sheets_given || !a.sheets.empty()) o.stock = layout::parse_stock(a.sheets);
  else o.sheet = layout::parse_sheet_size(a.sheet);
  o.group_steps = a.group_steps;
  o.margin_mm = a.margin_mm;
  o.spacing_mm = a.spacing_mm;
  o.rotations_deg = layout::parse_rotations(a.rotations, a.grain_lock);
  o.nest_in_holes = !a.no_holes;
  o.tile.kerf_mm = a.kerf_mm;
  o.tile.flare_mm = a.flare_mm;
  o.tile.labels = !a.no_labels;
  o.tile.label_height_mm = a.label_height_mm;
  o.tile.min_label_height_mm = std::min(o.tile.min_label_height_mm, a.label_height_mm);
  o.fit_test = a.fit_test;
  if (!a.print.empty()) {
    try {
      o.print_paper = layout::print_paper(a.print).name;
    } catch (const Error& e) {
      throw Error(ExitCode::usage, std::string("--print: ") + e.what());
    }
  }
  o.time_limit_s = a.nest_time_s;
  if (a.nest_evaluations > 0) o.max_evaluations = a.nest_evaluations;
  o.seed = a.seed;
  return o;
}

layout::LayoutSummary lay_out(const Design& design, const layout::LayoutOptions& options, const std::string& dir,
                              bool quiet) {
  const layout::Layout lay = layout::make_layout(design, options);
  layout::write_job(lay, design, dir);
  const layout::LayoutSummary s = layout::summarize(lay);
  if (s.labels_left_out > 0)
    std::cerr << "crdbrd: warning: " << s.labels_left_out
              << " label(s) found no room inside their part and were left out (try a smaller --label-height)\n";
  if (quiet) return s;
  std::printf("sheets      %s, %d parts, utilization %.1f %%\n", sheets_text(s, options).c_str(), s.parts,
              s.utilization_percent);
  if (s.offcut.sheet >= 0)
    std::printf("offcut      %.0f x %.0f mm left on sheet %d\n", s.offcut.width_mm, s.offcut.height_mm,
                s.offcut.sheet + 1);
  std::printf("paths       cut %.2f m, score %.2f m\n", s.cut_length_mm / 1000, s.score_length_mm / 1000);
  std::printf("nesting     %.2f s, %ld layouts tried\n", lay.nest_seconds, lay.nest_evaluations);
  std::printf("job         %s/ (layout.json, sheet-N.svg/.dxf/.png, leftover-N.svg, preview.pdf, %ssummary.json)\n", dir.c_str(),
              options.print_paper.empty() ? "" : ("print-" + options.print_paper + ".pdf, ").c_str());
  return s;
}

}  // namespace crdbrd::cli
