# report.md and report.html of a result folder; the plots come from plots.py beside it.
# Markdown to HTML through cmark-gfm (GitHub's tables extension), numbers through fmt.
find_package(PkgConfig REQUIRED)
pkg_check_modules(CMARK_GFM REQUIRED IMPORTED_TARGET libcmark-gfm)
find_package(fmt REQUIRED)
find_package(SQLite3 REQUIRED)
backhoe_add_library(bench_report
  SOURCES report.cpp statistics.cpp
  DEPS)
target_link_libraries(backhoe_bench_report PRIVATE backhoe::bench_results backhoe::bench_trial
                      backhoe::robot backhoe::control backhoe::io nlohmann_json::nlohmann_json
                      PkgConfig::CMARK_GFM fmt::fmt SQLite::SQLite3)
target_compile_definitions(backhoe_bench_report PRIVATE
  BACKHOE_REPORT_SCRIPT="${CMAKE_CURRENT_SOURCE_DIR}/plots.py"
  BACKHOE_REPORT_INSTALL_REL="../${CMAKE_INSTALL_DATADIR}/backhoe-bench/report")
