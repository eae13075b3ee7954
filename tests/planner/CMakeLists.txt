# Unit tests of crdbrd::planner, one test_<module>.cpp per module.
# test_plan_session.cpp also runs the independent assembly check (tests/assembly) on the session's
# designs; that check shares no code with the planner.
file(GLOB PLANNER_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
crdbrd_test(test_planner SOURCES ${PLANNER_TESTS}
            LIBS crdbrd::planner nlohmann_json::nlohmann_json crdbrd_assembly_check
                 crdbrd_lib3mf)  # test_mesh_3mf.cpp writes a 3MF with lib3mf's writer
