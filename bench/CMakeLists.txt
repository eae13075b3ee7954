add_executable(crdbrd_bench bench_planner.cpp)
target_link_libraries(crdbrd_bench PRIVATE crdbrd::planner)
target_compile_definitions(crdbrd_bench PRIVATE CRDBRD_TEST_DATA="${CRDBRD_TEST_DATA}")
crdbrd_warnings(crdbrd_bench)

# The design editor's re-planning (issue 19): a scripted edit session on bunny00 through one
# PlanSession, edit-to-result time per edit, each result checked against a fresh plan().
add_executable(crdbrd_bench_edit bench_edit_session.cpp)
target_link_libraries(crdbrd_bench_edit PRIVATE crdbrd::planner)
target_compile_definitions(crdbrd_bench_edit PRIVATE CRDBRD_TEST_DATA="${CRDBRD_TEST_DATA}")
crdbrd_warnings(crdbrd_bench_edit)

# Nesting benchmarks (need the independent check from tests/nesting, i.e. CRDBRD_BUILD_TESTS).
# libnest2d (Debian's header-only libnest2d-dev, Clipper backend, NLopt) is a baseline used here
# only; bench_nesting.cpp includes bench_libnest2d.cpp to run it in the same program.
if(TARGET crdbrd_nesting_check)
  set(CRDBRD_LIBNEST2D_DEFS LIBNEST2D_GEOMETRIES_clipper LIBNEST2D_OPTIMIZER_nlopt LIBNEST2D_THREADING_std
      CRDBRD_ESICUP_DIR="${CMAKE_SOURCE_DIR}/tests/data/esicup")
  add_executable(crdbrd_bench_libnest2d bench_libnest2d.cpp)
  target_compile_definitions(crdbrd_bench_libnest2d PRIVATE ${CRDBRD_LIBNEST2D_DEFS})
  target_link_libraries(crdbrd_bench_libnest2d PRIVATE crdbrd::nesting_check crdbrd::planner
                        nlohmann_json::nlohmann_json PkgConfig::POLYCLIPPING nlopt Threads::Threads)
  crdbrd_warnings(crdbrd_bench_libnest2d)

  add_executable(crdbrd_bench_nesting bench_nesting.cpp)
  target_compile_definitions(crdbrd_bench_nesting PRIVATE ${CRDBRD_LIBNEST2D_DEFS}
                             CRDBRD_TEST_DATA="${CRDBRD_TEST_DATA}")
  target_link_libraries(crdbrd_bench_nesting PRIVATE crdbrd::nesting_check crdbrd::layout crdbrd::planner
                        nlohmann_json::nlohmann_json PkgConfig::POLYCLIPPING nlopt Threads::Threads)
  crdbrd_warnings(crdbrd_bench_nesting)

  # Fewest sheets (issue 20): ten meshes' tile sets x grids 4/8/12 x A4/A3/600x400/12x24in.
  add_executable(crdbrd_bench_sheets bench_sheets.cpp)
  target_compile_definitions(crdbrd_bench_sheets PRIVATE ${CRDBRD_LIBNEST2D_DEFS}
                             CRDBRD_TEST_DATA="${CRDBRD_TEST_DATA}")
  target_link_libraries(crdbrd_bench_sheets PRIVATE crdbrd::nesting_check crdbrd::layout crdbrd::planner
                        nlohmann_json::nlohmann_json PkgConfig::POLYCLIPPING nlopt Threads::Threads)
  crdbrd_warnings(crdbrd_bench_sheets)
else()
  message(STATUS "CRDBRD_BUILD_TESTS is off: the nesting benchmarks are not built")
endif()

# Cut order: travel optimized vs the layout's order, on the five test meshes' jobs.
add_executable(crdbrd_bench_toolpath bench_toolpath.cpp)
target_link_libraries(crdbrd_bench_toolpath PRIVATE crdbrd::device crdbrd::layout crdbrd::planner)
target_compile_definitions(crdbrd_bench_toolpath PRIVATE CRDBRD_TEST_DATA="${CRDBRD_TEST_DATA}")
crdbrd_warnings(crdbrd_bench_toolpath)

# Streaming efficiency on a 115200-baud link (GRBL simulator on a pty, the real serial transport).
add_executable(crdbrd_bench_stream bench_stream.cpp)
target_link_libraries(crdbrd_bench_stream PRIVATE crdbrd::device crdbrd::sim crdbrd::layout crdbrd::planner)
crdbrd_warnings(crdbrd_bench_stream)

# Plane-quality sampling (§6.2): the full plane space on bunny00 and refined_elephant.
add_executable(crdbrd_bench_quality bench_quality.cpp)
target_link_libraries(crdbrd_bench_quality PRIVATE crdbrd::planner)
target_compile_definitions(crdbrd_bench_quality PRIVATE CRDBRD_TEST_DATA="${CRDBRD_TEST_DATA}")
crdbrd_warnings(crdbrd_bench_quality)

# The station's benchmarks: `crdbrd station` as a child process, clients on loopback
# (tests/station/load_driver.hpp: POSIX sockets, not the server's code).
function(crdbrd_station_bench name source)
  add_executable(${name} ${source})
  target_include_directories(${name} PRIVATE ${CMAKE_SOURCE_DIR}/tests/station)
  target_link_libraries(${name} PRIVATE nlohmann_json::nlohmann_json Threads::Threads)
  target_compile_definitions(${name} PRIVATE CRDBRD_TEST_DATA="${CRDBRD_TEST_DATA}" CRDBRD_BIN="$<TARGET_FILE:crdbrd>")
  add_dependencies(${name} crdbrd)
  crdbrd_warnings(${name})
endfunction()
# Under load: 50 clients submitting and polling.
crdbrd_station_bench(crdbrd_bench_station_load bench_station_load.cpp)
# Planning cannot hurt cutting: a laser cutting and clients polling while a planning job runs away
# in its worker process, against the same with no planning (issue 15).
crdbrd_station_bench(crdbrd_bench_station_runaway bench_station_runaway.cpp)

# Planning cost against the input's size: sliver cylinders 50k..400k, a 200k-corner fanned face,
# the bunny split to 1.2 M triangles (issue 16); time per stage, peak memory, growth exponents.
add_executable(crdbrd_bench_scaling bench_scaling.cpp)
target_link_libraries(crdbrd_bench_scaling PRIVATE crdbrd::planner)
target_compile_definitions(crdbrd_bench_scaling PRIVATE CRDBRD_TEST_DATA="${CRDBRD_TEST_DATA}")
crdbrd_warnings(crdbrd_bench_scaling)

# Mesh reading: load_mesh per format (binary/ASCII STL, OFF, PLY, OBJ, 3MF) on a 1.2 M-triangle torus.
add_executable(crdbrd_bench_mesh_io bench_mesh_io.cpp)
target_link_libraries(crdbrd_bench_mesh_io PRIVATE crdbrd::planner crdbrd_lib3mf)
crdbrd_warnings(crdbrd_bench_mesh_io)

# Self-intersection check and mesh repair (issue 16): CGAL's large meshes, a 1.2 M-triangle bunny,
# crumpled spheres.
add_executable(crdbrd_bench_mesh_repair bench_mesh_repair.cpp)
target_link_libraries(crdbrd_bench_mesh_repair PRIVATE crdbrd::planner)
target_compile_definitions(crdbrd_bench_mesh_repair PRIVATE CRDBRD_TEST_DATA="${CRDBRD_TEST_DATA}")
crdbrd_warnings(crdbrd_bench_mesh_repair)
