#pragma once
/// \file nest.hpp
/// Nesting of concave parts with holes onto rectangular sheets or a strip, without overlap.
/// No-fit polygons on Clipper's integer grid, bottom-left fill, and a search over the order and
/// rotations of the parts. Geometry only: no I/O.
///
/// Coordinates: a sheet spans [0, width] x [0, height] mm, origin at its bottom-left corner, x to
/// the right, y up. A strip spans [0, inf) x [0, height]; its length is the largest x used.
#include <string>
#include <vector>

#include "crdbrd/layout/path.hpp"
#include "crdbrd/planner/polygon.hpp"

namespace crdbrd::layout {

struct NestItem {
  PolygonWithHoles shape;             ///< mm, in the item's own coordinates; holes may take other items
  std::vector<double> rotations_deg;  ///< allowed rotations, counter-clockwise; empty means {0}
  /// Items of one group (an assembly step) are kept on few sheets when NestOptions::keep_groups
  /// is set and that costs no sheet; -1: no group.
  int group = -1;
};

struct NestOptions {
  double spacing_mm = 0;  ///< smallest gap between two parts
  double margin_mm = 0;   ///< smallest gap between a part and the sheet's edge
  bool use_holes = true;  ///< let small parts go into the holes of larger ones
  /// Search budget: the search stops at whichever comes first. The result is deterministic for a
  /// given seed and max_evaluations whatever the thread count (time_limit_s only cuts it short).
  double time_limit_s = 10;
  long max_evaluations = 1'000'000;
  unsigned seed = 1;
  int threads = 0;  ///< 0: all cores
  /// Sheets: keep the items of a group (NestItem::group) on as few sheets as possible, as long as
  /// that needs no more sheets (nor more stock area) than the best layout without it.
  bool keep_groups = false;
};

/// Where item `item` went: the placed shape is `placement` applied to NestItem::shape.
struct NestPlacement {
  int item = 0;   ///< index into the items
  int sheet = 0;  ///< 0-based
  Placement2 placement;
};

/// One kind of stock the sheet nester may use: a W x H rectangle, or a remnant (a used sheet):
/// its bounding rectangle with the regions no part may touch.
struct NestBin {
  double width_mm = 0, height_mm = 0;  ///< the rectangle [0, width] x [0, height]
  /// Regions of the rectangle that are not there or already used (a remnant's cut-out parts and
  /// the outside of its outline), mm in the bin's frame. Parts keep margin_mm from them, as from
  /// the rectangle's edge.
  std::vector<PolygonWithHoles> keep_out;
  int count = 1;  ///< how many of it are available; kUnlimited: as many as needed
  std::string name;  ///< for messages ("A4", "remnant.svg")
  static constexpr int kUnlimited = -1;
};

/// The free rectangle left on a sheet after nesting (the offcut), sheet mm.
struct Offcut {
  int sheet = -1;  ///< 0-based index into the used sheets; -1: none
  double x_mm = 0, y_mm = 0, width_mm = 0, height_mm = 0;
  double area_mm2() const { return width_mm * height_mm; }
};

struct StockNestResult {
  std::vector<NestPlacement> placements;  ///< every item, exactly once; sheet indexes `sheets`
  std::vector<int> sheets;                ///< per used sheet: index into the stock list
  double sheets_area_mm2 = 0;             ///< the board the used sheets consume (a remnant: less its holes)
  /// Lower bounds over all stock choices: no layout uses fewer sheets, nor sheets of less total
  /// area (from the parts' area and the parts too large to share a sheet).
  int lower_bound_sheets = 0;
  double lower_bound_area_mm2 = 0;
  Offcut offcut;  ///< the last sheet's free rectangle after compaction (largest of its two sides)
  long evaluations = 0;
};

struct SheetNestResult {
  std::vector<NestPlacement> placements;  ///< every item, exactly once
  int sheet_count = 0;
  long evaluations = 0;  ///< full layouts tried by the search
};

struct StripNestResult {
  std::vector<NestPlacement> placements;  ///< every item, exactly once (sheet 0)
  double length_mm = 0;                   ///< the strip length used (largest x, margin included)
  long evaluations = 0;
};

/// Nests every item onto as few sheets of width x height as it can (then: as tightly as it can
/// on the last one). Throws Error(layout_failed) naming the item when one cannot fit an empty
/// sheet in any allowed rotation.
SheetNestResult nest_sheets(const std::vector<NestItem>& items, double sheet_width_mm,
                            double sheet_height_mm, const NestOptions& options);

/// Nests every item onto stock: chooses the sheets (within the counts given) that minimise the
/// board consumed (a sheet's area; a remnant's without the regions already gone), then packs the last sheet toward one corner to leave one large
/// offcut. Throws Error(layout_failed) naming the item when one fits no stock in any allowed
/// rotation, and when the stock given cannot hold all the items.
StockNestResult nest_stock(const std::vector<NestItem>& items, const std::vector<NestBin>& stock,
                           const NestOptions& options);

/// Strip packing: minimises the length of a strip of the given height.
StripNestResult nest_strip(const std::vector<NestItem>& items, double strip_height_mm,
                           const NestOptions& options);

/// The shape rotated and moved by a placement.
PolygonWithHoles placed(const PolygonWithHoles& shape, const Placement2& placement);

}  // namespace crdbrd::layout
