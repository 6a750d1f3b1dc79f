find_package(GTest REQUIRED)
include(GoogleTest)

# backhoe_add_test(NAME SOURCES ... DEPS ...): one GoogleTest binary per area, every TEST
# registered with CTest. Tests find data through these compile definitions, never through cwd.
function(backhoe_add_test name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_DEPS} GTest::gmock GTest::gtest_main backhoe_warnings)
  target_compile_definitions(${name} PRIVATE
    BACKHOE_TEST_DATA_DIR="${CMAKE_CURRENT_SOURCE_DIR}/data"
    BACKHOE_SCENES_DIR="${BACKHOE_SCENES_DIR}")
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60)
endfunction()

backhoe_add_test(robot_test SOURCES robot/kinematics_test.cpp robot/urdf_loader_test.cpp
  DEPS backhoe::robot)
backhoe_add_test(scene_test SOURCES scene/scene_loader_test.cpp scene/scene_mesh_test.cpp
  DEPS backhoe::scene)
backhoe_add_test(control_test SOURCES control/trajectory_test.cpp DEPS backhoe::control)
backhoe_add_test(collision_test SOURCES collision/fcl_scene_world_test.cpp
  DEPS backhoe::collision)
backhoe_add_test(planners_test SOURCES planners/conformance_test.cpp DEPS backhoe::planners)
backhoe_add_test(bench_test SOURCES bench/cli_test.cpp DEPS nlohmann_json::nlohmann_json)
target_compile_definitions(bench_test PRIVATE BACKHOE_BENCH_EXE="$<TARGET_FILE:backhoe-bench>")
add_dependencies(bench_test backhoe-bench)

# The shipped robots are valid URDF for the reference parser's own tool too.
find_program(CHECK_URDF check_urdf)
if(CHECK_URDF)
  foreach(robot backhoe compact_backhoe)
    add_test(NAME check_urdf.${robot}
             COMMAND ${CHECK_URDF} ${BACKHOE_SCENES_DIR}/robots/${robot}.urdf)
  endforeach()
endif()
