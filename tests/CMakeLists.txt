find_package(GTest REQUIRED)
set(BACKHOE_TESTS_DIR ${CMAKE_CURRENT_SOURCE_DIR})
include(GoogleTest)

# backhoe_add_test(NAME SOURCES ... DEPS ...): one GoogleTest binary per area, every TEST
# registered with CTest. Tests find data through these compile definitions, never through cwd.
function(backhoe_add_test name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_DEPS} GTest::gmock GTest::gtest_main backhoe_warnings)
  target_compile_definitions(${name} PRIVATE
    BACKHOE_TEST_DATA_DIR="${BACKHOE_TESTS_DIR}/data"
    BACKHOE_SCENES_DIR="${BACKHOE_SCENES_DIR}")
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60)
endfunction()

# libFuzzer harnesses in tests/fuzz (clang; the `fuzz` preset). Off: only the fuzz targets and the
# replay of their regression inputs build, as part of the default suite.
option(BACKHOE_FUZZ "Build the libFuzzer harnesses of tests/fuzz (needs clang)" OFF)

# One folder per area, mirroring the source tree; each registers its own test binaries.
foreach(area robot scene control collision constraints perception planners sim export bench fuzz)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${area}/CMakeLists.txt)
    add_subdirectory(${area})
  endif()
endforeach()
