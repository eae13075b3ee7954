// The Wavefront OBJ reader (v and f records; everything else is skipped).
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

bool obj_keyword(std::string_view tok) {
  for (std::string_view k : {"v", "vt", "vn", "vp", "f", "o", "g", "s", "l", "p", "mtllib", "usemtl"})
    if (tok == k) return true;
  return false;
}

RawMesh read_obj(std::string_view data, const std::string& path) {
  const std::string redo = "; fix the file or re-export the mesh";
  Text t(data);
  RawMesh m;
  m.format = "obj";
  m.vertices.reserve(data.size() / 30);
  m.triangles.reserve(data.size() / 15);
  std::vector<std::uint32_t> poly;
  std::int64_t max_index = 0;  // largest positive (1-based) index, checked at the end
  std::size_t max_index_line = 0;
  while (true) {
    t.skip_blank();
    if (t.eof()) break;
    if (t.peek() == '\n' || t.peek() == '#') {
      t.skip_line();
      continue;
    }
    const std::string_view kw = t.token();
    if (kw == "v") {
      Vec3 v;
      for (int c = 0; c < 3; ++c) {
        if (t.at_eol('#'))
          fail(ExitCode::bad_format, path,
               at_line(t.line()) + "vertex has only " + std::to_string(c) + " coordinates; expected x y z" + redo);
        if (!t.number(v[c], '#'))
          fail(ExitCode::bad_format, path,
               at_line(t.line()) + "expected a vertex coordinate, found " + quoted(t.peek_token()) + redo);
      }
      if (!finite(v))
        fail(ExitCode::bad_format, path,
             at_line(t.line()) + "vertex has a non-finite coordinate " + fmt_point(v) + redo);
      m.vertices.push_back(v);
    } else if (kw == "f") {
      poly.clear();
      while (!t.at_eol('#')) {
        std::int64_t idx = 0;
        const std::string_view tok = t.peek_token();
        if (!t.integer(idx, '/'))
          fail(ExitCode::bad_format, path,
               at_line(t.line()) + "expected a vertex index (v, v/vt, v/vt/vn or v//vn), found " +
                   quoted(tok) + redo);
        t.skip_token();  // "/vt/vn"
        const auto nv = static_cast<std::int64_t>(m.vertices.size());
        if (idx == 0)
          fail(ExitCode::bad_format, path,
               at_line(t.line()) + "vertex index 0 is invalid (OBJ indices start at 1)" + redo);
        if (idx < 0) {
          if (nv + idx < 0)
            fail(ExitCode::bad_format, path,
                 at_line(t.line()) + "relative vertex index " + std::to_string(idx) + " reaches before the first vertex (only " +
                     count_of(static_cast<std::uint64_t>(nv), "vertex") + " so far)" + redo);
          idx = nv + idx;
        } else {
          if (idx > std::int64_t{kNone - 1})
            fail(ExitCode::bad_format, path, at_line(t.line()) + "vertex index " + std::to_string(idx) + " is too large" + redo);
          if (idx > max_index) {
            max_index = idx;
            max_index_line = t.line();
          }
          idx -= 1;
        }
        poly.push_back(static_cast<std::uint32_t>(idx));
      }
      if (poly.size() < 3)
        fail(ExitCode::bad_format, path,
             at_line(t.line()) + "face has " + std::to_string(poly.size()) + " vertices; a face needs at least 3" + redo);
      add_polygon(m, poly);
    } else if (std::isalpha(static_cast<unsigned char>(kw[0]))) {
      // vt, vn, o, g, s, usemtl, mtllib, l, p, curves, ...: nothing crdbrd needs
    } else {
      fail(ExitCode::bad_format, path,
           at_line(t.line()) + "unexpected " + quoted(kw) + "; not an OBJ statement" + redo);
    }
    t.skip_line();
  }
  if (max_index > static_cast<std::int64_t>(m.vertices.size()))
    fail(ExitCode::bad_format, path,
         at_line(max_index_line) + "face refers to vertex " + std::to_string(max_index) + " but the file has only " +
             count_of(m.vertices.size(), "vertex") + redo);
  return m;
}

}  // namespace crdbrd::mesh_io
