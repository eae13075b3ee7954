#pragma once
/// \file mesh.hpp
/// The input triangle mesh, how it is read from a file and what was found wrong with it.
#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "crdbrd/planner/geometry.hpp"

namespace crdbrd {

/// An indexed triangle mesh in millimetres (after load_mesh's scaling), triangles counter-clockwise
/// seen from outside (load_mesh orients a closed mesh outward).
struct Mesh {
  std::vector<Vec3> vertices;
  std::vector<std::array<std::uint32_t, 3>> triangles;
  BBox3 bounds() const;
  double surface_area() const;
  double volume() const;  ///< signed; > 0 when oriented outward
};

/// How to bring a mesh file to millimetres. At most one of size_mm / scale is set;
/// with neither, the mesh is used in its file units as millimetres.
struct MeshLoadOptions {
  double size_mm = 0;   ///< > 0: scale uniformly so the largest bounding-box side is size_mm
  double scale = 0;     ///< > 0: multiply every coordinate by scale
  bool center = true;   ///< translate so the bounding-box centre is at the origin
  /// A surface that passes through itself is used with a warning (slices follow the union of the
  /// overlapping parts), unless it is crumpled — crossing triangle pairs on 5 % of its triangles or
  /// more: that is refused (Error bad_mesh) unless this is set (CLI --allow-self-intersections).
  bool allow_self_intersections = false;
  /// A named pipe (FIFO, e.g. `<(zcat mesh.stl.gz)`) is read until its writer closes it; it is
  /// given up with an error when nothing arrives for pipe_idle_timeout_s seconds or when it
  /// delivers more than pipe_max_bytes (a regular file's size is known and needs no limit).
  double pipe_idle_timeout_s = 30;
  std::uint64_t pipe_max_bytes = std::uint64_t{1} << 30;
};

/// What load_mesh found and did; warnings are things it repaired or chose (printed by the CLI).
struct MeshReport {
  std::string path;
  std::string format;            ///< "off", "stl-ascii", "stl-binary", "obj", "ply-ascii", "ply-binary", "3mf"
  std::size_t file_vertices = 0, file_triangles = 0;  ///< as read (an n-corner polygon is n - 2 triangles)
  /// Faces of more than 3 corners that are not convex: triangulated in their best-fit plane (quietly),
  /// of which nonsimple_polygons cross or overlap themselves there and were fanned (with a warning).
  std::size_t nonconvex_polygons = 0, nonsimple_polygons = 0;
  std::size_t components = 1;    ///< connected components found (the largest is kept)
  std::size_t dropped_triangles = 0;   ///< in other components and repeated-index triangles
  std::size_t degenerate_triangles = 0;///< zero-area triangles (kept for topology; harmless to slicing)
  bool flipped = false;          ///< orientation was inward and has been reversed
  /// Repairs by CGAL (only when an edge is not shared by exactly two triangles): non-manifold edges
  /// cut apart (vertices duplicated there), tiny holes filled (patch triangles added).
  std::size_t nonmanifold_edges_repaired = 0, split_vertices = 0, holes_filled = 0, hole_triangles = 0;
  /// Pairs of triangles that cross each other (counted up to one past the crumpled limit, 5 % of the
  /// triangles: then self_intersections_at_least), and one point where they do, in file coordinates.
  std::size_t self_intersections = 0;
  bool self_intersections_at_least = false;
  Vec3 self_intersection_at{0, 0, 0};
  double self_intersection_s = 0;  ///< wall time of the self-intersection check, seconds
  /// false: the check stopped at its bound of candidate pairs (fans, slivers) before it had seen
  /// every pair (a warning says so); self_intersections is then what it found until then.
  bool self_intersection_check_complete = true;
  std::size_t self_intersection_candidates = 0;  ///< pairs of triangles with overlapping boxes it tested
  std::array<double, 16> transform{};  ///< row-major 4x4, file coordinates (3MF: in mm, build transforms applied) -> returned coordinates
  std::vector<std::string> warnings;
};

/// Reads OFF, STL (ASCII and binary), OBJ, PLY (ASCII, binary little/big endian) or 3MF (its
/// unit converted to mm, build items with their components and transforms merged), chosen by
/// content and extension; text may start with a UTF-8 byte-order mark, UTF-16 text is converted
/// (with a warning). Every count in a header is checked against the bytes that follow before
/// anything is read; devices and sockets are refused, a named pipe is read within
/// options.pipe_idle_timeout_s / pipe_max_bytes. Then it welds coincident vertices; checks it is a
/// closed 2-manifold; keeps the largest connected component; orients it outward; scales and
/// centres per `options`.
/// Throws crdbrd::Error (file_unreadable, bad_format or bad_mesh) with a message naming the file,
/// the problem and what to do.
Mesh load_mesh(const std::string& path, const MeshLoadOptions& options, MeshReport* report = nullptr);

}  // namespace crdbrd
