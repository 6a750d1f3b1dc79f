# File io shared by every layer: atomic, checked writes (core/io/atomic_write.h).
backhoe_add_library(io SOURCES atomic_write.cpp)
