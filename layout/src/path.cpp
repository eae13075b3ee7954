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

Vec2 Placement2::apply(Vec2 p) const {
  const double a = rotation_deg * std::numbers::pi / 180.0;
  const double c = std::cos(a), s = std::sin(a);
  return {c * p.x - s * p.y + translation_mm.x, s * p.x + c * p.y + translation_mm.y};
}

}  // namespace crdbrd::layout
