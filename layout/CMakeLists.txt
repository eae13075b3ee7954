# crdbrd::layout — tiles, labels, nesting, sheets, and the job folder's files (Cairo previews).
file(GLOB LAYOUT_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)

# The Hershey font is compiled in: the .jhf file becomes a C++ string at build time.
set(CRDBRD_HERSHEY_FONT "/usr/share/hershey-fonts/futural.jhf" CACHE FILEPATH
    "Hershey font (package hershey-fonts-data)")
if(NOT EXISTS "${CRDBRD_HERSHEY_FONT}")
  message(FATAL_ERROR "${CRDBRD_HERSHEY_FONT} not found: run scripts/setup.sh (package hershey-fonts-data)")
endif()
file(READ "${CRDBRD_HERSHEY_FONT}" CRDBRD_FONT_TEXT)
configure_file(${CMAKE_CURRENT_SOURCE_DIR}/src/font_data.cpp.in
               ${CMAKE_CURRENT_BINARY_DIR}/font_data.cpp @ONLY)

crdbrd_library(layout ${LAYOUT_SOURCES} ${CMAKE_CURRENT_BINARY_DIR}/font_data.cpp)
target_link_libraries(crdbrd_layout
  PUBLIC crdbrd::planner
  PRIVATE nlohmann_json::nlohmann_json PkgConfig::POLYCLIPPING PkgConfig::CAIRO PkgConfig::DXFLIB
          PkgConfig::LIBXML2)
