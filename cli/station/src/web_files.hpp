#pragma once
// The operator's page (cli/station/web/: index.html, station.js, station.css), embedded in the
// library at build time (cli/station/embed_web.cmake writes web_files.cpp into the build folder).
// Internal to crdbrd::station (http.cpp serves them).
#include <cstddef>
#include <string_view>

namespace crdbrd::station {

struct WebFile {
  const char* path;          ///< where it is served: "/", "/station.js", "/station.css"
  const char* content_type;  ///< "text/html; charset=utf-8", ...
  const char* data;
  std::size_t size;
};

extern const WebFile kWebFiles[];
extern const std::size_t kWebFileCount;

/// The page's file served at `path` (the request's path, without the query); nullptr: none.
inline const WebFile* find_web_file(std::string_view path) {
  for (std::size_t i = 0; i < kWebFileCount; ++i)
    if (path == kWebFiles[i].path) return &kWebFiles[i];
  return nullptr;
}

}  // namespace crdbrd::station
