#Boost.Graph is header - only(libboost - graph - dev).
find_package(Boost 1.74 REQUIRED)
    backhoe_add_library(planner_astar SOURCES astar_planner.cpp DEPS backhoe::planner_core)
        target_link_libraries(backhoe_planner_astar PRIVATE Boost::boost)
