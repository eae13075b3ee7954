include(GoogleTest)
add_subdirectory(planner)
add_subdirectory(assembly)
add_subdirectory(cli)
