backhoe_add_test(collision_test SOURCES fcl_scene_world_test.cpp DEPS backhoe::collision)
