#pragma once
/// \file remnant.hpp
/// Remnants: a used sheet or an offcut, read from an SVG or DXF of its outline, as stock for the
/// sheet nester (a NestBin whose keep_out holds what is not there any more).
///
/// What counts, in both formats:
/// - Only closed outlines: closed paths, polygons, rects, circles and ellipses (curves and arcs
///   flattened to within 0.05 mm); a polyline or path is also closed when its two ends meet within
///   0.01 mm. Open strokes (engraved labels, score lines) are ignored.
/// - The outline of largest area is the remnant's boundary (its edge). Every outline directly
///   inside it (inside no other outline but the boundary) is a hole: a region already cut out,
///   which no part may touch. Outlines nested deeper (the inner cuts of a part that was cut out,
///   the letters on it) are ignored: they lie in a hole anyway. An outline that repeats another
///   (same area within 0.01 %, same box within 0.01 mm) is the same outline.
/// - An outline that lies outside the boundary is an error: a remnant file holds one piece of
///   board (its edge, and the regions cut out of it), so a stray outline means the file is not
///   what the nester would think it is.
/// - The sheet files crdbrd itself writes (sheet-N.svg / sheet-N.dxf of `crdbrd layout`, told
///   apart by their "cut-outer" group or layer) do not draw the sheet's edge: for them the page
///   (the SVG's width x height, the DXF's $LIMMIN/$LIMMAX) is the boundary and every part that
///   was cut becomes a hole, unless the file does draw an outline around everything whose box is
///   the page (then that outline is the boundary, as above).
///
/// The bin: the boundary's bounding rectangle, moved so that its bottom-left corner is (0, 0),
/// y up (NestBin's frame; an SVG's y axis, which points down, is flipped). keep_out = the holes,
/// each a PolygonWithHoles with no holes of its own, plus, unless the boundary is that rectangle
/// (area within 0.01 %), the rectangle minus the boundary (outer ring: the rectangle; hole: the
/// boundary). count = 1; name = the file's name without its folder.
///
/// SVG: units from the root's width/height (mm, cm, in, pt, pc, px; none = px = 1/96 in) and
/// viewBox (preserveAspectRatio honoured); no width/height: 1 user unit = 1 px. Elements: path
/// (all commands), rect (rounded corners too), polygon, polyline, circle, ellipse, in nested
/// <g>/<a>/<switch>/<svg>, with transform attributes (matrix, translate, scale, rotate, skewX,
/// skewY). Ignored: line, text, <use>, anything in <defs>/<symbol>/<clipPath>/<mask>/<marker>/
/// <pattern>, and elements with display="none" (Inkscape's hidden layers).
/// DXF: units from $INSUNITS (0 or missing: mm; 1 in, 2 ft, 4 mm, 5 cm, 6 m). Entities of model
/// space: LWPOLYLINE and POLYLINE (closed flag, bulges), CIRCLE, ELLIPSE; LINE, ARC and open
/// polylines chained into closed loops where their ends meet within 0.01 mm. Ignored: SPLINE,
/// INSERT (block references), TEXT, polygon and polyface meshes, entities inside block
/// definitions.
#include <string>
#include <vector>

#include "crdbrd/layout/nest.hpp"
#include "crdbrd/planner/polygon.hpp"

namespace crdbrd::layout {

/// Reads a remnant from an SVG or DXF file (by extension, case-insensitive: .svg, .dxf).
/// Throws Error naming the file, the problem and the fix: usage (another extension),
/// file_unreadable (missing or unreadable), bad_format (not XML/DXF, unsupported units, no
/// closed outline, outlines outside the boundary).
NestBin read_remnant(const std::string& path);

/// The same from closed outlines in mm, y up (for tests and other formats): shared by both
/// readers. Each ring is closed (last point not repeated), of either orientation. `name` is the
/// NestBin's name and what the errors call the input. Throws Error(bad_format).
NestBin remnant_from_rings(std::vector<Ring> closed_rings, const std::string& name);

}  // namespace crdbrd::layout
