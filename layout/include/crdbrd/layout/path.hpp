#pragma once
/// \file path.hpp
/// Stroked and cut paths in millimetres, shared by tiles, sheets and the renderers.
#include <vector>

#include "crdbrd/planner/geometry.hpp"

namespace crdbrd::layout {

/// What a machine does along a path, in the order a job runs them.
enum class Operation {
  score,      ///< labels and marks: low power or a pen, never through the material
  cut_inner,  ///< holes, slits' inner features: cut before the contour they lie in
  cut_outer,  ///< outer contours: cut last, so a part never drops before its inside is cut
};
inline constexpr Operation kOperations[] = {Operation::score, Operation::cut_inner,
                                            Operation::cut_outer};
/// "score", "cut-inner", "cut-outer" (the names in layout.json, the SVG ids and the DXF layers).
const char* operation_name(Operation op);

/// An open or closed polyline (closed: the last point joins the first; it is not repeated).
struct Polyline {
  std::vector<Vec2> points;
  bool closed = false;
};

/// A rigid motion of the plane: p' = R(rotation_deg) p + translation_mm (counter-clockwise, degrees).
struct Placement2 {
  double rotation_deg = 0;
  Vec2 translation_mm{};
  Vec2 apply(Vec2 p) const;
};

}  // namespace crdbrd::layout
