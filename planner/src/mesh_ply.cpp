// The PLY reader: ASCII, binary little- and big-endian.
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

namespace {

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

}  // namespace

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

  // Every count must fit in what follows the header: an ASCII value takes at least 2 bytes (a
  // digit and a separator; the last one may lack its newline), a binary one its size (a list at
  // least its count). Refused at once, before a loop over a count of 10^12 could start.
  {
    const std::uint64_t left = data.size() - body, slack = enc == Enc::ascii ? 1 : 0;
    std::uint64_t need = 0;
    std::string declared;
    for (const PlyElement& el : elements) {
      std::uint64_t min_bytes = 0;
      for (const PlyProperty& prop : el.props)
        min_bytes += enc == Enc::ascii ? 2 : ply_size(prop.is_list() ? prop.count_type : prop.type);
      // An element without properties holds no data, but each of its instances is still a line
      // of ASCII PLY (binary: nothing): no file has more of them than it has bytes.
      check_count_fits(path, "the PLY header", el.count, el.name, std::max<std::uint64_t>(min_bytes, 1), left,
                       slack, redo);
      need += el.count * min_bytes;  // no overflow: each term is at most `left`
      if (min_bytes > 0 && el.count > 0) declared += (declared.empty() ? "" : ", ") + count_of(el.count, el.name);
      if (need > left + slack)
        fail(ExitCode::bad_format, path,
             "the PLY header declares " + declared + " but only " + count_of(left, "byte") +
                 " follow it (they need at least " + group(need - slack) +
                 "): the counts are wrong or the file is truncated" + redo);
    }
  }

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
      if (el.props.empty()) continue;  // an element without properties holds no data at all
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

}  // namespace crdbrd::mesh_io
