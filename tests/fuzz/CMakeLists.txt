# Fuzzing (issue 10). The targets (targets.cpp) are a library in every build: the default suite
# replays the crash inputs the fuzzers found (tests/data/fuzz-regressions/) through them. With
# BACKHOE_FUZZ=ON (the `fuzz` preset, clang) each target also becomes a libFuzzer harness
# fuzz_<target>, and the `fuzz` CTest label runs each for BACKHOE_FUZZ_SECONDS through
# tests/fuzz/run.
backhoe_add_library(fuzz_targets
  SOURCES targets.cpp
  DEPS backhoe::scene backhoe::robot backhoe::control backhoe::planner_dmp backhoe::perception
       backhoe::bench_experiment)
target_compile_definitions(backhoe_fuzz_targets PRIVATE BACKHOE_SCENES_DIR="${BACKHOE_SCENES_DIR}")

backhoe_add_test(fuzz_regression_test SOURCES regression_test.cpp DEPS backhoe::fuzz_targets)

if(NOT BACKHOE_FUZZ)
  return()
endif()
if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
  message(FATAL_ERROR "BACKHOE_FUZZ=ON needs clang (libFuzzer); configure with the `fuzz` preset "
                      "or -DCMAKE_CXX_COMPILER=clang++ (got ${CMAKE_CXX_COMPILER_ID})")
endif()
if(NOT CMAKE_CXX_FLAGS MATCHES "fuzzer-no-link")
  message(WARNING "BACKHOE_FUZZ=ON without -fsanitize=fuzzer-no-link in CMAKE_CXX_FLAGS: the "
                  "libraries are not coverage-instrumented and the fuzzers run blind")
endif()
set(BACKHOE_FUZZ_SECONDS 300 CACHE STRING "Seconds each harness runs under `ctest -L fuzz`")

# Seeds of a target: shipped files and test fixtures of its format, copied at configure time, and
# the files our own writers make (fuzz_make_seeds, for formats with no checked-in example).
set(seeds_dir ${CMAKE_CURRENT_BINARY_DIR}/seeds)
set(seed_globs_scene_yaml ${BACKHOE_SCENES_DIR}/*.yaml ${BACKHOE_TESTS_DIR}/data/scenes/*.yaml)
set(seed_globs_experiment_yaml ${BACKHOE_SCENES_DIR}/experiments/*.yaml)
set(seed_globs_urdf ${BACKHOE_SCENES_DIR}/robots/*.urdf ${BACKHOE_TESTS_DIR}/data/urdf/*.urdf)
set(fuzz_target_names
  scene_yaml urdf demo_csv trajectory_csv trajectory_json skill_json octomap_bt experiment_yaml)

add_executable(fuzz_make_seeds make_seeds.cpp)
target_link_libraries(fuzz_make_seeds PRIVATE backhoe::fuzz_targets backhoe_warnings)

add_custom_target(fuzz_all)
foreach(name ${fuzz_target_names})
  file(MAKE_DIRECTORY ${seeds_dir}/${name})
  if(DEFINED seed_globs_${name})
    file(GLOB files ${seed_globs_${name}})
    file(COPY ${files} DESTINATION ${seeds_dir}/${name})
  endif()
  add_executable(fuzz_${name} harness.cpp)
  target_compile_definitions(fuzz_${name} PRIVATE BACKHOE_FUZZ_TARGET="${name}")
  target_link_libraries(fuzz_${name} PRIVATE backhoe::fuzz_targets spdlog::spdlog
                        backhoe_warnings)
  target_link_options(fuzz_${name} PRIVATE -fsanitize=fuzzer)
  add_dependencies(fuzz_all fuzz_${name})
  add_test(NAME fuzz.${name}
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/run --build-dir ${CMAKE_BINARY_DIR}
                   --no-build --seconds ${BACKHOE_FUZZ_SECONDS} ${name})
  math(EXPR fuzz_timeout "${BACKHOE_FUZZ_SECONDS} + 120")
  set_tests_properties(fuzz.${name} PROPERTIES LABELS fuzz TIMEOUT ${fuzz_timeout})
endforeach()
add_custom_command(OUTPUT ${seeds_dir}/generated.stamp
  COMMAND fuzz_make_seeds ${seeds_dir}
  COMMAND ${CMAKE_COMMAND} -E touch ${seeds_dir}/generated.stamp
  DEPENDS fuzz_make_seeds
  COMMENT "Writing generated fuzz seeds to ${seeds_dir}")
add_custom_target(fuzz_seeds DEPENDS ${seeds_dir}/generated.stamp)
add_dependencies(fuzz_all fuzz_seeds)
