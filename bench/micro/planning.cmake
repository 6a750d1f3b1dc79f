# RRTConnect on the truck_loading carry phase, per collision backend and constraint manifold.
backhoe_add_benchmark(planning_bench SOURCES planning_bench.cpp
  DEPS backhoe::planners backhoe::collision backhoe::scene)
# Sweep over scenes x backends x planners x seeds (not a benchmark: prints a markdown table).
backhoe_add_benchmark(planning_sweep SOURCES planning_sweep.cpp
  DEPS backhoe::planners backhoe::collision backhoe::scene)
