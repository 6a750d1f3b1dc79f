backhoe_add_test(constraints_test SOURCES constraint_set_test.cpp DEPS backhoe::constraints)
