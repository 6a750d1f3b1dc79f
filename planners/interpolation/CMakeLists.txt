backhoe_add_library(planner_interpolation
  SOURCES interpolation_planner.cpp
  DEPS backhoe::planner_core)
