# Independent assembly check: verifies that designs are physically constructible.
# Deliberately apart from the planner: no crdbrd library or header is used here.
add_library(crdbrd_assembly_check STATIC assembly_check.cpp)
target_include_directories(crdbrd_assembly_check PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(crdbrd_assembly_check
  PUBLIC nlohmann_json::nlohmann_json
  PRIVATE CGAL::CGAL Threads::Threads)
crdbrd_warnings(crdbrd_assembly_check)

add_executable(crdbrd-check check_main.cpp)
target_link_libraries(crdbrd-check PRIVATE crdbrd_assembly_check)
crdbrd_warnings(crdbrd-check)

# Hand-made designs (test_assembly.cpp) and the planner's designs on real meshes
# (test_real_designs.cpp: runs $CRDBRD_BIN plan, then the check).
crdbrd_test(test_assembly SOURCES test_assembly.cpp test_real_designs.cpp LIBS crdbrd_assembly_check)
