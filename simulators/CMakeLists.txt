# crdbrd::sim — simulated GRBL laser and HPGL plotter, over a pseudo-terminal or TCP.
# The protocol cores (grbl_simulator, hpgl_simulator) are pure; host.cpp and endpoint.cpp do
# the I/O and the threading.
file(GLOB SIM_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
crdbrd_library(sim ${SIM_SOURCES})
target_link_libraries(crdbrd_sim
  PUBLIC crdbrd::planner Threads::Threads
  PRIVATE nlohmann_json::nlohmann_json PkgConfig::CAIRO)
