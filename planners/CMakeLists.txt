# Planners see core's interfaces only (CollisionWorld, Backhoe, Trajectory), never FCL or Bullet.
backhoe_add_library(planners
  SOURCES planner.cpp registry.cpp task_sequencer.cpp
          interpolation/interpolation_planner.cpp
  DEPS backhoe::robot backhoe::scene backhoe::collision backhoe::constraints backhoe::control)
