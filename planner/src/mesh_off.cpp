// The OFF reader (Geomview Object File Format, with its ST/C/N/4/n prefixes).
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

bool off_keyword(std::string_view tok, std::string_view* prefix) {
  if (!tok.ends_with("OFF")) return false;
  std::string_view pre = tok.substr(0, tok.size() - 3), rest = pre;
  for (std::string_view part : {"ST", "C", "N", "4", "n"})
    if (rest.starts_with(part)) rest.remove_prefix(part.size());
  if (!rest.empty()) return false;
  if (prefix) *prefix = pre;
  return true;
}

RawMesh read_off(std::string_view data, const std::string& path) {
  const std::string redo = "; fix the file or re-export the mesh";
  Text t(data);
  RawMesh m;
  m.format = "off";
  t.skip_space('#');
  std::string_view prefix;
  const std::string_view head = t.peek_token();
  if (off_keyword(head, &prefix)) {
    t.token();
    if (prefix.find('4') != std::string_view::npos)
      fail(ExitCode::bad_format, path,
           "4-dimensional OFF (" + std::string(head) + ") is not supported; save the mesh as 3D OFF, STL, OBJ, PLY or 3MF");
    t.skip_blank();
    if (t.peek_token() == "BINARY")
      fail(ExitCode::bad_format, path,
           "binary OFF is not supported; save the mesh as ASCII OFF, or as STL, OBJ, PLY or 3MF");
    if (prefix.find('n') != std::string_view::npos) {
      std::int64_t dim = 0;
      t.skip_space('#');
      if (!t.integer(dim, '#') || dim != 3)
        fail(ExitCode::bad_format, path,
             at_line(t.line()) + "only 3-dimensional nOFF files are supported (found dimension " +
                 quoted(t.peek_token()) + ")");
    }
  } else if (!(t.peek() >= '0' && t.peek() <= '9')) {
    fail(ExitCode::bad_format, path,
         at_line(t.line()) + "expected the 'OFF' header, found " + quoted(head) +
             "; the file is not an OFF file or is damaged");
  }

  auto read_count = [&](const char* what) {
    t.skip_space('#');
    if (t.eof())
      fail(ExitCode::bad_format, path,
           "OFF file ends before its header gives the number of " + std::string(what) + redo);
    std::int64_t v = 0;
    const std::size_t line = t.line();
    const std::string_view tok = t.peek_token();
    if (!t.integer(v, '#')) {
      // A number too large for 64 bits is still a count: say so rather than "expected a number".
      const bool digits = !tok.empty() && tok.find_first_not_of("+0123456789") == std::string_view::npos;
      fail(ExitCode::bad_format, path,
           at_line(line) + (digits ? "the OFF header declares " + std::string(tok) + " " + what +
                                         ", far more than any file holds; the count is wrong" + redo
                                   : "expected the number of " + std::string(what) + " in the OFF header, found " +
                                         quoted(tok) + redo));
    }
    if (v < 0)
      fail(ExitCode::bad_format, path,
           at_line(line) + "the OFF header declares a negative number of " + what + " (" + std::to_string(v) + ")" + redo);
    return v;
  };
  // Every vertex line holds at least "0 0 0\n" (6 bytes), every face line "3 0 1 2\n" (8 bytes);
  // the last line may lack its newline. A count the rest of the file cannot hold is refused at once.
  const std::int64_t nv = read_count("vertices");
  check_count_fits(path, at_line(t.line()) + "the OFF header", static_cast<std::uint64_t>(nv), "vertex", 6,
                   t.remaining(), 1, redo);
  const std::int64_t nf = read_count("faces");
  const std::uint64_t need = 6 * static_cast<std::uint64_t>(nv) + 8 * static_cast<std::uint64_t>(nf);
  if (static_cast<std::uint64_t>(nf) > (t.remaining() + 1) / 8 || need > t.remaining() + 1)
    fail(ExitCode::bad_format, path,
         at_line(t.line()) + "the OFF header declares " + count_of(static_cast<std::uint64_t>(nv), "vertex") +
             " and " + count_of(static_cast<std::uint64_t>(nf), "face") + " but only " +
             count_of(t.remaining(), "byte") + " follow (they need at least " +
             (static_cast<std::uint64_t>(nf) > (t.remaining() + 1) / 8 ? "8 bytes a face" : group(need - 1) + " bytes") +
             "): the counts are wrong or the file is truncated" + redo);
  if (nv > std::int64_t{kNone - 1})
    fail(ExitCode::bad_format, path,
         "the OFF header declares " + count_of(static_cast<std::uint64_t>(nv), "vertex") + "; crdbrd reads at most " +
             group(kNone - 1) + redo);
  if (!t.at_eol('#')) {
    std::int64_t ne = 0;
    if (!t.integer(ne, '#'))
      fail(ExitCode::bad_format, path,
           at_line(t.line()) + "expected the number of edges in the OFF header, found " +
               quoted(t.peek_token()) + redo);
  }
  t.skip_line();

  const std::size_t plausible = data.size() / 6;  // no vertex or face line is shorter than 6 bytes
  m.vertices.reserve(std::min<std::size_t>(static_cast<std::size_t>(nv), plausible));
  m.triangles.reserve(std::min<std::size_t>(static_cast<std::size_t>(nf), plausible));
  const std::string header_says = "the header says " + count_of(static_cast<std::uint64_t>(nv), "vertex") +
                                  " and " + count_of(static_cast<std::uint64_t>(nf), "face");

  auto truncated = [&](std::uint64_t n, const char* noun) {
    fail(ExitCode::bad_format, path,
         "OFF file is truncated: " + header_says + " but the file ends after " + count_of(n, noun) +
             "; re-export the mesh");
  };
  for (std::int64_t i = 0; i < nv; ++i) {
    t.skip_space('#');
    if (t.eof()) truncated(static_cast<std::uint64_t>(i), "vertex");
    Vec3 v;
    for (int c = 0; c < 3; ++c) {
      if (c > 0 && t.at_eol('#') && t.eof()) truncated(static_cast<std::uint64_t>(i), "vertex");
      if (c > 0 && t.at_eol('#'))
        fail(ExitCode::bad_format, path,
             at_line(t.line()) + "vertex " + std::to_string(i) + " has only " + std::to_string(c) +
                 " coordinates; expected x y z" + redo);
      if (!t.number(v[c], '#'))
        fail(ExitCode::bad_format, path,
             at_line(t.line()) + "expected a coordinate of vertex " + std::to_string(i) + ", found " +
                 quoted(t.peek_token()) + redo);
    }
    if (!finite(v))
      fail(ExitCode::bad_format, path,
           at_line(t.line()) + "vertex " + std::to_string(i) + " has a non-finite coordinate " +
               fmt_point(v) + redo);
    m.vertices.push_back(v);
    t.skip_line();  // normals, colours, texture coordinates
  }

  std::vector<std::uint32_t> poly;
  for (std::int64_t f = 0; f < nf; ++f) {
    t.skip_space('#');
    if (t.eof()) truncated(static_cast<std::uint64_t>(f), "face");
    std::int64_t n = 0;
    if (!t.integer(n, '#'))
      fail(ExitCode::bad_format, path,
           at_line(t.line()) + "expected the vertex count of face " + std::to_string(f) + ", found " +
               quoted(t.peek_token()) + redo);
    if (n < 3)
      fail(ExitCode::bad_format, path,
           at_line(t.line()) + "face " + std::to_string(f) + " has " + std::to_string(n) +
               " vertices; a face needs at least 3" + redo);
    poly.clear();
    for (std::int64_t k = 0; k < n; ++k) {
      std::int64_t idx = 0;
      if (t.at_eol('#') && t.eof()) truncated(static_cast<std::uint64_t>(f), "face");
      if (t.at_eol('#'))
        fail(ExitCode::bad_format, path,
             at_line(t.line()) + "face " + std::to_string(f) + " should have " + std::to_string(n) +
                 " vertex indices but has " + std::to_string(k) + redo);
      if (!t.integer(idx, '#'))
        fail(ExitCode::bad_format, path,
             at_line(t.line()) + "expected a vertex index in face " + std::to_string(f) + ", found " +
                 quoted(t.peek_token()) + redo);
      if (idx < 0 || idx >= nv)
        fail(ExitCode::bad_format, path,
             at_line(t.line()) + "face " + std::to_string(f) + " refers to vertex " + std::to_string(idx) +
                 " but there are only " + count_of(static_cast<std::uint64_t>(nv), "vertex") +
                 " (numbered from 0)" + redo);
      poly.push_back(static_cast<std::uint32_t>(idx));
    }
    add_polygon(m, poly);
    t.skip_line();  // optional colour
  }
  t.skip_space('#');
  if (!t.eof())
    fail(ExitCode::bad_format, path,
         at_line(t.line()) + "unexpected data " + quoted(t.peek_token()) + " after the last face: " +
             header_says + " but the file holds more" + redo);
  return m;
}

}  // namespace crdbrd::mesh_io
