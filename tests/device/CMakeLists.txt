# Tests of the device stage: one GoogleTest binary per test_*.cpp, linked with crdbrd::device.
# A real job (the elephant, grid 4, one 600 x 400 sheet) is made once by the fixture test
# device_make_job; the tests that read it require that fixture.
set(CRDBRD_TEST_JOB "${CMAKE_BINARY_DIR}/testjobs/elephant_g4")
add_test(NAME device_make_job
  COMMAND crdbrd make ${CRDBRD_TEST_DATA}/elephant.off --grid 4 --sheet 600x400 --nest-time 60 --nest-evaluations 2000 -q
          -o ${CRDBRD_TEST_JOB})
set_tests_properties(device_make_job PROPERTIES FIXTURES_SETUP device_job)

file(GLOB DEVICE_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
foreach(src ${DEVICE_TESTS})
  get_filename_component(name ${src} NAME_WE)
  crdbrd_test(device_${name} SOURCES ${src} LIBS crdbrd::device crdbrd::sim crdbrd::layout crdbrd::planner
              nlohmann_json::nlohmann_json FIXTURES device_job)
  target_include_directories(device_${name} PRIVATE ${CMAKE_SOURCE_DIR}/tests/planner
                                                    ${CMAKE_SOURCE_DIR}/tests/layout
                                                    ${CMAKE_SOURCE_DIR}/tests/simulators)
  target_compile_definitions(device_${name} PRIVATE
    CRDBRD_TEST_JOB="${CRDBRD_TEST_JOB}"
    CRDBRD_ESICUP_DIR="${CMAKE_SOURCE_DIR}/tests/data/esicup"
    CRDBRD_GCODE_TOOLPATH_DIR="${CMAKE_CURRENT_SOURCE_DIR}/gcode")
endforeach()
