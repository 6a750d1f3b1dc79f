backhoe_add_test(perception_test
  SOURCES sensors_test.cpp pipeline_test.cpp scene_map_test.cpp faults_test.cpp
          moving_obstacle_sensors_test.cpp
  DEPS backhoe::perception backhoe::scene backhoe::robot)
backhoe_add_test(semantics_test
  SOURCES semantics_test.cpp
  DEPS backhoe::perception backhoe::scene backhoe::robot)
