backhoe_add_test(planner_astar_test SOURCES astar_planner_test.cpp DEPS backhoe::planner_astar)
