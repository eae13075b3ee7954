// load_mesh: reads OFF, STL (ASCII/binary), OBJ and PLY (ASCII/binary LE/BE) with hand-written
// strict parsers (so errors can name a line, a vertex or a byte count), then welds, checks and
// repairs the mesh: closed 2-manifold, consistently oriented, outward, one component, scaled.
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

#include "crdbrd/planner/error.hpp"
#include "crdbrd/planner/mesh.hpp"
#include "mesh_io_text.hpp"

namespace crdbrd {
namespace {

using mesh_io::count_of;
using mesh_io::group;
using mesh_io::iequals;
using mesh_io::quoted;
using mesh_io::Text;
using Tri = std::array<std::uint32_t, 3>;

constexpr std::uint32_t kNone = std::numeric_limits<std::uint32_t>::max();

/// What a reader produces: coordinates as in the file, polygons fanned into triangles, every
/// index already checked to be in range.
struct RawMesh {
  std::vector<Vec3> vertices;
  std::vector<Tri> triangles;
  std::string format;
};

/// Throws the error for `path`: "<path>: <message>".
[[noreturn]] void fail(ExitCode code, const std::string& path, const std::string& message) {
  throw Error(code, path + ": " + message);
}

std::string at_line(std::size_t line) { return "line " + std::to_string(line) + ": "; }

std::string fmt_num(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.6g", v);
  return buf;
}
std::string fmt_point(Vec3 p) {
  std::string s = "(";
  s += fmt_num(p.x);
  s += ", ";
  s += fmt_num(p.y);
  s += ", ";
  s += fmt_num(p.z);
  s += ")";
  return s;
}

bool finite(Vec3 v) { return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z); }

void add_polygon(RawMesh& m, const std::vector<std::uint32_t>& poly) {
  for (std::size_t i = 1; i + 1 < poly.size(); ++i) m.triangles.push_back({poly[0], poly[i], poly[i + 1]});
}

// ------------------------------------------------------------------------------------------------
// OFF

/// "OFF" optionally preceded by the Geomview prefixes ST, C, N, 4, n (in that order).
bool off_keyword(std::string_view tok, std::string_view* prefix = nullptr) {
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
           "4-dimensional OFF (" + std::string(head) + ") is not supported; save the mesh as 3D OFF, STL, OBJ or PLY");
    t.skip_blank();
    if (t.peek_token() == "BINARY")
      fail(ExitCode::bad_format, path,
           "binary OFF is not supported; save the mesh as ASCII OFF, or as STL, OBJ or PLY");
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
    if (!t.integer(v, '#') || v < 0 || v > std::int64_t{kNone - 1})
      fail(ExitCode::bad_format, path,
           at_line(t.line()) + "expected the number of " + what + " in the OFF header, found " +
               quoted(t.peek_token()) + redo);
    return v;
  };
  const std::int64_t nv = read_count("vertices");
  const std::int64_t nf = read_count("faces");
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

// ------------------------------------------------------------------------------------------------
// STL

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
float load_le_float(const char* p) { return std::bit_cast<float>(load_le32(p)); }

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

// ------------------------------------------------------------------------------------------------
// OBJ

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

// ------------------------------------------------------------------------------------------------
// PLY

enum class PlyType { i8, u8, i16, u16, i32, u32, i64, u64, f32, f64, none };

PlyType ply_type(std::string_view s) {
  if (s == "char" || s == "int8") return PlyType::i8;
  if (s == "uchar" || s == "uint8") return PlyType::u8;
  if (s == "short" || s == "int16") return PlyType::i16;
  if (s == "ushort" || s == "uint16") return PlyType::u16;
  if (s == "int" || s == "int32") return PlyType::i32;
  if (s == "uint" || s == "uint32") return PlyType::u32;
  if (s == "int64") return PlyType::i64;
  if (s == "uint64") return PlyType::u64;
  if (s == "float" || s == "float32") return PlyType::f32;
  if (s == "double" || s == "float64") return PlyType::f64;
  return PlyType::none;
}
std::size_t ply_size(PlyType t) {
  switch (t) {
    case PlyType::i8: case PlyType::u8: return 1;
    case PlyType::i16: case PlyType::u16: return 2;
    case PlyType::i32: case PlyType::u32: case PlyType::f32: return 4;
    default: return 8;
  }
}
bool ply_integral(PlyType t) { return t != PlyType::f32 && t != PlyType::f64; }

struct PlyProperty {
  std::string name;
  PlyType type = PlyType::none;        // value type (list: item type)
  PlyType count_type = PlyType::none;  // list count type; none for a scalar
  bool is_list() const { return count_type != PlyType::none; }
};
struct PlyElement {
  std::string name;
  std::uint64_t count = 0;
  std::vector<PlyProperty> props;
};

/// Reads one binary value of type `t` at `p` (byte order swapped if `swap`).
template <class T>
T ply_load(const unsigned char* p, bool swap) {
  unsigned char b[sizeof(T)];
  std::memcpy(b, p, sizeof(T));
  if (swap) std::reverse(b, b + sizeof(T));
  T v;
  std::memcpy(&v, b, sizeof(T));
  return v;
}
double ply_binary_value(const unsigned char* p, PlyType t, bool swap) {
  switch (t) {
    case PlyType::i8: return static_cast<std::int8_t>(*p);
    case PlyType::u8: return *p;
    case PlyType::i16: return ply_load<std::int16_t>(p, swap);
    case PlyType::u16: return ply_load<std::uint16_t>(p, swap);
    case PlyType::i32: return ply_load<std::int32_t>(p, swap);
    case PlyType::u32: return ply_load<std::uint32_t>(p, swap);
    case PlyType::i64: return static_cast<double>(ply_load<std::int64_t>(p, swap));
    case PlyType::u64: return static_cast<double>(ply_load<std::uint64_t>(p, swap));
    case PlyType::f32: return ply_load<float>(p, swap);
    case PlyType::f64: return ply_load<double>(p, swap);
    default: return 0;
  }
}

RawMesh read_ply(std::string_view data, const std::string& path) {
  const std::string redo = "; fix the file or re-export the mesh";
  // Header: lines up to "end_header".
  std::vector<PlyElement> elements;
  enum class Enc { ascii, le, be } enc = Enc::ascii;
  bool have_format = false;
  std::size_t pos = 0, line_no = 0, body = std::string_view::npos;
  while (pos < data.size()) {
    const std::size_t nl = data.find('\n', pos);
    if (nl == std::string_view::npos) break;  // an unterminated last line: no end_header
    std::string_view line = data.substr(pos, nl - pos);
    pos = nl + 1;
    ++line_no;
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    std::vector<std::string_view> w;
    for (std::size_t i = 0; i < line.size();) {
      while (i < line.size() && mesh_io::is_blank(line[i])) ++i;
      std::size_t j = i;
      while (j < line.size() && !mesh_io::is_blank(line[j])) ++j;
      if (j > i) w.push_back(line.substr(i, j - i));
      i = j;
    }
    auto bad_header = [&](const std::string& what) {
      fail(ExitCode::bad_format, path, "PLY header " + at_line(line_no) + what + redo);
    };
    if (line_no == 1) {
      if (w.size() != 1 || w[0] != "ply") bad_header("expected 'ply'");
      continue;
    }
    if (w.empty() || w[0] == "comment" || w[0] == "obj_info") continue;
    if (w[0] == "format") {
      if (w.size() < 2) bad_header("'format' needs a value");
      if (w[1] == "ascii") enc = Enc::ascii;
      else if (w[1] == "binary_little_endian") enc = Enc::le;
      else if (w[1] == "binary_big_endian") enc = Enc::be;
      else bad_header("unknown format " + quoted(w[1]) + " (expected ascii, binary_little_endian or binary_big_endian)");
      have_format = true;
    } else if (w[0] == "element") {
      std::uint64_t count = 0;
      if (w.size() != 3 || std::from_chars(w[2].data(), w[2].data() + w[2].size(), count).ec != std::errc())
        bad_header("expected 'element <name> <count>'");
      elements.push_back({std::string(w[1]), count, {}});
    } else if (w[0] == "property") {
      if (elements.empty()) bad_header("'property' before any 'element'");
      PlyProperty prop;
      if (w.size() == 5 && w[1] == "list") {
        prop.count_type = ply_type(w[2]);
        prop.type = ply_type(w[3]);
        prop.name = std::string(w[4]);
        if (prop.count_type == PlyType::none || prop.type == PlyType::none) bad_header("unknown property type");
        if (!ply_integral(prop.count_type)) bad_header("a list count type must be an integer type");
      } else if (w.size() == 3) {
        prop.type = ply_type(w[1]);
        prop.name = std::string(w[2]);
        if (prop.type == PlyType::none) bad_header("unknown property type " + quoted(w[1]));
      } else {
        bad_header("expected 'property <type> <name>' or 'property list <count type> <type> <name>'");
      }
      elements.back().props.push_back(prop);
    } else if (w[0] == "end_header") {
      body = std::min(pos, data.size());
      break;
    } else {
      bad_header("unexpected " + quoted(w[0]));
    }
  }
  if (body == std::string_view::npos)
    fail(ExitCode::bad_format, path, "PLY header has no 'end_header' line: the file is truncated or damaged" + redo);
  if (!have_format) fail(ExitCode::bad_format, path, "PLY header has no 'format' line" + redo);

  // Which properties matter.
  const PlyElement* vertex_el = nullptr;
  const PlyElement* face_el = nullptr;
  int xyz[3] = {-1, -1, -1};
  int face_prop = -1;
  for (const PlyElement& el : elements) {
    if (el.name == "vertex" && !vertex_el) {
      vertex_el = &el;
      for (std::size_t i = 0; i < el.props.size(); ++i)
        for (int c = 0; c < 3; ++c)
          if (el.props[i].name == std::string(1, static_cast<char>('x' + c)) && !el.props[i].is_list())
            xyz[c] = static_cast<int>(i);
      for (int c = 0; c < 3; ++c)
        if (xyz[c] < 0)
          fail(ExitCode::bad_format, path,
               "PLY 'vertex' element has no '" + std::string(1, static_cast<char>('x' + c)) + "' property" + redo);
    } else if (el.name == "face" && !face_el) {
      face_el = &el;
      for (std::size_t i = 0; i < el.props.size(); ++i)
        if (el.props[i].is_list() && (el.props[i].name == "vertex_indices" || el.props[i].name == "vertex_index"))
          face_prop = static_cast<int>(i);
      if (face_prop < 0 && el.count > 0)
        fail(ExitCode::bad_format, path,
             "PLY 'face' element has no 'vertex_indices' (or 'vertex_index') list property" + redo);
      if (face_prop >= 0 && !ply_integral(el.props[static_cast<std::size_t>(face_prop)].type))
        fail(ExitCode::bad_format, path, "PLY face vertex indices must have an integer type" + redo);
    }
  }
  if (!vertex_el) fail(ExitCode::bad_format, path, "PLY file has no 'vertex' element" + redo);

  RawMesh m;
  m.format = enc == Enc::ascii ? "ply-ascii" : "ply-binary";
  const std::size_t plausible = (data.size() - body) / 2 + 1;
  m.vertices.reserve(std::min<std::uint64_t>(vertex_el->count, plausible));
  if (face_el) m.triangles.reserve(std::min<std::uint64_t>(face_el->count * 2, plausible));
  std::vector<std::uint32_t> poly;
  std::vector<std::int64_t> raw_poly;
  const std::uint64_t nv = vertex_el->count;
  if (nv > kNone - 1) fail(ExitCode::bad_format, path, "PLY file declares too many vertices (" + group(nv) + ")" + redo);
  auto push_face = [&](std::uint64_t f, const std::string& where) {
    if (raw_poly.size() < 3)
      fail(ExitCode::bad_format, path,
           "PLY face " + std::to_string(f) + where + " has " + std::to_string(raw_poly.size()) +
               " vertices; a face needs at least 3" + redo);
    poly.clear();
    for (std::int64_t idx : raw_poly) {
      if (idx < 0 || static_cast<std::uint64_t>(idx) >= nv)
        fail(ExitCode::bad_format, path,
             "PLY face " + std::to_string(f) + where + " refers to vertex " + std::to_string(idx) +
                 " but there are only " + count_of(nv, "vertex") + " (numbered from 0)" + redo);
      poly.push_back(static_cast<std::uint32_t>(idx));
    }
    add_polygon(m, poly);
  };
  auto truncated = [&](const PlyElement& el, std::uint64_t i, const std::string& where) {
    fail(ExitCode::bad_format, path,
         "PLY file is truncated: the header declares " + count_of(el.count, el.name) + " but the data ends at " +
             el.name + " " + std::to_string(i) + where + "; re-export the mesh");
  };

  if (enc == Enc::ascii) {
    Text t(data.substr(body));
    const std::size_t line0 = line_no;  // header lines before the body
    auto line_of = [&] { return " (line " + std::to_string(line0 + t.line()) + ")"; };
    for (const PlyElement& el : elements) {
      const bool is_vertex = &el == vertex_el, is_face = &el == face_el;
      for (std::uint64_t i = 0; i < el.count; ++i) {
        Vec3 v;
        for (std::size_t pi = 0; pi < el.props.size(); ++pi) {
          const PlyProperty& prop = el.props[pi];
          auto value = [&]() {
            t.skip_space();
            if (t.eof()) truncated(el, i, line_of());
            double x = 0;
            if (!t.number(x))
              fail(ExitCode::bad_format, path,
                   "PLY data" + line_of() + ": expected a number in " + el.name + " " + std::to_string(i) +
                       ", found " + quoted(t.peek_token()) + redo);
            return x;
          };
          if (prop.is_list()) {
            const double n = value();
            if (!(n >= 0 && n == std::floor(n) && n < 1e9))
              fail(ExitCode::bad_format, path,
                   "PLY data" + line_of() + ": invalid list length " + fmt_num(n) + " in " + el.name + " " +
                       std::to_string(i) + redo);
            const bool keep = is_face && static_cast<int>(pi) == face_prop;
            if (keep) raw_poly.clear();
            for (std::uint64_t k = 0; k < static_cast<std::uint64_t>(n); ++k) {
              const double x = value();
              if (keep) {
                if (x != std::floor(x))
                  fail(ExitCode::bad_format, path,
                       "PLY data" + line_of() + ": vertex index " + fmt_num(x) + " of face " + std::to_string(i) +
                           " is not an integer" + redo);
                raw_poly.push_back(static_cast<std::int64_t>(std::clamp(x, -1.0, 1e18)));
              }
            }
            if (keep) push_face(i, line_of());
          } else {
            const double x = value();
            if (is_vertex)
              for (int c = 0; c < 3; ++c)
                if (static_cast<int>(pi) == xyz[c]) v[c] = x;
          }
        }
        if (is_vertex) {
          if (!finite(v))
            fail(ExitCode::bad_format, path,
                 "PLY vertex " + std::to_string(i) + line_of() + " has a non-finite coordinate " + fmt_point(v) + redo);
          m.vertices.push_back(v);
        }
      }
    }
    t.skip_space();
    if (!t.eof())
      fail(ExitCode::bad_format, path,
           "PLY data" + line_of() + ": unexpected data " + quoted(t.peek_token()) +
               " after the last element: the counts in the header do not match the data" + redo);
  } else {
    const bool swap = (enc == Enc::le) != (std::endian::native == std::endian::little);
    const auto* p = reinterpret_cast<const unsigned char*>(data.data()) + body;
    const auto* end = reinterpret_cast<const unsigned char*>(data.data()) + data.size();
    for (const PlyElement& el : elements) {
      const bool is_vertex = &el == vertex_el, is_face = &el == face_el;
      bool fixed = true;
      std::size_t stride = 0;
      std::size_t offset[3] = {0, 0, 0};
      for (std::size_t pi = 0; pi < el.props.size(); ++pi) {
        if (el.props[pi].is_list()) fixed = false;
        for (int c = 0; c < 3; ++c)
          if (is_vertex && static_cast<int>(pi) == xyz[c]) offset[c] = stride;
        stride += ply_size(el.props[pi].type);
      }
      if (fixed) {
        const auto left = static_cast<std::uint64_t>(end - p);
        if (stride > 0 && left / stride < el.count) truncated(el, left / stride, "");
        if (is_vertex) {
          for (std::uint64_t i = 0; i < el.count; ++i, p += stride) {
            Vec3 v;
            for (int c = 0; c < 3; ++c)
              v[c] = ply_binary_value(p + offset[c], el.props[static_cast<std::size_t>(xyz[c])].type, swap);
            if (!finite(v))
              fail(ExitCode::bad_format, path,
                   "PLY vertex " + std::to_string(i) + " has a non-finite coordinate " + fmt_point(v) + redo);
            m.vertices.push_back(v);
          }
        } else {
          p += stride * el.count;
        }
        continue;
      }
      for (std::uint64_t i = 0; i < el.count; ++i) {
        Vec3 v;
        for (std::size_t pi = 0; pi < el.props.size(); ++pi) {
          const PlyProperty& prop = el.props[pi];
          if (prop.is_list()) {
            const std::size_t cs = ply_size(prop.count_type);
            if (static_cast<std::size_t>(end - p) < cs) truncated(el, i, "");
            const double n = ply_binary_value(p, prop.count_type, swap);
            p += cs;
            if (n < 0)
              fail(ExitCode::bad_format, path,
                   "PLY " + el.name + " " + std::to_string(i) + " has a negative list length" + redo);
            const std::size_t is = ply_size(prop.type);
            if (static_cast<double>(end - p) < n * static_cast<double>(is)) truncated(el, i, "");
            const auto count = static_cast<std::size_t>(n);
            if (is_face && static_cast<int>(pi) == face_prop) {
              raw_poly.clear();
              for (std::size_t k = 0; k < count; ++k)
                raw_poly.push_back(static_cast<std::int64_t>(ply_binary_value(p + k * is, prop.type, swap)));
              push_face(i, "");
            }
            p += count * is;
          } else {
            const std::size_t s = ply_size(prop.type);
            if (static_cast<std::size_t>(end - p) < s) truncated(el, i, "");
            if (is_vertex)
              for (int c = 0; c < 3; ++c)
                if (static_cast<int>(pi) == xyz[c]) v[c] = ply_binary_value(p, prop.type, swap);
            p += s;
          }
        }
        if (is_vertex) {
          if (!finite(v))
            fail(ExitCode::bad_format, path,
                 "PLY vertex " + std::to_string(i) + " has a non-finite coordinate " + fmt_point(v) + redo);
          m.vertices.push_back(v);
        }
      }
    }
    std::size_t extra = 0;
    for (const unsigned char* q = p; q < end; ++q)
      if (!mesh_io::is_space(static_cast<char>(*q))) ++extra;
    if (extra > 0)
      fail(ExitCode::bad_format, path,
           "PLY file has " + count_of(static_cast<std::uint64_t>(end - p), "byte") +
               " of unexpected data after the last element: the counts in the header do not match the data" + redo);
  }
  return m;
}

// ------------------------------------------------------------------------------------------------
// Format detection

enum class Format { off, stl_ascii, stl_binary, obj, ply, unknown };

const char* family(Format f) {
  switch (f) {
    case Format::off: return "OFF";
    case Format::stl_ascii: case Format::stl_binary: return "STL";
    case Format::obj: return "OBJ";
    case Format::ply: return "PLY";
    default: return "unknown";
  }
}

bool stl_binary_size_matches(std::string_view data) {
  return data.size() >= 84 && data.size() == 84 + 50 * std::uint64_t{load_le32(data.data() + 80)};
}

/// The first token of the file, skipping whitespace and '#' comment lines.
std::string_view first_token(std::string_view data) {
  Text t(data.substr(0, std::min<std::size_t>(data.size(), 1 << 16)));
  t.skip_space('#');
  return t.peek_token();
}

Format sniff_content(std::string_view data) {
  if (data.size() >= 4 && data.substr(0, 3) == "ply" && (data[3] == '\n' || data[3] == '\r')) return Format::ply;
  if (stl_binary_size_matches(data)) return Format::stl_binary;
  const std::string_view tok = first_token(data);
  if (off_keyword(tok)) return Format::off;
  if (iequals(tok, "solid")) return looks_binary(data) ? Format::stl_binary : Format::stl_ascii;
  if (obj_keyword(tok)) return Format::obj;
  return Format::unknown;
}

Format by_extension(const std::string& path, std::string_view data) {
  std::string ext = std::filesystem::path(path).extension().string();
  for (char& c : ext) c = mesh_io::lower(c);
  if (ext == ".off") return Format::off;
  if (ext == ".obj") return Format::obj;
  if (ext == ".ply") return Format::ply;
  if (ext == ".stl")
    return (iequals(first_token(data), "solid") && !looks_binary(data)) ? Format::stl_ascii : Format::stl_binary;
  return Format::unknown;
}

// ------------------------------------------------------------------------------------------------
// Reading the file

std::string read_file(const std::string& path) {
  namespace fs = std::filesystem;
  std::error_code ec;
  const fs::file_status st = fs::status(path, ec);
  if (!fs::exists(st))
    fail(ExitCode::file_unreadable, path, "no such file; check the path");
  if (fs::is_directory(st))
    fail(ExitCode::file_unreadable, path, "is a directory, not a mesh file; give the path of an OFF, STL, OBJ or PLY file");
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (!f)
    fail(ExitCode::file_unreadable, path,
         std::string("cannot open: ") + std::strerror(errno) + "; check the file's permissions");
  std::string data;
  char buf[1 << 16];
  std::size_t n;
  if (fs::is_regular_file(st)) {
    const auto size = fs::file_size(path, ec);
    if (!ec) data.reserve(static_cast<std::size_t>(size));
  }
  while ((n = std::fread(buf, 1, sizeof buf, f)) > 0) data.append(buf, n);
  const bool err = std::ferror(f) != 0;
  const int saved = errno;
  std::fclose(f);
  if (err)
    fail(ExitCode::file_unreadable, path, std::string("cannot read: ") + std::strerror(saved));
  if (data.empty()) fail(ExitCode::file_unreadable, path, "the file is empty; export the mesh again");
  return data;
}

// ------------------------------------------------------------------------------------------------
// Checking and repairing

/// Counting sort: start[k]..start[k+1] in `items` are the i < n with key(i) == k, in order.
template <class Key>
void group_by(std::size_t nkeys, std::size_t n, Key key, std::vector<std::uint32_t>& start,
              std::vector<std::uint32_t>& items) {
  start.assign(nkeys + 1, 0);
  for (std::size_t i = 0; i < n; ++i) ++start[key(i) + 1];
  for (std::size_t k = 0; k < nkeys; ++k) start[k + 1] += start[k];
  items.resize(n);
  std::vector<std::uint32_t> fill(start.begin(), start.end() - 1);
  for (std::size_t i = 0; i < n; ++i) items[fill[key(i)]++] = static_cast<std::uint32_t>(i);
}

/// Sorts a range that is usually tiny (the triangles or edges around one vertex).
template <class Less>
void sort_small(std::uint32_t* b, std::uint32_t* e, Less less) {
  if (e - b > 32) {
    std::sort(b, e, less);
    return;
  }
  for (std::uint32_t* i = b + 1; i < e; ++i)
    for (std::uint32_t* j = i; j > b && less(*j, *(j - 1)); --j) std::swap(*j, *(j - 1));
}

struct UnionFind {
  std::vector<std::uint32_t> parent;
  explicit UnionFind(std::size_t n) : parent(n) { std::iota(parent.begin(), parent.end(), 0u); }
  std::uint32_t find(std::uint32_t x) {
    while (parent[x] != x) x = parent[x] = parent[parent[x]];
    return x;
  }
  bool unite(std::uint32_t a, std::uint32_t b) {
    a = find(a), b = find(b);
    if (a == b) return false;
    parent[std::max(a, b)] = std::min(a, b);
    return true;
  }
};

double signed_volume6(const std::vector<Vec3>& v, const Tri& t, Vec3 o) {
  return dot(v[t[0]] - o, cross(v[t[1]] - o, v[t[2]] - o));
}

Mesh finish(RawMesh raw, const std::string& path, const MeshLoadOptions& options, MeshReport& rep) {
  const bool is_stl = raw.format.starts_with("stl");
  rep.format = raw.format;
  rep.file_vertices = raw.vertices.size();
  rep.file_triangles = raw.triangles.size();
  const std::size_t nv = raw.vertices.size();
  std::vector<Vec3>& V = raw.vertices;
  std::vector<Tri>& T = raw.triangles;

  if (T.empty()) {
    if (nv > 0)
      fail(ExitCode::bad_mesh, path,
           "has " + count_of(nv, "vertex") + " but no triangles: it is a point cloud, not a surface; "
           "reconstruct a closed surface first (e.g. MeshLab 'Screened Poisson Surface Reconstruction')");
    fail(ExitCode::bad_mesh, path, "contains no triangles; export the mesh with its faces");
  }

  // Weld vertices with exactly equal coordinates: each maps to the lowest-numbered equal one.
  std::vector<std::uint32_t> rep_of(nv);
  {
    std::size_t cap = 16;
    while (cap < 2 * nv) cap <<= 1;
    std::vector<std::uint32_t> table(cap, kNone);
    auto mix = [](double d) {
      d += 0.0;  // -0.0 -> +0.0, which compares equal
      std::uint64_t h = std::bit_cast<std::uint64_t>(d);
      h ^= h >> 33;
      h *= 0xff51afd7ed558ccdULL;
      h ^= h >> 33;
      return h;
    };
    for (std::uint32_t i = 0; i < nv; ++i) {
      const Vec3 p = V[i];
      std::uint64_t h = mix(p.x) * 0x9E3779B97F4A7C15ULL + mix(p.y);
      h = h * 0x9E3779B97F4A7C15ULL + mix(p.z);
      h ^= h >> 29;
      for (std::size_t slot = h & (cap - 1);; slot = (slot + 1) & (cap - 1)) {
        const std::uint32_t j = table[slot];
        if (j == kNone) {
          table[slot] = i;
          rep_of[i] = i;
          break;
        }
        if (V[j] == p) {
          rep_of[i] = j;
          break;
        }
      }
    }
  }
  std::size_t welded = 0;
  for (std::size_t i = 0; i < nv; ++i) welded += rep_of[i] != i;
  for (Tri& t : T)
    for (auto& idx : t) idx = rep_of[idx];

  // Drop triangles that use a vertex twice.
  std::size_t repeated = 0;
  std::string repeated_example;
  {
    std::size_t w = 0;
    for (std::size_t i = 0; i < T.size(); ++i) {
      const Tri& t = T[i];
      if (t[0] == t[1] || t[1] == t[2] || t[0] == t[2]) {
        if (repeated++ == 0)
          repeated_example = "triangle " + std::to_string(i) +
                             (is_stl ? ", whose corners coincide"
                                     : ": vertices " + std::to_string(t[0]) + " " + std::to_string(t[1]) + " " +
                                           std::to_string(t[2]));
        continue;
      }
      T[w++] = t;
    }
    T.resize(w);
  }
  // Drop exact duplicates (same corners in the same cyclic order), keeping the first.
  std::vector<std::uint32_t> start, bucket;
  std::size_t duplicates = 0;
  {
    auto rotated = [&](std::uint32_t t) {
      Tri k = T[t];
      std::rotate(k.begin(), std::min_element(k.begin(), k.end()), k.end());
      return k;
    };
    group_by(nv, T.size(), [&](std::size_t t) { return *std::min_element(T[t].begin(), T[t].end()); }, start, bucket);
    std::vector<char> drop(T.size(), 0);
    auto less = [&](std::uint32_t x, std::uint32_t y) {
      const Tri kx = rotated(x), ky = rotated(y);
      return kx != ky ? kx < ky : x < y;
    };
    for (std::size_t a = 0; a < nv; ++a) {
      std::uint32_t* b = bucket.data() + start[a];
      std::uint32_t* e = bucket.data() + start[a + 1];
      sort_small(b, e, less);
      for (std::uint32_t* i = b + 1; i < e; ++i)
        if (rotated(*i) == rotated(*(i - 1))) {
          drop[*i] = 1;
          ++duplicates;
        }
    }
    if (duplicates > 0) {
      std::size_t w = 0;
      for (std::size_t i = 0; i < T.size(); ++i)
        if (!drop[i]) T[w++] = T[i];
      T.resize(w);
    }
  }
  if (T.empty())
    fail(ExitCode::bad_mesh, path,
         "every triangle uses a vertex twice, so no triangles are left; re-export the mesh");

  // Edges: half-edge 3t+k runs from corner k of triangle t to corner k+1. Group the half-edges by
  // their lower vertex, then by their upper vertex within each group.
  const std::size_t nt = T.size();
  std::vector<std::uint32_t> lo(3 * nt), up(3 * nt);
  for (std::size_t t = 0; t < nt; ++t)
    for (std::size_t k = 0; k < 3; ++k) {
      const std::uint32_t a = T[t][k], b = T[t][(k + 1) % 3];
      lo[3 * t + k] = std::min(a, b);
      up[3 * t + k] = std::max(a, b);
    }
  auto upper = [&](std::uint32_t he) { return up[he]; };
  group_by(nv, 3 * nt, [&](std::size_t he) { return lo[he]; }, start, bucket);
  std::vector<std::uint32_t> opposite(3 * nt, kNone);
  std::size_t boundary = 0, nonmanifold = 0;
  std::vector<std::pair<std::uint32_t, std::uint32_t>> boundary_edges;
  std::pair<std::uint32_t, std::uint32_t> nonmanifold_example{0, 0};
  for (std::uint32_t a = 0; a < nv; ++a) {
    std::uint32_t* b = bucket.data() + start[a];
    std::uint32_t* e = bucket.data() + start[a + 1];
    sort_small(b, e, [&](std::uint32_t x, std::uint32_t y) {
      const std::uint32_t ux = upper(x), uy = upper(y);
      return ux != uy ? ux < uy : x < y;
    });
    for (std::uint32_t* i = b; i < e;) {
      std::uint32_t* j = i + 1;
      const std::uint32_t u = upper(*i);
      while (j < e && upper(*j) == u) ++j;
      const std::size_t uses = static_cast<std::size_t>(j - i);
      if (uses == 1) {
        ++boundary;
        boundary_edges.push_back({a, u});
      } else if (uses == 2) {
        opposite[i[0]] = i[1];
        opposite[i[1]] = i[0];
      } else if (nonmanifold++ == 0) {
        nonmanifold_example = {a, u};
      }
      i = j;
    }
  }
  if (boundary > 0 || nonmanifold > 0) {
    auto edge_at = [&](std::pair<std::uint32_t, std::uint32_t> e) {
      return "between " + fmt_point(V[e.first]) + " and " + fmt_point(V[e.second]);
    };
    std::string msg;
    if (boundary > 0) {
      UnionFind holes(nv);
      for (auto [a, b] : boundary_edges) holes.unite(a, b);
      std::vector<char> seen(nv, 0);
      std::size_t loops = 0;
      for (auto [a, b] : boundary_edges) {
        const std::uint32_t r = holes.find(a);
        if (!seen[r]) {
          seen[r] = 1;
          ++loops;
        }
      }
      msg = "the mesh is not closed: it has " + count_of(boundary, "boundary edge") + " around " +
            count_of(loops, "hole") + " (e.g. the edge " + edge_at(boundary_edges.front()) + ")";
    }
    if (nonmanifold > 0) {
      msg += (msg.empty() ? "the mesh has " : "; it also has ") + count_of(nonmanifold, "non-manifold edge") +
             " shared by more than two triangles (e.g. the edge " + edge_at(nonmanifold_example) + ")";
    }
    msg += boundary > 0
               ? "; crdbrd needs a closed (watertight) surface: close the holes first, e.g. with MeshLab "
                 "'Close Holes' or Blender 'Fill Holes' (3D-Print Toolbox), and re-export"
               : "; crdbrd needs each edge shared by exactly two triangles: repair the mesh, e.g. with "
                 "MeshLab 'Repair non Manifold Edges' or Blender's 3D-Print Toolbox, and re-export";
    fail(ExitCode::bad_mesh, path, msg);
  }

  // Components (edge-connected) and a consistent orientation of each, by breadth-first search.
  std::vector<std::uint32_t> comp(nt, kNone);
  std::vector<char> flip(nt, 0);
  struct Component {
    std::size_t triangles = 0, flipped = 0;
    double volume6 = 0;
    std::uint32_t seed = 0;
  };
  std::vector<Component> comps;
  std::vector<std::uint32_t> queue;
  queue.reserve(nt);
  const Vec3 origin = V[T[0][0]];
  for (std::uint32_t s = 0; s < nt; ++s) {
    if (comp[s] != kNone) continue;
    const auto c = static_cast<std::uint32_t>(comps.size());
    comps.push_back({});
    comps.back().seed = s;
    comp[s] = c;
    queue.clear();
    queue.push_back(s);
    for (std::size_t qi = 0; qi < queue.size(); ++qi) {
      const std::uint32_t t = queue[qi];
      for (int k = 0; k < 3; ++k) {
        const std::uint32_t o = opposite[3 * t + k];
        const std::uint32_t u = o / 3;
        // Same direction of the shared edge in both triangles means one of them must be flipped.
        const bool same_dir = T[t][k] == T[u][o % 3];
        const char want = static_cast<char>(flip[t] ^ (same_dir ? 1 : 0));
        if (comp[u] == kNone) {
          comp[u] = c;
          flip[u] = want;
          queue.push_back(u);
        } else if (flip[u] != want) {
          fail(ExitCode::bad_mesh, path,
               "the surface is not orientable (like a Moebius strip or Klein bottle): it has no inside "
               "and outside; crdbrd needs the surface of a solid");
        }
      }
    }
    Component& cc = comps.back();
    cc.triangles = queue.size();
    for (std::uint32_t t : queue) {
      const double v6 = signed_volume6(V, T[t], origin);
      cc.volume6 += flip[t] ? -v6 : v6;
      cc.flipped += flip[t];
    }
  }
  rep.components = comps.size();
  std::size_t best = 0;
  for (std::size_t c = 1; c < comps.size(); ++c) {
    const double a = std::abs(comps[c].volume6), b = std::abs(comps[best].volume6);
    if (a > b || (a == b && comps[c].triangles > comps[best].triangles)) best = c;
  }
  Component& kept = comps[best];
  // Report as re-oriented whichever side is the minority.
  bool invert = kept.flipped * 2 > kept.triangles;
  std::size_t reoriented = invert ? kept.triangles - kept.flipped : kept.flipped;
  double volume6 = invert ? -kept.volume6 : kept.volume6;
  const bool outward_flip = volume6 < 0;
  if (outward_flip) {
    invert = !invert;
    volume6 = -volume6;
  }

  // Build the kept mesh: vertices in file order, only those used.
  Mesh mesh;
  mesh.triangles.reserve(kept.triangles);
  std::vector<std::uint32_t> new_index(nv, kNone);
  for (std::uint32_t t = 0; t < nt; ++t)
    if (comp[t] == best)
      for (std::uint32_t idx : T[t]) new_index[idx] = 0;
  for (std::size_t i = 0; i < nv; ++i)
    if (new_index[i] != kNone) {
      new_index[i] = static_cast<std::uint32_t>(mesh.vertices.size());
      mesh.vertices.push_back(V[i]);
    }
  mesh.triangles.reserve(kept.triangles);
  for (std::uint32_t t = 0; t < nt; ++t) {
    if (comp[t] != best) continue;
    Tri tri{new_index[T[t][0]], new_index[T[t][1]], new_index[T[t][2]]};
    if ((flip[t] != 0) != invert) std::swap(tri[1], tri[2]);
    mesh.triangles.push_back(tri);
  }
  std::size_t used_vertices = 0;
  {
    std::vector<char> used(nv, 0);
    for (const Tri& t : T)
      for (std::uint32_t idx : t) used[idx] = 1;
    for (char u : used) used_vertices += u;
  }
  const std::size_t unused = nv - welded - used_vertices;

  // Degenerate triangles, flatness.
  std::size_t degenerate = 0;
  for (const Tri& t : mesh.triangles) {
    const Vec3 a = mesh.vertices[t[0]], b = mesh.vertices[t[1]], c = mesh.vertices[t[2]];
    const double longest2 = std::max({dot(b - a, b - a), dot(c - b, c - b), dot(a - c, a - c)});
    if (norm(cross(b - a, c - a)) <= 1e-12 * longest2) ++degenerate;
  }
  if (degenerate == mesh.triangles.size())
    fail(ExitCode::bad_mesh, path,
         "all " + count_of(degenerate, "triangle") + " have zero area, so the mesh encloses nothing; re-export the mesh");
  const BBox3 box = mesh.bounds();
  const Vec3 size = box.size();
  const double longest = std::max({size.x, size.y, size.z});
  for (int i = 0; i < 3; ++i)
    if (!(size[i] > 1e-12 * longest))
      fail(ExitCode::bad_mesh, path,
           std::string("the mesh is flat: its bounding box has zero extent along ") + "xyz"[i] +
               "; crdbrd needs the surface of a solid");
  if (!(volume6 / 6 > 1e-12 * size.x * size.y * size.z))
    fail(ExitCode::bad_mesh, path,
         "the mesh encloses no volume (its surface folds back onto itself); crdbrd needs the surface of a solid");

  // Warnings, in the order things were done.
  auto& W = rep.warnings;
  if (welded > 0 && !is_stl) W.push_back("merged " + count_of(welded, "duplicate vertex") + " with equal coordinates");
  if (unused > 0) W.push_back("ignored " + count_of(unused, "vertex") + " not used by any triangle");
  if (repeated > 0)
    W.push_back("dropped " + count_of(repeated, "triangle") + " with a repeated vertex (e.g. " + repeated_example + ")");
  if (duplicates > 0) W.push_back("dropped " + count_of(duplicates, "duplicate triangle"));
  if (comps.size() > 1) {
    const std::size_t others = comps.size() - 1;
    W.push_back("kept the largest of " + group(comps.size()) + " components (" + group(kept.triangles) + " of " +
                count_of(nt, "triangle") + "); dropped " + group(others) +
                (others == 1 ? " smaller one" : " smaller ones"));
  }
  if (reoriented > 0)
    W.push_back("re-oriented " + group(reoriented) + " of " + count_of(kept.triangles, "triangle") +
                " that faced the other way from their neighbours (inconsistent orientation)");
  if (outward_flip) W.push_back("the triangles faced inward; reversed all of them to face outward");
  if (degenerate > 0)
    W.push_back("kept " + count_of(degenerate, "zero-area triangle") + " (harmless for slicing)");
  rep.flipped = outward_flip;
  rep.dropped_triangles = repeated + duplicates + (nt - kept.triangles);
  rep.degenerate_triangles = degenerate;

  // Units and placement.
  double s = 1;
  if (options.size_mm > 0) s = options.size_mm / longest;
  if (options.scale > 0) s = options.scale;
  Vec3 shift{0, 0, 0};
  if (options.center) shift = -(s * box.center());
  for (Vec3& v : mesh.vertices) v = s * v + shift;
  rep.transform = {s, 0, 0, shift.x, 0, s, 0, shift.y, 0, 0, s, shift.z, 0, 0, 0, 1};
  return mesh;
}

}  // namespace

Mesh load_mesh(const std::string& path, const MeshLoadOptions& options, MeshReport* report) {
  if (!(options.size_mm >= 0) || !(options.scale >= 0) || !std::isfinite(options.size_mm) ||
      !std::isfinite(options.scale))
    throw Error(ExitCode::usage, "the target size and the scale factor must be positive numbers");
  if (options.size_mm > 0 && options.scale > 0)
    throw Error(ExitCode::usage,
                "both a target size and a scale factor were given; use only one of them");
  MeshReport local;
  MeshReport& rep = report ? *report : local;
  rep = MeshReport{};
  rep.path = path;

  const std::string data = read_file(path);
  const std::string_view view(data);
  Format fmt = sniff_content(view);
  const Format ext = by_extension(path, view);
  if (fmt == Format::unknown) fmt = ext;
  if (fmt == Format::unknown) {
    const std::string_view tok = first_token(view);
    fail(ExitCode::bad_format, path,
         looks_binary(view)
             ? std::string("unknown mesh format (binary data that is neither binary STL nor binary PLY); "
                           "use an OFF, STL, OBJ or PLY file")
             : "unknown mesh format (the file starts with " + quoted(tok) +
                   "); use an OFF, STL, OBJ or PLY file");
  }
  RawMesh raw;
  switch (fmt) {
    case Format::off: raw = read_off(view, path); break;
    case Format::stl_ascii: raw = read_stl_ascii(view, path); break;
    case Format::stl_binary: raw = read_stl_binary(view, path); break;
    case Format::obj: raw = read_obj(view, path); break;
    case Format::ply: raw = read_ply(view, path); break;
    case Format::unknown: break;
  }
  Mesh mesh = finish(std::move(raw), path, options, rep);
  if (ext != Format::unknown && std::string_view(family(ext)) != family(fmt))
    rep.warnings.insert(rep.warnings.begin(), std::string("the file holds ") + family(fmt) + " data although its name says " +
                                                  family(ext) + "; read it as " + family(fmt));
  return mesh;
}

}  // namespace crdbrd
