#pragma once
/// \file nest.hpp
/// Nesting of concave parts with holes onto rectangular sheets or a strip, without overlap.
/// No-fit polygons on Clipper's integer grid, bottom-left fill, and a search over the order and
/// rotations of the parts. Geometry only: no I/O.
///
/// Coordinates: a sheet spans [0, width] x [0, height] mm, origin at its bottom-left corner, x to
/// the right, y up. A strip spans [0, inf) x [0, height]; its length is the largest x used.
#include <vector>

#include "crdbrd/layout/path.hpp"
#include "crdbrd/planner/polygon.hpp"

namespace crdbrd::layout {

struct NestItem {
  PolygonWithHoles shape;             ///< mm, in the item's own coordinates; holes may take other items
  std::vector<double> rotations_deg;  ///< allowed rotations, counter-clockwise; empty means {0}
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
};

/// Where item `item` went: the placed shape is `placement` applied to NestItem::shape.
struct NestPlacement {
  int item = 0;   ///< index into the items
  int sheet = 0;  ///< 0-based
  Placement2 placement;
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

/// Strip packing: minimises the length of a strip of the given height.
StripNestResult nest_strip(const std::vector<NestItem>& items, double strip_height_mm,
                           const NestOptions& options);

/// The shape rotated and moved by a placement.
PolygonWithHoles placed(const PolygonWithHoles& shape, const Placement2& placement);

}  // namespace crdbrd::layout
