#pragma once
// The editor's page (cli/editor/web/: index.html, editor.js, editor.css) and three.js from npm
// (cli/editor/web/node_modules/three, pinned by package-lock.json), embedded at build time
// (cmake/embed_web.cmake writes editor_web_files.cpp into the build folder). Internal to
// crdbrd::editor (the service serves them).
#include <cstddef>
#include <string_view>

#include "crdbrd/http/web_file.hpp"

namespace crdbrd::editor {

extern const http::WebFile kEditorFiles[];
extern const std::size_t kEditorFileCount;

/// The page's file served at `path`; nullptr: none.
inline const http::WebFile* find_editor_file(std::string_view path) {
  return http::find_web_file(kEditorFiles, kEditorFileCount, path);
}

}  // namespace crdbrd::editor
