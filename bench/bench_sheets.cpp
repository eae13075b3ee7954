/// \file bench_sheets.cpp
/// Fewest sheets (issue 20): crdbrd's sheet nester (layout::nest_stock) on the tile sets of ten
/// CGAL meshes at grids 4, 8 and 12, onto A4, A3, 600 x 400 mm and 12 x 24 in sheets, against
/// the lower bound, the 85 % density bound and libnest2d (bench_libnest2d.cpp, same program), every
/// crdbrd layout judged by the independent nesting check (tests/nesting/nesting_check.hpp). Not a
/// test: it prints, it asserts nothing.
///
/// Tile sets: `crdbrd plan MESH --size 200 --thickness 3 --grid G` (`crdbrd plan`'s default size,
/// --size MM to change it; a case whose pieces do not fit its sheet says so) (200 mm keeps every piece
/// within an A4 sheet's 287 x 200 mm usable area), planned in-process once and cached as design
/// JSON in --design-dir. Items exactly as `crdbrd layout` makes them (layout.cpp make_layout):
/// layout::make_tiles with the default TileOptions, NestItem{tile.cut, rotations}, margin,
/// spacing, rotations, holes and budget from a default LayoutOptions.
///
/// Per case: the parts' area; nest_stock's lower bound; the 85 % bound ceil(area / (0.85 x
/// (W - 2m)(H - 2m))); crdbrd's sheets, its last-sheet offcut and its time; libnest2d's sheets
/// (convex hulls, the fewest over its configurations, preferring layouts that pass the check); the
/// check of crdbrd's layout (per sheet, with the offcut as a keep-out region of the last sheet:
/// no part may overlap it). Then the totals and the goals as counts.
///
/// Usage: crdbrd_bench_sheets [--time S] [--threads N] [--seed N] [--evaluations N]
///                            [--only MESH]... [--grid N]... [--sheet NAME]...
///                            [--design-dir DIR] [--no-libnest2d] [--fresh-libnest2d] [--size MM]
///                            [--libnest2d-default]
///   --libnest2d-default  libnest2d's default configuration only (6x faster; a case whose best of
///                    all configurations is cached uses that)
///   --time S         nest_stock's budget per case (default: LayoutOptions' time_limit_s)
///   --threads N      nester threads (default 2)
///   --seed N         the nester's seed (default: LayoutOptions' seed)
///   --evaluations N  the nester's evaluation budget (default: LayoutOptions' max_evaluations);
///                    with a long --time, a run whose sheets do not depend on the machine
///   --only MESH      these meshes only (default: the ten below)
///   --grid N         these grids only (default 4, 8, 12)
///   --sheet NAME     these sheets only, as `--sheet` takes them (default A4, A3, 600x400, 12x24in)
///   --design-dir DIR the designs' and libnest2d figures' cache (default /tmp/crdbrd_sheet_designs);
///                    delete it after a planner change
///   --no-libnest2d   skip the baseline
///   --fresh-libnest2d  run libnest2d again even where its figures are cached in the design dir
///                    (they do not depend on crdbrd: a re-run of the benchmark reuses them)
#define CRDBRD_LIBNEST2D_NO_MAIN
#include "bench_libnest2d.cpp"  // the libnest2d baseline (crdbrd::ln2d), same program

#include <cstdlib>
#include <cstring>

#include "crdbrd/layout/layout.hpp"
#include "crdbrd/layout/nest.hpp"
#include "crdbrd/layout/sheet.hpp"
#include "crdbrd/layout/tile.hpp"
#include "crdbrd/planner/atomic_file.hpp"
#include "crdbrd/planner/design.hpp"
#include "crdbrd/planner/error.hpp"
#include "nest_support.hpp"
#include "sheet_cases.hpp"

namespace {

using namespace crdbrd;
using bench::Clock;
using bench::seconds_since;

double kSizeMm = 200;  // --size; `crdbrd plan`'s default
constexpr double kThicknessMm = 3;
const std::vector<std::string> kMeshes = {"elephant", "armadillo", "bunny00", "cow", "camel",
                                          "bull", "dino", "man", "triceratops", "cactus"};

/// What `crdbrd layout` uses when given no options.
const layout::LayoutOptions kLayoutDefaults;

struct Settings {
  double time_s = kLayoutDefaults.time_limit_s;
  int threads = 2;
  unsigned seed = kLayoutDefaults.seed;
  long evaluations = kLayoutDefaults.max_evaluations;
  std::vector<std::string> meshes, sheets;
  std::vector<int> grids;
  std::string design_dir = "/tmp/crdbrd_sheet_designs";
  bool libnest2d = true;
  bool fresh_libnest2d = false;
  bool libnest2d_default = false;  // --libnest2d-default: its default configuration only (center, accuracy 0.65)
};

/// The design of MESH at grid G: read from the cache, else planned and written there.
Design tile_set_design(const std::string& mesh, int grid, const std::string& dir) {
  char name[128];
  std::snprintf(name, sizeof name, "%s_g%d_%gmm_%gmm.json", mesh.c_str(), grid, kSizeMm, kThicknessMm);
  const std::filesystem::path file = std::filesystem::path(dir) / name;
  if (std::filesystem::exists(file)) return read_design(file.string());
  const auto t0 = Clock::now();
  Design d = bench::plan_test_mesh(mesh, grid, kSizeMm, kThicknessMm);
  std::filesystem::create_directories(dir);
  write_design(d, file.string());
  std::fprintf(stderr, "planned %s at grid %d: %zu pieces in %.1f s -> %s\n", mesh.c_str(), grid,
               d.pieces.size(), seconds_since(t0), file.string().c_str());
  return d;
}

/// The largest extent of the tiles' cut outlines, mm: the long and the short side of the widest
/// tile's bounding box (rotations 0/90, as crdbrd layout allows by default).
std::pair<double, double> largest_tile(const std::vector<layout::NestItem>& items) {
  double lo = 0, hi = 0;
  for (const auto& it : items) {
    double x0 = 1e300, x1 = -1e300, y0 = 1e300, y1 = -1e300;
    for (const Vec2& p : it.shape.outer) {
      x0 = std::min(x0, p.x), x1 = std::max(x1, p.x);
      y0 = std::min(y0, p.y), y1 = std::max(y1, p.y);
    }
    const double a = std::max(x1 - x0, y1 - y0), b = std::min(x1 - x0, y1 - y0);
    if (a > hi || (a == hi && b > lo)) hi = a, lo = b;
  }
  return {hi, lo};
}

struct Totals {
  int cases = 0, lower = 0, bound85 = 0, crdbrd = 0, libnest2d = 0;
  int over85 = 0, worse = 0, better = 0, compared = 0, failed = 0, errors = 0, ln_invalid = 0;
  double time_s = 0, max_time_s = 0;
  std::string max_time_case;
};

/// The independent check of a nest_stock result: every used sheet its stock's size and keep-out
/// regions; rotations; the sheet list matching the sheets used; then no part over the offcut.
nesting::CheckReport check_stock(const std::vector<layout::NestItem>& items, const layout::StockNestResult& r,
                                 const std::vector<layout::NestBin>& stock, const layout::NestOptions& o) {
  nesting::CheckSpec spec;
  spec.margin_mm = o.margin_mm;
  spec.spacing_mm = o.spacing_mm;
  std::string bad_stock;
  for (int s : r.sheets) {
    if (s < 0 || s >= int(stock.size())) {
      bad_stock = "sheet list names stock " + std::to_string(s) + " of " + std::to_string(stock.size());
      spec.sheets.push_back({});
      continue;
    }
    spec.sheets.push_back({stock[std::size_t(s)].width_mm, stock[std::size_t(s)].height_mm,
                           stock[std::size_t(s)].keep_out});
  }
  const std::vector<PolygonWithHoles> shapes = nesting::shapes_of(items);
  const std::vector<nesting::CheckPlacement> placements = nesting::check_placements(r.placements);
  nesting::CheckReport report = nesting::check_nesting(shapes, placements, spec);
  nesting::check_rotations(items, r.placements, report);
  if (!bad_stock.empty()) report.violations.push_back(bad_stock);
  if (report.sheets_used != int(r.sheets.size()))
    report.violations.push_back("the result lists " + std::to_string(r.sheets.size()) + " sheet(s) but " +
                                std::to_string(report.sheets_used) + " are used");
  const layout::Offcut& c = r.offcut;
  if (c.sheet >= 0 && c.sheet < int(spec.sheets.size()) && c.width_mm > 0 && c.height_mm > 0) {
    // The offcut must be free: as a keep-out region with no margin, no part may overlap it.
    nesting::CheckSpec free = spec;
    free.margin_mm = 0;
    free.spacing_mm = 0;
    free.sheets[std::size_t(c.sheet)].keep_out.push_back(
        {{{c.x_mm, c.y_mm}, {c.x_mm + c.width_mm, c.y_mm}, {c.x_mm + c.width_mm, c.y_mm + c.height_mm},
          {c.x_mm, c.y_mm + c.height_mm}},
         {}});
    const std::string region = "keep-out region " +
                               std::to_string(free.sheets[std::size_t(c.sheet)].keep_out.size() - 1) +
                               " of sheet " + std::to_string(c.sheet);
    for (const std::string& v : nesting::check_nesting(shapes, placements, free).violations)
      if (v.find(region + " ") != std::string::npos) report.violations.push_back("offcut: " + v);
  } else if (c.sheet >= int(spec.sheets.size())) {
    report.violations.push_back("the offcut is on sheet " + std::to_string(c.sheet) + " of " +
                                std::to_string(spec.sheets.size()));
  }
  return report;
}

/// libnest2d's figures for one case (best_sheets over its configurations; seconds: all of them).
struct LibnestFigures {
  int sheets = 0, unplaced = 0;
  bool check_ok = false;
  std::string config;
  double seconds = 0;
};

/// libnest2d's figures, cached next to the designs (it takes minutes on the larger tile sets and
/// does not change with crdbrd): DIR/libnest2d_MESH_gG_SHEET.txt, unless --fresh-libnest2d.
LibnestFigures libnest2d_figures(const std::string& mesh, int grid, const layout::SheetSize& sheet,
                                 const bench::HullInput& hulls, const Settings& st) {
  const layout::LayoutOptions& lo = kLayoutDefaults;
  char name[160];
  std::snprintf(name, sizeof name, "libnest2d_%s_g%d_%gmm_%s_m%g_s%g.txt", mesh.c_str(), grid, kSizeMm,
                sheet.name.c_str(), lo.margin_mm, lo.spacing_mm);
  std::filesystem::path file = std::filesystem::path(st.design_dir) / name;
  const std::filesystem::path default_file = file.string() + ".default";
  LibnestFigures f;
  if (!st.fresh_libnest2d) {
    // The best of all configurations when it was run; with --libnest2d-default, else the default's.
    for (const auto& path : {file, default_file}) {
      if (path == default_file && !st.libnest2d_default) break;
      std::ifstream in(path);
      int ok = 0;
      if (in >> f.sheets >> f.unplaced >> ok >> f.config >> f.seconds) {
        f.check_ok = ok != 0;
        if (path == default_file) f.config += "(default)";
        return f;
      }
    }
  }
  const auto t0 = Clock::now();
  const ln2d::SheetRun ln =
      st.libnest2d_default
          ? ln2d::run_sheets(hulls.outers, hulls.areas, sheet.width_mm, sheet.height_mm, lo.margin_mm,
                             lo.spacing_mm, lo.rotations_deg, ln2d::all_configs().front())
          : ln2d::best_sheets(hulls.outers, hulls.areas, sheet.width_mm, sheet.height_mm, lo.margin_mm,
                              lo.spacing_mm, lo.rotations_deg);
  if (st.libnest2d_default) file = default_file;
  f = {ln.sheets, ln.unplaced, ln.check.ok(), ln.config, seconds_since(t0)};
  if (!ln.check.ok())
    std::fprintf(stderr, "%s grid %d %s (libnest2d): %s\n", mesh.c_str(), grid, sheet.name.c_str(),
                 nesting::describe(ln.check, 5).c_str());
  std::filesystem::create_directories(st.design_dir);
  write_file_atomically(file.string(), std::to_string(f.sheets) + " " + std::to_string(f.unplaced) + " " +
                                           (f.check_ok ? "1 " : "0 ") + f.config + " " +
                                           std::to_string(f.seconds) + "\n");
  return f;
}

void run_case(const std::string& mesh, int grid, const std::vector<layout::NestItem>& items,
              const layout::SheetSize& sheet, const Settings& st, Totals& tot) {
  const layout::LayoutOptions& lo = kLayoutDefaults;
  const double W = sheet.width_mm, H = sheet.height_mm, m = lo.margin_mm;
  const bench::HullInput hulls = bench::hull_input(items);
  const double usable = (W - 2 * m) * (H - 2 * m);
  const int bound85 = int(std::ceil(hulls.total_area_mm2 / (0.85 * usable) - 1e-9));

  layout::NestOptions o = layout::nest_options(lo);
  o.time_limit_s = st.time_s;
  o.max_evaluations = st.evaluations;
  o.seed = st.seed;
  o.threads = st.threads;
  const std::vector<layout::NestBin> stock = {{W, H, {}, layout::NestBin::kUnlimited, sheet.name}};

  std::string lower = "-", sheets = "-", offcut = "-", evals = "-", check = "-", verdict;
  int crdbrd_sheets = -1;
  const auto t0 = Clock::now();
  double t = 0;
  try {
    if (std::getenv("CRDBRD_BENCH_STRIP")) {  // experiment: the strip nester on the same parts
      const auto sr = layout::nest_strip(items, H, o);
      std::fprintf(stderr, "strip of height %.0f: length %.1f mm = %.2f sheets' usable width\n", H, sr.length_mm,
                   (sr.length_mm - m) / (W - 2 * m));
    }
    const layout::StockNestResult r = layout::nest_stock(items, stock, o);
    t = seconds_since(t0);
    crdbrd_sheets = int(r.sheets.size());
    sheets = std::to_string(crdbrd_sheets);
    lower = std::to_string(r.lower_bound_sheets);
    evals = std::to_string(r.evaluations);
    tot.lower += r.lower_bound_sheets;
    if (r.offcut.sheet >= 0) {
      char buf[64];
      std::snprintf(buf, sizeof buf, "%.0f x %.0f", r.offcut.width_mm, r.offcut.height_mm);
      offcut = buf;
    }
    const nesting::CheckReport rep = check_stock(items, r, stock, o);
    check = rep.ok() ? "ok" : "FAIL";
    if (!rep.ok()) {
      ++tot.failed;
      std::fprintf(stderr, "%s grid %d %s: FAIL %s\n", mesh.c_str(), grid, sheet.name.c_str(),
                   nesting::describe(rep, 8).c_str());
    }
  } catch (const std::exception& e) {
    t = seconds_since(t0);
    ++tot.errors;
    ++tot.failed;
    check = "error";
    std::fprintf(stderr, "%s grid %d %s: error: %s\n", mesh.c_str(), grid, sheet.name.c_str(), e.what());
  }
  tot.time_s += t;
  if (t > tot.max_time_s) {
    tot.max_time_s = t;
    tot.max_time_case = mesh + " g" + std::to_string(grid) + " " + sheet.name;
  }

  std::string ln_cell = "-";
  if (st.libnest2d) {
    const LibnestFigures ln = libnest2d_figures(mesh, grid, sheet, hulls, st);
    const bool valid = ln.check_ok && ln.unplaced == 0;
    char buf[160];
    std::snprintf(buf, sizeof buf, "%d%s (%s, %.1f s%s)", ln.sheets,
                  ln.unplaced > 0 ? (" +" + std::to_string(ln.unplaced) + " dropped").c_str() : "",
                  ln.config.c_str(), ln.seconds, ln.check_ok ? "" : ", FAILS check");
    ln_cell = buf;
    tot.libnest2d += ln.sheets;
    if (!valid) ++tot.ln_invalid;
    if (valid && crdbrd_sheets > 0) {
      ++tot.compared;
      if (crdbrd_sheets > ln.sheets) ++tot.worse, verdict += "> ln2d ";
      if (crdbrd_sheets < ln.sheets) ++tot.better, verdict += "< ln2d ";
    }
  }
  if (crdbrd_sheets > 0) {
    tot.crdbrd += crdbrd_sheets;
    if (crdbrd_sheets > bound85) ++tot.over85, verdict += "> 85 % ";
  }
  tot.bound85 += bound85;
  ++tot.cases;
  if (!verdict.empty()) verdict.pop_back();
  const bool bold = verdict.find("< ln2d") != std::string::npos;
  std::printf("| %s | %d | %s | %zu | %.4f | %s | %d | %s%s%s | %s | %.1f | %s | %s | %s | %s |\n", mesh.c_str(),
              grid, sheet.name.c_str(), items.size(), hulls.total_area_mm2 / 1e6, lower.c_str(), bound85,
              bold ? "**" : "", sheets.c_str(), bold ? "**" : "", offcut.c_str(), t, evals.c_str(), check.c_str(),
              ln_cell.c_str(), verdict.c_str());
  std::fflush(stdout);
}

[[noreturn]] void usage() {
  std::fprintf(stderr,
               "usage: crdbrd_bench_sheets [--time S] [--threads N] [--seed N] [--evaluations N] [--only MESH]...\n"
               "                           [--grid N]... [--sheet NAME]... [--design-dir DIR] [--no-libnest2d] [--size MM]\n"
               "                           [--fresh-libnest2d]\n");
  std::exit(2);
}

}  // namespace

int main(int argc, char** argv) {
  Settings st;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto next = [&]() -> std::string {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "%s needs a value\n", a.c_str());
        usage();
      }
      return argv[++i];
    };
    if (a == "--time") st.time_s = std::stod(next());
    else if (a == "--threads") st.threads = std::stoi(next());
    else if (a == "--seed") st.seed = unsigned(std::stoul(next()));
    else if (a == "--evaluations") st.evaluations = std::stol(next());
    else if (a == "--only") st.meshes.push_back(next());
    else if (a == "--grid") st.grids.push_back(std::stoi(next()));
    else if (a == "--sheet") st.sheets.push_back(next());
    else if (a == "--design-dir") st.design_dir = next();
    else if (a == "--no-libnest2d") st.libnest2d = false;
    else if (a == "--size") kSizeMm = std::stod(next());
    else if (a == "--libnest2d-default") st.libnest2d_default = true;
    else if (a == "--fresh-libnest2d") st.fresh_libnest2d = true;
    else usage();
  }
  if (st.meshes.empty()) st.meshes = kMeshes;
  if (st.grids.empty()) st.grids = {4, 8, 12};
  if (st.sheets.empty()) st.sheets = {"A4", "A3", "600x400", "12x24in"};
  try {
    std::vector<layout::SheetSize> sheets;
    for (const std::string& s : st.sheets) sheets.push_back(layout::parse_sheet_size(s));
    const layout::LayoutOptions& lo = kLayoutDefaults;
    std::printf("Sheets (issue 20): `crdbrd plan MESH --size %g --thickness %g --grid G`, tiles as `crdbrd "
                "layout` makes them (margin %g mm, spacing %g mm, rotations",
                kSizeMm, kThicknessMm, lo.margin_mm, lo.spacing_mm);
    for (double r : lo.rotations_deg) std::printf(" %g", r);
    std::printf(", holes %s); crdbrd nest_stock: %g s budget, %ld evaluations, %d threads, seed %u; "
                "libnest2d: convex hulls, fewest sheets of %zu configurations%s\n\n",
                lo.nest_in_holes ? "used" : "not used", st.time_s, st.evaluations, st.threads, st.seed,
                ln2d::all_configs().size(), st.libnest2d ? "" : " (not run)");
    std::printf("| mesh | grid | sheet | pieces | parts' area m2 | lower bound | 85 %% bound | crdbrd sheets | "
                "offcut mm | time s | evaluations | check | libnest2d sheets (best config, time of all) | verdict |\n"
                "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n");
    std::fflush(stdout);
    Totals tot;
    for (const std::string& mesh : st.meshes)
      for (int grid : st.grids) {
        Design design;
        try {
          design = tile_set_design(mesh, grid, st.design_dir);
        } catch (const std::exception& e) {
          std::fprintf(stderr, "%s grid %d: planning failed: %s\n", mesh.c_str(), grid, e.what());
          continue;
        }
        std::vector<layout::NestItem> items;
        for (const layout::Tile& tile : layout::make_tiles(design, lo.tile))
          items.push_back({tile.cut, lo.rotations_deg});
        const auto [hi, lo_side] = largest_tile(items);
        std::fprintf(stderr, "%s grid %d: %zu tiles, largest %.1f x %.1f mm\n", mesh.c_str(), grid, items.size(), hi,
                     lo_side);
        for (const layout::SheetSize& sheet : sheets) run_case(mesh, grid, items, sheet, st, tot);
      }
    std::printf("\nTotals over %d cases: lower bound %d, 85 %% bound %d, crdbrd %d", tot.cases, tot.lower, tot.bound85,
                tot.crdbrd);
    if (st.libnest2d) std::printf(", libnest2d %d (%d case(s) where libnest2d dropped parts or failed the check)",
                                  tot.libnest2d, tot.ln_invalid);
    std::printf(" sheets\n");
    std::printf("crdbrd > 85 %% bound: %d case(s) (goal 0)\n", tot.over85);
    if (st.libnest2d) {
      const int third = (tot.cases + 2) / 3;
      std::printf("crdbrd > libnest2d: %d case(s) (goal 0)\n", tot.worse);
      std::printf("crdbrd < libnest2d: %d of %d case(s) (goal >= %d, a third)%s\n", tot.better, tot.cases, third,
                  tot.better >= third ? "" : " -- not met");
    }
    std::printf("checks failed: %d (goal 0; %d of them nester errors)\n", tot.failed, tot.errors);
    std::printf("crdbrd time: %.1f s in total, %.1f s at most (%s)\n", tot.time_s, tot.max_time_s,
                tot.max_time_case.c_str());
  } catch (const std::exception& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return 1;
  }
  return 0;
}
