# Tests of the simulators: one GoogleTest binary per test_*.cpp, each linked with crdbrd::sim.
file(GLOB SIM_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
foreach(src ${SIM_TESTS})
  get_filename_component(name ${src} NAME_WE)
  crdbrd_test(sim_${name} SOURCES ${src} LIBS crdbrd::sim nlohmann_json::nlohmann_json)
endforeach()
