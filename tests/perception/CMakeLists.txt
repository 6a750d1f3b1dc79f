backhoe_add_test(perception_test
  SOURCES sensors_test.cpp pipeline_test.cpp scene_map_test.cpp faults_test.cpp
    unknown_space_test.cpp moving_obstacle_sensors_test.cpp voxel_downsample_test.cpp
  DEPS backhoe::perception backhoe::scene backhoe::robot)
backhoe_add_test(semantics_test
  SOURCES semantics_test.cpp
  DEPS backhoe::perception backhoe::scene backhoe::robot)
# unknown_space_test reads the perceived OctoMap tree's unknown cells directly.
find_package(octomap REQUIRED)
target_link_libraries(perception_test PRIVATE ${OCTOMAP_LIBRARIES})
target_include_directories(perception_test SYSTEM PRIVATE ${OCTOMAP_INCLUDE_DIRS})
