# Google Benchmark micro suites (not part of the default tests; run them with bench/micro/run).
# Each area owns bench/micro/<area>.cmake, which calls backhoe_add_benchmark.
find_package(benchmark REQUIRED)

function(backhoe_add_benchmark name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_DEPS} benchmark::benchmark backhoe_warnings)
  target_compile_definitions(${name} PRIVATE BACKHOE_SCENES_DIR="${BACKHOE_SCENES_DIR}")
endfunction()

foreach(area kinematics collision perception dmp planning sim)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${area}.cmake)
    include(${CMAKE_CURRENT_SOURCE_DIR}/${area}.cmake)
  endif()
endforeach()
