#pragma once
/// \file nesting_check.hpp
/// Independent check of a nesting result, written apart from crdbrd's nester: the geometry runs on
/// Boost.Geometry (doubles), not on Clipper and not on any of the nester's code. It takes the
/// parts' shapes, where each went (sheet, rotation, translation: p' = R(rot) p + t) and the sheet
/// or strip, and returns every violation it finds as a human-readable sentence:
///   - every item placed exactly once (missing, twice, unknown item, bad sheet index);
///   - every placed part inside its sheet, at least `margin` from the edges (for a strip: from the
///     bottom, top and left edges, and from the claimed strip length if one is given);
///   - on mixed stock and remnants (CheckSpec::sheets), each sheet's own size, and no part over a
///     keep-out region of its sheet nor closer than `margin` to one's boundary;
///   - no two parts on a sheet overlapping by more than the tolerance area;
///   - the spacing held: the smallest distance between the boundaries of two parts (outer rings and
///     holes alike, so a part inside another's hole is measured against that hole's boundary) is
///     at least spacing - tolerance.
/// Millimetres throughout.
#include <string>
#include <vector>

#include "crdbrd/planner/geometry.hpp"
#include "crdbrd/planner/polygon.hpp"

namespace crdbrd::nesting {

struct CheckPlacement {
  int item = 0;   ///< index into the shapes
  int sheet = 0;  ///< 0-based; always 0 on a strip
  double rotation_deg = 0;
  Vec2 translation_mm{};
};

/// One sheet of a layout on mixed stock: its rectangle [0, width] x [0, height] and, for a remnant,
/// the regions no part may touch (its cut-out parts, the outside of its outline), sheet mm. A
/// region is its outer ring minus its holes: each ring a simple polygon, the holes inside the
/// outer ring and apart from each other; a hole may touch the outer ring along an edge (the
/// outside of an outline that reaches the rectangle's edge).
struct CheckSheet {
  double width_mm = 0, height_mm = 0;
  std::vector<PolygonWithHoles> keep_out;
};

struct CheckSpec {
  /// Every sheet the same size (used when `sheets` is empty). Width 0: a strip (no right edge;
  /// see strip_length_mm).
  double sheet_width_mm = 0;
  double sheet_height_mm = 0;
  /// Per sheet, indexed by CheckPlacement::sheet; when non-empty it replaces sheet_width_mm and
  /// sheet_height_mm (never a strip), a sheet index >= sheets.size() is a violation, and parts keep
  /// margin_mm from every keep-out region's boundary as from the sheet's edges.
  std::vector<CheckSheet> sheets;
  double margin_mm = 0;
  double spacing_mm = 0;
  /// Length slack: positions and distances may be off by this much (grid rounding).
  double tolerance_mm = 1e-3;
  /// Overlap slack: two parts may share at most area_tolerance_mm2 + tolerance_mm x the smaller
  /// perimeter (a boundary shifted by the length tolerance).
  double area_tolerance_mm2 = 1e-6;
  /// Strip only, if >= 0: the length the nester claims; every part must end margin before it.
  double strip_length_mm = -1;
};

struct CheckReport {
  std::vector<std::string> violations;
  int sheets_used = 0;         ///< 1 + the largest sheet index used
  double max_x_mm = 0;         ///< the largest x of any placed part (strip length without margin)
  double placed_area_mm2 = 0;  ///< the parts' true area (holes subtracted), each placed item once
  long pairs_checked = 0;      ///< pairs of parts close enough to need the exact tests
  long keep_out_checked = 0;   ///< (part, keep-out region) pairs close enough for the exact tests
  bool ok() const { return violations.empty(); }
};

/// The shape moved by a placement: p' = R(rotation_deg) p + translation_mm.
PolygonWithHoles transformed(const PolygonWithHoles& shape, double rotation_deg, Vec2 translation_mm);

CheckReport check_nesting(const std::vector<PolygonWithHoles>& shapes,
                          const std::vector<CheckPlacement>& placements, const CheckSpec& spec);

/// All violations on one line each, or "ok".
std::string describe(const CheckReport& report, std::size_t max_lines = 20);

}  // namespace crdbrd::nesting
