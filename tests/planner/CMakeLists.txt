# Unit tests of crdbrd::planner, one test_<module>.cpp per module.
file(GLOB PLANNER_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
crdbrd_test(test_planner SOURCES ${PLANNER_TESTS}
            LIBS crdbrd::planner nlohmann_json::nlohmann_json
                 crdbrd_lib3mf)  # test_mesh_3mf.cpp writes a 3MF with lib3mf's writer
