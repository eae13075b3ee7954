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

/// What a reader produces: coordinates as in the file, polygons fanned into triangles, every
/// index already checked to be in range.
struct RawMesh {
  std::vector<Vec3> vertices;
  std::vector<Tri> triangles;
  std::string format;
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
inline std::string fmt_point(Vec3 p) { return "(" + fmt_num(p.x) + ", " + fmt_num(p.y) + ", " + fmt_num(p.z) + ")"; }

inline bool finite(Vec3 v) { return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z); }

inline void add_polygon(RawMesh& m, const std::vector<std::uint32_t>& poly) {
  for (std::size_t i = 1; i + 1 < poly.size(); ++i) m.triangles.push_back({poly[0], poly[i], poly[i + 1]});
}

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

// mesh_check.cpp
/// Welds, checks and repairs `raw` into the mesh load_mesh returns, filling `rep`.
Mesh finish(RawMesh raw, const std::string& path, const MeshLoadOptions& options, MeshReport& rep);

}  // namespace crdbrd::mesh_io
