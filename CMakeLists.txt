cmake_minimum_required(VERSION 3.25)
project(crdbrd VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(CRDBRD_BUILD_TESTS "Build the test binaries" ON)
option(CRDBRD_BUILD_BENCH "Build the benchmark target" ON)

list(APPEND CMAKE_MODULE_PATH "${CMAKE_CURRENT_SOURCE_DIR}/cmake")
include(CrdbrdDependencies)
include(CrdbrdHelpers)

# Test and demo meshes: Debian's libcgal-demo ships CGAL's data set as a local tarball.
set(CRDBRD_CGAL_DATA_TARBALL "/usr/share/doc/libcgal-dev/data.tar.gz" CACHE FILEPATH
    "CGAL data tarball (package libcgal-demo)")
set(CRDBRD_TEST_DATA "${CMAKE_BINARY_DIR}/testdata/data/meshes")
if(NOT EXISTS "${CRDBRD_TEST_DATA}/elephant.off")
  if(NOT EXISTS "${CRDBRD_CGAL_DATA_TARBALL}")
    message(FATAL_ERROR "${CRDBRD_CGAL_DATA_TARBALL} not found: run scripts/setup.sh (package libcgal-demo)")
  endif()
  file(ARCHIVE_EXTRACT INPUT "${CRDBRD_CGAL_DATA_TARBALL}" DESTINATION "${CMAKE_BINARY_DIR}/testdata"
       PATTERNS "data/meshes/*")
endif()

add_subdirectory(planner)
add_subdirectory(layout)
add_subdirectory(device)
add_subdirectory(simulators)
add_subdirectory(cli)
if(CRDBRD_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(CRDBRD_BUILD_BENCH)
  add_subdirectory(bench)
endif()
