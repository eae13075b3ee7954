#pragma once
// Private to mesh_check.cpp: the steps of load_mesh that use CGAL's Polygon Mesh Processing
// (implemented in mesh_repair.cpp, the only mesh file that includes CGAL). Coordinates are the
// file's; nothing here reads or writes files.
#include <cstddef>
#include <cstdint>
#include <vector>

#include "crdbrd/planner/geometry.hpp"
#include "mesh_io_common.hpp"

namespace crdbrd::mesh_io {

/// One boundary cycle found by repair_soup.
struct RepairedHole {
  std::size_t edges = 0;    ///< boundary edges around it
  double patch_area = 0;    ///< area of the triangles that fill it (file units squared; 0 if not filled)
  Vec3 at{};                ///< centroid of its boundary vertices (file coordinates)
  bool filled = false;      ///< false: more than max_hole_edges edges, or the triangulation failed
};

struct SoupRepair {
  std::size_t split_vertices = 0;    ///< vertices duplicated to cut non-manifold edges and vertices apart
  std::size_t reversed = 0;          ///< triangles whose orientation CGAL reversed
  std::size_t added_triangles = 0;   ///< triangles of all hole patches
  std::vector<RepairedHole> holes;   ///< every boundary cycle after the cut, filled or not
};

/// Repairs a welded triangle soup that is not a closed 2-manifold: cuts it apart at non-manifold
/// edges and vertices (CGAL orient_polygon_soup, which duplicates the vertices there), then fills
/// every boundary cycle of at most `max_hole_edges` edges (CGAL triangulate_hole). V and T are
/// replaced by the result: V gains the duplicated vertices, T keeps the input triangles in order
/// (some reversed) followed by the patches. Holes that are not filled stay open.
SoupRepair repair_soup(std::vector<Vec3>& V, std::vector<Tri>& T, std::size_t max_hole_edges);

struct SelfIntersections {
  std::size_t pairs = 0;       ///< pairs of triangles found to cross each other
  bool at_least = false;       ///< the search stopped early: there may be more
  bool stopped_early = false;  ///< it stopped at max_candidates, not at the limit of pairs
  std::size_t candidates = 0;  ///< pairs of triangles whose bounding boxes overlap, tested
  Vec3 example{};              ///< a point where two of them cross (file coordinates)
};

/// Pairs of triangles of a mesh that cross each other: an edge of one passes through the other's
/// interior, or they overlap in a common plane; touching (at a corner, along an edge, a corner on
/// an edge) is not crossing, and corners count as shared when their coordinates are equal (so a
/// surface cut apart along a non-manifold edge, which touches itself there, does not count).
/// Zero-area triangles are skipped. Candidates are the pairs whose bounding boxes overlap (CGAL's
/// box_self_intersection_d), tested with exact predicates. Stops counting at `limit` pairs, and
/// after `max_candidates` candidates (long thin triangles meeting at one point, a fan, overlap each
/// other's boxes by the square of their number).
SelfIntersections find_self_intersections(const std::vector<Vec3>& V, const std::vector<Tri>& T,
                                          std::size_t limit, std::size_t max_candidates);

}  // namespace crdbrd::mesh_io
