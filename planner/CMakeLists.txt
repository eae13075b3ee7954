# crdbrd::planner — mesh input, plane sampling, slicing, extended BSP construction, design files.
# CGAL stays inside src/ (never in a public header): only the .cpp files that need it include it.
file(GLOB PLANNER_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
crdbrd_library(planner ${PLANNER_SOURCES})
target_link_libraries(crdbrd_planner
  PUBLIC Threads::Threads
  PRIVATE CGAL::CGAL nlohmann_json::nlohmann_json PkgConfig::POLYCLIPPING crdbrd_lib3mf)  # lib3mf: mesh_3mf.cpp only
