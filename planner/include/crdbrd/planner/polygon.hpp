#pragma once
/// \file polygon.hpp
/// Planar regions in a piece's (s,t) coordinates, millimetres. Boolean operations and offsets run
/// on Clipper's 64-bit integer grid (kPolygonResolution_mm) so they are exact and robust; the
/// double API scales at the edge.
#include <vector>

#include "crdbrd/planner/geometry.hpp"

namespace crdbrd {

/// Integer grid step of the boolean operations: 1e-4 mm (0.1 micrometre).
inline constexpr double kPolygonResolution_mm = 1e-4;

using Ring = std::vector<Vec2>;  ///< a closed ring, last vertex not repeated

/// One connected region: an outer ring (counter-clockwise) and its holes (clockwise).
struct PolygonWithHoles {
  Ring outer;
  std::vector<Ring> holes;
};

/// A set of disjoint connected regions.
using Region = std::vector<PolygonWithHoles>;

double signed_area(const Ring& ring);  ///< > 0 for counter-clockwise
double area(const PolygonWithHoles& polygon);
double area(const Region& region);
bool contains(const PolygonWithHoles& polygon, Vec2 p);  ///< boundary counts as inside
bool contains(const Region& region, Vec2 p);

/// Builds regions from closed rings with the non-zero rule (orientation gives inside/outside);
/// each connected component with its holes becomes one PolygonWithHoles. strictly_simple = false
/// skips Clipper's strict-simplicity pass (rings may touch at vertices): cheaper for
/// intermediate regions that go through another boolean anyway.
Region region_from_rings(const std::vector<Ring>& rings, bool strictly_simple = true);

/// Union of many rings (non-zero rule, e.g. thousands of projected triangles); cracks and gaps
/// narrower than 2 * close_mm are closed (a morphological closing).
Region union_closed(const std::vector<Ring>& rings, double close_mm);

Region intersection(const Region& a, const Region& b);
/// Union of many regions in one pass.
Region unite_all(const std::vector<Region>& regions);
Region difference(const Region& a, const Region& b);
Region unite(const Region& a, const Region& b);
/// Grows (delta > 0) or shrinks (delta < 0) by delta mm with mitred corners.
Region offset(const Region& a, double delta_mm);
/// The rectangle around the line origin + tau*dir (dir unit) for tau in [from, to], reaching
/// half_width to either side.
Region strip_region(Vec2 origin, Vec2 dir, double half_width, double from, double to);
/// The part of `a` on the side of the line through `point` where dot(x - point, normal) >= 0.
Region clip_half_plane(const Region& a, Vec2 point, Vec2 normal);
/// Douglas–Peucker simplification of every ring: no vertex moves the outline by more than
/// tolerance_mm; rings that collapse are dropped. The result is re-normalised (booleans).
Region simplify(const Region& a, double tolerance_mm);
/// Douglas–Peucker on one ring (no boolean afterwards): anchored at vertex 0 and the vertex
/// farthest from it; no point of the ring is farther than tolerance_mm from the result.
/// Linear-ish in the ring's size (an explicit stack, no recursion depth to exhaust).
Ring simplify_ring(const Ring& ring, double tolerance_mm);
/// Convex polygon (counter-clockwise) as a region.
Region convex_region(const std::vector<Vec2>& points);

/// 1D intervals [first, second] of the line p(t) = origin + t*direction (direction unit) inside
/// `region`, sorted, merged.
std::vector<std::pair<double, double>> line_intervals(const Region& region, Vec2 origin,
                                                      Vec2 direction);

}  // namespace crdbrd
