add_executable(crdbrd_bench bench_planner.cpp)
target_link_libraries(crdbrd_bench PRIVATE crdbrd::planner)
target_compile_definitions(crdbrd_bench PRIVATE CRDBRD_TEST_DATA="${CRDBRD_TEST_DATA}")
crdbrd_warnings(crdbrd_bench)
