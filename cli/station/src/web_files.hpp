#pragma once
// The operator's page (cli/station/web/: index.html, station.js, station.css), embedded in the
// library at build time (cmake/embed_web.cmake writes web_files.cpp into the build folder).
// Internal to crdbrd::station (http.cpp serves them).
#include <cstddef>
#include <string_view>

#include "crdbrd/http/web_file.hpp"

namespace crdbrd::station {

using http::WebFile;

extern const WebFile kWebFiles[];
extern const std::size_t kWebFileCount;

/// The page's file served at `path` (the request's path, without the query); nullptr: none.
inline const WebFile* find_web_file(std::string_view path) { return http::find_web_file(kWebFiles, kWebFileCount, path); }

}  // namespace crdbrd::station
