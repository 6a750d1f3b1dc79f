backhoe_add_library(scene
  SOURCES scene.cpp scene_mesh.cpp voxelize.cpp perturbation.cpp yaml_limits.cpp
          obstacle_motion.cpp
  DEPS backhoe::robot yaml-cpp)
