find_package(GTest REQUIRED)
set(BACKHOE_TESTS_DIR ${CMAKE_CURRENT_SOURCE_DIR})
include(GoogleTest)

# backhoe_add_test(NAME SOURCES ... DEPS ...): one GoogleTest binary per area, every TEST
# registered with CTest. Tests find data through these compile definitions, never through cwd.
function(backhoe_add_test name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_DEPS} GTest::gmock GTest::gtest_main backhoe_warnings)
  # tests/support/*.h, included as "tests/support/...".
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR})
  target_compile_definitions(${name} PRIVATE
    BACKHOE_TEST_DATA_DIR="${BACKHOE_TESTS_DIR}/data"
    BACKHOE_SCENES_DIR="${BACKHOE_SCENES_DIR}")
  # Skipped only on BACKHOE_SKIP()'s marker (tests/support/skip.h): GoogleTest prints
  # "[  SKIPPED ]" also for every test of a suite whose SetUpTestSuite failed, which CTest's
  # default pattern would count as skipped, not failed.
  set(skip SKIP_REGULAR_EXPRESSION "skipped by the test: ")
  if(name IN_LIST BACKHOE_ASAN_CI_TESTS)
    gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES LABELS asan-ci ${skip})
  else()
    gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES ${skip})
  endif()
endfunction()

# GCC 12 with -fsanitize=address warns that std::regex's internal std::function "may be used
# uninitialized" (a false positive of its inliner, not seen without the sanitizer or with clang):
# sources that use <regex> compile without that warning in sanitizer builds only.
function(backhoe_regex_sources)
  if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND CMAKE_CXX_FLAGS MATCHES "sanitize=address")
    set_source_files_properties(${ARGN} PROPERTIES COMPILE_OPTIONS -Wno-maybe-uninitialized)
  endif()
endfunction()

# The subset of the suite CI runs under AddressSanitizer + UndefinedBehaviorSanitizer
# (`tests/run --asan-ci`: the `asan` preset, build target asan_ci_tests, ctest -L asan-ci): the
# io, robot, scene, control, collision, constraints and DMP libraries and their file parsers. The
# whole suite under ASan (tests/run --asan) covers more, at a build cost CI cannot pay on every
# change (issue 10: about 24 s of CPU per ASan object measured, 139 build steps in all).
set(BACKHOE_ASAN_CI_TESTS
    io_test robot_test scene_test control_test collision_test collision_backends_test
    constraints_test dmp_test)

# libFuzzer harnesses in tests/fuzz (clang; the `fuzz` preset). Off: only the fuzz targets and the
# replay of their regression inputs build, as part of the default suite.
option(BACKHOE_FUZZ "Build the libFuzzer harnesses of tests/fuzz (needs clang)" OFF)

# One folder per area, mirroring the source tree; each registers its own test binaries.
foreach(area io robot scene control collision constraints perception planners sim export bench fuzz)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${area}/CMakeLists.txt)
    add_subdirectory(${area})
  endif()
endforeach()

add_custom_target(asan_ci_tests)
add_dependencies(asan_ci_tests ${BACKHOE_ASAN_CI_TESTS})

# Issue 18: no function over 120 lines in core/, planners/ or bench/ (measured with
# universal-ctags; skipped where it is not installed).
add_test(NAME function_length_test
  COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/function_length_test.sh ${PROJECT_SOURCE_DIR} 120)
set_tests_properties(function_length_test PROPERTIES SKIP_REGULAR_EXPRESSION "skipped by the test: ")
