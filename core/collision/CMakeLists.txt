find_package(octomap REQUIRED)

backhoe_add_library(collision
  SOURCES collision_world.cpp fcl_scene_world.cpp voxel_map.cpp sphere_model.cpp
          distance_field.cpp obstacle_field.cpp octree_world.cpp fast_world.cpp
          confirmed_world.cpp fcl_shape_queries.cpp clearance_bound.cpp
  DEPS backhoe::robot backhoe::scene)
# FCL and OctoMap stay behind our interface: planners see CollisionWorld only
# (the public headers forward-declare octomap::OcTree).
target_link_libraries(backhoe_collision PRIVATE fcl ${OCTOMAP_LIBRARIES})
target_include_directories(backhoe_collision SYSTEM PRIVATE ${OCTOMAP_INCLUDE_DIRS})
