backhoe_add_library(control
  SOURCES trajectory.cpp time_parameterization.cpp minimum_jerk_path.cpp
  DEPS backhoe::robot Eigen3::Eigen)
target_link_libraries(backhoe_control PRIVATE nlohmann_json::nlohmann_json backhoe::io)
