// End-to-end: `crdbrd plan FILE -o OUT.json` on bad mesh files. Each must exit with the documented
// code, print "crdbrd: error: " with a message naming the file and the problem on stderr, and
// leave no design file behind. The program is $CRDBRD_BIN (set by CTest).
#include <gtest/gtest.h>

#include <array>
#include <cstdint>
#include <map>
#include <filesystem>
#include <string>

#include "cli_support.hpp"

namespace {

namespace fs = std::filesystem;
using cli_support::Result;

class CliMeshErrors : public cli_support::CliTest {
 protected:
  /// Runs `crdbrd plan MESH -o OUT.json EXTRA` and collects its exit code and stderr.
  Result plan(const std::string& mesh, const std::string& extra = "") {
    return run("plan " + cli_support::shell_quote(mesh) + " -o " + cli_support::shell_quote(out()) + " " + extra);
  }
  std::string out() const { return (dir_ / "OUT.json").string(); }

  /// The run failed with `code`, stderr says "crdbrd: error: ", names the file, contains `phrase`,
  /// and no design file was written.
  void expect_failure(const std::string& mesh, int code, const std::string& phrase) {
    SCOPED_TRACE(mesh);
    const Result r = plan(mesh);
    EXPECT_EQ(r.exit_code, code) << r.err;
    EXPECT_NE(r.err.find("crdbrd: error: "), std::string::npos) << r.err;
    EXPECT_NE(r.err.find(fs::path(mesh).filename().string()), std::string::npos) << "file not named: " << r.err;
    EXPECT_NE(r.err.find(phrase), std::string::npos) << "expected \"" << phrase << "\" in: " << r.err;
    EXPECT_FALSE(fs::exists(out())) << "a design file was written for a bad mesh";
  }

};

constexpr int kFileUnreadable = 3, kBadFormat = 4, kBadMesh = 5, kUsage = 2;

const char* const kCubeOff =
    "OFF\n8 6 0\n0 0 0\n1 0 0\n0 1 0\n1 1 0\n0 0 1\n1 0 1\n0 1 1\n1 1 1\n"
    "4 0 2 3 1\n4 4 5 7 6\n4 0 1 5 4\n4 2 6 7 3\n4 0 4 6 2\n4 1 3 7 5\n";

std::string truncated_binary_stl() {
  std::string s = "solid truncated";
  s.resize(80, ' ');
  const std::uint32_t n = 12;  // promises 684 bytes
  for (int i = 0; i < 4; ++i) s += static_cast<char>((n >> (8 * i)) & 0xff);
  s += std::string(200, '\x01');
  return s;
}

TEST_F(CliMeshErrors, MissingFile) { expect_failure((dir_ / "missing.off").string(), kFileUnreadable, "no such file"); }

TEST_F(CliMeshErrors, Directory) {
  fs::create_directory(dir_ / "folder.stl");
  expect_failure((dir_ / "folder.stl").string(), kFileUnreadable, "directory");
}

TEST_F(CliMeshErrors, EmptyFile) { expect_failure(write("empty.off", ""), kFileUnreadable, "empty"); }

TEST_F(CliMeshErrors, UnknownFormat) {
  expect_failure(write("notes.txt", "this is not a mesh\n"), kBadFormat, "unknown mesh format");
}

TEST_F(CliMeshErrors, Garbage) {
  expect_failure(write("garbage.off", "hello world\n"), kBadFormat, "'OFF' header");
}

TEST_F(CliMeshErrors, TruncatedBinaryStl) {
  expect_failure(write("short.stl", truncated_binary_stl()), kBadFormat,
                 "binary STL is truncated: header says 12 triangles (684 bytes) but the file has 284 bytes");
}

TEST_F(CliMeshErrors, TruncatedOff) {
  const std::string off = kCubeOff;
  expect_failure(write("cut.off", off.substr(0, off.size() - 25)), kBadFormat, "truncated");
}

TEST_F(CliMeshErrors, CountsDoNotMatch) {
  std::string off = kCubeOff;
  off.replace(off.find("8 6 0"), 5, "8 5 0");
  expect_failure(write("counts.off", off), kBadFormat, "after the last face");
}

TEST_F(CliMeshErrors, IndexOutOfRange) {
  expect_failure(write("index.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 9\n"),
                 kBadFormat, "refers to vertex 9");
}

TEST_F(CliMeshErrors, NonFiniteCoordinate) {
  std::string off = kCubeOff;
  off.replace(off.find("1 1 1"), 5, "1 nan 1");
  expect_failure(write("nan.off", off), kBadFormat, "non-finite");
}

TEST_F(CliMeshErrors, NoTriangles) {
  expect_failure(write("cloud.ply",
                       "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
                       "property float z\nelement face 0\nproperty list uchar int vertex_indices\nend_header\n"
                       "0 0 0\n1 0 0\n0 1 0\n"),
                 kBadMesh, "no triangles");
}

TEST_F(CliMeshErrors, OpenBoundary) {
  std::string off = kCubeOff;
  off.replace(off.find("8 6 0"), 5, "8 5 0");
  off.erase(off.rfind("4 1 3 7 5\n"));
  expect_failure(write("open.off", off), kBadMesh, "4 boundary edges");
}

TEST_F(CliMeshErrors, NonManifoldEdgeIsRepairedWithAWarning) {
  // Two tetrahedra sharing only the edge 0-1: cut apart there (issue 16), one is kept.
  const Result r = plan(write("bowtie.off",
                              "OFF\n6 8 0\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n1 -1 -1\n0 -1 0\n"
                              "3 0 2 1\n3 0 1 3\n3 0 3 2\n3 1 2 3\n3 0 1 4\n3 0 5 1\n3 0 4 5\n3 1 5 4\n"),
                        "");
  EXPECT_NE(r.err.find("warning: "), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("repaired 1 non-manifold edge"), std::string::npos) << r.err;
  EXPECT_NE(r.exit_code, kBadMesh) << r.err;
}

TEST_F(CliMeshErrors, CrumpledSelfIntersectionRefusedUnlessAllowed) {
  // A cube whose top corner (2,2,2) is pulled down through the bottom face to (1.5,1.5,-1): of
  // its 12 triangles, more than 5 % cross each other.
  std::string off = "OFF\n8 12 0\n0 0 0\n2 0 0\n0 2 0\n2 2 0\n0 0 2\n2 0 2\n0 2 2\n1.5 1.5 -1\n"
                    "3 0 2 3\n3 0 3 1\n3 4 5 7\n3 4 7 6\n3 0 1 5\n3 0 5 4\n"
                    "3 2 6 7\n3 2 7 3\n3 0 4 6\n3 0 6 2\n3 1 3 7\n3 1 7 5\n";
  const std::string mesh = write("poked.off", off);
  expect_failure(mesh, kBadMesh, "the surface intersects itself");
  expect_failure(mesh, kBadMesh, "the surface is crumpled");
  const Result r = plan(mesh, "--allow-self-intersections");
  EXPECT_NE(r.err.find("planned anyway (--allow-self-intersections)"), std::string::npos) << r.err;
  EXPECT_NE(r.exit_code, kBadMesh) << r.err;
}

/// A 10 mm cube with each face an n x n grid of triangle pairs; the top face's grid vertex (i, j)
/// is moved to `poke`.
std::string grid_cube_off(int n, int i, int j, const std::string& poke) {
  std::string v, f;
  int nv = 0, nf = 0;
  const double h = 10.0 / n;
  // Vertices on the cube's surface, numbered once each.
  std::map<std::array<int, 3>, int> id;
  auto vertex = [&](int x, int y, int z) {
    auto [it, fresh] = id.emplace(std::array<int, 3>{x, y, z}, nv);
    if (fresh) {
      ++nv;
      v += (z == n && x == i && y == j) ? poke + "\n"
                                          : std::to_string(x * h) + " " + std::to_string(y * h) + " " +
                                                std::to_string(z * h) + "\n";
    }
    return it->second;
  };
  // Face `axis` at `side` (0 or n), corners ordered so the normal points outward.
  for (int axis = 0; axis < 3; ++axis)
    for (int side : {0, n})
      for (int a = 0; a < n; ++a)
        for (int b = 0; b < n; ++b) {
          auto at = [&](int p, int q) {
            std::array<int, 3> c{};
            c[axis] = side;
            c[(axis + 1) % 3] = p;
            c[(axis + 2) % 3] = q;
            return vertex(c[0], c[1], c[2]);
          };
          int q[4] = {at(a, b), at(a + 1, b), at(a + 1, b + 1), at(a, b + 1)};
          if (side == 0) std::swap(q[1], q[3]);
          f += "3 " + std::to_string(q[0]) + " " + std::to_string(q[1]) + " " + std::to_string(q[2]) + "\n";
          f += "3 " + std::to_string(q[0]) + " " + std::to_string(q[2]) + " " + std::to_string(q[3]) + "\n";
          nf += 2;
        }
  return "OFF\n" + std::to_string(nv) + " " + std::to_string(nf) + " 0\n" + v + f;
}

TEST_F(CliMeshErrors, LocalSelfIntersectionIsPlannedWithAWarning) {
  // 600 triangles; one vertex of the top face pushed through the bottom: a few crossing pairs.
  const std::string mesh = write("dent.off", grid_cube_off(5, 2, 3, "4.5 6.5 -2"));
  const Result r = plan(mesh, "--grid 2");
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.err.find("warning: "), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("the surface intersects itself: "), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("slices follow the union of the overlapping parts"), std::string::npos) << r.err;
  EXPECT_EQ(r.err.find("planned anyway"), std::string::npos) << r.err;
  EXPECT_TRUE(fs::exists(out()));
  // Unpoked, the same cube plans without that warning.
  const Result clean = plan(write("cube.off", grid_cube_off(5, 2, 3, "4 6 10")), "--grid 2");
  EXPECT_EQ(clean.exit_code, 0) << clean.err;
  EXPECT_EQ(clean.err.find("intersects itself"), std::string::npos) << clean.err;
}

TEST_F(CliMeshErrors, SizeAndScaleTogether) {
  const Result r = plan(write("cube.off", kCubeOff), "--size 100 --scale 2");
  EXPECT_EQ(r.exit_code, kUsage) << r.err;
  EXPECT_FALSE(fs::exists(out()));
}

}  // namespace
