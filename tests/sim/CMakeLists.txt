backhoe_add_test(sim_test SOURCES sim_test.cpp DEPS backhoe::sim backhoe::scene backhoe::robot)
# `backhoe-bench execute` through its library entry point (bad input, files written).
backhoe_add_test(sim_execute_command_test SOURCES execute_command_test.cpp
                 DEPS backhoe::bench_runner backhoe::sim)
