# Independent nesting check (Boost.Geometry, not the nester's Clipper code) and its tests.
#   crdbrd_nesting_check   the check library (nesting_check.hpp); esicup.hpp and nest_support.hpp
#                          are header-only helpers shared with bench/bench_nesting.cpp
#   nesting_test_check     hand-made placements that must pass or fail (no nester involved)
#   nesting_test_nester    crdbrd's nester on the ESICUP instances and on planner tile sets
add_library(crdbrd_nesting_check STATIC nesting_check.cpp)
add_library(crdbrd::nesting_check ALIAS crdbrd_nesting_check)
target_include_directories(crdbrd_nesting_check PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(crdbrd_nesting_check PUBLIC crdbrd::planner PRIVATE Boost::headers)
# Boost 1.74 Geometry includes a deprecated Boost header that prints a #pragma message.
target_compile_definitions(crdbrd_nesting_check PRIVATE BOOST_ALLOW_DEPRECATED_HEADERS)
crdbrd_warnings(crdbrd_nesting_check)

crdbrd_test(nesting_test_check SOURCES test_nesting_check.cpp LIBS crdbrd::nesting_check)

# The nester's tests need its implementation (layout/src/nest.cpp, being written alongside).
if(EXISTS ${CMAKE_SOURCE_DIR}/layout/src/nest.cpp)
  crdbrd_test(nesting_test_nester SOURCES test_nester.cpp
              LIBS crdbrd::nesting_check crdbrd::layout crdbrd::planner nlohmann_json::nlohmann_json)
  target_include_directories(nesting_test_nester PRIVATE ${CMAKE_SOURCE_DIR}/tests/planner)
  target_compile_definitions(nesting_test_nester PRIVATE
    CRDBRD_ESICUP_DIR="${CMAKE_SOURCE_DIR}/tests/data/esicup")
  crdbrd_test(nesting_test_stock_nester SOURCES test_stock_nester.cpp
              LIBS crdbrd::nesting_check crdbrd::layout crdbrd::planner)
else()
  message(STATUS "layout/src/nest.cpp not there yet: nesting_test_nester not built")
endif()
