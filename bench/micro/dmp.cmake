# DMP planner micro benchmarks (issue 5): learning and the 1 kHz rollout of a truck-loading cycle.
backhoe_add_benchmark(dmp_bench
  SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/dmp_bench.cpp
  DEPS backhoe::planner_dmp backhoe::collision)
