# The Bullet execution harness (issue 7). core/sim is the only folder that includes Bullet; its
# public headers do not, so users of backhoe::sim never see it.
find_package(PkgConfig REQUIRED)
pkg_check_modules(BULLET REQUIRED IMPORTED_TARGET bullet)

backhoe_add_library(sim
  SOURCES model.cpp sim_world.cpp execution.cpp soil_cutting.cpp dump_landing.cpp
  DEPS backhoe::robot backhoe::scene backhoe::control backhoe::collision)
# Imported targets' include folders are SYSTEM, so Bullet's headers do not trip our warnings.
target_link_libraries(backhoe_sim PRIVATE PkgConfig::BULLET urdfdom::urdfdom_model)
