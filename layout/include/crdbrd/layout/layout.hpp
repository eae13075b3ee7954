#pragma once
/// \file layout.hpp
/// A design laid out on sheets: tiles nested, and per sheet the paths a machine follows, by
/// operation, in sheet millimetres (origin at the sheet's bottom-left corner, x right, y up).
#include <string>
#include <vector>

#include "crdbrd/layout/nest.hpp"
#include "crdbrd/layout/path.hpp"
#include "crdbrd/layout/sheet.hpp"
#include "crdbrd/layout/tile.hpp"
#include "crdbrd/planner/design.hpp"

namespace crdbrd::layout {

struct LayoutOptions {
  /// The sheet size when `stock` is empty: as many sheets of it as needed.
  SheetSize sheet{"600x400", 600, 400};
  /// The stock to nest onto (parse_stock: sizes with counts, remnants); when given, `sheet` is
  /// not used. The nester chooses the sheets that consume the least board area.
  std::vector<NestBin> stock;
  double margin_mm = 5;   ///< from the sheet's edge
  double spacing_mm = 2;  ///< between parts
  std::vector<double> rotations_deg{0, 90, 180, 270};
  bool nest_in_holes = true;
  TileOptions tile;
  bool fit_test = false;  ///< fit-test coupon and calibration bar on the first sheet
  /// "" or a paper for tiled_pdf (A4, Letter, A3): write_job then also writes print-<paper>.pdf
  /// (the sheets at 1:1 tiled onto that paper). Not part of layout.json.
  std::string print_paper;
  double time_limit_s = 5;  ///< nesting search budget
  long max_evaluations = 1'000'000;
  unsigned seed = 1;
  /// Keep the parts of one assembly step on few sheets when that costs no sheet (nor area).
  bool group_steps = false;
};

/// The stock a layout nests onto: options.stock, or options.sheet without a count limit.
std::vector<NestBin> layout_stock(const LayoutOptions& options);

/// One path on a sheet.
struct SheetPath {
  Operation operation = Operation::cut_outer;
  int piece_id = 0;  ///< the tile it belongs to (fit-test parts: <= 0)
  Polyline line;     ///< sheet mm
};

struct PlacedTile {
  int tile = 0;      ///< index into Layout::tiles
  int sheet = 0;     ///< 0-based
  Placement2 placement;  ///< tile (s,t) -> sheet mm
};

struct Sheet {
  double width_mm = 0, height_mm = 0;  ///< of the stock it is cut from
  std::vector<SheetPath> paths;  ///< score, then cut-inner, then cut-outer
  double parts_area_mm2 = 0;     ///< finished parts' area on this sheet
  std::string stock_name;        ///< the stock it is ("A4", "600x400", a remnant's file name)
  /// A remnant's regions that are not there or already used (sheet mm): previews draw them;
  /// they are not cut. Empty for a whole sheet.
  std::vector<PolygonWithHoles> keep_out;
};

struct Layout {
  std::vector<Tile> tiles;  ///< design pieces in step order, then fit-test parts
  std::vector<PlacedTile> placements;  ///< one per tile
  std::vector<Sheet> sheets;
  LayoutOptions options;
  double thickness_mm = 0;
  std::string design_name;  ///< the design file (or mesh) it came from
  long nest_evaluations = 0;
  double nest_seconds = 0;
  /// No layout of these parts on this stock uses fewer sheets, nor sheets of less total area.
  int lower_bound_sheets = 0;
  double lower_bound_area_mm2 = 0;
  Offcut offcut;  ///< the free rectangle left on a sheet (Offcut::sheet indexes `sheets`), or none
};

/// The nester's options for a layout (spacing, margin, holes, budget, seed, steps kept together).
NestOptions nest_options(const LayoutOptions& options);

/// Builds the tiles, nests them, and fills each sheet's paths. Throws Error(layout_failed) when a
/// tile fits no stock (naming the tile, its size and the stock's usable sizes) and when the stock
/// cannot hold all the parts; Error(usage) when the margin leaves nothing of a stock kind.
Layout make_layout(const Design& design, const LayoutOptions& options);

/// How many sheets of one stock kind a layout uses.
struct StockUse {
  std::string name;
  double width_mm = 0, height_mm = 0;
  bool remnant = false;  ///< has keep-out regions
  int sheets = 0;
};

/// Figures for summary.json and the printed summary.
struct LayoutSummary {
  int sheets = 0, parts = 0;
  double parts_area_mm2 = 0;
  double sheets_area_mm2 = 0;      ///< the used sheets' rectangles, summed
  double utilization_percent = 0;  ///< parts' area / area of the used sheets
  double cut_length_mm = 0, score_length_mm = 0;
  int labels_left_out = 0;
  std::vector<StockUse> stock_used;  ///< per stock kind used (name and size), in order of first use
  int lower_bound_sheets = 0;        ///< Layout::lower_bound_sheets
  double lower_bound_area_mm2 = 0;
  Offcut offcut;
};
LayoutSummary summarize(const Layout& layout);

}  // namespace crdbrd::layout
