# Perception: every stage of one frame, one whole frame, and the baseline (stock
# OcTree::insertPointCloud of the raw fused cloud) in the same run.
backhoe_add_benchmark(perception_bench
  SOURCES perception_bench.cpp
  DEPS backhoe::perception backhoe::scene backhoe::robot)
# Bullet only for the ray-casting comparison against Embree (BM_Sim_BulletRayTest).
find_package(PkgConfig REQUIRED)
if(NOT TARGET PkgConfig::BULLET)
  pkg_check_modules(BULLET REQUIRED IMPORTED_TARGET bullet)
endif()
target_link_libraries(perception_bench PRIVATE PkgConfig::BULLET)
