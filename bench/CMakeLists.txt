# The trial runner is a library so tests can drive it without spawning the CLI.
backhoe_add_library(bench_runner
  SOURCES run_trial.cpp
  DEPS backhoe::planners backhoe::collision backhoe::scene backhoe::robot)
target_link_libraries(backhoe_bench_runner PRIVATE nlohmann_json::nlohmann_json spdlog::spdlog)
target_compile_definitions(backhoe_bench_runner PRIVATE BACKHOE_VERSION="${PROJECT_VERSION}")

add_executable(backhoe-bench main.cpp demo_command.cpp perceive_command.cpp export_command.cpp)
target_link_libraries(backhoe-bench PRIVATE backhoe::bench_runner backhoe::planner_dmp CLI11::CLI11
                      spdlog::spdlog
                      backhoe::perception backhoe::export nlohmann_json::nlohmann_json
                      backhoe_warnings)
target_compile_definitions(backhoe-bench PRIVATE
  BACKHOE_DEFAULT_SCENES_DIR="${BACKHOE_SCENES_DIR}")
add_subdirectory(micro)
