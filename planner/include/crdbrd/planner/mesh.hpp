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
};

/// What load_mesh found and did; warnings are things it repaired or chose (printed by the CLI).
struct MeshReport {
  std::string path;
  std::string format;            ///< "off", "stl-ascii", "stl-binary", "obj", "ply-ascii", "ply-binary"
  std::size_t file_vertices = 0, file_triangles = 0;  ///< as read (polygons fanned into triangles)
  std::size_t components = 1;    ///< connected components found (the largest is kept)
  std::size_t dropped_triangles = 0;   ///< in other components and repeated-index triangles
  std::size_t degenerate_triangles = 0;///< zero-area triangles (kept for topology; harmless to slicing)
  bool flipped = false;          ///< orientation was inward and has been reversed
  std::array<double, 16> transform{};  ///< row-major 4x4, file coordinates -> returned coordinates
  std::vector<std::string> warnings;
};

/// Reads OFF, STL (ASCII and binary), OBJ or PLY (ASCII, binary little/big endian), chosen by
/// content and extension; welds coincident vertices; checks it is a closed 2-manifold; keeps the
/// largest connected component; orients it outward; scales and centres per `options`.
/// Throws crdbrd::Error (file_unreadable, bad_format or bad_mesh) with a message naming the file,
/// the problem and what to do.
Mesh load_mesh(const std::string& path, const MeshLoadOptions& options, MeshReport* report = nullptr);

}  // namespace crdbrd
