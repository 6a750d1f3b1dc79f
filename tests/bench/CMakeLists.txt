backhoe_add_test(bench_test SOURCES cli_test.cpp DEPS nlohmann_json::nlohmann_json)
target_compile_definitions(bench_test PRIVATE BACKHOE_BENCH_EXE="$<TARGET_FILE:backhoe-bench>")
add_dependencies(bench_test backhoe-bench)
