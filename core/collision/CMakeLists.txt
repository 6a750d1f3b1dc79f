backhoe_add_library(collision
  SOURCES collision_world.cpp fcl_scene_world.cpp
  DEPS backhoe::robot backhoe::scene)
# FCL stays behind our interface: planners see CollisionWorld, never FCL.
target_link_libraries(backhoe_collision PRIVATE fcl)
