# End-to-end tests of the crdbrd program (exit codes, messages, files it writes).
file(GLOB CLI_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
crdbrd_test(test_cli SOURCES ${CLI_TESTS} LIBS nlohmann_json::nlohmann_json)
