backhoe_add_test(sim_test SOURCES sim_test.cpp moving_obstacle_test.cpp DEPS backhoe::sim backhoe::scene backhoe::robot)
# `backhoe-bench execute` through its library entry point (bad input, files written).
backhoe_add_test(sim_execute_command_test SOURCES execute_command_test.cpp
                 DEPS backhoe::bench_cli backhoe::bench_runner backhoe::sim)
# Dig runs: the soil bed at the dig site and the fill factor (issue 7).
backhoe_add_test(sim_dig_test SOURCES dig_test.cpp DEPS backhoe::sim backhoe::scene backhoe::robot)
