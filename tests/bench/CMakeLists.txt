backhoe_add_test(bench_test SOURCES cli_test.cpp DEPS nlohmann_json::nlohmann_json)
target_compile_definitions(bench_test PRIVATE BACKHOE_BENCH_EXE="$<TARGET_FILE:backhoe-bench>")
add_dependencies(bench_test backhoe-bench)
# runner: experiments end to end through the CLI (fake planners via BACKHOE_TEST_PLANNERS=1),
# and the scene perturbations.
find_package(SQLite3 REQUIRED)
backhoe_add_test(bench_experiment_test SOURCES experiment_test.cpp
  DEPS nlohmann_json::nlohmann_json SQLite::SQLite3)
target_compile_definitions(bench_experiment_test PRIVATE
  BACKHOE_BENCH_EXE="$<TARGET_FILE:backhoe-bench>")
add_dependencies(bench_experiment_test backhoe-bench)
# The typed trial result: codec round trip, verdict, failure taxonomy (issue 18).
backhoe_add_test(bench_trial_result_test SOURCES trial_result_test.cpp
  DEPS backhoe::bench_trial backhoe::bench_runner backhoe::sim)
backhoe_add_test(bench_perturbation_test SOURCES perturbation_test.cpp DEPS backhoe::scene)
# The run's world cache: read back equal, keyed by content, damaged entries rebuilt.
backhoe_add_test(bench_world_cache_test SOURCES world_cache_test.cpp
  DEPS backhoe::bench_runner backhoe::collision backhoe::scene)
# Bad input for every subcommand, as a table (issue 10).
backhoe_add_test(bench_cli_table_test SOURCES cli_table_test.cpp)
target_compile_definitions(bench_cli_table_test PRIVATE
  BACKHOE_BENCH_EXE="$<TARGET_FILE:backhoe-bench>")
add_dependencies(bench_cli_table_test backhoe-bench)
# Same seed, same result.json and trajectory.csv (issue 10).
backhoe_add_test(bench_determinism_test SOURCES determinism_test.cpp
  DEPS nlohmann_json::nlohmann_json SQLite::SQLite3)
target_compile_definitions(bench_determinism_test PRIVATE
  BACKHOE_BENCH_EXE="$<TARGET_FILE:backhoe-bench>")
add_dependencies(bench_determinism_test backhoe-bench)
# Perception in the loop: the map grows over the operation, each phase planned on it (issue 20).
backhoe_add_test(bench_in_loop_test SOURCES in_loop_test.cpp DEPS nlohmann_json::nlohmann_json)
target_compile_definitions(bench_in_loop_test PRIVATE
  BACKHOE_BENCH_EXE="$<TARGET_FILE:backhoe-bench>")
add_dependencies(bench_in_loop_test backhoe-bench)
# A moving obstacle end to end: a worker walking into the swing path (issue 20).
backhoe_add_test(bench_moving_obstacle_test SOURCES moving_obstacle_test.cpp
                 DEPS backhoe::scene nlohmann_json::nlohmann_json)
target_compile_definitions(bench_moving_obstacle_test PRIVATE
  BACKHOE_BENCH_EXE="$<TARGET_FILE:backhoe-bench>")
add_dependencies(bench_moving_obstacle_test backhoe-bench)
# Unwritable and full output folders: clear errors, the earlier results.db intact (issue 10).
backhoe_add_test(bench_output_faults_test SOURCES output_faults_test.cpp DEPS SQLite::SQLite3)
target_compile_definitions(bench_output_faults_test PRIVATE
  BACKHOE_BENCH_EXE="$<TARGET_FILE:backhoe-bench>")
add_dependencies(bench_output_faults_test backhoe-bench)
backhoe_regex_sources(determinism_test.cpp)
# The soil figures (fill factor, delivered m^3, productivity, spill) in summary and report.
backhoe_add_test(bench_results_summary_test SOURCES results_summary_test.cpp
  DEPS backhoe::bench_results backhoe::bench_report backhoe::bench_trial backhoe::io
       SQLite::SQLite3)
target_compile_definitions(bench_results_summary_test PRIVATE
  BACKHOE_SCENES_DIR="${BACKHOE_SCENES_DIR}")
# The report's statistics against scipy's values: Wilson, bootstrap, McNemar, Wilcoxon (issue 19).
backhoe_add_test(bench_report_statistics_test SOURCES report_statistics_test.cpp
  DEPS backhoe::bench_report)
# The report on a two-scene fixture: intervals, paired tests, figures, failure pages (issue 19).
backhoe_add_test(bench_report_test SOURCES report_test.cpp
  DEPS backhoe::bench_results backhoe::bench_report backhoe::bench_trial backhoe::io)
# Merged shards: experiment properties checked, planner parameters and versions combined.
backhoe_add_test(bench_results_merge_test SOURCES results_merge_test.cpp
  DEPS backhoe::bench_results backhoe::bench_trial backhoe::io)
# Issue 23's attacks on the experiment folder and the input files, as tables: locks, identities,
# duplicate trial ids, outside signals and exit statuses, ranges, node budget, cost caps, URDF
# numbers, scene check of via points and the undercarriage.
backhoe_add_test(bench_input_attacks_test SOURCES input_attacks_test.cpp
  DEPS nlohmann_json::nlohmann_json)
target_compile_definitions(bench_input_attacks_test PRIVATE
  BACKHOE_BENCH_EXE="$<TARGET_FILE:backhoe-bench>")
add_dependencies(bench_input_attacks_test backhoe-bench)
# The experiment file's planning budget and the runner's time-left estimate (issue 21).
backhoe_add_test(bench_budget_eta_test SOURCES budget_eta_test.cpp
  DEPS backhoe::bench_experiment_runner backhoe::bench_experiment backhoe::bench_trial)
# Planner Arena's own server code and OMPL's own log parser on a fresh small result folder
# (issue 19): the fixture runs tests/data/experiments/plannerarena.yaml (two trials, seconds).
set(plannerarena_out "${CMAKE_CURRENT_BINARY_DIR}/plannerarena_results")
add_test(NAME bench_plannerarena_fixture
  COMMAND sh -c "rm -rf '${plannerarena_out}' && '$<TARGET_FILE:backhoe-bench>' experiment '${PROJECT_SOURCE_DIR}/tests/data/experiments/plannerarena.yaml' --out '${plannerarena_out}' --no-progress")
set_tests_properties(bench_plannerarena_fixture PROPERTIES FIXTURES_SETUP plannerarena_db)
foreach(check arena ompl)
  add_test(NAME bench_plannerarena_${check}_test
    COMMAND sh "${CMAKE_CURRENT_SOURCE_DIR}/plannerarena_test.sh" ${check} "${plannerarena_out}")
  set_tests_properties(bench_plannerarena_${check}_test PROPERTIES
    FIXTURES_REQUIRED plannerarena_db SKIP_REGULAR_EXPRESSION "skipped by the test: ")
endforeach()
# `cmake --install` into a temporary prefix; the installed binary runs a trial elsewhere.
add_test(NAME bench_install_test
  COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/install_test.sh ${CMAKE_BINARY_DIR})
# Perceived goals: `run --goals perceived` end to end, the sequencer's anchor points (issue 20).
backhoe_add_test(bench_perceived_goals_test SOURCES perceived_goals_test.cpp
  DEPS backhoe::bench_runner backhoe::bench_trial)
# Unknown space as a policy: `run --unknown` end to end (issue 20).
backhoe_add_test(bench_unknown_space_test SOURCES unknown_space_test.cpp
  DEPS backhoe::bench_runner backhoe::bench_trial nlohmann_json::nlohmann_json)
