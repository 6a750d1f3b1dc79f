backhoe_add_test(planner_ompl_test SOURCES ompl_planner_test.cpp DEPS backhoe::planner_ompl)
