# Perception: every stage of one frame, one whole frame, and the baseline (stock
# OcTree::insertPointCloud of the raw fused cloud) in the same run.
backhoe_add_benchmark(perception_bench
  SOURCES perception_bench.cpp
  DEPS backhoe::perception backhoe::scene backhoe::robot)
