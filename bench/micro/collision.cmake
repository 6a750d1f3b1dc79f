# Collision backends: Google Benchmark of one configuration and one edge check per backend on the
# same map (truck_loading), and the long cross-check sweep (not a test: 100,000 configurations
# per shipped scene). Run: collision_bench --benchmark_format=json; collision_crosscheck [N].
backhoe_add_benchmark(collision_bench SOURCES collision_bench.cpp DEPS backhoe::collision)
backhoe_add_benchmark(collision_crosscheck SOURCES collision_crosscheck.cpp
                      DEPS backhoe::collision)
# The octree backend on a perceived map against the exact scene where the map is right.
backhoe_add_benchmark(collision_perceived_crosscheck SOURCES collision_perceived_crosscheck.cpp
                      DEPS backhoe::collision backhoe::perception)
