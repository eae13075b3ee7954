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

/// The colour convention of the cut files, one per operation: score blue, cut-inner red,
/// cut-outer black. SVG and PNG/PDF use `rgb`; DXF layers use the AutoCAD colour index `aci`.
struct OperationColour {
  unsigned char r, g, b;  ///< 0-255
  const char* hex;        ///< "#RRGGBB"
  int aci;                ///< 5 blue, 1 red, 7 black/white
};
const OperationColour& operation_colour(Operation op);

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
