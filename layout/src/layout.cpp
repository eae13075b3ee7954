// make_layout: tiles -> nesting -> per-sheet paths in the order a machine runs them.
#include "crdbrd/layout/layout.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <sstream>

#include "crdbrd/planner/error.hpp"
#include "labels.hpp"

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

double usable_w(const NestBin& b, const LayoutOptions& o) { return b.width_mm - 2 * o.margin_mm; }
double usable_h(const NestBin& b, const LayoutOptions& o) { return b.height_mm - 2 * o.margin_mm; }

/// Every stock kind is a real rectangle with a count, and the margin leaves something of it.
/// `from_sheet`: the stock is --sheet (the messages name that option), else --sheets.
void check_stock(const std::vector<NestBin>& stock, const LayoutOptions& o, bool from_sheet) {
  if (stock.empty()) throw Error(ExitCode::usage, "--sheets: no stock given; give e.g. 600x400*2,A4");
  for (const NestBin& b : stock) {
    if (!(b.width_mm > 0 && b.height_mm > 0) || !std::isfinite(b.width_mm) || !std::isfinite(b.height_mm))
      throw Error(ExitCode::usage, "--sheets: the stock " + b.name + " has no size; give WxH in mm");
    if (b.count != NestBin::kUnlimited && b.count < 1)
      throw Error(ExitCode::usage, "--sheets: the stock " + b.name + " has a count of " + std::to_string(b.count) +
                                       "; give at least 1, or no count for as many as needed");
    if (usable_w(b, o) <= 0 || usable_h(b, o) <= 0)
      throw Error(ExitCode::usage, "--margin " + fmt_mm(o.margin_mm) + " leaves nothing of the " +
                                       fmt_mm(b.width_mm) + " x " + fmt_mm(b.height_mm) + " mm " +
                                       (from_sheet ? std::string("sheet") : "stock " + b.name + " in --sheets") +
                                       "; use a smaller margin");
  }
}

/// A tile fits iff its rotated bounding box fits the usable rectangle of some stock kind in some
/// allowed rotation (a remnant's keep-out regions are the nester's business).
void check_fits(const Ring& outer, const std::string& name, const std::vector<NestBin>& stock,
                const LayoutOptions& o, bool from_sheet) {
  Extent best{std::numeric_limits<double>::infinity(), std::numeric_limits<double>::infinity()};
  for (double r : o.rotations_deg) {
    const Extent e = rotated_extent(outer, r);
    for (const NestBin& b : stock)
      if (e.w <= usable_w(b, o) + 1e-9 && e.h <= usable_h(b, o) + 1e-9) return;
    if (e.w * e.h < best.w * best.h) best = e;
  }
  const std::string part = name + " (" + fmt_mm(best.w) + " x " + fmt_mm(best.h) + " mm) does not fit ";
  const std::string fixes = " in any allowed rotation; use a larger " + std::string(from_sheet ? "--sheet" : "size in --sheets") +
                            ", allow more --rotations, or plan the model at a smaller --size";
  if (from_sheet) {
    const NestBin& b = stock.front();
    throw Error(ExitCode::layout_failed, part + "the usable " + fmt_mm(usable_w(b, o)) + " x " + fmt_mm(usable_h(b, o)) +
                                             " mm of the " + b.name + " sheet (margin " + fmt_mm(o.margin_mm) + " mm)" +
                                             fixes);
  }
  std::string kinds;
  for (const NestBin& b : stock)
    kinds += (kinds.empty() ? "" : ", ") + b.name + " " + fmt_mm(usable_w(b, o)) + " x " + fmt_mm(usable_h(b, o)) + " mm";
  throw Error(ExitCode::layout_failed, part + "the usable size of any stock given (" + kinds + "; margin " +
                                           fmt_mm(o.margin_mm) + " mm)" + fixes);
}

/// The fit-test parts travel as one block, so they land together on one sheet: the widest part
/// (the calibration bar) along the bottom, the others side by side above it, `gap` apart.
struct FitBlock {
  PolygonWithHoles shape;     ///< the block's rectangle: what the nester places
  std::vector<Vec2> offsets;  ///< per fit-test part: its tile coordinates -> block coordinates
};

FitBlock fit_block(const std::vector<Tile>& parts, double gap) {
  struct Box { double x0, y0, x1, y1; };
  std::vector<Box> boxes;
  for (const auto& t : parts) {
    Box b{1e300, 1e300, -1e300, -1e300};
    for (Vec2 p : t.cut.outer) b = {std::min(b.x0, p.x), std::min(b.y0, p.y), std::max(b.x1, p.x), std::max(b.y1, p.y)};
    boxes.push_back(b);
  }
  std::size_t widest = 0;
  for (std::size_t i = 1; i < boxes.size(); ++i)
    if (boxes[i].x1 - boxes[i].x0 > boxes[widest].x1 - boxes[widest].x0) widest = i;
  FitBlock block;
  block.offsets.resize(parts.size());
  const double row0_h = boxes[widest].y1 - boxes[widest].y0;
  double width = boxes[widest].x1 - boxes[widest].x0, x = 0, row1_h = 0;
  block.offsets[widest] = {-boxes[widest].x0, -boxes[widest].y0};
  for (std::size_t i = 0; i < boxes.size(); ++i) {
    if (i == widest) continue;
    block.offsets[i] = {x - boxes[i].x0, row0_h + gap - boxes[i].y0};
    x += boxes[i].x1 - boxes[i].x0 + gap;
    row1_h = std::max(row1_h, boxes[i].y1 - boxes[i].y0);
  }
  width = std::max(width, x - gap);
  const double height = boxes.size() > 1 ? row0_h + gap + row1_h : row0_h;
  block.shape.outer = {{0, 0}, {width, 0}, {width, height}, {0, height}};
  return block;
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

NestOptions nest_options(const LayoutOptions& options) {
  NestOptions no;
  no.spacing_mm = options.spacing_mm;
  no.margin_mm = options.margin_mm;
  no.use_holes = options.nest_in_holes;
  no.time_limit_s = options.time_limit_s;
  no.max_evaluations = options.max_evaluations;
  no.seed = options.seed;
  no.keep_groups = options.group_steps;
  return no;
}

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
  const std::vector<Tile> fit_parts(layout.tiles.begin() + static_cast<long>(design_tiles), layout.tiles.end());
  const FitBlock block = fit_parts.empty() ? FitBlock{} : fit_block(fit_parts, options.spacing_mm);
  const bool from_sheet = options.stock.empty();
  const std::vector<NestBin> stock = layout_stock(options);
  check_stock(stock, options, from_sheet);
  for (std::size_t i = 0; i < design_tiles; ++i)
    check_fits(layout.tiles[i].cut.outer, layout.tiles[i].name, stock, options, from_sheet);
  if (!fit_parts.empty())
    check_fits(block.shape.outer, "the fit-test parts (coupons and calibration bar)", stock, options, from_sheet);

  std::vector<NestItem> items;
  items.reserve(design_tiles + 1);
  for (std::size_t i = 0; i < design_tiles; ++i)
    items.push_back({layout.tiles[i].cut, options.rotations_deg, options.group_steps ? layout.tiles[i].step : -1});
  if (!fit_parts.empty()) items.push_back({block.shape, options.rotations_deg, -1});
  const NestOptions no = nest_options(options);
  const auto t0 = std::chrono::steady_clock::now();
  StockNestResult nest = nest_stock(items, stock, no);
  layout.nest_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  layout.nest_evaluations = nest.evaluations;
  layout.lower_bound_sheets = nest.lower_bound_sheets;
  layout.lower_bound_area_mm2 = nest.lower_bound_area_mm2;
  const int sheet_count = static_cast<int>(nest.sheets.size());
  std::vector<int> used(stock.size(), 0);
  for (int k : nest.sheets) {
    if (k < 0 || static_cast<std::size_t>(k) >= stock.size())
      throw Error(ExitCode::layout_failed, "internal: the nester used a stock kind that was not given (please report this)");
    const NestBin& bin = stock[static_cast<std::size_t>(k)];
    if (++used[static_cast<std::size_t>(k)] > bin.count && bin.count != NestBin::kUnlimited)
      throw Error(ExitCode::layout_failed, "internal: the nester used more sheets of " + bin.name + " than the " +
                                               std::to_string(bin.count) + " given (please report this)");
  }

  // The fit-test block belongs on the first sheet, where the operator cuts it first.
  std::vector<NestPlacement> placements;
  for (const auto& p : nest.placements) {
    if (p.item < 0 || static_cast<std::size_t>(p.item) >= items.size() || p.sheet < 0 || p.sheet >= sheet_count)
      throw Error(ExitCode::layout_failed, "internal: the nester returned an invalid placement (please report this)");
    if (static_cast<std::size_t>(p.item) < design_tiles) {
      placements.push_back(p);
      continue;
    }
    for (std::size_t k = 0; k < fit_parts.size(); ++k) {
      const Vec2 o = Placement2{p.placement.rotation_deg, {0, 0}}.apply(block.offsets[k]);
      placements.push_back({static_cast<int>(design_tiles + k), p.sheet,
                            {p.placement.rotation_deg, o + p.placement.translation_mm}});
    }
  }
  // new_index[s]: where the nester's sheet s goes (the fit-test block's sheet first, the others
  // keep their order).
  std::vector<int> new_index(static_cast<std::size_t>(sheet_count));
  for (int s = 0; s < sheet_count; ++s) new_index[static_cast<std::size_t>(s)] = s;
  if (!fit_parts.empty()) {
    const int first = placements.back().sheet;
    for (int s = 0; s < sheet_count; ++s)
      new_index[static_cast<std::size_t>(s)] = s == first ? 0 : (s < first ? s + 1 : s);
    for (auto& p : placements) p.sheet = new_index[static_cast<std::size_t>(p.sheet)];
  }

  layout.placements.resize(layout.tiles.size());
  std::vector<bool> seen(layout.tiles.size(), false);
  for (const auto& p : placements) {
    if (seen[p.item])
      throw Error(ExitCode::layout_failed, "internal: the nester placed a part twice (please report this)");
    seen[p.item] = true;
    layout.placements[p.item] = {p.item, p.sheet, p.placement};
  }
  for (std::size_t i = 0; i < seen.size(); ++i)
    if (!seen[i]) throw Error(ExitCode::layout_failed, layout.tiles[i].name + " was not placed (please report this)");

  // Every label reads upright on its sheet, whatever the part's rotation there.
  for (const auto& pt : layout.placements)
    detail::orient_labels_upright(layout.tiles[static_cast<std::size_t>(pt.tile)], pt.placement.rotation_deg);

  layout.sheets.resize(static_cast<std::size_t>(sheet_count));
  for (int s = 0; s < sheet_count; ++s) {
    const NestBin& bin = stock[static_cast<std::size_t>(nest.sheets[static_cast<std::size_t>(s)])];
    Sheet& sheet = layout.sheets[static_cast<std::size_t>(new_index[static_cast<std::size_t>(s)])];
    sheet.width_mm = bin.width_mm;
    sheet.height_mm = bin.height_mm;
    sheet.stock_name = bin.name;
    sheet.keep_out = bin.keep_out;
  }
  layout.offcut = nest.offcut;
  if (layout.offcut.sheet >= sheet_count || layout.offcut.area_mm2() <= 0) layout.offcut = Offcut{};
  if (layout.offcut.sheet >= 0) layout.offcut.sheet = new_index[static_cast<std::size_t>(layout.offcut.sheet)];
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

std::vector<NestBin> layout_stock(const LayoutOptions& options) {
  if (!options.stock.empty()) return options.stock;
  NestBin bin;
  bin.width_mm = options.sheet.width_mm;
  bin.height_mm = options.sheet.height_mm;
  bin.count = NestBin::kUnlimited;
  bin.name = options.sheet.name;
  return {bin};
}

LayoutSummary summarize(const Layout& layout) {
  LayoutSummary s;
  s.sheets = static_cast<int>(layout.sheets.size());
  s.parts = static_cast<int>(layout.tiles.size());
  for (const auto& sh : layout.sheets) {
    s.parts_area_mm2 += sh.parts_area_mm2;
    s.sheets_area_mm2 += sh.width_mm * sh.height_mm;
    for (const auto& p : sh.paths)
      (p.operation == Operation::score ? s.score_length_mm : s.cut_length_mm) += polyline_length(p.line);
    const bool remnant = !sh.keep_out.empty();
    auto same = [&](const StockUse& u) {
      return u.name == sh.stock_name && u.width_mm == sh.width_mm && u.height_mm == sh.height_mm && u.remnant == remnant;
    };
    auto it = std::find_if(s.stock_used.begin(), s.stock_used.end(), same);
    if (it == s.stock_used.end()) s.stock_used.push_back({sh.stock_name, sh.width_mm, sh.height_mm, remnant, 1});
    else ++it->sheets;
  }
  s.utilization_percent = s.sheets_area_mm2 > 0 ? 100.0 * s.parts_area_mm2 / s.sheets_area_mm2 : 0;
  s.lower_bound_sheets = layout.lower_bound_sheets;
  s.lower_bound_area_mm2 = layout.lower_bound_area_mm2;
  s.offcut = layout.offcut;
  for (const auto& t : layout.tiles) s.labels_left_out += t.labels_left_out;
  return s;
}

}  // namespace crdbrd::layout
