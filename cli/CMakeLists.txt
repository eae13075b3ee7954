# The crdbrd program: the operator's one command. Links the stage libraries only.
add_subdirectory(http)
add_subdirectory(station)
add_subdirectory(editor)
add_executable(crdbrd main.cpp plan_args.cpp edit_cmd.cpp simulate.cpp cut.cpp machine_cmd.cpp render.cpp station_cmd.cpp)
target_link_libraries(crdbrd PRIVATE crdbrd::planner crdbrd::layout crdbrd::device crdbrd::sim crdbrd::station crdbrd::editor CLI11::CLI11)
target_compile_definitions(crdbrd PRIVATE
  CRDBRD_DEFAULT_MESH="${CRDBRD_TEST_DATA}/elephant.off"
  CRDBRD_VERSION="${PROJECT_VERSION}")
crdbrd_warnings(crdbrd)
