#pragma once
/// \file web_file.hpp
/// A file of a page embedded in the program at build time (cmake/embed_web.cmake writes the
/// table; crdbrd_embed_web() in cmake/CrdbrdHelpers.cmake runs it), served without reading disk.
#include <cstddef>
#include <string_view>

namespace crdbrd::http {

struct WebFile {
  const char* path;          ///< where it is served: "/", "/station.js", ...
  const char* content_type;  ///< "text/html; charset=utf-8", ...
  const char* data;
  std::size_t size;
};

/// The file served at `path` (the request's path, without the query) in `files`; nullptr: none.
inline const WebFile* find_web_file(const WebFile* files, std::size_t count, std::string_view path) {
  for (std::size_t i = 0; i < count; ++i)
    if (path == files[i].path) return &files[i];
  return nullptr;
}

}  // namespace crdbrd::http
