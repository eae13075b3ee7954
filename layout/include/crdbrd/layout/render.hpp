#pragma once
/// \file render.hpp
/// Files for one laid-out job, returned as bytes (the caller writes them atomically):
/// per sheet an SVG and a DXF at true scale and a PNG thumbnail; a preview PDF with the sheets at
/// 1:1 and the assembly instructions.
///
/// Operation colours (SVG stroke, DXF layer colour): score = blue #0000FF (ACI 5),
/// cut-inner = red #FF0000 (ACI 1), cut-outer = black #000000 (ACI 7).
#include <string>

#include "crdbrd/layout/layout.hpp"
#include "crdbrd/planner/design.hpp"

namespace crdbrd::layout {

/// SVG: width/height in mm with a matching viewBox (1 user unit = 1 mm), one <g> per operation
/// (id = operation name), hairline strokes (0.1 mm, non-scaling).
std::string sheet_svg(const Layout& layout, int sheet);
/// DXF (AutoCAD 2000 text), $INSUNITS = 4 (mm), one layer per operation ("score",
/// "cut-inner", "cut-outer"), closed contours as closed LWPOLYLINEs.
std::string sheet_dxf(const Layout& layout, int sheet);
/// PNG thumbnail, the sheet's longer side `longest_side_px` pixels.
std::string sheet_png(const Layout& layout, int sheet, int longest_side_px = 800);
/// PDF: one page per sheet at 1:1 (page size = sheet size) with a 100 mm scale bar, then one
/// assembly step per page: the model so far drawn in 3D (boards shaded by depth), the new piece
/// highlighted, an arrow for its sliding direction, its id and its pivot's id.
std::string preview_pdf(const Layout& layout, const Design& design);

}  // namespace crdbrd::layout
