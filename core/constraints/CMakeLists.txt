backhoe_add_library(constraints SOURCES constraint_set.cpp DEPS
                        backhoe::robot backhoe::scene backhoe::collision backhoe::control)
