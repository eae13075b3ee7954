#pragma once
// Private to the mesh readers (mesh_*.cpp): what a reader produces, the error helper and the
// message formatting they share, and the entry points load_mesh (mesh_io.cpp) calls.
#include <array>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <limits>
#include <string>
#include <string_view>
#include <vector>

#include "crdbrd/planner/error.hpp"
#include "crdbrd/planner/mesh.hpp"
#include "mesh_io_text.hpp"

namespace crdbrd::mesh_io {

using Tri = std::array<std::uint32_t, 3>;

inline constexpr std::uint32_t kNone = std::numeric_limits<std::uint32_t>::max();

/// A face of more than 3 corners as add_polygon stored it: fanned from its corner 0 into the
/// triangles first_triangle .. first_triangle + corners - 3 (corner 0, corner 1, then the far corner
/// of each fan triangle), until triangulate_polygons re-triangulates it if it is not convex.
struct RawPolygon {
  std::size_t first_triangle = 0;
  std::uint32_t corners = 0;
};

/// What a reader produces: coordinates as in the file, polygons fanned into triangles, every
/// index already checked to be in range.
struct RawMesh {
  std::vector<Vec3> vertices;
  std::vector<Tri> triangles;
  std::vector<RawPolygon> polygons;   ///< faces of more than 3 corners (for triangulate_polygons)
  std::string format;
  std::vector<std::string> warnings;  ///< what the reader converted or skipped (load_mesh reports them)
  std::size_t nonconvex_polygons = 0;  ///< set by triangulate_polygons: re-triangulated in their plane
  std::size_t nonsimple_polygons = 0;  ///< set by triangulate_polygons: outline crosses itself, left fanned
};

/// Throws the error for `path`: "<path>: <message>".
[[noreturn]] inline void fail(ExitCode code, const std::string& path, const std::string& message) {
  throw Error(code, path + ": " + message);
}

inline std::string at_line(std::size_t line) { return "line " + std::to_string(line) + ": "; }

inline std::string fmt_num(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.6g", v);
  return buf;
}
inline std::string fmt_point(Vec3 p) {
  std::string s = "(";  // appended, not "(" + ...: GCC 12 warns falsely (-Wrestrict) on that
  s += fmt_num(p.x);
  s += ", ";
  s += fmt_num(p.y);
  s += ", ";
  s += fmt_num(p.z);
  s += ")";
  return s;
}

inline bool finite(Vec3 v) { return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z); }

/// Adds a face: a triangle as it is; a polygon fanned from its corner 0 for now (right when it is
/// convex, which triangulate_polygons checks once all vertices are read: OBJ faces may refer to
/// vertices defined after them). Any triangulation of an n-gon has n - 2 triangles, so the fan's
/// slots are where the final triangles go.
inline void add_polygon(RawMesh& m, const std::vector<std::uint32_t>& poly) {
  if (poly.size() > 3) m.polygons.push_back({m.triangles.size(), static_cast<std::uint32_t>(poly.size())});
  for (std::size_t i = 1; i + 1 < poly.size(); ++i) m.triangles.push_back({poly[0], poly[i], poly[i + 1]});
}

// mesh_triangulate.cpp (CGAL's 2D constrained Delaunay triangulation)
/// Re-triangulates every polygon of `m` (m.polygons) that is not convex seen along its best-fit
/// plane's normal (Newell): projected onto that plane and triangulated there (constrained Delaunay,
/// only the triangles inside the outline kept), in the fan's slots, oriented like the polygon.
/// Convex polygons keep their fan up to 16 corners; larger ones are swept along their plane into
/// triangles that stay local (O(n), no CGAL). A polygon whose outline is not simple in its
/// plane (it crosses or overlaps itself, or repeats a corner) keeps its fan, and a warning in
/// m.warnings says how many and where. Sets m.nonconvex_polygons, m.nonsimple_polygons.
void triangulate_polygons(RawMesh& m);

// mesh_off.cpp
/// "OFF" optionally preceded by the Geomview prefixes ST, C, N, 4, n (in that order).
bool off_keyword(std::string_view tok, std::string_view* prefix = nullptr);
RawMesh read_off(std::string_view data, const std::string& path);

// mesh_stl.cpp
bool looks_binary(std::string_view data);
std::uint32_t load_le32(const char* p);
RawMesh read_stl_binary(std::string_view data, const std::string& path);
RawMesh read_stl_ascii(std::string_view data, const std::string& path);

// mesh_obj.cpp
bool obj_keyword(std::string_view tok);
RawMesh read_obj(std::string_view data, const std::string& path);

// mesh_ply.cpp
RawMesh read_ply(std::string_view data, const std::string& path);

// mesh_3mf.cpp (the only file that includes lib3mf)
/// True if `data` starts like a ZIP archive ("PK\3\4"; a 3MF file is one).
bool looks_zip(std::string_view data);
/// Reads a 3MF package: every build item's mesh (components and transforms applied), in mm.
RawMesh read_3mf(std::string_view data, const std::string& path);

/// "declares 1,000 vertices but only 312 bytes follow": refuses a count in a header that the rest
/// of the file (`bytes_left`, plus `slack` for a last line without its newline) cannot hold at
/// `min_bytes` bytes per item. `where` says whose count it is, e.g. "the OFF header".
inline void check_count_fits(const std::string& path, const std::string& where, std::uint64_t count,
                             std::string_view noun, std::uint64_t min_bytes, std::uint64_t bytes_left,
                             std::uint64_t slack, const std::string& fix) {
  if (min_bytes == 0 || count <= (bytes_left + slack) / min_bytes) return;
  throw Error(ExitCode::bad_format,
              path + ": " + where + " declares " + count_of(count, noun) + " but only " +
                  count_of(bytes_left, "byte") + " follow (each needs at least " + count_of(min_bytes, "byte") +
                  "): the count is wrong or the file is truncated" + fix);
}

// mesh_check.cpp
/// Welds, checks and repairs `raw` into the mesh load_mesh returns, filling `rep`.
Mesh finish(RawMesh raw, const std::string& path, const MeshLoadOptions& options, MeshReport& rep);

}  // namespace crdbrd::mesh_io
