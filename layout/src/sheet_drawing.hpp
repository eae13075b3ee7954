#pragma once
/// \file sheet_drawing.hpp
/// Private to crdbrd::layout: a sheet drawn with Cairo the way every page and thumbnail shows it
/// (a remnant's keep-out regions light grey, parts filled light cardboard, grey sheet border,
/// strokes in the operation colours). Shared by render_cairo.cpp (thumbnail, preview sheet
/// pages) and render_tiles.cpp (tiled print).
#include <cairo.h>

#include "crdbrd/layout/layout.hpp"

namespace crdbrd::layout::detail {

/// Draws a sheet in the current user space, which maps sheet mm with y up (the caller sets up
/// the transformation). `line_width` is in device units (so strokes stay hairlines).
void draw_sheet(cairo_t* cr, const Sheet& s, double line_width);

}  // namespace crdbrd::layout::detail
