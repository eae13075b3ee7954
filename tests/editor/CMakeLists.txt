# Tests of the design editor (`ctest -R Editor`): its HTTP API over plain sockets against
# `crdbrd plan` and the independent assembly check (test_editor_api.cpp), and its page in a real
# browser (test_editor_browser.cpp).
crdbrd_test(Editor_api SOURCES test_editor_api.cpp LIBS crdbrd_assembly_check nlohmann_json::nlohmann_json)
# The editor's page in a real browser (`crdbrd edit` + Debian's chromium via tests/editor/browser):
# finds its playwright harness in the source tree, keeps its screenshots, runs the assembly check.
crdbrd_test(Editor_browser SOURCES test_editor_browser.cpp LIBS crdbrd_assembly_check)
target_compile_definitions(Editor_browser PRIVATE CRDBRD_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
                           CRDBRD_TEST_OUTPUT_DIR="${CMAKE_BINARY_DIR}/test-output")
