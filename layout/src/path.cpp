#include "crdbrd/layout/path.hpp"

#include <cmath>
#include <numbers>

namespace crdbrd::layout {

const char* operation_name(Operation op) {
  switch (op) {
    case Operation::score: return "score";
    case Operation::cut_inner: return "cut-inner";
    case Operation::cut_outer: return "cut-outer";
  }
  return "?";
}

const OperationColour& operation_colour(Operation op) {
  static const OperationColour score{0, 0, 255, "#0000FF", 5}, inner{255, 0, 0, "#FF0000", 1},
      outer{0, 0, 0, "#000000", 7};
  switch (op) {
    case Operation::score: return score;
    case Operation::cut_inner: return inner;
    case Operation::cut_outer: return outer;
  }
  return outer;
}

Vec2 Placement2::apply(Vec2 p) const {
  const double a = rotation_deg * std::numbers::pi / 180.0;
  const double c = std::cos(a), s = std::sin(a);
  return {c * p.x - s * p.y + translation_mm.x, s * p.x + c * p.y + translation_mm.y};
}

}  // namespace crdbrd::layout
