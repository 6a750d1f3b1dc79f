backhoe_add_test(collision_test SOURCES fcl_scene_world_test.cpp DEPS backhoe::collision)

find_package(octomap REQUIRED)
backhoe_add_test(collision_backends_test SOURCES backends_test.cpp DEPS backhoe::collision)
target_link_libraries(collision_backends_test PRIVATE ${OCTOMAP_LIBRARIES})
target_include_directories(collision_backends_test SYSTEM PRIVATE ${OCTOMAP_INCLUDE_DIRS})
# The dig allowance on perceived maps: soil labels on a noisy synthetic trench with a pole and a
# wall in the dig zone (issue 20).
backhoe_add_test(collision_perceived_soil_test SOURCES perceived_soil_test.cpp
  DEPS backhoe::collision backhoe::perception)
