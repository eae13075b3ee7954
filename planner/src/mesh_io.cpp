// load_mesh: reads OFF, STL (ASCII/binary), OBJ and PLY (ASCII/binary LE/BE) with hand-written
// strict parsers (mesh_off/stl/obj/ply.cpp, so errors can name a line, a vertex or a byte count)
// and 3MF with lib3mf (mesh_3mf.cpp), then mesh_check.cpp welds, checks and repairs the mesh. This
// file reads the file (refusing devices, bounding pipes), undoes UTF-16 and finds the format.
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

#include <fcntl.h>
#include <poll.h>
#include <sys/stat.h>
#include <unistd.h>

#include "mesh_io_common.hpp"

namespace crdbrd {
namespace {

using namespace mesh_io;

// ------------------------------------------------------------------------------------------------
// Format detection

enum class Format { off, stl_ascii, stl_binary, obj, ply, threemf, unknown };

const char* family(Format f) {
  switch (f) {
    case Format::off: return "OFF";
    case Format::stl_ascii: case Format::stl_binary: return "STL";
    case Format::obj: return "OBJ";
    case Format::ply: return "PLY";
    case Format::threemf: return "3MF";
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
  if (looks_zip(data)) return Format::threemf;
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
  if (ext == ".3mf") return Format::threemf;
  if (ext == ".stl")
    return (iequals(first_token(data), "solid") && !looks_binary(data)) ? Format::stl_ascii : Format::stl_binary;
  return Format::unknown;
}

// ------------------------------------------------------------------------------------------------
// Reading the file: a regular file by its size, a named pipe within a time and a byte limit;
// devices and sockets are refused (/dev/zero would never end, a terminal would wait for typing).

[[noreturn]] void fail_errno(const std::string& path, int err, const char* doing) {
  switch (err) {
    case ELOOP:
      fail(ExitCode::file_unreadable, path,
           "is a symbolic link loop (its links point at each other and never reach a file); "
           "fix the links or give the path of the mesh file itself");
    case ENOENT: {
      struct stat l {};
      if (::lstat(path.c_str(), &l) == 0 && S_ISLNK(l.st_mode)) {
        std::error_code ec;
        const std::string target = std::filesystem::read_symlink(path, ec).string();
        fail(ExitCode::file_unreadable, path,
             "is a dangling symbolic link: it points to '" + target +
                 "', which does not exist; fix the link or give the path of the mesh file itself");
      }
      fail(ExitCode::file_unreadable, path, "no such file; check the path");
    }
    case ENOTDIR:
      fail(ExitCode::file_unreadable, path, "a part of the path is a file, not a folder; check the path");
    case EACCES:
      fail(ExitCode::file_unreadable, path,
           std::string(doing) + ": permission denied; check the permissions of the file and of its folders");
    default:
      fail(ExitCode::file_unreadable, path, std::string(doing) + ": " + std::strerror(err));
  }
}

/// Refuses what is not a regular file or a named pipe, naming what it is.
void check_kind(const std::string& path, mode_t mode) {
  const char* what = nullptr;
  if (S_ISDIR(mode)) what = "is a directory";
  else if (S_ISCHR(mode)) what = "is a character device (like /dev/zero or a terminal)";
  else if (S_ISBLK(mode)) what = "is a block device (a disk or a partition)";
  else if (S_ISSOCK(mode)) what = "is a socket";
  else if (!S_ISREG(mode) && !S_ISFIFO(mode)) what = "is not a regular file";
  if (what)
    fail(ExitCode::file_unreadable, path,
         std::string(what) + ", not a mesh file; give the path of an OFF, STL, OBJ, PLY or 3MF file");
}

std::string mib(std::uint64_t bytes) {
  return bytes % (1 << 20) == 0 ? group(bytes >> 20) + " MiB" : count_of(bytes, "byte");
}

/// Appends what `fd` delivers until end of file. A pipe is waited on with poll() for at most
/// `idle_ms` between chunks; at most `cap` bytes in all are kept.
void read_stream(int fd, const std::string& path, std::string& data, bool pipe, int idle_ms, std::uint64_t cap) {
  char buf[1 << 16];
  for (;;) {
    if (pipe) {
      pollfd p{fd, POLLIN, 0};
      const int r = ::poll(&p, 1, idle_ms);
      if (r < 0 && errno == EINTR) continue;
      if (r < 0) fail_errno(path, errno, "cannot read");
      if (r == 0)
        fail(ExitCode::file_unreadable, path,
             "is a named pipe (FIFO) and nothing arrived on it for " + fmt_num(idle_ms / 1000.0) + " s" +
                 (data.empty() ? " (is anything writing to it?)" : " after " + count_of(data.size(), "byte")) +
                 "; save the mesh to a file and give its path");
    }
    const ssize_t n = ::read(fd, buf, sizeof buf);
    if (n < 0 && (errno == EINTR || errno == EAGAIN)) continue;
    if (n < 0) fail_errno(path, errno, "cannot read");
    if (n == 0) return;
    if (data.size() + static_cast<std::uint64_t>(n) > cap)
      fail(ExitCode::file_unreadable, path,
           std::string(pipe ? "is a named pipe (FIFO) that" : "grew while it was read and") + " delivered more than " +
               mib(cap) + " without ending; save the mesh to a file and give its path");
    data.append(buf, static_cast<std::size_t>(n));
  }
}

std::string read_file(const std::string& path, const MeshLoadOptions& options) {
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0) fail_errno(path, errno, "cannot open");
  check_kind(path, st.st_mode);
  // O_NONBLOCK: opening a named pipe must not wait for a writer (poll() waits, with a limit).
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC | O_NOCTTY | O_NONBLOCK);
  if (fd < 0) fail_errno(path, errno, "cannot open");
  struct Closer {
    int fd;
    ~Closer() { ::close(fd); }
  } closer{fd};
  if (::fstat(fd, &st) != 0) fail_errno(path, errno, "cannot read");
  check_kind(path, st.st_mode);  // what was opened, in case the path changed since stat()
  const double idle_s = std::clamp(options.pipe_idle_timeout_s, 0.001, 1e6);
  const int idle_ms = static_cast<int>(std::ceil(idle_s * 1000));
  std::string data;
  if (S_ISREG(st.st_mode)) {
    // Exactly the size the file has; a file that grows meanwhile is read on within the pipe limit.
    const auto size = static_cast<std::size_t>(st.st_size);
    data.resize(size);
    std::size_t got = 0;
    while (got < size) {
      const ssize_t n = ::read(fd, data.data() + got, size - got);
      if (n < 0 && errno == EINTR) continue;
      if (n < 0) fail_errno(path, errno, "cannot read");
      if (n == 0) break;
      got += static_cast<std::size_t>(n);
    }
    data.resize(got);
    if (got == size) read_stream(fd, path, data, false, idle_ms, size + options.pipe_max_bytes);
  } else {
    read_stream(fd, path, data, true, idle_ms, options.pipe_max_bytes);
  }
  if (data.empty()) fail(ExitCode::file_unreadable, path, "the file is empty; export the mesh again");
  return data;
}

// ------------------------------------------------------------------------------------------------
// Text encodings: a UTF-8 byte-order mark is skipped by the readers (Text); UTF-16 text (with
// its byte-order mark, as some Windows programs save "Unicode" files) is converted to UTF-8.

bool starts_utf16(std::string_view d) {
  if (d.size() < 2) return false;
  const auto a = static_cast<unsigned char>(d[0]), b = static_cast<unsigned char>(d[1]);
  return (a == 0xFF && b == 0xFE) || (a == 0xFE && b == 0xFF);
}

void put_utf8(std::string& out, std::uint32_t c) {
  if (c < 0x80) {
    out += static_cast<char>(c);
  } else if (c < 0x800) {
    out += static_cast<char>(0xC0 | (c >> 6));
    out += static_cast<char>(0x80 | (c & 0x3F));
  } else if (c < 0x10000) {
    out += static_cast<char>(0xE0 | (c >> 12));
    out += static_cast<char>(0x80 | ((c >> 6) & 0x3F));
    out += static_cast<char>(0x80 | (c & 0x3F));
  } else {
    out += static_cast<char>(0xF0 | (c >> 18));
    out += static_cast<char>(0x80 | ((c >> 12) & 0x3F));
    out += static_cast<char>(0x80 | ((c >> 6) & 0x3F));
    out += static_cast<char>(0x80 | (c & 0x3F));
  }
}

/// UTF-16 (after its byte-order mark) to UTF-8; an unpaired surrogate becomes U+FFFD.
std::string utf16_to_utf8(std::string_view d, const std::string& path) {
  const bool big = static_cast<unsigned char>(d[0]) == 0xFE;
  if (d.size() % 2 != 0)
    fail(ExitCode::bad_format, path,
         "is UTF-16 text (it starts with a UTF-16 byte-order mark) but has an odd number of bytes: it is "
         "damaged; save it as ASCII/UTF-8 text or as binary STL");
  auto unit = [&](std::size_t i) -> std::uint32_t {
    const auto hi = static_cast<unsigned char>(d[i + (big ? 0 : 1)]), lo = static_cast<unsigned char>(d[i + (big ? 1 : 0)]);
    return (std::uint32_t{hi} << 8) | lo;
  };
  std::string out;
  out.reserve(d.size() / 2);
  for (std::size_t i = 2; i < d.size(); i += 2) {
    std::uint32_t c = unit(i);
    if (c == 0)
      fail(ExitCode::bad_format, path,
           "starts with a UTF-16 byte-order mark but holds a NUL character at byte " + group(i) +
               ": it is not text; save it as ASCII/UTF-8 text or as binary STL");
    if (c >= 0xD800 && c < 0xDC00 && i + 2 < d.size() && unit(i + 2) >= 0xDC00 && unit(i + 2) < 0xE000) {
      c = 0x10000 + ((c - 0xD800) << 10) + (unit(i + 2) - 0xDC00);
      i += 2;
    } else if (c >= 0xD800 && c < 0xE000) {
      c = 0xFFFD;
    }
    put_utf8(out, c);
  }
  return out;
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

  if (!(options.pipe_idle_timeout_s > 0) || !(options.pipe_max_bytes > 0))
    throw Error(ExitCode::usage, "the pipe time limit and byte limit must be positive");

  std::string data = read_file(path, options);
  std::vector<std::string> notes;  // what reading did, reported before the reader's warnings
  std::string_view view(data);
  // A binary STL's 80-byte header and a ZIP archive may start with any bytes: only other files
  // can be text with a byte-order mark.
  if (!stl_binary_size_matches(view) && !looks_zip(view)) {
    if (view.starts_with("\xEF\xBB\xBF")) {
      view.remove_prefix(3);  // UTF-8 byte-order mark
    } else if (starts_utf16(view)) {
      data = utf16_to_utf8(view, path);
      view = data;
      notes.push_back("the file is UTF-16 text; converted it to UTF-8 to read it (save it as ASCII/UTF-8 text to avoid this)");
    }
  }
  Format fmt = sniff_content(view);
  const Format ext = by_extension(path, view);
  if (fmt == Format::unknown) fmt = ext;
  if (fmt == Format::unknown) {
    const std::string_view tok = first_token(view);
    fail(ExitCode::bad_format, path,
         looks_binary(view)
             ? std::string("unknown mesh format (binary data that is neither binary STL, binary PLY nor 3MF); "
                           "use an OFF, STL, OBJ, PLY or 3MF file")
             : "unknown mesh format (the file starts with " + quoted(tok) +
                   "); use an OFF, STL, OBJ, PLY or 3MF file");
  }
  RawMesh raw;
  switch (fmt) {
    case Format::off: raw = read_off(view, path); break;
    case Format::stl_ascii: raw = read_stl_ascii(view, path); break;
    case Format::stl_binary: raw = read_stl_binary(view, path); break;
    case Format::obj: raw = read_obj(view, path); break;
    case Format::ply: raw = read_ply(view, path); break;
    case Format::threemf: raw = read_3mf(view, path); break;
    case Format::unknown: break;
  }
  triangulate_polygons(raw);  // faces of more than 3 corners that are not convex
  rep.nonconvex_polygons = raw.nonconvex_polygons;
  rep.nonsimple_polygons = raw.nonsimple_polygons;
  notes.insert(notes.end(), raw.warnings.begin(), raw.warnings.end());
  raw.warnings.clear();
  view = {};
  std::string().swap(data);  // the raw mesh holds everything now: free the file before welding
  Mesh mesh = finish(std::move(raw), path, options, rep);
  if (ext != Format::unknown && std::string_view(family(ext)) != family(fmt))
    notes.insert(notes.begin(), std::string("the file holds ") + family(fmt) + " data although its name says " +
                                    family(ext) + "; read it as " + family(fmt));
  rep.warnings.insert(rep.warnings.begin(), notes.begin(), notes.end());
  return mesh;
}

}  // namespace crdbrd
