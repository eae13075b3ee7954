#pragma once
/// \file nest_geometry.hpp
/// Private integer-grid geometry of the nester (Clipper 6.4 types): conservative simplification,
/// convex decomposition of polygons with holes, and no-fit polygons as unions of convex
/// Minkowski sums. Everything here is exact on the integer grid, except where a comment says it
/// errs on the safe side (a shape only ever grows).
#include <polyclipping/clipper.hpp>

#include <vector>

namespace crdbrd::layout::nestgeo {

using ClipperLib::cInt;
using ClipperLib::IntPoint;
using ClipperLib::Path;
using ClipperLib::Paths;

struct Box {
  cInt minx = 0, miny = 0, maxx = 0, maxy = 0;
};
Box bounds(const Paths& paths);
Box bounds(const Path& path);

/// Douglas–Peucker on a closed ring with the given tolerance (grid units).
Path simplify_ring(const Path& ring, double tolerance);

/// A region (outer rings positive, holes negative) grown by `delta` grid units (mitred), then
/// simplified so that it still contains the region grown by delta - tolerance: callers pass
/// delta >= tolerance to keep the original inside. tolerance 0: no simplification.
Paths grow_and_simplify(const Paths& region, double delta, double tolerance);

/// Convex pieces (counter-clockwise) whose union is the region. Holes are cut open with
/// overlapping vertical cuts; a piece that cannot be triangulated falls back to its convex
/// hull (larger: safe for nesting).
std::vector<Path> convex_pieces(const Paths& region);

/// Convex hull (counter-clockwise, no collinear points) of a point set.
Path convex_hull(std::vector<IntPoint> pts);

/// The no-fit polygon of `moving` around `fixed` (both given as convex pieces, each in its own
/// frame): the set of translations t for which fixed and moving + t overlap with positive area,
/// i.e. fixed ⊕ (−moving), as a union with real holes.
Paths no_fit_polygon(const std::vector<Path>& fixed_pieces, const std::vector<Path>& moving_pieces);

/// Appends `ring` moved by (dx, dy) to `out`, with fewer vertices where that changes nothing
/// inside `box`: of a run of consecutive vertices strictly beyond one side of the box only the
/// first and the last are kept (the chord between them stays beyond that side too, so the ring's
/// winding numbers inside the box, and the edges there, are exactly the same); a ring wholly
/// beyond one side is left out.
void append_cropped(Paths& out, const Path& ring, cInt dx, cInt dy, const Box& box);

}  // namespace crdbrd::layout::nestgeo
