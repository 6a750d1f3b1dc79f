# OMPL 1.5 (Debian's libompl-dev exports variables, not an imported target).
find_package(ompl REQUIRED)
backhoe_add_library(planner_ompl
  SOURCES ompl_planner.cpp
  DEPS backhoe::planner_core)
target_include_directories(backhoe_planner_ompl SYSTEM PRIVATE ${OMPL_INCLUDE_DIRS})
target_link_libraries(backhoe_planner_ompl PRIVATE ${OMPL_LIBRARIES})
