# One GoogleTest binary per test_*.cpp file here, each linked with crdbrd::layout.
file(GLOB LAYOUT_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
foreach(src ${LAYOUT_TESTS})
  get_filename_component(name ${src} NAME_WE)
  crdbrd_test(layout_${name} SOURCES ${src} LIBS crdbrd::layout crdbrd::planner PkgConfig::CAIRO)
  target_include_directories(layout_${name} PRIVATE ${CMAKE_SOURCE_DIR}/tests/planner
                                                    ${CMAKE_SOURCE_DIR}/tests/cli)
  target_compile_definitions(layout_${name} PRIVATE
    CRDBRD_ESICUP_DIR="${CMAKE_SOURCE_DIR}/tests/data/esicup"
    CRDBRD_TEST_OUTPUT_DIR="${CMAKE_BINARY_DIR}/test-output")
endforeach()
# test_leftover judges a layout on a leftover with the independent check of tests/nesting.
if(TARGET layout_test_leftover)
  target_link_libraries(layout_test_leftover PRIVATE crdbrd::nesting_check)
endif()
