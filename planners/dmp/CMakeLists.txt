# The DMP planner (issue 5): primitive, avoidance coupling, demonstrations, skill library.
backhoe_add_library(planner_dmp
  SOURCES dmp.cpp avoidance.cpp demonstration.cpp dmp_planner.cpp
  DEPS backhoe::planner_core)
target_link_libraries(backhoe_planner_dmp PRIVATE nlohmann_json::nlohmann_json backhoe::io)
target_compile_definitions(backhoe_planner_dmp PRIVATE BACKHOE_SCENES_DIR="${BACKHOE_SCENES_DIR}")
