// Tests of load_mesh (planner/src/mesh_io.cpp) and the Mesh measurements (planner/src/mesh.cpp).
// Small meshes are generated in every supported format in a temporary directory; real meshes come
// from CGAL's data set (env var CRDBRD_TEST_DATA, set by CTest).
#include <gtest/gtest.h>
#include <unistd.h>

#include <bit>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <string>
#include <vector>

#include "crdbrd/planner/error.hpp"
#include "crdbrd/planner/mesh.hpp"
#include "mesh_file_test.hpp"
#include "test_support.hpp"

namespace crdbrd {
namespace {

using namespace test_support;

namespace fs = std::filesystem;

// ------------------------------------------------------------------------------------------------
// Test meshes as polygon soups, and writers for every format.

struct Soup {
  std::vector<Vec3> v;
  std::vector<std::vector<std::uint32_t>> f;  // polygons, counter-clockwise seen from outside
};

/// Axis-aligned cube from `lo` with side `side`, as 6 outward quads. Vertex i has x, y, z bits
/// i&1, i&2, i&4.
Soup cube(Vec3 lo = {1, 2, 3}, double side = 2) {
  Soup s;
  for (int i = 0; i < 8; ++i)
    s.v.push_back({lo.x + side * (i & 1), lo.y + side * ((i >> 1) & 1), lo.z + side * ((i >> 2) & 1)});
  s.f = {{0, 2, 3, 1}, {4, 5, 7, 6}, {0, 1, 5, 4}, {2, 6, 7, 3}, {0, 4, 6, 2}, {1, 3, 7, 5}};
  return s;
}

Soup tetrahedron() {
  Soup s;
  s.v = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
  s.f = {{0, 2, 1}, {0, 1, 3}, {0, 3, 2}, {1, 2, 3}};
  return s;
}

Soup triangulated(Soup s) {
  std::vector<std::vector<std::uint32_t>> tris;
  for (const auto& p : s.f)
    for (std::size_t i = 1; i + 1 < p.size(); ++i) tris.push_back({p[0], p[i], p[i + 1]});
  s.f = tris;
  return s;
}

Soup shifted(Soup s, Vec3 d) {
  for (Vec3& v : s.v) v = v + d;
  return s;
}

Soup merged(Soup a, const Soup& b) {
  const auto base = static_cast<std::uint32_t>(a.v.size());
  a.v.insert(a.v.end(), b.v.begin(), b.v.end());
  for (auto p : b.f) {
    for (auto& i : p) i += base;
    a.f.push_back(p);
  }
  return a;
}

std::string num(double x) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.17g", x);
  return buf;
}

std::string to_off(const Soup& s) {
  std::string out = "OFF\n" + std::to_string(s.v.size()) + " " + std::to_string(s.f.size()) + " 0\n";
  for (const Vec3& p : s.v) out += num(p.x) + " " + num(p.y) + " " + num(p.z) + "\n";
  for (const auto& f : s.f) {
    out += std::to_string(f.size());
    for (auto i : f) (out += ' ') += std::to_string(i);
    out += "\n";
  }
  return out;
}

std::string to_stl_ascii(const Soup& soup) {
  const Soup s = triangulated(soup);
  std::string out = "solid test\n";
  for (const auto& f : s.f) {
    out += "  facet normal 0 0 0\n    outer loop\n";
    for (auto i : f) out += "      vertex " + num(s.v[i].x) + " " + num(s.v[i].y) + " " + num(s.v[i].z) + "\n";
    out += "    endloop\n  endfacet\n";
  }
  return out + "endsolid test\n";
}

void put_le32(std::string& out, std::uint32_t v) {
  for (int i = 0; i < 4; ++i) out += static_cast<char>((v >> (8 * i)) & 0xff);
}
void put_le_float(std::string& out, float f) { put_le32(out, std::bit_cast<std::uint32_t>(f)); }

/// Binary STL; the 80-byte header starts with `header` (often "solid ..." in the wild).
std::string to_stl_binary(const Soup& soup, const std::string& header = "solid binary STL written by a test") {
  const Soup s = triangulated(soup);
  std::string out = header;
  out.resize(80, ' ');
  put_le32(out, static_cast<std::uint32_t>(s.f.size()));
  for (const auto& f : s.f) {
    for (int k = 0; k < 3; ++k) put_le_float(out, 0.0f);
    for (auto i : f) {
      put_le_float(out, static_cast<float>(s.v[i].x));
      put_le_float(out, static_cast<float>(s.v[i].y));
      put_le_float(out, static_cast<float>(s.v[i].z));
    }
    out += std::string(2, '\0');
  }
  return out;
}

/// OBJ using every face-vertex form in turn (v, v/vt, v/vt/vn, v//vn) and, for odd faces,
/// negative (relative) indices.
std::string to_obj(const Soup& s) {
  std::string out = "# test OBJ\nmtllib test.mtl\no thing\n";
  for (const Vec3& p : s.v) out += "v " + num(p.x) + " " + num(p.y) + " " + num(p.z) + "\n";
  out += "vt 0 0\nvt 1 0\nvn 0 0 1\ng part\nusemtl paper\ns off\n";
  const auto nv = static_cast<long>(s.v.size());
  for (std::size_t fi = 0; fi < s.f.size(); ++fi) {
    out += "f";
    for (auto i : s.f[fi]) {
      const long idx = fi % 2 == 0 ? static_cast<long>(i) + 1 : static_cast<long>(i) - nv;
      const std::string v = std::to_string(idx);
      switch ((fi / 2) % 4) {
        case 0: out += " " + v; break;
        case 1: out += " " + v + "/1"; break;
        case 2: out += " " + v + "/2/1"; break;
        default: out += " " + v + "//1"; break;
      }
    }
    out += "\n";
  }
  return out;
}

std::string ply_header(const Soup& s, const std::string& format, const std::string& xyz_type,
                       const std::string& list_types, const std::string& list_name) {
  return "ply\nformat " + format + " 1.0\ncomment written by test_mesh_io\n"
         "element vertex " + std::to_string(s.v.size()) + "\n"
         "property " + xyz_type + " x\nproperty " + xyz_type + " y\nproperty " + xyz_type + " z\n"
         "property float nx\nproperty uchar red\n"
         "element face " + std::to_string(s.f.size()) + "\n"
         "property uchar flags\nproperty list " + list_types + " " + list_name + "\nproperty int label\n"
         "element edge 1\nproperty int vertex1\nproperty int vertex2\nproperty list uchar float weights\n"
         "end_header\n";
}

std::string to_ply_ascii(const Soup& s) {
  std::string out = ply_header(s, "ascii", "double", "uchar int", "vertex_indices");
  for (const Vec3& p : s.v) out += num(p.x) + " " + num(p.y) + " " + num(p.z) + " 0.5 255\n";
  for (const auto& f : s.f) {
    out += "7 " + std::to_string(f.size());
    for (auto i : f) (out += ' ') += std::to_string(i);
    out += " -1\n";
  }
  return out + "0 1 2 0.25 0.75\n";
}

template <class T>
void put(std::string& out, T value, bool big_endian) {
  char b[sizeof(T)];
  std::memcpy(b, &value, sizeof(T));
  if (big_endian != (std::endian::native == std::endian::big)) std::reverse(b, b + sizeof(T));
  out.append(b, sizeof(T));
}

/// Binary PLY: float coordinates and ushort/uint lists for big endian, double and uchar/int for
/// little endian, so that several types are exercised.
std::string to_ply_binary(const Soup& s, bool big_endian) {
  std::string out = big_endian ? ply_header(s, "binary_big_endian", "float", "ushort uint", "vertex_index")
                               : ply_header(s, "binary_little_endian", "double", "uchar int", "vertex_indices");
  for (const Vec3& p : s.v) {
    for (int c = 0; c < 3; ++c) {
      if (big_endian) put<float>(out, static_cast<float>(p[c]), true);
      else put<double>(out, p[c], false);
    }
    put<float>(out, 0.5f, big_endian);
    put<std::uint8_t>(out, 255, big_endian);
  }
  for (const auto& f : s.f) {
    put<std::uint8_t>(out, 7, big_endian);
    if (big_endian) put<std::uint16_t>(out, static_cast<std::uint16_t>(f.size()), true);
    else put<std::uint8_t>(out, static_cast<std::uint8_t>(f.size()), false);
    for (auto i : f) {
      if (big_endian) put<std::uint32_t>(out, i, true);
      else put<std::int32_t>(out, static_cast<std::int32_t>(i), false);
    }
    put<std::int32_t>(out, -1, big_endian);
  }
  put<std::int32_t>(out, 0, big_endian);
  put<std::int32_t>(out, 1, big_endian);
  put<std::uint8_t>(out, 2, big_endian);
  put<float>(out, 0.25f, big_endian);
  put<float>(out, 0.75f, big_endian);
  return out;
}

// ------------------------------------------------------------------------------------------------
// Fixture: a fresh temporary directory per test.

class MeshIo : public mesh_test::MeshFileTest {};
using mesh_test::has_warning;
using mesh_test::in_file_units;

/// Loads `path` expecting an Error with `code` whose message names the file and contains `phrase`.
::testing::AssertionResult fails_with(const std::string& path, ExitCode code, const std::string& phrase,
                                      const MeshLoadOptions& options = {}) {
  try {
    load_mesh(path, options);
  } catch (const Error& e) {
    const std::string msg = e.what();
    if (e.code() != code)
      return ::testing::AssertionFailure() << "exit code " << e.exit_code() << " instead of "
                                           << static_cast<int>(code) << ": " << msg;
    if (msg.find(phrase) == std::string::npos)
      return ::testing::AssertionFailure() << "message lacks \"" << phrase << "\": " << msg;
    if (code != ExitCode::usage && msg.find(fs::path(path).filename().string()) == std::string::npos)
      return ::testing::AssertionFailure() << "message does not name the file: " << msg;
    return ::testing::AssertionSuccess() << msg;
  } catch (const std::exception& e) {
    return ::testing::AssertionFailure() << "not a crdbrd::Error: " << e.what();
  }
  return ::testing::AssertionFailure() << "loaded without error";
}

std::string warnings(const MeshReport& r) {
  std::string s;
  for (const auto& w : r.warnings) s += "\n  " + w;
  return s;
}

void expect_cube(const Mesh& m, const MeshReport& r, const std::string& format) {
  EXPECT_EQ(r.format, format);
  EXPECT_EQ(m.vertices.size(), 8u);
  EXPECT_EQ(m.triangles.size(), 12u);
  EXPECT_EQ(r.file_triangles, 12u);
  EXPECT_EQ(r.components, 1u);
  EXPECT_FALSE(r.flipped);
  EXPECT_NEAR(m.volume(), 8.0, 1e-9);
  EXPECT_NEAR(m.surface_area(), 24.0, 1e-9);
  const BBox3 b = m.bounds();
  EXPECT_EQ(b.min, (Vec3{1, 2, 3}));
  EXPECT_EQ(b.max, (Vec3{3, 4, 5}));
}

// ------------------------------------------------------------------------------------------------
// Every format

TEST_F(MeshIo, OffCubeOfQuadsIsFanned) {
  MeshReport r;
  const Mesh m = load_mesh(write("cube.off", to_off(cube())), in_file_units(), &r);
  expect_cube(m, r, "off");
  EXPECT_EQ(r.file_vertices, 8u);
  EXPECT_TRUE(r.warnings.empty()) << warnings(r);
  EXPECT_EQ(r.path, (dir_ / "cube.off").string());
}

TEST_F(MeshIo, OffHeaderVariants) {
  // Counts on the header line, comments, blank lines, CRLF, colours after indices (COFF).
  const std::string coff =
      "# a comment before the header\r\nCOFF 4 4 6\r\n\r\n# vertices with RGBA\r\n"
      "0 0 0 1 0 0 1\r\n1 0 0 0 1 0 1  # trailing comment\r\n0 1 0 0 0 1 1\r\n0 0 1 1 1 1 1\r\n"
      "3 0 2 1 255 0 0\r\n3 0 1 3 0 255 0\r\n3 0 3 2\r\n3 1 2 3 0.5 0.5 0.5 1\r\n";
  MeshReport r;
  Mesh m = load_mesh(write("tetra.off", coff), in_file_units(), &r);
  EXPECT_EQ(m.triangles.size(), 4u);
  EXPECT_NEAR(m.volume(), 1.0 / 6, 1e-12);
  // NOFF (normals after coordinates), counts on their own line after a comment.
  const std::string noff =
      "NOFF\n# counts next\n4 4 0\n0 0 0 0 0 -1\n1 0 0 1 0 0\n0 1 0 0 1 0\n0 0 1 0 0 1\n"
      "3 0 2 1\n3 0 1 3\n3 0 3 2\n3 1 2 3\n";
  m = load_mesh(write("tetra_n.off", noff), in_file_units());
  EXPECT_NEAR(m.volume(), 1.0 / 6, 1e-12);
  // No header keyword at all: accepted for a .off file.
  m = load_mesh(write("headerless.off", to_off(cube()).substr(4)), in_file_units());
  EXPECT_NEAR(m.volume(), 8.0, 1e-9);
  // A pentagon and a hexagon are fanned (a pentagonal prism: 2 x 3 + 5 x 2 = 16 triangles).
  Soup prism;
  for (int k = 0; k < 2; ++k)
    for (int i = 0; i < 5; ++i)
      prism.v.push_back({std::cos(2 * std::numbers::pi * i / 5), std::sin(2 * std::numbers::pi * i / 5), static_cast<double>(k)});
  prism.f = {{4, 3, 2, 1, 0}, {5, 6, 7, 8, 9}};
  for (std::uint32_t i = 0; i < 5; ++i) prism.f.push_back({i, (i + 1) % 5, 5 + (i + 1) % 5, 5 + i});
  m = load_mesh(write("prism.off", to_off(prism)), in_file_units(), &r);
  EXPECT_EQ(m.triangles.size(), 16u);
  EXPECT_NEAR(m.volume(), 2.5 * std::sin(2 * std::numbers::pi / 5), 1e-12);
}

TEST_F(MeshIo, StlAsciiIsWelded) {
  MeshReport r;
  const Mesh m = load_mesh(write("cube.stl", to_stl_ascii(cube())), in_file_units(), &r);
  expect_cube(m, r, "stl-ascii");
  EXPECT_EQ(r.file_vertices, 36u);
  EXPECT_TRUE(r.warnings.empty()) << warnings(r);  // welding is normal for STL: no warning
}

TEST_F(MeshIo, StlBinaryEvenWhenHeaderSaysSolid) {
  MeshReport r;
  Mesh m = load_mesh(write("cube.stl", to_stl_binary(cube())), in_file_units(), &r);
  expect_cube(m, r, "stl-binary");
  EXPECT_EQ(r.file_vertices, 36u);
  m = load_mesh(write("cube2.stl", to_stl_binary(cube(), "")), in_file_units(), &r);
  expect_cube(m, r, "stl-binary");
}

TEST_F(MeshIo, ObjAllFaceFormsAndNegativeIndices) {
  MeshReport r;
  const Mesh m = load_mesh(write("cube.obj", to_obj(cube())), in_file_units(), &r);
  expect_cube(m, r, "obj");
  EXPECT_TRUE(r.warnings.empty()) << warnings(r);
}

TEST_F(MeshIo, PlyAsciiAndBinaryBothEndians) {
  MeshReport r;
  Mesh m = load_mesh(write("a.ply", to_ply_ascii(cube())), in_file_units(), &r);
  expect_cube(m, r, "ply-ascii");
  m = load_mesh(write("le.ply", to_ply_binary(cube(), false)), in_file_units(), &r);
  expect_cube(m, r, "ply-binary");
  m = load_mesh(write("be.ply", to_ply_binary(cube(), true)), in_file_units(), &r);
  expect_cube(m, r, "ply-binary");
}

TEST_F(MeshIo, TetrahedronInEveryFormatAgrees) {
  const Soup t = tetrahedron();
  for (const std::string& path :
       {write("t.off", to_off(t)), write("ta.stl", to_stl_ascii(t)), write("tb.stl", to_stl_binary(t)),
        write("t.obj", to_obj(t)), write("t.ply", to_ply_ascii(t)), write("tle.ply", to_ply_binary(t, false)),
        write("tbe.ply", to_ply_binary(t, true))}) {
    MeshReport r;
    const Mesh m = load_mesh(path, in_file_units(), &r);
    EXPECT_EQ(m.vertices.size(), 4u) << path;
    EXPECT_EQ(m.triangles.size(), 4u) << path;
    EXPECT_NEAR(m.volume(), 1.0 / 6, 1e-7) << path;
    EXPECT_FALSE(r.flipped) << path;
  }
}

TEST_F(MeshIo, ContentWinsOverExtension) {
  MeshReport r;
  Mesh m = load_mesh(write("really_off.stl", to_off(cube())), in_file_units(), &r);
  expect_cube(m, r, "off");
  EXPECT_TRUE(has_warning(r, "holds OFF data although its name says STL")) << warnings(r);
  m = load_mesh(write("no_extension", to_ply_binary(cube(), false)), in_file_units(), &r);
  expect_cube(m, r, "ply-binary");
  m = load_mesh(write("mesh.txt", to_obj(cube())), in_file_units(), &r);
  expect_cube(m, r, "obj");
  m = load_mesh(write("mesh.dat", to_stl_binary(cube())), in_file_units(), &r);
  expect_cube(m, r, "stl-binary");
}

// ------------------------------------------------------------------------------------------------
// Repairs

TEST_F(MeshIo, InwardMeshIsFlipped) {
  Soup s = cube();
  for (auto& f : s.f) std::reverse(f.begin(), f.end());
  MeshReport r;
  const Mesh m = load_mesh(write("inward.off", to_off(s)), in_file_units(), &r);
  EXPECT_TRUE(r.flipped);
  EXPECT_NEAR(m.volume(), 8.0, 1e-9);
  EXPECT_TRUE(has_warning(r, "faced inward")) << warnings(r);
}

TEST_F(MeshIo, InconsistentOrientationIsRepaired) {
  Soup s = triangulated(cube());
  std::reverse(s.f[3].begin(), s.f[3].end());
  std::reverse(s.f[7].begin(), s.f[7].end());
  MeshReport r;
  const Mesh m = load_mesh(write("mixed.obj", to_obj(s)), in_file_units(), &r);
  EXPECT_FALSE(r.flipped);
  EXPECT_NEAR(m.volume(), 8.0, 1e-9);
  EXPECT_TRUE(has_warning(r, "re-oriented 2 of 12 triangles")) << warnings(r);
  // Every edge is now used once in each direction.
  std::vector<std::pair<std::uint32_t, std::uint32_t>> he;
  for (const auto& t : m.triangles)
    for (int k = 0; k < 3; ++k) he.push_back({t[k], t[(k + 1) % 3]});
  std::sort(he.begin(), he.end());
  EXPECT_EQ(std::adjacent_find(he.begin(), he.end()), he.end());
  for (auto [a, b] : he) EXPECT_TRUE(std::binary_search(he.begin(), he.end(), std::make_pair(b, a)));
}

TEST_F(MeshIo, LargestComponentIsKept) {
  const Soup s = merged(merged(cube({0, 0, 0}, 1), cube({5, 5, 5}, 3)), shifted(tetrahedron(), {-5, 0, 0}));
  MeshReport r;
  const Mesh m = load_mesh(write("three.off", to_off(s)), in_file_units(), &r);
  EXPECT_EQ(r.components, 3u);
  EXPECT_EQ(m.triangles.size(), 12u);
  EXPECT_EQ(m.vertices.size(), 8u);
  EXPECT_EQ(r.dropped_triangles, 16u);
  EXPECT_NEAR(m.volume(), 27.0, 1e-9);
  EXPECT_EQ(m.bounds().min, (Vec3{5, 5, 5}));
  EXPECT_TRUE(has_warning(r, "kept the largest of 3 components (12 of 28 triangles); dropped 2 smaller ones"))
      << warnings(r);
}

TEST_F(MeshIo, ComponentTieGoesToMoreTriangles) {
  // Same volume: a cube of 12 triangles and one whose top face is split into 4 triangles (14).
  Soup fine = cube({10, 0, 0}, 2);
  fine.v.push_back({11, 1, 2});  // centre of the top face
  fine.f[1] = {4, 5, 8};
  fine.f.push_back({5, 7, 8});
  fine.f.push_back({7, 6, 8});
  fine.f.push_back({6, 4, 8});
  MeshReport r;
  const Mesh m = load_mesh(write("tie.off", to_off(merged(cube({0, 0, 0}, 2), fine))), in_file_units(), &r);
  EXPECT_EQ(r.components, 2u);
  EXPECT_EQ(m.triangles.size(), 14u);
  EXPECT_EQ(m.bounds().min.x, 10);
}

TEST_F(MeshIo, RepeatedIndexTrianglesAreDroppedDuplicatesToo) {
  Soup s = triangulated(cube());
  s.f.push_back({3, 3, 5});
  s.f.push_back(s.f[0]);  // an exact duplicate
  MeshReport r;
  const Mesh m = load_mesh(write("rep.off", to_off(s)), in_file_units(), &r);
  EXPECT_EQ(r.file_triangles, 14u);
  EXPECT_EQ(m.triangles.size(), 12u);
  EXPECT_EQ(r.dropped_triangles, 2u);
  EXPECT_TRUE(has_warning(r, "dropped 1 triangle with a repeated vertex (e.g. triangle 12: vertices 3 3 5)"))
      << warnings(r);
  EXPECT_TRUE(has_warning(r, "1 duplicate triangle")) << warnings(r);
}

TEST_F(MeshIo, DuplicateVerticesAreWelded) {
  // Each quad of the cube gets its own 4 vertices (24 in all) as some exporters write.
  const Soup c = cube();
  Soup s;
  for (const auto& f : c.f) {
    std::vector<std::uint32_t> poly;
    for (auto i : f) {
      poly.push_back(static_cast<std::uint32_t>(s.v.size()));
      s.v.push_back(c.v[i]);
    }
    s.f.push_back(poly);
  }
  s.v.push_back({100, 100, 100});  // unused
  MeshReport r;
  const Mesh m = load_mesh(write("split.ply", to_ply_ascii(s)), in_file_units(), &r);
  EXPECT_EQ(r.file_vertices, 25u);
  EXPECT_EQ(m.vertices.size(), 8u);
  EXPECT_NEAR(m.volume(), 8.0, 1e-9);
  EXPECT_TRUE(has_warning(r, "merged 16 duplicate vertices")) << warnings(r);
  EXPECT_TRUE(has_warning(r, "ignored 1 vertex not used")) << warnings(r);
}

TEST_F(MeshIo, ZeroAreaTrianglesAreKeptAndCounted) {
  // A tetrahedron whose edge a-b is split by m on one side only, closed by the flat triangle a b m.
  Soup s;
  s.v = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}, {0.5, 0, 0}};
  s.f = {{0, 2, 1}, {0, 4, 3}, {4, 1, 3}, {0, 3, 2}, {1, 2, 3}, {0, 1, 4}};
  MeshReport r;
  const Mesh m = load_mesh(write("sliver.off", to_off(s)), in_file_units(), &r);
  EXPECT_EQ(m.triangles.size(), 6u);
  EXPECT_EQ(r.degenerate_triangles, 1u);
  EXPECT_NEAR(m.volume(), 1.0 / 6, 1e-12);
  EXPECT_TRUE(has_warning(r, "1 zero-area triangle")) << warnings(r);
}

// ------------------------------------------------------------------------------------------------
// Units and placement

TEST_F(MeshIo, CentredByDefault) {
  MeshReport r;
  const Mesh m = load_mesh(write("c.off", to_off(cube())), MeshLoadOptions{}, &r);
  EXPECT_EQ(m.bounds().min, (Vec3{-1, -1, -1}));
  EXPECT_EQ(m.bounds().max, (Vec3{1, 1, 1}));
  const std::array<double, 16> t = {1, 0, 0, -2, 0, 1, 0, -3, 0, 0, 1, -4, 0, 0, 0, 1};
  EXPECT_EQ(r.transform, t);
}

TEST_F(MeshIo, SizeScalesLargestSide) {
  Soup s = cube();
  for (Vec3& v : s.v) v.z = 3 + (v.z - 3) * 2;  // 2 x 2 x 4 box
  MeshLoadOptions o;
  o.size_mm = 100;
  MeshReport r;
  const Mesh m = load_mesh(write("box.stl", to_stl_binary(s)), o, &r);
  const Vec3 size = m.bounds().size();
  EXPECT_NEAR(size.x, 50, 1e-9);
  EXPECT_NEAR(size.z, 100, 1e-9);
  EXPECT_NEAR(m.volume(), 50.0 * 50 * 100, 1e-6);
  EXPECT_NEAR(m.bounds().center().z, 0, 1e-9);
  EXPECT_DOUBLE_EQ(r.transform[0], 25);
  EXPECT_DOUBLE_EQ(r.transform[5], 25);
  EXPECT_DOUBLE_EQ(r.transform[10], 25);
  EXPECT_DOUBLE_EQ(r.transform[3], -25 * 2);
  EXPECT_DOUBLE_EQ(r.transform[11], -25 * 5);
  EXPECT_DOUBLE_EQ(r.transform[15], 1);
}

TEST_F(MeshIo, ScaleMultipliesAndTransformMapsFileToResult) {
  MeshLoadOptions o;
  o.scale = 10;
  o.center = false;
  MeshReport r;
  const Mesh m = load_mesh(write("c.obj", to_obj(cube())), o, &r);
  EXPECT_EQ(m.bounds().min, (Vec3{10, 20, 30}));
  EXPECT_NEAR(m.volume(), 8000, 1e-9);
  const std::array<double, 16> t = {10, 0, 0, 0, 0, 10, 0, 0, 0, 0, 10, 0, 0, 0, 0, 1};
  EXPECT_EQ(r.transform, t);
}

TEST_F(MeshIo, SizeAndScaleTogetherIsAUsageError) {
  MeshLoadOptions o;
  o.size_mm = 100;
  o.scale = 2;
  EXPECT_TRUE(fails_with(write("c.off", to_off(cube())), ExitCode::usage, "only one", o));
  o.size_mm = -1;
  o.scale = 0;
  EXPECT_TRUE(fails_with(write("c.off", to_off(cube())), ExitCode::usage, "positive", o));
}

// ------------------------------------------------------------------------------------------------
// Bad files: unreadable

TEST_F(MeshIo, MissingFile) {
  EXPECT_TRUE(fails_with((dir_ / "nope.off").string(), ExitCode::file_unreadable, "no such file"));
}

TEST_F(MeshIo, Directory) {
  fs::create_directory(dir_ / "meshes.off");
  EXPECT_TRUE(fails_with((dir_ / "meshes.off").string(), ExitCode::file_unreadable, "is a directory"));
}

TEST_F(MeshIo, EmptyFile) {
  EXPECT_TRUE(fails_with(write("empty.stl", ""), ExitCode::file_unreadable, "empty"));
}

TEST_F(MeshIo, UnreadableFile) {
  if (::geteuid() == 0) GTEST_SKIP() << "root can read any file";
  const std::string path = write("secret.off", to_off(cube()));
  fs::permissions(path, fs::perms::none);
  EXPECT_TRUE(fails_with(path, ExitCode::file_unreadable, "cannot open"));
}

// Bad files: format

TEST_F(MeshIo, UnknownFormat) {
  EXPECT_TRUE(fails_with(write("notes.txt", "hello, this is not a mesh\n"), ExitCode::bad_format,
                         "unknown mesh format"));
  std::string noise;
  for (int i = 0; i < 1000; ++i) noise += static_cast<char>((i * 7919) % 251);
  EXPECT_TRUE(fails_with(write("noise.bin", noise), ExitCode::bad_format, "unknown mesh format"));
}

TEST_F(MeshIo, GarbageWithAMeshExtension) {
  EXPECT_TRUE(fails_with(write("g.off", "hello world\n"), ExitCode::bad_format, "expected the 'OFF' header"));
  EXPECT_TRUE(fails_with(write("g.stl", "hello world\n"), ExitCode::bad_format, "too short for a binary STL"));
  EXPECT_TRUE(fails_with(write("g.ply", "hello world\n"), ExitCode::bad_format, "PLY header line 1: expected 'ply'"));
  EXPECT_TRUE(fails_with(write("g.obj", "v 1 2 3\n!!\n"), ExitCode::bad_format, "line 2: unexpected '!!'"));
  EXPECT_TRUE(fails_with(write("g2.off", "OFF\n2 0 0\n1 2 3\nfoo bar baz\n"), ExitCode::bad_format,
                         "line 4: expected a coordinate of vertex 1, found 'foo'"));
  EXPECT_TRUE(fails_with(write("g3.stl", "solid x\nfacet normal 0 0 1\n outer loop\n vertex 1 2 3\n bogus\n"),
                         ExitCode::bad_format, "line 5: expected 'vertex' or 'endloop', found 'bogus'"));
  EXPECT_TRUE(fails_with(write("g.off.bin", "OFF BINARY\n"), ExitCode::bad_format, "binary OFF is not supported"));
}

TEST_F(MeshIo, TruncatedFiles) {
  const std::string off = to_off(cube());
  // Cut inside the last face (a cut that leaves too few bytes for the counts is refused at once:
  // test_mesh_limits.cpp).
  EXPECT_TRUE(fails_with(write("t1.off", off.substr(0, off.size() - 12)), ExitCode::bad_format,
                         "truncated: the header says 8 vertices and 6 faces but the file ends after"));
  const std::string stl = to_stl_binary(triangulated(cube()));
  EXPECT_TRUE(fails_with(write("t2.stl", stl.substr(0, 600)), ExitCode::bad_format,
                         "binary STL is truncated: header says 12 triangles (684 bytes) but the file has 600 bytes"));
  EXPECT_TRUE(fails_with(write("t3.stl", stl + "xx"), ExitCode::bad_format, "does not match its triangle count"));
  const std::string ascii = to_stl_ascii(cube());
  EXPECT_TRUE(fails_with(write("t4.stl", ascii.substr(0, ascii.find("endfacet", ascii.size() / 2))),
                         ExitCode::bad_format, "ASCII STL is truncated"));
  for (std::size_t cut : {ascii.size() / 3, ascii.size() / 3 + 3, ascii.size() / 3 + 7, ascii.size() - 20})
    EXPECT_TRUE(fails_with(write("t4b.stl", ascii.substr(0, cut)), ExitCode::bad_format, "ASCII STL is truncated"))
        << cut;
  const std::string ply = to_ply_binary(cube(), false);
  EXPECT_TRUE(fails_with(write("t5.ply", ply.substr(0, ply.size() - 40)), ExitCode::bad_format,
                         "PLY file is truncated: the header declares 6 faces"));
  const std::string aply = to_ply_ascii(cube());
  EXPECT_TRUE(fails_with(write("t6.ply", aply.substr(0, aply.size() - 40)), ExitCode::bad_format,
                         "PLY file is truncated"));
  EXPECT_TRUE(fails_with(write("t7.ply", aply.substr(0, 100)), ExitCode::bad_format, "no 'end_header'"));
}

TEST_F(MeshIo, CountsThatDoNotMatch) {
  std::string off = to_off(cube());
  off.replace(off.find("8 6 0"), 5, "8 5 0");
  EXPECT_TRUE(fails_with(write("more.off", off), ExitCode::bad_format, "after the last face"));
  std::string ply = to_ply_ascii(cube());
  EXPECT_TRUE(fails_with(write("more.ply", ply + "1 2 3\n"), ExitCode::bad_format,
                         "the counts in the header do not match"));
  EXPECT_TRUE(fails_with(write("short.off", "OFF\n2 0 0\n0 0 0\n1 0\n"), ExitCode::bad_format,
                         "vertex 1 has only 2 coordinates"));
  EXPECT_TRUE(fails_with(write("face.off", "OFF\n4 1 0\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n4 0 1 2\n"), ExitCode::bad_format,
                         "face 0 should have 4 vertex indices but has 3"));
}

TEST_F(MeshIo, IndicesOutOfRange) {
  std::string off = to_off(cube());
  off.replace(off.rfind("1 3 7 5"), 7, "1 3 7 8");
  EXPECT_TRUE(fails_with(write("idx.off", off), ExitCode::bad_format,
                         "face 5 refers to vertex 8 but there are only 8 vertices"));
  EXPECT_TRUE(fails_with(write("idx.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 4\n"), ExitCode::bad_format,
                         "line 4: face refers to vertex 4 but the file has only 3 vertices"));
  EXPECT_TRUE(fails_with(write("zero.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 0 1 2\n"), ExitCode::bad_format,
                         "index 0 is invalid"));
  EXPECT_TRUE(fails_with(write("neg.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf -1 -2 -4\n"), ExitCode::bad_format,
                         "reaches before the first vertex"));
  Soup s = cube();
  s.f[2][1] = 9;
  EXPECT_TRUE(fails_with(write("idx.ply", to_ply_binary(s, true)), ExitCode::bad_format,
                         "PLY face 2 refers to vertex 9"));
  EXPECT_TRUE(fails_with(write("idx2.ply", to_ply_ascii(s)), ExitCode::bad_format, "PLY face 2 (line 29) refers to vertex 9"));
}

TEST_F(MeshIo, NonFiniteCoordinates) {
  std::string off = to_off(cube());
  off.replace(off.find("3 4 3"), 5, "3 nan 3");
  EXPECT_TRUE(fails_with(write("nan.off", off), ExitCode::bad_format, "line 6: vertex 3 has a non-finite coordinate"));
  EXPECT_TRUE(fails_with(write("inf.obj", "v 0 0 0\nv 1 inf 0\nv 0 1 0\nf 1 2 3\n"), ExitCode::bad_format,
                         "line 2: vertex has a non-finite coordinate"));
  EXPECT_TRUE(fails_with(write("big.obj", "v 0 0 0\nv 1 1e999 0\nv 0 1 0\nf 1 2 3\n"), ExitCode::bad_format,
                         "non-finite"));
  Soup s = cube();
  s.v[3].y = std::nan("");
  EXPECT_TRUE(fails_with(write("nan.stl", to_stl_binary(s)), ExitCode::bad_format, "non-finite coordinate"));
  EXPECT_TRUE(fails_with(write("nan_a.stl", to_stl_ascii(s)), ExitCode::bad_format, "non-finite coordinate"));
  EXPECT_TRUE(fails_with(write("nan.ply", to_ply_binary(s, false)), ExitCode::bad_format,
                         "PLY vertex 3 has a non-finite coordinate"));
}

// Bad files: topology

TEST_F(MeshIo, NoTriangles) {
  EXPECT_TRUE(fails_with(write("none.off", "OFF\n0 0 0\n"), ExitCode::bad_mesh, "contains no triangles"));
  EXPECT_TRUE(fails_with(write("cloud.off", "OFF\n3 0 0\n0 0 0\n1 0 0\n0 1 0\n"), ExitCode::bad_mesh,
                         "has 3 vertices but no triangles: it is a point cloud"));
  EXPECT_TRUE(fails_with(write("solid.stl", "solid empty\nendsolid empty\n"), ExitCode::bad_mesh, "no triangles"));
  EXPECT_TRUE(fails_with(write("deg.off", "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 1 1 2\n"), ExitCode::bad_mesh,
                         "every triangle uses a vertex twice"));
}

TEST_F(MeshIo, OpenBoundary) {
  Soup s = cube();
  s.f.pop_back();
  EXPECT_TRUE(fails_with(write("open.off", to_off(s)), ExitCode::bad_mesh,
                         "the mesh is not closed: it has 4 boundary edges around 1 hole"));
  EXPECT_TRUE(fails_with(write("open.off", to_off(s)), ExitCode::bad_mesh, "Fill Holes"));
  s = cube();
  s.f.erase(s.f.begin(), s.f.begin() + 2);  // top and bottom gone: two holes
  EXPECT_TRUE(fails_with(write("tube.stl", to_stl_binary(s)), ExitCode::bad_mesh, "8 boundary edges around 2 holes"));
}

TEST_F(MeshIo, NonManifoldEdges) {
  // Two tetrahedra sharing the edge 0-1 only: that edge has four triangles.
  Soup s = tetrahedron();
  s.v.push_back({1, -1, -1});
  s.v.push_back({0, -1, 0});
  s.f.push_back({0, 1, 4});
  s.f.push_back({0, 5, 1});
  s.f.push_back({0, 4, 5});
  s.f.push_back({1, 5, 4});
  // Repaired: cut apart along the edge, the tetrahedra are two components and one is kept.
  MeshReport r;
  const Mesh m = load_mesh(write("nm.off", to_off(s)), in_file_units(), &r);
  EXPECT_TRUE(has_warning(r, "repaired 1 non-manifold edge shared by more than two triangles")) << warnings(r);
  EXPECT_EQ(r.nonmanifold_edges_repaired, 1u);
  EXPECT_EQ(r.components, 2u);
  EXPECT_EQ(m.triangles.size(), 4u);
}

TEST_F(MeshIo, NotOrientable) {
  // The 6-vertex real projective plane: closed, every edge in two triangles, but one-sided.
  Soup s;
  for (int i = 0; i < 6; ++i) s.v.push_back({std::cos(i * 1.1), std::sin(i * 1.7), 0.3 * i * i});
  s.f = {{0, 1, 2}, {0, 2, 3}, {0, 3, 4}, {0, 4, 5}, {0, 5, 1}, {1, 2, 4}, {2, 3, 5}, {3, 4, 1}, {4, 5, 2}, {5, 1, 3}};
  EXPECT_TRUE(fails_with(write("rp2.off", to_off(s)), ExitCode::bad_mesh, "not orientable"));
}

TEST_F(MeshIo, FlatOrDegenerateMeshes) {
  // Two triangles back to back: closed, but flat.
  EXPECT_TRUE(fails_with(write("flat.off", "OFF\n3 2 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n3 0 2 1\n"), ExitCode::bad_mesh,
                         "flat: its bounding box has zero extent along z"));
  // A tetrahedron with its four corners on a line.
  EXPECT_TRUE(fails_with(write("line.off", "OFF\n4 4 0\n0 0 0\n1 1 1\n2 2 2\n3 3 3\n3 0 2 1\n3 0 1 3\n3 0 3 2\n3 1 2 3\n"),
                         ExitCode::bad_mesh, "all 4 triangles have zero area"));
}

// ------------------------------------------------------------------------------------------------
// Mesh measurements

TEST(MeshMeasures, EmptyAndSimple) {
  Mesh empty;
  EXPECT_TRUE(empty.bounds().empty());
  EXPECT_EQ(empty.volume(), 0);
  EXPECT_EQ(empty.surface_area(), 0);
  Mesh t;
  t.vertices = {{10, 10, 10}, {11, 10, 10}, {10, 11, 10}, {10, 10, 11}};
  t.triangles = {{0, 2, 1}, {0, 1, 3}, {0, 3, 2}, {1, 2, 3}};
  EXPECT_NEAR(t.volume(), 1.0 / 6, 1e-12);
  EXPECT_NEAR(t.surface_area(), 1.5 + std::sqrt(3.0) / 2, 1e-12);
  for (auto& tri : t.triangles) std::swap(tri[1], tri[2]);
  EXPECT_NEAR(t.volume(), -1.0 / 6, 1e-12);
  EXPECT_EQ(t.bounds().min, (Vec3{10, 10, 10}));
  EXPECT_EQ(t.bounds().max, (Vec3{11, 11, 11}));
}

// ------------------------------------------------------------------------------------------------
// Real meshes (CGAL's data/meshes)

TEST(MeshIoRealMeshes, ClosedMeshesLoadWithPositiveVolume) {
  const std::string dir = data_dir();
  if (dir.empty() || !fs::exists(fs::path(dir) / "elephant.off")) GTEST_SKIP() << "CRDBRD_TEST_DATA not set";
  struct Case {
    const char* file;
    std::size_t triangles;
  };
  // Counts as in the files. cow.off has one pair of coincident vertices, welded (warning). cow.off
  // and camel.off intersect themselves a little (test_mesh_repair.cpp): planned with a warning.
  for (const Case& c : {Case{"elephant.off", 5558}, Case{"bunny00.off", 75408}, Case{"armadillo.off", 52000},
                        Case{"cow.off", 5804}, Case{"camel.off", 19536}, Case{"sphere.ply", 320},
                        Case{"sphere.stl", 320}, Case{"sphere.off", 320}}) {
    MeshReport r;
    const Mesh m = load_mesh((fs::path(dir) / c.file).string(), {}, &r);
    EXPECT_EQ(m.triangles.size(), c.triangles) << c.file;
    EXPECT_EQ(r.file_triangles, c.triangles) << c.file;
    EXPECT_EQ(r.components, 1u) << c.file;
    EXPECT_FALSE(r.flipped) << c.file;
    EXPECT_GT(m.volume(), 0) << c.file;
    EXPECT_NEAR(m.bounds().center().x, 0, 1e-9 * norm(m.bounds().size())) << c.file;
  }
}

TEST(MeshIoRealMeshes, SphereIsTheSameInThreeFormats) {
  const std::string dir = data_dir();
  if (dir.empty() || !fs::exists(fs::path(dir) / "sphere.off")) GTEST_SKIP() << "CRDBRD_TEST_DATA not set";
  const double off = load_mesh(dir + "/sphere.off", {}).volume();
  EXPECT_NEAR(load_mesh(dir + "/sphere.ply", {}).volume(), off, 1e-9);
  EXPECT_NEAR(load_mesh(dir + "/sphere.stl", {}).volume(), off, 1e-6);  // float coordinates
}

TEST(MeshIoRealMeshes, KnownProblemsAreReported) {
  const std::string dir = data_dir();
  if (dir.empty() || !fs::exists(fs::path(dir) / "pig.stl")) GTEST_SKIP() << "CRDBRD_TEST_DATA not set";
  // pig.stl (16,848 triangles) is open: five real holes (1,296 boundary edges) even with exact
  // welding; its boundary vertices are not near-coincident and there are no T-junctions.
  EXPECT_TRUE(fails_with(dir + "/pig.stl", ExitCode::bad_mesh, "1,296 boundary edges around 5 holes"));
  // b9.ply is a point cloud: 22,300 vertices, "element face 0".
  EXPECT_TRUE(fails_with(dir + "/b9.ply", ExitCode::bad_mesh, "has 22,300 vertices but no triangles"));
  // elephant-with-holes.off, as its name says.
  EXPECT_TRUE(fails_with(dir + "/elephant-with-holes.off", ExitCode::bad_mesh, "boundary edges"));
  // diplodocus.off has two vertices duplicated with identical coordinates; welding them pinches
  // the surface so that two edges are shared by four triangles. Those are repaired
  // (test_mesh_repair.cpp), and the surface also passes through itself a little: a warning.
  {
    MeshReport rd;
    load_mesh(dir + "/diplodocus.off", {}, &rd);
    EXPECT_TRUE(has_warning(rd, "the surface intersects itself")) << warnings(rd);
  }
  // prim.off's header says 7 faces but the file holds 8.
  EXPECT_TRUE(fails_with(dir + "/prim.off", ExitCode::bad_format, "after the last face"));
  // bones.off is 26 separate bones; the largest is kept.
  MeshReport r;
  const Mesh m = load_mesh(dir + "/bones.off", {}, &r);
  EXPECT_EQ(r.components, 26u);
  EXPECT_TRUE(has_warning(r, "kept the largest of 26 components (598 of 4,204 triangles); dropped 25 smaller ones"))
      << warnings(r);
  EXPECT_GT(m.volume(), 0);
  // tetrahedron.off is oriented inward; blobby-shuffled.off has triangles facing both ways.
  load_mesh(dir + "/tetrahedron.off", {}, &r);
  EXPECT_TRUE(r.flipped);
  const Mesh b = load_mesh(dir + "/blobby-shuffled.off", {}, &r);
  EXPECT_TRUE(has_warning(r, "re-oriented")) << warnings(r);
  EXPECT_NEAR(b.volume(), load_mesh(dir + "/blobby.off", {}).volume(), 1e-12);
}

// Load time is measured in the bench target (crdbrd_bench prints it), not asserted here.
TEST(MeshIoRealMeshes, BunnyLoadsWhole) {
  const std::string dir = data_dir();
  if (dir.empty() || !fs::exists(fs::path(dir) / "bunny00.off")) GTEST_SKIP() << "CRDBRD_TEST_DATA not set";
  const Mesh m = load_mesh(dir + "/bunny00.off", {});
  EXPECT_EQ(m.triangles.size(), 75408u);
}

}  // namespace
}  // namespace crdbrd
