# crdbrd::device — machine profiles, toolpaths and program writers (G-code, HPGL).
file(GLOB DEVICE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
crdbrd_library(device ${DEVICE_SOURCES})
target_link_libraries(crdbrd_device
  PUBLIC crdbrd::layout crdbrd::planner
  PRIVATE nlohmann_json::nlohmann_json)
