backhoe_add_test(scene_test SOURCES scene_loader_test.cpp scene_mesh_test.cpp voxelize_test.cpp
                 obstacle_motion_test.cpp DEPS backhoe::scene)
