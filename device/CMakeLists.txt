# crdbrd::device — machine profiles, toolpaths and program writers (G-code, HPGL).
file(GLOB DEVICE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
crdbrd_library(device ${DEVICE_SOURCES})
# Boost.Asio (serial lines, TCP), libserialport and libusb stay inside src/: no public header
# includes them.
target_link_libraries(crdbrd_device
  PUBLIC crdbrd::layout crdbrd::planner Threads::Threads
  PRIVATE crdbrd::sim nlohmann_json::nlohmann_json Boost::boost PkgConfig::SERIALPORT PkgConfig::LIBUSB)
