backhoe_add_test(sim_test SOURCES sim_test.cpp DEPS backhoe::sim backhoe::scene backhoe::robot)
