backhoe_add_library(robot
  SOURCES backhoe.cpp reach.cpp task_coordinates.cpp
  DEPS Eigen3::Eigen urdfdom::urdfdom_model)
