#pragma once
/// \file test_support.hpp
/// Helpers shared by the planner's unit tests (tests/planner/test_*.cpp): rectangles, meshes built
/// in code (voxel sets, boxes), the test-data lookup and the elephant, and catching crdbrd::Error.
/// Everything is in crdbrd::test_support; a test file says `using namespace test_support;`.
#include <algorithm>
#include <array>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <optional>
#include <set>
#include <string>
#include <tuple>
#include <utility>
#include <vector>

#include "crdbrd/planner/error.hpp"
#include "crdbrd/planner/mesh.hpp"
#include "crdbrd/planner/polygon.hpp"

namespace crdbrd::test_support {

// ------------------------------------------------------------------------------------------------
// Rectangles and regions

/// Axis-aligned rectangle [x0,x1]x[y0,y1], counter-clockwise.
inline Ring rect(double x0, double y0, double x1, double y1) { return {{x0, y0}, {x1, y0}, {x1, y1}, {x0, y1}}; }
inline Region rect_region(double x0, double y0, double x1, double y1) {
  return {PolygonWithHoles{rect(x0, y0, x1, y1), {}}};
}

inline std::size_t hole_count(const Region& r) {
  std::size_t n = 0;
  for (const auto& p : r) n += p.holes.size();
  return n;
}

// ------------------------------------------------------------------------------------------------
// Meshes built in code

using Voxel = std::tuple<int, int, int>;

/// The closed surface of a set of unit voxels (scaled by `size`, shifted by `lo`): every face
/// between a filled and an empty cell as two triangles, counter-clockwise seen from outside,
/// vertices welded on the integer lattice. A cube of n^3 voxels is a subdivided cube with vertex
/// layers at every integer coordinate.
inline Mesh voxel_mesh(const std::set<Voxel>& voxels, double size = 1, Vec3 lo = {0, 0, 0}) {
  Mesh m;
  std::map<Voxel, std::uint32_t> index;
  auto vid = [&](int x, int y, int z) {
    auto [it, fresh] = index.try_emplace({x, y, z}, static_cast<std::uint32_t>(m.vertices.size()));
    if (fresh) m.vertices.push_back({lo.x + size * x, lo.y + size * y, lo.z + size * z});
    return it->second;
  };
  for (auto [x, y, z] : voxels) {
    for (int axis = 0; axis < 3; ++axis)
      for (int side : {0, 1}) {
        int n[3] = {x, y, z};
        n[axis] += side ? 1 : -1;
        if (voxels.count({n[0], n[1], n[2]})) continue;
        // The face at coordinate (x,y,z)[axis] + side, spanned by the two other axes a, b with
        // (axis, a, b) cyclic so that e_a x e_b = +e_axis.
        const int a = (axis + 1) % 3, b = (axis + 2) % 3;
        auto corner = [&](int da, int db) {
          int c[3] = {x, y, z};
          c[axis] += side;
          c[a] += da;
          c[b] += db;
          return vid(c[0], c[1], c[2]);
        };
        const std::uint32_t q0 = corner(0, 0), q1 = corner(1, 0), q2 = corner(1, 1), q3 = corner(0, 1);
        if (side) {  // outward normal +e_axis: (0,0),(1,0),(1,1),(0,1) is counter-clockwise
          m.triangles.push_back({q0, q1, q2});
          m.triangles.push_back({q0, q2, q3});
        } else {
          m.triangles.push_back({q0, q2, q1});
          m.triangles.push_back({q0, q3, q2});
        }
      }
  }
  return m;
}

/// The nx x ny x nz voxels with their lowest corner at (ox, oy, oz).
inline std::set<Voxel> block(int nx, int ny, int nz, int ox = 0, int oy = 0, int oz = 0) {
  std::set<Voxel> s;
  for (int x = 0; x < nx; ++x)
    for (int y = 0; y < ny; ++y)
      for (int z = 0; z < nz; ++z) s.insert({ox + x, oy + y, oz + z});
  return s;
}

/// Every triangle split into four at its edge midpoints (a shared edge shares its midpoint, so a
/// closed mesh stays closed).
inline void split_in_four(Mesh& m) {
  std::map<std::pair<std::uint32_t, std::uint32_t>, std::uint32_t> mid;
  auto midpoint = [&](std::uint32_t a, std::uint32_t b) {
    auto [it, fresh] = mid.emplace(std::minmax(a, b), static_cast<std::uint32_t>(m.vertices.size()));
    if (fresh) m.vertices.push_back(0.5 * (m.vertices[a] + m.vertices[b]));
    return it->second;
  };
  std::vector<std::array<std::uint32_t, 3>> next;
  next.reserve(4 * m.triangles.size());
  for (const auto& t : m.triangles) {
    const std::uint32_t ab = midpoint(t[0], t[1]), bc = midpoint(t[1], t[2]), ca = midpoint(t[2], t[0]);
    next.insert(next.end(), {{t[0], ab, ca}, {ab, t[1], bc}, {ca, bc, t[2]}, {ab, bc, ca}});
  }
  m.triangles = std::move(next);
}

/// The 12-triangle box [lo, hi], counter-clockwise seen from outside.
inline Mesh box_mesh(Vec3 lo, Vec3 hi) {
  Mesh m;
  for (int i = 0; i < 8; ++i)
    m.vertices.push_back({(i & 1) ? hi.x : lo.x, (i & 2) ? hi.y : lo.y, (i & 4) ? hi.z : lo.z});
  const std::uint32_t quads[6][4] = {{0, 2, 3, 1}, {4, 5, 7, 6}, {0, 1, 5, 4}, {2, 6, 7, 3}, {0, 4, 6, 2}, {1, 3, 7, 5}};
  for (const auto& q : quads) {
    m.triangles.push_back({q[0], q[1], q[2]});
    m.triangles.push_back({q[0], q[2], q[3]});
  }
  return m;
}

// ------------------------------------------------------------------------------------------------
// Test data (CGAL's data/meshes): $CRDBRD_TEST_DATA, else the build's CRDBRD_TEST_DATA_DEFAULT

/// The test-data directory ("" if there is none).
inline std::string data_dir() {
  const char* d = (std::getenv("CRDBRD_TEST_DATA") ? std::getenv("CRDBRD_TEST_DATA") : CRDBRD_TEST_DATA_DEFAULT);
  return d ? d : "";
}

/// The path of a test-data file, or "" if it is not there.
inline std::string data_file(const char* name) {
  const std::string d = data_dir();
  if (d.empty()) return {};
  const std::filesystem::path p = std::filesystem::path(d) / name;
  return std::filesystem::exists(p) ? p.string() : std::string();
}

/// The elephant scaled to 200 mm, loaded once; nullptr without test data.
inline const Mesh* elephant() {
  static const Mesh* m = []() -> const Mesh* {
    const std::string path = data_file("elephant.off");
    if (path.empty()) return nullptr;
    MeshLoadOptions o;
    o.size_mm = 200;
    return new Mesh(load_mesh(path, o));
  }();
  return m;
}

// ------------------------------------------------------------------------------------------------
// Errors

/// The crdbrd::Error that f() throws, or nothing if it returns.
template <class F>
std::optional<Error> caught(F&& f) {
  try {
    f();
  } catch (const Error& e) {
    return e;
  }
  return std::nullopt;
}

/// The Error f() throws, or Error(ExitCode::ok, "no error") if it returns.
template <class F>
Error error_of(F&& f) {
  const std::optional<Error> e = caught(f);
  return e ? *e : Error(ExitCode::ok, "no error");
}

/// The exit code of the Error f() throws, or ExitCode::ok if it returns.
template <class F>
ExitCode code_of(F&& f) {
  const std::optional<Error> e = caught(f);
  return e ? e->code() : ExitCode::ok;
}

/// The message of the Error f() throws, or "" if it returns.
template <class F>
std::string message_of(F&& f) {
  const std::optional<Error> e = caught(f);
  return e ? std::string(e->what()) : std::string();
}

}  // namespace crdbrd::test_support
