# The experiment file and its expansion into trials (no processes, no results).
backhoe_add_library(bench_experiment
  SOURCES experiment_spec.cpp
  DEPS backhoe::scene backhoe::bench_trial)
target_link_libraries(backhoe_bench_experiment PRIVATE backhoe::bench_results backhoe::planners
                      yaml-cpp nlohmann_json::nlohmann_json)

# The process pool: each trial a child process with limits, then the results rebuilt.
backhoe_add_library(bench_experiment_runner
  SOURCES experiment_runner.cpp eta.cpp stage_timing.cpp
  DEPS backhoe::bench_experiment)
target_link_libraries(backhoe_bench_experiment_runner PRIVATE backhoe::bench_results
                      backhoe::bench_trial backhoe::io nlohmann_json::nlohmann_json)
