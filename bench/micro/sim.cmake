# Bullet execution harness (issue 7): the harness with 0..1000 soil particles, a whole truck-
# loading cycle, and the plain Bullet baseline of the issue in the same run. The baseline includes
# Bullet directly (stated in sim_bench.cpp); pkg-config's imported target keeps its headers SYSTEM.
find_package(PkgConfig REQUIRED)
pkg_check_modules(BULLET_BENCH REQUIRED IMPORTED_TARGET bullet)
backhoe_add_benchmark(sim_bench SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/sim_bench.cpp
  DEPS backhoe::sim backhoe::planners backhoe::scene backhoe::robot PkgConfig::BULLET_BENCH)
