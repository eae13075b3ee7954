/// \file bench_nesting.cpp
/// crdbrd's nester (layout/nest.hpp) against libnest2d and the published best, checked by the
/// independent nesting check (tests/nesting/nesting_check.hpp). Not a test: it prints, it asserts
/// nothing.
///
///   1. Strip packing, ESICUP instances (tests/data/esicup): nest_strip with the given budget;
///      density = total true part area / (length x strip height). libnest2d runs in the same
///      program (bench_libnest2d.cpp, convex hulls, best of its configurations); "best" is the
///      strongest published figure (sparrow, best ever; tests/data/esicup/README.md).
///   2. Sheets: the planner designs of the benchmark meshes (pieces' outlines and holes,
///      rotations 0/90/180/270) onto 600 x 400 mm sheets, margin 5 mm, spacing 2 mm: sheets used
///      and utilisation (parts' area / used sheets' area), next to libnest2d's sheet count on the
///      convex hulls of the same pieces. A last row nests all the designs' pieces together.
///
/// Usage: crdbrd_bench_nesting [--time S] [--threads N] [--esicup DIR] [--only NAME]... [--sheet WxH]
///                             [--no-strip] [--no-sheets] [--libnest2d-only] [--simplify MM]
///                             [--design FILE]... [--seed N] [--evaluations N] [--svg DIR]
///   --time S     nester budget per instance / tile set, seconds (default 60)
///   --threads N  nester threads (default 2)
///   --only NAME  run only these ESICUP instances
///   --seed N     the nester's seed (default 1)
///   --evaluations N  the nester's evaluation budget (layouts decoded and overlap moves): with a
///                long --time, a deterministic run whose time measures speed alone
///   --simplify MM  nest the pieces' outlines simplified by MM (Douglas-Peucker; default 0: as
///                planned)
///   --libnest2d-only  skip crdbrd's nester (baseline figures only)
///   --svg DIR    write each strip layout to DIR/NAME-seedN.svg (the cut files' sheet SVG, true scale)
///   --design F   design files (crdbrd plan's JSON) for the sheet part; default: the meshes
///                bunny00, elephant, armadillo, camel, cow planned here at grid 8, 200 mm, 3 mm
#define CRDBRD_LIBNEST2D_NO_MAIN
#include "bench_libnest2d.cpp"  // the libnest2d baseline (crdbrd::ln2d), same program

#include <cstring>
#include <fstream>
#include <map>
#include <optional>
#include <regex>

#include "crdbrd/layout/nest.hpp"
#include "crdbrd/layout/render.hpp"
#include "crdbrd/planner/atomic_file.hpp"
#include "crdbrd/planner/design.hpp"
#include "crdbrd/planner/error.hpp"
#include "crdbrd/planner/mesh.hpp"
#include "crdbrd/planner/planner.hpp"
#include "nest_support.hpp"
#include "sheet_cases.hpp"

namespace {

using namespace crdbrd;
using bench::Clock;
using bench::check_word;
using bench::seconds_since;
bool g_skip_crdbrd = false;  ///< --libnest2d-only
unsigned g_seed = 1;         ///< --seed: the nester's seed
long g_evaluations = 1'000'000'000;  ///< --evaluations: the nester's evaluation budget
double g_simplify_mm = 0;    ///< --simplify: Douglas-Peucker tolerance for the pieces' outlines
std::string g_svg_dir;       ///< --svg: write each strip layout there as NAME-seedN.svg

/// Published best densities (percent) from the README's table: | name | parts | rot | best | mean |.
std::map<std::string, std::string> published_best(const std::filesystem::path& dir) {
  std::map<std::string, std::string> out;
  std::ifstream in(dir / "README.md");
  std::string line;
  const std::regex row(R"(^\|\s*(\w+)\s*\|\s*\d+\s*\|[^|]*\|\s*([0-9.]+)\s*%\s*\|)");
  std::smatch m;
  while (std::getline(in, line))
    if (std::regex_search(line, m, row)) out[m[1]] = m[2].str() + " %";
  return out;
}

/// The strip layout as the job's sheet SVG (layout::sheet_svg: true scale, y up): one sheet of
/// the strip's length, outer rings as cut-outer, holes as cut-inner.
std::string strip_svg(const std::vector<layout::NestItem>& items, const layout::StripNestResult& r,
                      const std::string& name, double height_mm) {
  layout::Layout view;
  view.design_name = name;
  layout::Sheet& sheet = view.sheets.emplace_back();
  sheet.width_mm = r.length_mm;
  sheet.height_mm = height_mm;
  for (const layout::NestPlacement& pl : r.placements) {
    const PolygonWithHoles shape = layout::placed(items[std::size_t(pl.item)].shape, pl.placement);
    sheet.paths.push_back({layout::Operation::cut_outer, pl.item, {shape.outer, true}});
    for (const Ring& h : shape.holes) sheet.paths.push_back({layout::Operation::cut_inner, pl.item, {h, true}});
  }
  return layout::sheet_svg(view, 0);
}

void strip_part(const std::filesystem::path& dir, const std::vector<std::string>& only, double budget,
                int threads) {
  const auto best = published_best(dir);
  std::printf("\nStrip packing, ESICUP (crdbrd nest_strip: %.0f s budget, %d threads; libnest2d: "
              "convex hulls, best of %zu configurations)\n",
              budget, threads, ln2d::all_configs().size());
  std::printf("| instance | parts | crdbrd density | time s | evaluations | check | libnest2d density "
              "(config, time s, check) | published best |\n|---|---|---|---|---|---|---|---|\n");
  std::fflush(stdout);
  for (const auto& file : nesting::esicup_files(dir)) {
    const nesting::EsicupInstance inst = nesting::read_esicup(file);
    if (!only.empty() && std::find(only.begin(), only.end(), inst.name) == only.end()) continue;
    const std::vector<layout::NestItem> items = nesting::esicup_nest_items(inst);
    layout::NestOptions o;
    o.time_limit_s = budget;
    o.max_evaluations = g_evaluations;
    o.threads = threads;
    o.seed = g_seed;
    std::string density = "-", evals = "-", check = "-";
    double t = 0;
    const auto t0 = Clock::now();
    if (!g_skip_crdbrd) try {
      const layout::StripNestResult r = layout::nest_strip(items, inst.strip_height, o);
      t = seconds_since(t0);
      if (!g_svg_dir.empty())
        write_file_atomically(g_svg_dir + "/" + inst.name + "-seed" + std::to_string(g_seed) + ".svg",
                              strip_svg(items, r, inst.name, inst.strip_height));
      const nesting::CheckReport rep = nesting::check_strip(items, r, inst.strip_height, o);
      char buf[64];
      std::snprintf(buf, sizeof buf, "%.2f %%", 100 * inst.part_area() / (r.length_mm * inst.strip_height));
      density = buf;
      evals = std::to_string(r.evaluations);
      check = check_word(rep);
      if (!rep.ok()) std::fprintf(stderr, "%s: %s\n", inst.name.c_str(), nesting::describe(rep, 5).c_str());
    } catch (const std::exception& e) {
      t = seconds_since(t0);
      check = std::string("error: ") + e.what();
    }
    const ln2d::StripRun ln = ln2d::best_strip(inst);
    const auto b = best.find(inst.name);
    std::printf("| %s | %d | %s | %.1f | %s | %s | %.2f %% (%s, %.2f, %s) | %s |\n", inst.name.c_str(),
                inst.part_count(), density.c_str(), t, evals.c_str(), check.c_str(), 100 * ln.density,
                ln.config.c_str(), ln.seconds, ln.valid ? "ok" : "FAILS",
                b == best.end() ? "-" : b->second.c_str());
    std::fflush(stdout);
  }
}

struct TileSet {
  std::string name;
  Design design;
};

double g_sheet_w = 600, g_sheet_h = 400;  // --sheet WxH, mm

void sheet_part(const std::vector<TileSet>& sets, double budget, int threads) {
  const double W = g_sheet_w, H = g_sheet_h, margin = 5, spacing = 2;
  const std::vector<double> rotations = {0, 90, 180, 270};
  char note[64] = "as planned";
  if (g_simplify_mm > 0) std::snprintf(note, sizeof note, "simplified by %g mm", g_simplify_mm);
  const std::string simplify_note = note;
  std::printf("\nSheets %.0f x %.0f mm, margin %.0f, spacing %.0f, rotations 0/90/180/270 (crdbrd "
              "nest_sheets: %.0f s budget, %d threads; libnest2d: convex hulls, fewest sheets of %zu "
              "configurations); outlines %s\n",
              W, H, margin, spacing, budget, threads, ln2d::all_configs().size(),
              simplify_note.c_str());
  std::printf("| design | pieces / vertices | parts' area m2 | crdbrd sheets | utilisation | time s | evaluations | "
              "check | libnest2d sheets (utilisation, config, time s, check) |\n|---|---|---|---|---|---|---|---|---|\n");
  std::fflush(stdout);
  for (const TileSet& set : sets) {
    std::vector<layout::NestItem> items = nesting::design_nest_items(set.design, rotations);
    std::size_t vertices = 0;
    for (auto& it : items) {
      it.shape = nesting::simplified(it.shape, g_simplify_mm);
      vertices += it.shape.outer.size();
      for (const Ring& h : it.shape.holes) vertices += h.size();
    }
    layout::NestOptions o;
    o.time_limit_s = budget;
    o.max_evaluations = g_evaluations;
    o.threads = threads;
    o.seed = g_seed;
    o.margin_mm = margin;
    o.spacing_mm = spacing;
    const bench::HullInput hulls = bench::hull_input(items);
    const double part_area = hulls.total_area_mm2;
    std::string sheets = "-", util = "-", evals = "-", check = "-";
    double t = 0;
    const auto t0 = Clock::now();
    if (!g_skip_crdbrd) try {
      const layout::SheetNestResult r = layout::nest_sheets(items, W, H, o);
      t = seconds_since(t0);
      const nesting::CheckReport rep = nesting::check_sheets(items, r, W, H, o);
      char buf[64];
      std::snprintf(buf, sizeof buf, "%.1f %%", 100 * rep.placed_area_mm2 / (r.sheet_count * W * H));
      sheets = std::to_string(r.sheet_count);
      util = buf;
      evals = std::to_string(r.evaluations);
      check = check_word(rep);
      if (!rep.ok()) std::fprintf(stderr, "%s: %s\n", set.name.c_str(), nesting::describe(rep, 5).c_str());
    } catch (const std::exception& e) {
      t = seconds_since(t0);
      check = std::string("error: ") + e.what();
    }
    const ln2d::SheetRun ln = ln2d::best_sheets(hulls.outers, hulls.areas, W, H, margin, spacing, rotations);
    std::string ln_sheets = std::to_string(ln.sheets);
    if (ln.unplaced > 0) ln_sheets += " (" + std::to_string(ln.unplaced) + " dropped)";
    if (!ln.check.ok())
      std::fprintf(stderr, "%s (libnest2d): %s\n", set.name.c_str(), nesting::describe(ln.check, 5).c_str());
    std::printf("| %s | %zu / %zu | %.3f | %s | %s | %.1f | %s | %s | %s (%.1f %%, %s, %.1f, %s) |\n",
                set.name.c_str(), items.size(), vertices, part_area / 1e6, sheets.c_str(), util.c_str(), t, evals.c_str(), check.c_str(),
                ln_sheets.c_str(), 100 * ln.utilization, ln.config.c_str(), ln.seconds,
                check_word(ln.check).c_str());
    std::fflush(stdout);
  }
}

}  // namespace

int main(int argc, char** argv) {
  double budget = 60;
  int threads = 2;
  std::filesystem::path esicup = CRDBRD_ESICUP_DIR;
  std::vector<std::string> only, design_files;
  bool strip = true, sheets = true;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto next = [&]() -> std::string {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "%s needs a value\n", a.c_str());
        std::exit(2);
      }
      return argv[++i];
    };
    if (a == "--time") budget = std::stod(next());
    else if (a == "--threads") threads = std::stoi(next());
    else if (a == "--esicup") esicup = next();
    else if (a == "--only") only.push_back(next());
    else if (a == "--design") design_files.push_back(next());
    else if (a == "--seed") g_seed = unsigned(std::stoul(next()));
    else if (a == "--evaluations") g_evaluations = std::stol(next());
    else if (a == "--no-strip") strip = false;
    else if (a == "--no-sheets") sheets = false;
    else if (a == "--libnest2d-only") g_skip_crdbrd = true;
    else if (a == "--simplify") g_simplify_mm = std::stod(next());
    else if (a == "--svg") g_svg_dir = next();
    else if (a == "--sheet") {
      const std::string v = next();
      const auto x = v.find('x');
      g_sheet_w = std::stod(v.substr(0, x));
      g_sheet_h = std::stod(v.substr(x + 1));
    }
    else {
      std::fprintf(stderr,
                   "usage: crdbrd_bench_nesting [--time S] [--threads N] [--esicup DIR] [--only NAME]... "
                   "[--no-strip] [--no-sheets] [--libnest2d-only] [--simplify MM] [--sheet WxH] [--design FILE]... [--seed N] [--evaluations N] [--svg DIR]\n");
      return 2;
    }
  }
  try {
    if (strip) strip_part(esicup, only, budget, threads);
    if (sheets) {
      std::vector<TileSet> sets;
      if (!design_files.empty()) {
        for (const auto& f : design_files)
          sets.push_back({std::filesystem::path(f).stem().string(), read_design(f)});
      } else {
        for (const char* mesh : {"bunny00", "elephant", "armadillo", "camel", "cow"}) {
          const auto t0 = Clock::now();
          Design d = bench::plan_test_mesh(mesh, 8, 200, 3);
          std::fprintf(stderr, "planned %s at grid 8: %zu pieces in %.1f s\n", mesh, d.pieces.size(),
                       seconds_since(t0));
          sets.push_back({std::string(mesh) + "_g8", std::move(d)});
        }
      }
      // All designs together: the only set that needs more than one sheet.
      if (sets.size() > 1) {
        TileSet all{"all " + std::to_string(sets.size()), Design{}};
        for (const TileSet& set : sets)
          all.design.pieces.insert(all.design.pieces.end(), set.design.pieces.begin(), set.design.pieces.end());
        sets.push_back(std::move(all));
      }
      sheet_part(sets, budget, threads);
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return 1;
  }
  return 0;
}
