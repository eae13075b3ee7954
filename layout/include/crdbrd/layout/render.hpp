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

/// SVG: width/height in mm with a matching viewBox (1 user unit = 1 mm), y flipped so the
/// sheet's bottom-left corner is the picture's; one <g id="score|cut-inner|cut-outer"> per
/// operation (always all three, in that order), fill none, stroke-width 0.1 (mm, user units; no
/// vector-effect, so it stays 0.1 mm in LightBurn/Inkscape); closed paths as <path d="M..Z">,
/// open ones as <polyline>. Numbers to 0.001 mm, locale-independent.
/// Throws std::out_of_range for a sheet index outside the layout.
std::string sheet_svg(const Layout& layout, int sheet);
/// DXF (AutoCAD 2000 / AC1015, ASCII, written by dxflib), $INSUNITS = 4 (mm), $MEASUREMENT = 1;
/// one layer per operation ("score" ACI 5, "cut-inner" ACI 1, "cut-outer" ACI 7), entities
/// BYLAYER; every path of 2 or more points as one LWPOLYLINE, closed flag as the path's.
std::string sheet_dxf(const Layout& layout, int sheet);
/// PNG thumbnail, the sheet's longer side `longest_side_px` pixels: white background, sheet
/// border, parts filled light (closed cut paths, even-odd), strokes in the operation colours.
std::string sheet_png(const Layout& layout, int sheet, int longest_side_px = 800);
/// PDF: a summary page (A4 landscape: job, pieces, sheets, the finished model), then one page per
/// sheet at 1:1 (page size = sheet size) with a 100 mm scale bar (shorter on sheets under
/// 120 mm) and a caption, then one assembly step per page (A4 landscape): the model so far in
/// 3D (boards shaded by their normal and by depth), the new piece highlighted with a dashed
/// outline where it starts and an arrow along its sliding direction, "piece N slides onto
/// piece M", and the sheet it is on. Pages = 1 + sheets + pieces.
/// Throws Error(write_failed) when Cairo fails.
std::string preview_pdf(const Layout& layout, const Design& design);

/// A picture of the finished model (every piece in place), drawn as boards with the assembly
/// pages' view (the same colours, shading and hidden-surface order, no highlight) on white, with
/// a caption "N pieces, A m² of board" at the bottom.
struct ModelPictureOptions {
  int width_px = 1200, height_px = 900;  ///< 16..8192 each
  int up_axis = -1;  ///< 0 = x, 1 = y, 2 = z: the axis drawn upwards; -1: the preview PDF's (y)
  double azimuth_deg = 35, elevation_deg = 25;  ///< the viewpoint around / above the up axis
  std::string title;     ///< drawn small at the top-left when not empty (e.g. mesh name, plane mode)
  bool show_ids = false;  ///< piece ids at the piece centroids
};
/// The finished model (all pieces) drawn as boards, as PNG bytes (width_px x height_px).
/// Throws Error(usage) for a size outside 16..8192 px, an up_axis other than -1..2 or an
/// elevation outside -89..89 degrees; Error(write_failed) when Cairo fails.
std::string design_png(const Design& design, const ModelPictureOptions& options = {});
/// The same picture as SVG / PDF bytes (Cairo's surfaces), size in px = pt: the SVG's
/// width/height are width_px x height_px in px, the PDF's one page is that many pt.
std::string design_svg(const Design& design, const ModelPictureOptions& options = {});
std::string design_pdf(const Design& design, const ModelPictureOptions& options = {});

}  // namespace crdbrd::layout
