backhoe_add_benchmark(kinematics_bench SOURCES kinematics_bench.cpp DEPS backhoe::robot)
