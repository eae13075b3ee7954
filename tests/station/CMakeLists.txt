# Tests of the fabrication station: config, the job store (with kill -9), the runner on the
# simulated laser, and the HTTP API on loopback (a Beast client: no extra package); black-box
# tests against `crdbrd station` as a child process (load, machine drop, browser, the jobs' design
# editor: test_station_editor.cpp). Every test_*.cpp here is a test target Station_<name>.
file(GLOB STATION_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
foreach(src ${STATION_TESTS})
  get_filename_component(name ${src} NAME_WE)
  string(REPLACE "test_station_" "" short ${name})
  crdbrd_test(Station_${short} SOURCES ${src} LIBS crdbrd::station nlohmann_json::nlohmann_json Boost::boost)
endforeach()

# The browser test finds its playwright harness in the source tree and keeps its screenshots.
if(TARGET Station_browser)
  target_compile_definitions(Station_browser PRIVATE CRDBRD_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
                             CRDBRD_TEST_OUTPUT_DIR="${CMAKE_BINARY_DIR}/test-output")
endif()
