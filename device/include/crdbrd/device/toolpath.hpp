#pragma once
/// \file toolpath.hpp
/// The order a machine runs a sheet's paths in, in sheet millimetres (origin bottom-left, x
/// right, y up). Pure geometry: no machine, no I/O.
///
/// Rules, in this priority:
///  1. every `score` path before any cut (the sheet still holds every part);
///  2. a cut before every closed cut that contains it: holes and slits of a part before its
///     contour, and a part nested in another's hole before that hole, so nothing drops or shifts
///     before its inside is cut (the outer contours come last);
///  3. within that, short travel: nearest neighbour, then 2-opt moves that keep rules 1-2, with
///     the start point of each closed contour chosen between its neighbours.
#include <vector>

#include "crdbrd/layout/layout.hpp"
#include "crdbrd/layout/path.hpp"

namespace crdbrd::device {

/// One continuous tool-down path.
struct Stroke {
  layout::Operation operation = layout::Operation::cut_outer;
  int piece_id = 0;
  /// Points in run order. A closed contour ends with its start point again.
  std::vector<Vec2> points;
  bool closed = false;  ///< a whole closed contour (first point == last point)
  Vec2 start() const { return points.front(); }
  Vec2 end() const { return points.back(); }
  double length_mm() const;
};

struct ToolpathOptions {
  bool optimize = true;  ///< false: the layout's own order, each contour from its first point
  /// Leave out the parts of a cut that run along an earlier cut (parts touching at spacing 0).
  bool merge_shared_edges = false;
  double merge_tolerance_mm = 0.02;
  Vec2 start_mm{0, 0};  ///< where the head is before the sheet starts (sheet mm)
};

struct SheetToolpath {
  std::vector<Stroke> strokes;  ///< run order
  double travel_mm = 0;         ///< tool-up travel from start_mm through every stroke
  double cut_mm = 0;            ///< tool-down length (score included)
  int merged_segments = 0;      ///< pieces of cuts left out because an earlier cut ran there
};

SheetToolpath plan_toolpath(const layout::Sheet& sheet, const ToolpathOptions& options = {});

/// Tool-up travel of strokes run in this order from `start`.
double travel_length_mm(const std::vector<Stroke>& strokes, Vec2 start);

}  // namespace crdbrd::device
