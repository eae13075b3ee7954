// make_layout: tiles -> nesting -> per-sheet paths in the order a machine runs them.
#include "crdbrd/layout/layout.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <sstream>

#include "crdbrd/planner/error.hpp"

namespace crdbrd::layout {

namespace {

std::string fmt_mm(double v) {
  std::ostringstream ss;
  ss.precision(1);
  ss << std::fixed << v;
  return ss.str();
}

struct Extent {
  double w = 0, h = 0;
};

Extent rotated_extent(const Ring& ring, double rotation_deg) {
  const Placement2 p{rotation_deg, {0, 0}};
  double x0 = std::numeric_limits<double>::infinity(), y0 = x0, x1 = -x0, y1 = -x0;
  for (Vec2 q : ring) {
    const Vec2 r = p.apply(q);
    x0 = std::min(x0, r.x), x1 = std::max(x1, r.x), y0 = std::min(y0, r.y), y1 = std::max(y1, r.y);
  }
  return {x1 - x0, y1 - y0};
}

/// A tile fits an empty sheet in some allowed rotation iff its rotated bounding box does.
void check_fits(const Tile& tile, const LayoutOptions& o) {
  const double uw = o.sheet.width_mm - 2 * o.margin_mm, uh = o.sheet.height_mm - 2 * o.margin_mm;
  if (uw <= 0 || uh <= 0)
    throw Error(ExitCode::usage, "--margin " + fmt_mm(o.margin_mm) + " leaves nothing of the " +
                                     fmt_mm(o.sheet.width_mm) + " x " + fmt_mm(o.sheet.height_mm) +
                                     " mm sheet; use a smaller margin");
  Extent best{std::numeric_limits<double>::infinity(), std::numeric_limits<double>::infinity()};
  for (double r : o.rotations_deg) {
    const Extent e = rotated_extent(tile.cut.outer, r);
    if (e.w <= uw + 1e-9 && e.h <= uh + 1e-9) return;
    if (e.w * e.h < best.w * best.h) best = e;
  }
  throw Error(ExitCode::layout_failed,
              tile.name + " (" + fmt_mm(best.w) + " x " + fmt_mm(best.h) + " mm) does not fit the usable " +
                  fmt_mm(uw) + " x " + fmt_mm(uh) + " mm of the " + o.sheet.name + " sheet (margin " +
                  fmt_mm(o.margin_mm) + " mm) in any allowed rotation; use a larger --sheet, allow more "
                  "--rotations, or plan the model at a smaller --size");
}

Polyline moved(const Ring& ring, const Placement2& p, bool closed) {
  Polyline out;
  out.closed = closed;
  out.points.reserve(ring.size());
  for (Vec2 q : ring) out.points.push_back(p.apply(q));
  return out;
}

double polyline_length(const Polyline& l) {
  double len = 0;
  const std::size_t n = l.points.size();
  if (n < 2) return 0;
  for (std::size_t i = 0; i + 1 < n; ++i) len += norm(l.points[i + 1] - l.points[i]);
  if (l.closed) len += norm(l.points.front() - l.points.back());
  return len;
}

}  // namespace

Layout make_layout(const Design& design, const LayoutOptions& options) {
  if (options.spacing_mm < 0 || !std::isfinite(options.spacing_mm))
    throw Error(ExitCode::usage, "--spacing must be zero or a positive number of mm");
  if (options.margin_mm < 0 || !std::isfinite(options.margin_mm))
    throw Error(ExitCode::usage, "--margin must be zero or a positive number of mm");
  if (options.rotations_deg.empty()) throw Error(ExitCode::usage, "--rotations: no rotation allowed");

  Layout layout;
  layout.options = options;
  layout.thickness_mm = design.thickness_mm;
  layout.design_name = design.source.mesh;
  layout.tiles = make_tiles(design, options.tile);
  const std::size_t design_tiles = layout.tiles.size();
  if (options.fit_test)
    for (auto& t : fit_test_tiles(design, options.tile)) layout.tiles.push_back(std::move(t));
  if (layout.tiles.empty()) throw Error(ExitCode::bad_design, "the design has no pieces to lay out");
  for (const auto& t : layout.tiles) check_fits(t, options);

  std::vector<NestItem> items;
  items.reserve(layout.tiles.size());
  for (const auto& t : layout.tiles) items.push_back({t.cut, options.rotations_deg});
  NestOptions no;
  no.spacing_mm = options.spacing_mm;
  no.margin_mm = options.margin_mm;
  no.use_holes = options.nest_in_holes;
  no.time_limit_s = options.time_limit_s;
  no.max_evaluations = options.max_evaluations;
  no.seed = options.seed;
  const auto t0 = std::chrono::steady_clock::now();
  SheetNestResult nest = nest_sheets(items, options.sheet.width_mm, options.sheet.height_mm, no);
  layout.nest_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  layout.nest_evaluations = nest.evaluations;

  // The fit-test parts belong on the first sheet, where the operator cuts them first: when they
  // all landed on one sheet, that sheet becomes the first.
  if (options.fit_test && design_tiles < layout.tiles.size()) {
    std::vector<int> fit_sheets;
    for (const auto& p : nest.placements)
      if (static_cast<std::size_t>(p.item) >= design_tiles) fit_sheets.push_back(p.sheet);
    std::sort(fit_sheets.begin(), fit_sheets.end());
    const int first = fit_sheets.empty() ? 0 : fit_sheets.front();
    if (first != 0)
      for (auto& p : nest.placements)
        p.sheet = p.sheet == first ? 0 : (p.sheet < first ? p.sheet + 1 : p.sheet);
  }

  layout.placements.resize(layout.tiles.size());
  std::vector<bool> seen(layout.tiles.size(), false);
  for (const auto& p : nest.placements) {
    if (p.item < 0 || static_cast<std::size_t>(p.item) >= layout.tiles.size() || seen[p.item])
      throw Error(ExitCode::layout_failed, "internal: the nester returned an invalid placement (please report this)");
    seen[p.item] = true;
    layout.placements[p.item] = {p.item, p.sheet, p.placement};
  }
  for (std::size_t i = 0; i < seen.size(); ++i)
    if (!seen[i]) throw Error(ExitCode::layout_failed, layout.tiles[i].name + " was not placed (please report this)");

  layout.sheets.assign(nest.sheet_count, Sheet{options.sheet.width_mm, options.sheet.height_mm, {}, 0});
  for (Operation op : kOperations) {
    for (const auto& pt : layout.placements) {
      const Tile& tile = layout.tiles[pt.tile];
      Sheet& sheet = layout.sheets.at(pt.sheet);
      switch (op) {
        case Operation::score:
          for (const auto& label : tile.labels)
            for (const auto& stroke : label.strokes)
              sheet.paths.push_back({op, tile.piece_id, moved(stroke.points, pt.placement, stroke.closed)});
          break;
        case Operation::cut_inner:
          for (const auto& hole : tile.cut.holes)
            sheet.paths.push_back({op, tile.piece_id, moved(hole, pt.placement, true)});
          break;
        case Operation::cut_outer:
          sheet.paths.push_back({op, tile.piece_id, moved(tile.cut.outer, pt.placement, true)});
          sheet.parts_area_mm2 += tile.area_mm2();
          break;
      }
    }
  }
  return layout;
}

LayoutSummary summarize(const Layout& layout) {
  LayoutSummary s;
  s.sheets = static_cast<int>(layout.sheets.size());
  s.parts = static_cast<int>(layout.tiles.size());
  double sheet_area = 0;
  for (const auto& sh : layout.sheets) {
    s.parts_area_mm2 += sh.parts_area_mm2;
    sheet_area += sh.width_mm * sh.height_mm;
    for (const auto& p : sh.paths)
      (p.operation == Operation::score ? s.score_length_mm : s.cut_length_mm) += polyline_length(p.line);
  }
  s.utilization_percent = sheet_area > 0 ? 100.0 * s.parts_area_mm2 / sheet_area : 0;
  for (const auto& t : layout.tiles) s.labels_left_out += t.labels_left_out;
  return s;
}

}  // namespace crdbrd::layout
