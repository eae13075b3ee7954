// The STL readers, binary and ASCII.
#include <algorithm>
#include <bit>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <limits>
#include <numeric>
#include <string>
#include <string_view>
#include <system_error>
#include <vector>

#include "mesh_io_common.hpp"

namespace crdbrd::mesh_io {

bool looks_binary(std::string_view data) {
  const std::size_t n = std::min<std::size_t>(data.size(), 4096);
  for (std::size_t i = 0; i < n; ++i) {
    const unsigned char c = static_cast<unsigned char>(data[i]);
    if (c < 0x20 && c != '\n' && c != '\r' && c != '\t' && c != '\f' && c != '\v') return true;
  }
  return false;
}

std::uint32_t load_le32(const char* p) {
  std::uint32_t v;
  std::memcpy(&v, p, 4);
  if constexpr (std::endian::native == std::endian::big) v = __builtin_bswap32(v);
  return v;
}
namespace {
float load_le_float(const char* p) { return std::bit_cast<float>(load_le32(p)); }
}  // namespace

RawMesh read_stl_binary(std::string_view data, const std::string& path) {
  if (data.size() < 84)
    fail(ExitCode::bad_format, path,
         "too short for a binary STL (" + count_of(data.size(), "byte") +
             "; a binary STL has at least 84) and it does not start with 'solid' either; re-export the mesh");
  const std::uint64_t n = load_le32(data.data() + 80);
  const std::uint64_t expected = 84 + 50 * n;
  if (data.size() < expected)
    fail(ExitCode::bad_format, path,
         "binary STL is truncated: header says " + count_of(n, "triangle") + " (" + group(expected) +
             " bytes) but the file has " + group(data.size()) + " bytes; re-export the mesh");
  if (data.size() > expected)
    fail(ExitCode::bad_format, path,
         "binary STL size does not match its triangle count: header says " + count_of(n, "triangle") +
             " (" + group(expected) + " bytes) but the file has " + group(data.size()) +
             " bytes; re-export the mesh");
  RawMesh m;
  m.format = "stl-binary";
  m.vertices.resize(3 * n);
  m.triangles.resize(n);
  const char* p = data.data() + 84;
  for (std::uint64_t i = 0; i < n; ++i, p += 50) {
    for (int k = 0; k < 3; ++k) {
      const char* q = p + 12 + 12 * k;
      Vec3 v{load_le_float(q), load_le_float(q + 4), load_le_float(q + 8)};
      if (!finite(v))
        fail(ExitCode::bad_format, path,
             "triangle " + std::to_string(i) + " has a non-finite coordinate " + fmt_point(v) +
                 "; fix the file or re-export the mesh");
      m.vertices[3 * i + k] = v;
    }
    const auto base = static_cast<std::uint32_t>(3 * i);
    m.triangles[i] = {base, base + 1, base + 2};
  }
  return m;
}

RawMesh read_stl_ascii(std::string_view data, const std::string& path) {
  const std::string redo = "; fix the file or re-export the mesh";
  Text t(data);
  RawMesh m;
  m.format = "stl-ascii";
  t.skip_space();
  if (!iequals(t.token(), "solid"))
    fail(ExitCode::bad_format, path, "ASCII STL must start with 'solid'" + redo);
  t.skip_line();
  m.vertices.reserve(data.size() / 40);
  m.triangles.reserve(data.size() / 130);
  auto truncated = [&](const char* where) {
    fail(ExitCode::bad_format, path,
         "ASCII STL is truncated: the file ends " + std::string(where) + " (line " +
             std::to_string(t.line()) + ") without 'endsolid'; re-export the mesh");
  };
  auto expect = [&](const char* keyword) {
    t.skip_space();
    if (t.eof()) truncated("inside a facet");
    const std::string_view tok = t.token();
    if (t.eof() && !iequals(tok, keyword)) truncated("inside a facet");
    if (!iequals(tok, keyword))
      fail(ExitCode::bad_format, path,
           at_line(t.line()) + "expected '" + keyword + "', found " + quoted(tok) + redo);
  };
  bool in_solid = true;
  std::vector<std::uint32_t> poly;
  for (;;) {
    t.skip_space();
    if (t.eof()) {
      if (in_solid) truncated("after the last complete facet");
      break;
    }
    const std::size_t line = t.line();
    const std::string_view tok = t.token();
    if (iequals(tok, "facet") && in_solid) {
      t.skip_line();  // "normal nx ny nz": recomputed from the vertices, never trusted
      expect("outer");
      expect("loop");
      poly.clear();
      for (;;) {
        t.skip_space();
        if (t.eof()) truncated("inside a facet");
        const std::string_view kw = t.token();
        if (iequals(kw, "endloop")) break;
        if (t.eof()) truncated("inside a facet");
        if (!iequals(kw, "vertex"))
          fail(ExitCode::bad_format, path,
               at_line(t.line()) + "expected 'vertex' or 'endloop', found " + quoted(kw) + redo);
        Vec3 v;
        for (int c = 0; c < 3; ++c) {
          if (t.at_eol() && t.eof()) truncated("inside a facet");
          if (t.at_eol())
            fail(ExitCode::bad_format, path,
                 at_line(t.line()) + "vertex has only " + std::to_string(c) + " coordinates; expected x y z" + redo);
          if (!t.number(v[c])) {
            if (t.token_reaches_end()) truncated("inside a facet");
            fail(ExitCode::bad_format, path,
                 at_line(t.line()) + "expected a vertex coordinate, found " + quoted(t.peek_token()) + redo);
          }
        }
        if (!finite(v))
          fail(ExitCode::bad_format, path,
               at_line(t.line()) + "vertex has a non-finite coordinate " + fmt_point(v) + redo);
        poly.push_back(static_cast<std::uint32_t>(m.vertices.size()));
        m.vertices.push_back(v);
      }
      if (poly.size() < 3)
        fail(ExitCode::bad_format, path,
             at_line(line) + "facet has " + std::to_string(poly.size()) + " vertices; a facet needs 3" + redo);
      expect("endfacet");
      add_polygon(m, poly);
    } else if (iequals(tok, "endsolid") && in_solid) {
      t.skip_line();
      in_solid = false;
    } else if (iequals(tok, "solid") && !in_solid) {
      t.skip_line();  // several solids in one file: read them all
      in_solid = true;
    } else {
      if (t.eof() && in_solid) truncated("after the last complete facet");
      fail(ExitCode::bad_format, path,
           at_line(line) + "expected " + (in_solid ? "'facet' or 'endsolid'" : "'solid' or the end of the file") +
               ", found " + quoted(tok) + redo);
    }
  }
  return m;
}

}  // namespace crdbrd::mesh_io
