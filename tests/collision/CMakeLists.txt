backhoe_add_test(collision_test SOURCES fcl_scene_world_test.cpp DEPS backhoe::collision)

find_package(octomap REQUIRED)
backhoe_add_test(collision_backends_test SOURCES backends_test.cpp DEPS backhoe::collision)
target_link_libraries(collision_backends_test PRIVATE ${OCTOMAP_LIBRARIES})
target_include_directories(collision_backends_test SYSTEM PRIVATE ${OCTOMAP_INCLUDE_DIRS})
