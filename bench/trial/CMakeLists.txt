# The typed trial result and its one JSON codec (result.json), and the perturbation spec's JSON
# form: what every writer reads.
backhoe_add_library(bench_trial
  SOURCES trial_result.cpp perturbation_json.cpp
  DEPS backhoe::planners backhoe::robot backhoe::scene nlohmann_json::nlohmann_json)
target_link_libraries(backhoe_bench_trial PRIVATE backhoe::io)

# Failed trials export their meshes and 3D viewer: the failure export reads the typed trial
# result and builds its layers with core/export (issue 9).
backhoe_add_library(bench_failure_export
  SOURCES failure_export.cpp
  DEPS backhoe::bench_trial backhoe::export backhoe::perception backhoe::scene backhoe::robot)
target_link_libraries(backhoe_bench_failure_export PRIVATE backhoe::constraints backhoe::collision
                      backhoe::control backhoe::io nlohmann_json::nlohmann_json spdlog::spdlog)

# The trial runner (`run`) and the Bullet execution of a trial (`run` and `execute`, issue 7): a
# library so tests drive it without spawning the CLI.
backhoe_add_library(bench_runner
  SOURCES run_trial.cpp trial_execution.cpp world_cache.cpp
  DEPS backhoe::bench_trial backhoe::sim backhoe::scene)
target_link_libraries(backhoe_bench_runner PRIVATE backhoe::bench_failure_export backhoe::planners
                      backhoe::collision backhoe::constraints backhoe::perception backhoe::robot
                      backhoe::control backhoe::io nlohmann_json::nlohmann_json spdlog::spdlog)
target_compile_definitions(backhoe_bench_runner PRIVATE BACKHOE_VERSION="${PROJECT_VERSION}")
