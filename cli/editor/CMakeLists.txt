# crdbrd::editor — the design editor (docs/editor.md): the service (its API without HTTP, one
# planning thread on a PlanSession) and its HTTP server (Boost.Beast, only in
# src/editor_server.cpp; no public header includes Beast or CGAL).
crdbrd_library(editor src/editor_service.cpp src/editor_server.cpp src/plan_json.cpp)
target_link_libraries(crdbrd_editor
  PUBLIC crdbrd::planner crdbrd::http
  PRIVATE nlohmann_json::nlohmann_json Boost::boost Threads::Threads)

# The page (web/, its files listed in web/FILES.txt) and three.js from npm (web/node_modules, pinned
# by web/package-lock.json) are embedded at build time: the binary serves them from memory.
set(EDITOR_WEB ${CMAKE_CURRENT_SOURCE_DIR}/web)
set(THREE ${EDITOR_WEB}/node_modules/three)
if(NOT EXISTS ${THREE}/build/three.module.js OR NOT EXISTS ${THREE}/examples/jsm/controls/OrbitControls.js)
  message(FATAL_ERROR "${THREE} is missing (three.js for the design editor's page): run scripts/setup.sh "
                      "(it runs npm ci --prefix cli/editor/web)")
endif()
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${EDITOR_WEB}/FILES.txt)
file(STRINGS ${EDITOR_WEB}/FILES.txt EDITOR_PAGE_FILES REGEX "^[A-Za-z0-9_.-]+$")
set(EDITOR_EMBED "")
foreach(name ${EDITOR_PAGE_FILES})
  get_filename_component(ext ${name} LAST_EXT)
  if(ext STREQUAL ".html")
    set(type text/html)
  elseif(ext STREQUAL ".js")
    set(type text/javascript)
  elseif(ext STREQUAL ".css")
    set(type text/css)
  else()
    message(FATAL_ERROR "${EDITOR_WEB}/FILES.txt: ${name}: the editor's page embeds .html, .js and .css files")
  endif()
  if(name STREQUAL "index.html")
    list(APPEND EDITOR_EMBED ${EDITOR_WEB}/${name} / ${type})
  else()
    list(APPEND EDITOR_EMBED ${EDITOR_WEB}/${name} /${name} ${type})
  endif()
endforeach()
# three 0.188 ships no minified module: the page imports ./three.module.js, which imports
# ./three.core.js. OrbitControls imports the bare name 'three'; a browser resolves that only through
# an inline import map, which the page's Content-Security-Policy (script-src 'self') would have to
# allow. Instead its one import is pointed at ./three.module.js here, at configure time.
file(READ ${THREE}/examples/jsm/controls/OrbitControls.js ORBIT)
string(REPLACE "} from 'three';" "} from './three.module.js';" ORBIT_SERVED "${ORBIT}")
if(ORBIT_SERVED STREQUAL ORBIT)
  message(FATAL_ERROR "${THREE}/examples/jsm/controls/OrbitControls.js: its import from 'three' was not found "
                      "(three.js changed: see cli/editor/CMakeLists.txt)")
endif()
set(ORBIT_OUT ${CMAKE_CURRENT_BINARY_DIR}/OrbitControls.js)
set(ORBIT_OLD "")
if(EXISTS ${ORBIT_OUT})
  file(READ ${ORBIT_OUT} ORBIT_OLD)
endif()
if(NOT ORBIT_OLD STREQUAL ORBIT_SERVED)  # rewritten only when it changes: no needless rebuild
  file(WRITE ${ORBIT_OUT} "${ORBIT_SERVED}")
endif()
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${THREE}/examples/jsm/controls/OrbitControls.js)
crdbrd_embed_web(TARGET crdbrd_editor OUTPUT editor_web_files.cpp HEADER web_files.hpp NAMESPACE crdbrd::editor
                 VARIABLE kEditorFiles COUNT kEditorFileCount WHAT "the editor's page (cli/editor/web/) and three.js"
                 FILES ${EDITOR_EMBED}
                       ${THREE}/build/three.module.js /three.module.js text/javascript
                       ${THREE}/build/three.core.js /three.core.js text/javascript
                       ${ORBIT_OUT} /OrbitControls.js text/javascript)
