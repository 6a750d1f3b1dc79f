backhoe_add_test(control_test SOURCES trajectory_test.cpp DEPS backhoe::control)
