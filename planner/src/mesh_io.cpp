// load_mesh: reads OFF, STL (ASCII/binary), OBJ and PLY (ASCII/binary LE/BE) with hand-written
// strict parsers (mesh_off/stl/obj/ply.cpp, so errors can name a line, a vertex or a byte count),
// then mesh_check.cpp welds, checks and repairs the mesh. This file finds the format and reads the file.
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

namespace crdbrd {
namespace {

using namespace mesh_io;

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
