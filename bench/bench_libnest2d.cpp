/// \file bench_libnest2d.cpp
/// Baseline: libnest2d (the nester inside Cura and PrusaSlicer's arrange; Debian's header-only
/// libnest2d-dev with the Clipper backend and NLopt) on the ESICUP strip-packing instances and on
/// sheet nesting, fed with the convex hulls of the parts as those programs do.
///
/// Strip packing with a bin nester: one bin of the strip height and a length no layout can need
/// (the sum of the parts' largest extents); the NfpPlacer's fit check compares the pile's bounding
/// box with the bin's size, so the pile may grow anywhere as long as it stays within the strip
/// height. Used length = max x - min x of the placed hulls; density = total TRUE part area /
/// (length x strip height). Configurations tried (FirstFitSelection, largest area first):
///   center  NfpPlacer's default objective (item near the bin centre), CENTER alignment (Cura)
///   width   custom objective: width of the pile's bounding box, ties to the left and bottom;
///           BOTTOM_LEFT alignment and starting point
///   left    custom objective: bottom-left fill in the bin anchored at the first part: the
///           item's right edge as far left as it goes, then low; BOTTOM_LEFT alignment
/// each at accuracy 0.65 (the default) and 1.0. The best is the densest whose layout passes the
/// independent check (tests/nesting/nesting_check.hpp: libnest2d does overlap parts at times).
///
/// Sheet mode (run_sheets): hulls onto W x H sheets with a margin and a spacing; libnest2d's
/// min_obj_distance inflates every hull by spacing/2, so the bin is the sheet minus the margin,
/// grown by spacing/2 on every side.
///
/// Usage: crdbrd_bench_libnest2d [esicup_dir] [--out FILE]
/// This file is also #included by bench_nesting.cpp (with CRDBRD_LIBNEST2D_NO_MAIN defined) so
/// that benchmark can run the baseline in the same program.
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>
#include <string>
#include <vector>

#include <libnest2d/common.hpp>
namespace libnest2d {
// C++20 rewrites `a != b` with the reversed Degrees/Radians operator== candidates, which makes
// libnest2d's own `Radians != Radians` ambiguous; an exact-match overload restores the C++17
// meaning (compare the values).
inline bool operator==(const Radians& a, const Radians& b) { return double(a) == double(b); }
}  // namespace libnest2d
#include <libnest2d/libnest2d.hpp>

#include "esicup.hpp"
#include "nesting_check.hpp"

namespace crdbrd::ln2d {

namespace ln = libnest2d;
namespace sl = libnest2d::shapelike;

/// Integer coordinates per unit (mm) on libnest2d's Clipper grid.
inline constexpr double kScale = 1000.0;

enum class Objective { center, width, left };
inline const char* objective_name(Objective o) {
  switch (o) {
    case Objective::center: return "center";
    case Objective::width: return "width";
    case Objective::left: return "left";
  }
  return "?";
}

struct Config {
  Objective objective = Objective::center;
  float accuracy = 0.65f;
  std::string name() const {
    std::ostringstream s;
    s << objective_name(objective) << "/acc" << accuracy;
    return s.str();
  }
};

inline std::vector<Config> all_configs() {
  std::vector<Config> out;
  for (float acc : {0.65f, 1.0f})
    for (Objective o : {Objective::center, Objective::width, Objective::left}) out.push_back({o, acc});
  return out;
}

/// Convex hull of a ring (mm) as a libnest2d shape (clockwise, closed, grid units).
inline ln::PolygonImpl hull_shape(const Ring& ring) {
  ln::PathImpl path;
  for (const Vec2& p : ring)
    path.push_back({static_cast<ClipperLib::cInt>(std::llround(p.x * kScale)),
                    static_cast<ClipperLib::cInt>(std::llround(p.y * kScale))});
  path.push_back(path.front());
  ln::PathImpl hull = sl::convexHull(path);
  ln::PolygonImpl shape;
  shape.Contour = hull;
  return shape;
}

/// A placed hull back in mm (counter-clockwise ring).
inline Ring to_ring(const ln::PolygonImpl& shape) {
  Ring r;
  for (const auto& p : shape.Contour) r.push_back({p.X / kScale, p.Y / kScale});
  if (r.size() > 1 && r.front() == r.back()) r.pop_back();
  if (signed_area(r) < 0) std::reverse(r.begin(), r.end());
  return r;
}

inline std::vector<ln::Radians> radians(const std::vector<double>& degrees) {
  std::vector<ln::Radians> out;
  for (double d : degrees) out.emplace_back(d * ln::Pi / 180.0);
  if (out.empty()) out.emplace_back(0.0);
  return out;
}

/// State shared between before_packing and the custom objectives: the pile's bounding box.
struct PileState {
  bool empty = true;
  ln::Box box;
};

/// NfpPlacer configuration for one of the objectives; `limit_h` (grid units) is the height the
/// pile must stay within (strip height or bin height), used for the custom objectives' penalty.
inline ln::NfpPlacer::Config placer_config(const Config& cfg, const std::vector<double>& rotations_deg,
                                           double limit_w, double limit_h,
                                           std::shared_ptr<PileState> pile) {
  using Align = ln::NfpPlacer::Config::Alignment;
  ln::NfpPlacer::Config pc;
  pc.rotations = radians(rotations_deg);
  pc.accuracy = cfg.accuracy;
  pc.parallel = true;
  if (cfg.objective == Objective::center) {
    pc.alignment = Align::CENTER;
    pc.starting_point = Align::CENTER;
    return pc;
  }
  pc.alignment = Align::BOTTOM_LEFT;
  pc.starting_point = Align::BOTTOM_LEFT;
  pc.before_packing = [pile](const ln::nfp::Shapes<ln::PolygonImpl>& merged, const auto&, const auto&) {
    pile->empty = merged.empty();
    if (!pile->empty) pile->box = sl::boundingBox(merged);
  };
  const Objective objective = cfg.objective;
  const double norm = limit_h;
  pc.object_function = [pile, objective, norm, limit_w, limit_h](const ln::Item& item) {
    const ln::Box ib = item.boundingBox();
    ln::Box full = ib;
    if (!pile->empty) full = sl::boundingBox(pile->box, ib);
    const double fw = static_cast<double>(full.width());
    const double fh = static_cast<double>(full.height());
    double penalty = 0;
    if (fh > limit_h) penalty += 10.0 + 100.0 * std::pow((fh - limit_h) / norm, 2);
    if (fw > limit_w) penalty += 10.0 + 100.0 * std::pow((fw - limit_w) / norm, 2);
    if (objective == Objective::width) {
      const double x_right = static_cast<double>(ib.maxCorner().X - full.minCorner().X);
      const double y_low = static_cast<double>(ib.minCorner().Y - full.minCorner().Y);
      return penalty + fw / norm + 0.1 * x_right / norm + 0.01 * y_low / norm;
    }
    // left: bottom-left fill in the fixed box [0, limit_w] x [0, limit_h] (the first item sits at
    // its bottom-left corner): the item must stay inside it, then rightmost edge as low as it goes.
    const double out = std::max({0.0, -static_cast<double>(ib.minCorner().X),
                                 -static_cast<double>(ib.minCorner().Y),
                                 static_cast<double>(ib.maxCorner().Y) - limit_h});
    if (out > 0) penalty += 10.0 + 100.0 * std::pow(out / norm, 2);
    return penalty + static_cast<double>(ib.maxCorner().X) / norm +
           0.01 * static_cast<double>(ib.minCorner().Y) / norm;
  };
  return pc;
}

struct StripRun {
  std::string config;
  bool valid = false;     ///< every part placed in the one bin and within the strip height
  double length = 0;      ///< used strip length
  double density = 0;     ///< true part area / (length x height)
  double seconds = 0;
  std::vector<Ring> hulls;  ///< placed hulls (mm)
  std::vector<int> item_of; ///< instance item index of each hull
};

inline StripRun run_strip(const nesting::EsicupInstance& inst, const Config& cfg) {
  StripRun run;
  run.config = cfg.name();
  std::vector<ln::Item> items;
  const std::vector<int> parts = inst.expanded();
  double total_extent = 0;
  for (int i : parts) {
    items.emplace_back(hull_shape(inst.items[i].shape));
    const ln::Box bb = items.back().boundingBox();
    total_extent += static_cast<double>(std::max(bb.width(), bb.height()));
  }
  // Every item of these instances has the same orientations.
  const std::vector<double> rotations = inst.items.front().orientations_deg;
  const auto H = static_cast<ClipperLib::cInt>(std::llround(inst.strip_height * kScale));
  const auto L = static_cast<ClipperLib::cInt>(std::ceil(total_extent * 1.05));
  ln::Box bin({0, 0}, {L, H});
  auto pile = std::make_shared<PileState>();
  ln::NestConfig<ln::NfpPlacer, ln::FirstFitSelection> nc(
      placer_config(cfg, rotations, static_cast<double>(L), static_cast<double>(H), pile));

  const auto t0 = std::chrono::steady_clock::now();
  const std::size_t bins = ln::nest(items, bin, 0, nc);
  run.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();

  double x0 = std::numeric_limits<double>::max(), x1 = -x0, y0 = x0, y1 = -x0;
  bool all_in_bin0 = bins == 1;
  for (std::size_t k = 0; k < items.size(); ++k) {
    if (items[k].binId() != 0) all_in_bin0 = false;
    Ring r = to_ring(items[k].transformedShape());
    for (const Vec2& p : r) {
      x0 = std::min(x0, p.x), x1 = std::max(x1, p.x);
      y0 = std::min(y0, p.y), y1 = std::max(y1, p.y);
    }
    run.hulls.push_back(std::move(r));
    run.item_of.push_back(parts[k]);
  }
  run.length = x1 - x0;
  run.valid = all_in_bin0 && (y1 - y0) <= inst.strip_height * (1 + 1e-6) + 1e-6;
  run.density = run.length > 0 ? inst.part_area() / (run.length * inst.strip_height) : 0;
  return run;
}

/// libnest2d's strip result judged by the independent check (the placed hulls are the shapes,
/// identity placements shifted so the pile starts at x = 0, y = 0; spacing 0).
inline nesting::CheckReport check_strip_run(const nesting::EsicupInstance& inst, const StripRun& run) {
  double x0 = 1e300, y0 = 1e300;
  for (const Ring& r : run.hulls)
    for (const Vec2& p : r) x0 = std::min(x0, p.x), y0 = std::min(y0, p.y);
  std::vector<PolygonWithHoles> shapes;
  std::vector<nesting::CheckPlacement> pl;
  for (std::size_t k = 0; k < run.hulls.size(); ++k) {
    shapes.push_back({run.hulls[k], {}});
    pl.push_back({static_cast<int>(k), 0, 0, {-x0, -y0}});
  }
  nesting::CheckSpec spec;
  spec.sheet_height_mm = inst.strip_height;
  spec.tolerance_mm = 1e-2;  // libnest2d's 1e-3 grid and its truncating rotation
  nesting::CheckReport report = nesting::check_nesting(shapes, pl, spec);
  if (!run.valid) report.violations.push_back("libnest2d opened more than one bin");
  return report;
}

/// Best run over the configurations: the densest that passes the check (if none does, the
/// densest, with checked = false). All runs in `all` if given.
inline StripRun best_strip(const nesting::EsicupInstance& inst, std::vector<StripRun>* all = nullptr,
                           std::vector<nesting::CheckReport>* reports = nullptr) {
  StripRun best;
  bool best_ok = false;
  for (const Config& cfg : all_configs()) {
    StripRun r = run_strip(inst, cfg);
    const nesting::CheckReport rep = check_strip_run(inst, r);
    const bool ok = rep.ok();
    if ((ok && !best_ok) || (ok == best_ok && r.density > best.density)) best = r, best_ok = ok;
    if (all) all->push_back(r);
    if (reports) reports->push_back(rep);
  }
  best.valid = best_ok;
  return best;
}

struct SheetRun {
  std::string config;
  int sheets = 0;      ///< bins opened
  int unplaced = 0;    ///< parts libnest2d dropped (too large for an empty sheet)
  double seconds = 0;
  double utilization = 0;  ///< true part area / (sheets x W x H)
  nesting::CheckReport check;  ///< the placed hulls judged by the independent check
};

/// Sheet nesting of parts given by their outer rings (hulls are taken), true areas in `areas`.
inline SheetRun run_sheets(const std::vector<Ring>& outers, const std::vector<double>& areas, double W,
                           double H, double margin, double spacing,
                           const std::vector<double>& rotations_deg, const Config& cfg) {
  SheetRun run;
  run.config = cfg.name();
  std::vector<ln::Item> items;
  for (const Ring& r : outers) items.emplace_back(hull_shape(r));
  const auto dist = static_cast<ClipperLib::cInt>(std::llround(spacing * kScale));
  const double infl = std::ceil(dist / 2.0);  // what libnest2d inflates each item by
  const double grow = infl - margin * kScale;
  const auto bw = static_cast<ClipperLib::cInt>(std::llround(W * kScale + 2 * grow));
  const auto bh = static_cast<ClipperLib::cInt>(std::llround(H * kScale + 2 * grow));
  ln::Box bin({0, 0}, {bw, bh});
  auto pile = std::make_shared<PileState>();
  ln::NestConfig<ln::NfpPlacer, ln::FirstFitSelection> nc(
      placer_config(cfg, rotations_deg, static_cast<double>(bw), static_cast<double>(bh), pile));
  const auto t0 = std::chrono::steady_clock::now();
  const std::size_t bins = ln::nest(items, bin, dist, nc);
  run.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  run.sheets = static_cast<int>(bins);
  double placed_area = 0;
  for (std::size_t k = 0; k < items.size(); ++k) {
    if (items[k].binId() < 0) ++run.unplaced;
    else placed_area += areas[k];
  }
  run.utilization = run.sheets > 0 ? placed_area / (run.sheets * W * H) : 0;
  // The hulls as placed, in sheet coordinates (the bin's origin is at margin - spacing/2).
  const double shift = -grow / kScale;
  std::vector<PolygonWithHoles> shapes;
  std::vector<nesting::CheckPlacement> pl;
  for (std::size_t k = 0; k < items.size(); ++k) {
    if (items[k].binId() < 0) continue;
    shapes.push_back({to_ring(items[k].transformedShape()), {}});
    pl.push_back({static_cast<int>(shapes.size()) - 1, items[k].binId(), 0, {shift, shift}});
  }
  nesting::CheckSpec spec;
  spec.sheet_width_mm = W;
  spec.sheet_height_mm = H;
  spec.margin_mm = margin;
  spec.spacing_mm = spacing;
  spec.tolerance_mm = 1e-2;
  run.check = nesting::check_nesting(shapes, pl, spec);
  return run;
}

/// Fewest sheets over the configurations, preferring layouts that pass the check (ties: first).
inline SheetRun best_sheets(const std::vector<Ring>& outers, const std::vector<double>& areas, double W,
                            double H, double margin, double spacing,
                            const std::vector<double>& rotations_deg) {
  SheetRun best;
  bool have = false;
  for (const Config& cfg : all_configs()) {
    SheetRun r = run_sheets(outers, areas, W, H, margin, spacing, rotations_deg, cfg);
    const bool better = !have || (r.check.ok() && !best.check.ok()) ||
                        (r.check.ok() == best.check.ok() &&
                         (r.unplaced < best.unplaced || (r.unplaced == best.unplaced && r.sheets < best.sheets)));
    if (better) best = r, have = true;
  }
  return best;
}

}  // namespace crdbrd::ln2d

#ifndef CRDBRD_LIBNEST2D_NO_MAIN
int main(int argc, char** argv) {
  using namespace crdbrd;
  std::filesystem::path dir = CRDBRD_ESICUP_DIR;
  std::string out_file;
  for (int i = 1; i < argc; ++i) {
    std::string a = argv[i];
    if (a == "--out" && i + 1 < argc) out_file = argv[++i];
    else dir = a;
  }
  std::string table = "libnest2d 5.0 (Debian), convex hulls, NfpPlacer + FirstFitSelection, std threads\n"
                      "instance  parts  best density  length      time s  config      | all: config density time\n";
  std::fputs(table.c_str(), stdout);
  for (const auto& file : nesting::esicup_files(dir)) {
    const nesting::EsicupInstance inst = nesting::read_esicup(file);
    std::vector<ln2d::StripRun> all;
    std::vector<nesting::CheckReport> reports;
    const ln2d::StripRun best = ln2d::best_strip(inst, &all, &reports);
    char buf[256];
    std::snprintf(buf, sizeof buf, "%-9s %5d  %10.2f %%  %-10.2f  %6.2f  %-11s%s |", inst.name.c_str(),
                  inst.part_count(), 100 * best.density, best.length, best.seconds, best.config.c_str(),
                  best.valid ? "" : " (FAILS CHECK)");
    std::string line = buf;
    for (std::size_t k = 0; k < all.size(); ++k) {
      const auto& r = all[k];
      std::snprintf(buf, sizeof buf, " %s %.2f%s %.2fs;", r.config.c_str(), 100 * r.density,
                    reports[k].ok() ? "" : "(FAILS CHECK)", r.seconds);
      line += buf;
      if (!reports[k].ok())
        std::fprintf(stderr, "%s %s: %s\n", inst.name.c_str(), r.config.c_str(),
                     nesting::describe(reports[k], 3).c_str());
    }
    line += "\n";
    table += line;
    std::fputs(line.c_str(), stdout);
    std::fflush(stdout);
    if (!out_file.empty()) std::ofstream(out_file) << table;  // rewritten as each instance ends
  }
  return 0;
}
#endif
