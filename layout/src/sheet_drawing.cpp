/// \file sheet_drawing.cpp
/// A sheet drawn with Cairo (sheet_drawing.hpp), first moved here from render_cairo.cpp.
#include "sheet_drawing.hpp"

#include <cmath>

namespace crdbrd::layout::detail {
namespace {

void stroke_colour(cairo_t* cr, Operation op) {
  const OperationColour& c = operation_colour(op);
  cairo_set_source_rgb(cr, c.r / 255.0, c.g / 255.0, c.b / 255.0);
}

}  // namespace

void draw_sheet(cairo_t* cr, const Sheet& s, double line_width) {
  auto line_width_user = [&] {
    double w = line_width, dummy = 0;
    cairo_device_to_user_distance(cr, &w, &dummy);
    return std::fabs(w);
  };
  // A remnant's missing or used regions, light grey: not cut, there to see where the board is.
  // Each region is filled alone: regions may overlap.
  for (const PolygonWithHoles& region : s.keep_out) {
    cairo_new_path(cr);
    for (std::size_t r = 0; r <= region.holes.size(); ++r) {
      const Ring& ring = r == 0 ? region.outer : region.holes[r - 1];
      if (ring.size() < 3) continue;
      cairo_move_to(cr, ring[0].x, ring[0].y);
      for (std::size_t i = 1; i < ring.size(); ++i) cairo_line_to(cr, ring[i].x, ring[i].y);
      cairo_close_path(cr);
    }
    cairo_set_fill_rule(cr, CAIRO_FILL_RULE_EVEN_ODD);
    cairo_set_source_rgb(cr, 0.82, 0.82, 0.82);
    cairo_fill(cr);
  }
  // Parts: cut-outer minus cut-inner, even-odd, in a light cardboard colour.
  cairo_new_path(cr);
  for (const SheetPath& p : s.paths) {
    if (p.operation == Operation::score || !p.line.closed || p.line.points.size() < 3) continue;
    const auto& pts = p.line.points;
    cairo_move_to(cr, pts[0].x, pts[0].y);
    for (std::size_t i = 1; i < pts.size(); ++i) cairo_line_to(cr, pts[i].x, pts[i].y);
    cairo_close_path(cr);
  }
  cairo_set_fill_rule(cr, CAIRO_FILL_RULE_EVEN_ODD);
  cairo_set_source_rgb(cr, 0.93, 0.87, 0.76);
  cairo_fill(cr);

  // Sheet border, inside the sheet so no half of it is clipped off.
  const double half = line_width_user() / 2;
  cairo_rectangle(cr, half, half, s.width_mm - 2 * half, s.height_mm - 2 * half);
  cairo_set_source_rgb(cr, 0.55, 0.55, 0.55);
  cairo_set_line_width(cr, line_width_user());
  cairo_stroke(cr);

  cairo_set_line_join(cr, CAIRO_LINE_JOIN_ROUND);
  cairo_set_line_cap(cr, CAIRO_LINE_CAP_ROUND);
  for (Operation op : kOperations) {
    cairo_new_path(cr);
    for (const SheetPath& p : s.paths) {
      if (p.operation != op || p.line.points.empty()) continue;
      const auto& pts = p.line.points;
      cairo_move_to(cr, pts[0].x, pts[0].y);
      for (std::size_t i = 1; i < pts.size(); ++i) cairo_line_to(cr, pts[i].x, pts[i].y);
      if (p.line.closed) cairo_close_path(cr);
    }
    stroke_colour(cr, op);
    cairo_set_line_width(cr, line_width_user());
    cairo_stroke(cr);
  }
}

}  // namespace crdbrd::layout::detail
