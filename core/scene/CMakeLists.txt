backhoe_add_library(scene
  SOURCES scene.cpp scene_mesh.cpp voxelize.cpp perturbation.cpp
  DEPS backhoe::robot yaml-cpp)
