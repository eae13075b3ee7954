// Tests of what load_mesh (planner/src/mesh_io.cpp and the readers) does with hostile or odd input:
// header counts that the file cannot hold, paths that are not regular files (devices, sockets,
// named pipes, symbolic link loops) and text encodings (UTF-8 byte-order marks, UTF-16). Every
// input is generated here and is small: big numbers are declared, never written.
#include <gtest/gtest.h>
#include <fcntl.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <unistd.h>

#include <bit>
#include <cerrno>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <string>
#include <thread>
#include <vector>

#include "crdbrd/planner/error.hpp"
#include "crdbrd/planner/mesh.hpp"
#include "mesh_file_test.hpp"

namespace crdbrd {
namespace {

namespace fs = std::filesystem;
using mesh_test::has_warning;
using mesh_test::in_file_units;

// The tetrahedron (0,0,0) (1,0,0) (0,1,0) (0,0,1), volume 1/6, in every text format.
const std::vector<Vec3> kTetraV = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
const std::vector<std::array<int, 3>> kTetraF = {{0, 2, 1}, {0, 1, 3}, {0, 3, 2}, {1, 2, 3}};

std::string tetra_off() { return "OFF\n4 4 0\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n3 0 2 1\n3 0 1 3\n3 0 3 2\n3 1 2 3\n"; }
std::string tetra_obj() { return "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n"; }
std::string tetra_ply_body() { return "0 0 0\n1 0 0\n0 1 0\n0 0 1\n3 0 2 1\n3 0 1 3\n3 0 3 2\n3 1 2 3\n"; }
std::string tetra_ply(const std::string& extra_elements = "") {
  return "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\nproperty float z\n" +
         extra_elements + "element face 4\nproperty list uchar int vertex_indices\nend_header\n" + tetra_ply_body();
}
std::string tetra_stl() {
  std::string out = "solid t\n";
  for (const auto& f : kTetraF) {
    out += "facet normal 0 0 0\nouter loop\n";
    for (int i : f)
      out += "vertex " + std::to_string(kTetraV[i].x) + " " + std::to_string(kTetraV[i].y) + " " +
             std::to_string(kTetraV[i].z) + "\n";
    out += "endloop\nendfacet\n";
  }
  return out + "endsolid t\n";
}
std::string tetra_stl_binary(const std::string& header) {
  std::string out = header;
  out.resize(80, ' ');
  auto le32 = [&](std::uint32_t v) {
    for (int i = 0; i < 4; ++i) out += static_cast<char>((v >> (8 * i)) & 0xff);
  };
  le32(4);
  for (const auto& f : kTetraF) {
    for (int k = 0; k < 3; ++k) le32(0);
    for (int i : f)
      for (int c = 0; c < 3; ++c) le32(std::bit_cast<std::uint32_t>(static_cast<float>(kTetraV[i][c])));
    out += std::string(2, '\0');
  }
  return out;
}

/// `text` (ASCII) as UTF-16 with its byte-order mark.
std::string utf16(const std::string& text, bool big_endian) {
  std::string out = big_endian ? "\xFE\xFF" : "\xFF\xFE";
  for (char c : text) {
    if (big_endian) out += '\0';
    out += c;
    if (!big_endian) out += '\0';
  }
  return out;
}

class MeshLimits : public mesh_test::MeshFileTest {};

#define EXPECT_CONTAINS(haystack, needle) EXPECT_NE((haystack).find(needle), std::string::npos) << (haystack)

// ------------------------------------------------------------------------------------------------
// Counts the file cannot hold are refused at once, naming the count

TEST_F(MeshLimits, OffVertexCountLargerThanTheFile) {
  const std::string msg = mesh_test::load_error(write("huge.off", "OFF\n1000000000000 1 0\n0 0 0\n"), ExitCode::bad_format);
  EXPECT_CONTAINS(msg, "line 2: the OFF header declares 1,000,000,000,000 vertices but only 11 bytes follow");
  // Beyond 64 bits: still named as a count, not "found ''".
  const std::string msg2 = mesh_test::load_error(write("huger.off", "OFF\n99999999999999999999999 4 0\n"), ExitCode::bad_format);
  EXPECT_CONTAINS(msg2, "declares 99999999999999999999999 vertices");
  EXPECT_EQ(msg2.find("found ''"), std::string::npos) << msg2;
  const std::string msg3 = mesh_test::load_error(write("neg.off", "OFF\n-4 4 0\n"), ExitCode::bad_format);
  EXPECT_CONTAINS(msg3, "negative number of vertices (-4)");
}

TEST_F(MeshLimits, OffFaceCountLargerThanTheFile) {
  std::string off = tetra_off();
  off.replace(off.find("4 4 0"), 5, "4 1000000000 0");
  const std::string msg = mesh_test::load_error(write("faces.off", off), ExitCode::bad_format);
  EXPECT_CONTAINS(msg, "declares 4 vertices and 1,000,000,000 faces but only");
  // Each count fits alone, both together do not: 4 vertices (24 bytes) and 4 faces (32 bytes)
  // in 50 bytes.
  const std::string both = "OFF\n4 4\n" + std::string(48, ' ') + "\n";
  EXPECT_CONTAINS(mesh_test::load_error(write("both.off", both), ExitCode::bad_format),
                  "declares 4 vertices and 4 faces but only 50 bytes follow (they need at least 55 bytes)");
}

TEST_F(MeshLimits, PlyAsciiCountLargerThanTheFile) {
  std::string ply = tetra_ply();
  ply.replace(ply.find("vertex 4"), 8, "vertex 1000000000000");
  EXPECT_CONTAINS(mesh_test::load_error(write("huge.ply", ply), ExitCode::bad_format),
                  "the PLY header declares 1,000,000,000,000 vertices but only 56 bytes follow");
  // Together too many: 4 vertices (24 bytes at least) and 25 faces (50) in 56 bytes.
  ply = tetra_ply();
  ply.replace(ply.find("face 4"), 6, "face 25");
  EXPECT_CONTAINS(mesh_test::load_error(write("sum.ply", ply), ExitCode::bad_format),
                  "the PLY header declares 4 vertices, 25 faces but only 56 bytes follow it (they need at least 73)");
}

TEST_F(MeshLimits, PlyBinaryCountLargerThanTheFile) {
  std::string ply = "ply\nformat binary_little_endian 1.0\nelement vertex 1000000000000\nproperty float x\n"
                    "property float y\nproperty float z\nelement face 0\nproperty list uchar int vertex_indices\n"
                    "end_header\n" + std::string(36, '\0');
  EXPECT_CONTAINS(mesh_test::load_error(write("huge_bin.ply", ply), ExitCode::bad_format),
                  "the PLY header declares 1,000,000,000,000 vertices but only 36 bytes follow (each needs at least 12 bytes)");
}

// An element without properties holds no data, but each instance is still a line of ASCII PLY:
// a count larger than the bytes left is refused at once, as in binary PLY (the ASCII reader used
// to loop over its 10^12 items; ctest's timeout would catch that). A plausible count is skipped.
TEST_F(MeshLimits, PlyElementWithoutPropertiesAndAHugeCount) {
  EXPECT_CONTAINS(mesh_test::load_error(write("empty_el.ply", tetra_ply("element nothing 1000000000000\n")),
                                        ExitCode::bad_format),
                  "the PLY header declares 1,000,000,000,000 nothings but only");
  std::string binary = tetra_ply("element nothing 1000000000000\n");
  binary.replace(binary.find("format ascii"), 12, "format binary_little_endian");
  EXPECT_CONTAINS(mesh_test::load_error(write("empty_el_bin.ply", binary), ExitCode::bad_format),
                  "1,000,000,000,000 nothings");
  MeshReport r;
  const Mesh m = load_mesh(write("few_el.ply", tetra_ply("element nothing 3\n")), in_file_units(), &r);
  EXPECT_EQ(m.triangles.size(), 4u);
  EXPECT_NEAR(m.volume(), 1.0 / 6, 1e-12);
}

TEST_F(MeshLimits, StlBinaryTriangleCountLargerThanTheFile) {
  std::string stl = tetra_stl_binary("binary");
  const std::uint32_t n = 1000000000;
  std::memcpy(stl.data() + 80, &n, 4);  // little-endian hosts only; checked below
  if (std::endian::native != std::endian::little) GTEST_SKIP();
  EXPECT_CONTAINS(mesh_test::load_error(write("huge.stl", stl), ExitCode::bad_format),
                  "header says 1,000,000,000 triangles (50,000,000,084 bytes) but the file has 284 bytes");
}

// ------------------------------------------------------------------------------------------------
// Paths that are not regular files

TEST_F(MeshLimits, SymbolicLinkLoopAndDanglingLink) {
  fs::create_symlink(at("b.off"), at("a.off"));
  fs::create_symlink(at("a.off"), at("b.off"));
  EXPECT_CONTAINS(mesh_test::load_error(at("a.off"), ExitCode::file_unreadable), "is a symbolic link loop");
  fs::create_symlink(at("gone.off"), at("dangling.off"));
  const std::string msg = mesh_test::load_error(at("dangling.off"), ExitCode::file_unreadable);
  EXPECT_CONTAINS(msg, "is a dangling symbolic link: it points to '");
  EXPECT_CONTAINS(msg, "gone.off', which does not exist");
  EXPECT_CONTAINS(mesh_test::load_error(at("missing.off"), ExitCode::file_unreadable), "no such file");
  // A link to a real file is followed.
  fs::create_symlink(write("real.off", tetra_off()), at("link.off"));
  EXPECT_NEAR(load_mesh(at("link.off"), in_file_units()).volume(), 1.0 / 6, 1e-12);
}

TEST_F(MeshLimits, DevicesAreRefused) {
  for (const char* dev : {"/dev/zero", "/dev/null"}) {
    if (!fs::exists(dev)) continue;
    EXPECT_CONTAINS(mesh_test::load_error(dev, ExitCode::file_unreadable), "is a character device");
  }
}

TEST_F(MeshLimits, SocketIsRefused) {
  const std::string path = at("mesh.stl");
  const int s = ::socket(AF_UNIX, SOCK_STREAM, 0);
  ASSERT_GE(s, 0);
  sockaddr_un addr{};
  addr.sun_family = AF_UNIX;
  ASSERT_LT(path.size(), sizeof addr.sun_path);
  std::memcpy(addr.sun_path, path.c_str(), path.size() + 1);
  ASSERT_EQ(::bind(s, reinterpret_cast<sockaddr*>(&addr), sizeof addr), 0) << std::strerror(errno);
  EXPECT_CONTAINS(mesh_test::load_error(path, ExitCode::file_unreadable), "is a socket, not a mesh file");
  ::close(s);
}

TEST_F(MeshLimits, NamedPipeIsReadToItsEnd) {
  const std::string path = at("pipe.off");
  ASSERT_EQ(::mkfifo(path.c_str(), 0600), 0);
  std::thread writer([&] {
    const int fd = ::open(path.c_str(), O_WRONLY);  // waits for the reader
    if (fd < 0) return;
    const std::string off = tetra_off();
    for (std::size_t i = 0; i < off.size(); i += 7) {  // in pieces, with pauses
      if (::write(fd, off.data() + i, std::min<std::size_t>(7, off.size() - i)) < 0) break;
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
    ::close(fd);
  });
  MeshReport r;
  const Mesh m = load_mesh(path, in_file_units(), &r);
  writer.join();
  EXPECT_EQ(r.format, "off");
  EXPECT_NEAR(m.volume(), 1.0 / 6, 1e-12);
}

TEST_F(MeshLimits, NamedPipeWithoutWriterTimesOut) {
  const std::string path = at("silent.stl");
  ASSERT_EQ(::mkfifo(path.c_str(), 0600), 0);
  MeshLoadOptions o = in_file_units();
  o.pipe_idle_timeout_s = 0.2;
  EXPECT_CONTAINS(mesh_test::load_error(path, ExitCode::file_unreadable, o),
                  "is a named pipe (FIFO) and nothing arrived on it for 0.2 s (is anything writing to it?)");
}

TEST_F(MeshLimits, NamedPipeThatNeverEndsIsCut) {
  const std::string path = at("flood.stl");
  ASSERT_EQ(::mkfifo(path.c_str(), 0600), 0);
  ::signal(SIGPIPE, SIG_IGN);  // the writer learns of the closed reader from EPIPE
  std::thread writer([&] {
    const int fd = ::open(path.c_str(), O_WRONLY);
    if (fd < 0) return;
    const std::string chunk(1 << 16, ' ');
    while (::write(fd, chunk.data(), chunk.size()) > 0) {
    }
    ::close(fd);
  });
  MeshLoadOptions o = in_file_units();
  o.pipe_max_bytes = 1 << 20;
  EXPECT_CONTAINS(mesh_test::load_error(path, ExitCode::file_unreadable, o),
                  "is a named pipe (FIFO) that delivered more than 1 MiB without ending");
  writer.join();
}

// ------------------------------------------------------------------------------------------------
// Text encodings

TEST_F(MeshLimits, Utf8ByteOrderMarkInEveryTextFormat) {
  const std::string bom = "\xEF\xBB\xBF";
  struct Case {
    const char* name;
    std::string text;
    const char* format;
  };
  for (const Case& c : {Case{"bom.off", tetra_off(), "off"}, Case{"bom.ply", tetra_ply(), "ply-ascii"},
                        Case{"bom.stl", tetra_stl(), "stl-ascii"}, Case{"bom.obj", tetra_obj(), "obj"},
                        Case{"bom_noext", tetra_ply(), "ply-ascii"}}) {
    MeshReport r;
    const Mesh m = load_mesh(write(c.name, bom + c.text), in_file_units(), &r);
    EXPECT_EQ(r.format, c.format) << c.name;
    EXPECT_NEAR(m.volume(), 1.0 / 6, 1e-6) << c.name;
  }
}

TEST_F(MeshLimits, Utf16TextIsConvertedWithAWarning) {
  struct Case {
    const char* name;
    std::string text;
    const char* format;
  };
  for (bool big : {false, true})
    for (const Case& c : {Case{"u16.stl", tetra_stl(), "stl-ascii"}, Case{"u16.off", tetra_off(), "off"},
                          Case{"u16.obj", tetra_obj(), "obj"}, Case{"u16.ply", tetra_ply(), "ply-ascii"}}) {
      MeshReport r;
      const Mesh m = load_mesh(write(c.name, utf16(c.text, big)), in_file_units(), &r);
      EXPECT_EQ(r.format, c.format) << c.name << (big ? " BE" : " LE");
      EXPECT_NEAR(m.volume(), 1.0 / 6, 1e-6) << c.name;
      EXPECT_TRUE(has_warning(r, "the file is UTF-16 text; converted it to UTF-8")) << c.name;
    }
  // Odd length: damaged.
  EXPECT_CONTAINS(mesh_test::load_error(write("odd.stl", utf16(tetra_stl(), false) + "x"), ExitCode::bad_format),
                  "is UTF-16 text");
}

TEST_F(MeshLimits, BinaryStlWhoseHeaderLooksLikeTextStaysBinary) {
  // Headers that start like ASCII STL, a UTF-8 byte-order mark or a UTF-16 one: the size matches
  // the triangle count, so the file is binary.
  for (const std::string& header : {std::string("solid looks like ASCII"), std::string("\xEF\xBB\xBFsolid x"),
                                   std::string("\xFF\xFEs\0o\0l\0i\0d\0", 12)}) {
    MeshReport r;
    const Mesh m = load_mesh(write("bin.stl", tetra_stl_binary(header)), in_file_units(), &r);
    EXPECT_EQ(r.format, "stl-binary");
    EXPECT_NEAR(m.volume(), 1.0 / 6, 1e-6);
    EXPECT_FALSE(has_warning(r, "UTF-16"));
  }
}

}  // namespace
}  // namespace crdbrd
