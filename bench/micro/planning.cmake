# RRTConnect on the truck_loading carry phase, per collision backend and constraint manifold.
backhoe_add_benchmark(planning_bench SOURCES planning_bench.cpp
  DEPS backhoe::planners backhoe::collision backhoe::scene)
