backhoe_add_test(io_test SOURCES atomic_write_test.cpp DEPS backhoe::io)
