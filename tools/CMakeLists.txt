# tools: the `magmap` command line and the benchmark runner.
add_subdirectory(sim)  # magmap_sim, the scenario simulator
configure_file(magmap/version.h.in ${CMAKE_CURRENT_BINARY_DIR}/generated/magmap_version.h @ONLY)

# The command implementations live in a library of their own so that the
# executable stays a thin main() and the benchmark runner can reuse helpers.
add_library(magmap_cli STATIC
  magmap/cli_common.cc
  magmap/commands.cc
  magmap/cmd_declination.cc
  magmap/cmd_demo.cc
  magmap/cmd_simulate.cc
  magmap/cmd_navigate.cc
  magmap/nav_config.cc
  magmap/cmd_log.cc
  magmap/cmd_map.cc
  magmap/cmd_site.cc
  magmap/cmd_calibrate.cc
  magmap/cmd_render.cc
  magmap/cmd_survey.cc
  magmap/solve_report.cc)
target_include_directories(magmap_cli PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/magmap
                           ${CMAKE_CURRENT_BINARY_DIR}/generated)
target_link_libraries(magmap_cli PUBLIC magmap::mapper magmap::store CLI11::CLI11
                      fmt::fmt nlohmann_json::nlohmann_json yaml-cpp
                      PRIVATE magmap_warnings)
target_link_libraries(magmap_cli PUBLIC magmap_sim)
# The sanitizer build (-O1, see .ci/run) compiles the command layer at -O0:
# its run time is option parsing and output, its compile time is CLI11's and
# nlohmann-json's templates (g++ 12, -fsanitize: 17.7 -> 11.8 s for
# cmd_site.cc; the 14 files 237 s of CPU at -O1). The libraries, where the
# tests spend their time, keep -O1.
if(MAGMAP_SANITIZE)
  target_compile_options(magmap_cli PRIVATE -O0)
endif()

add_executable(magmap magmap/main.cc)
target_link_libraries(magmap PRIVATE magmap_cli magmap_warnings)
install(TARGETS magmap RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})

if(MAGMAP_BUILD_BENCH)
  add_executable(magmap_bench
    bench/bench_main.cc
    bench/bench_registry.cc
    bench/bench_geomag.cc
    bench/bench_sim.cc
    bench/bench_logs.cc
    bench/bench_logs_columns.cc
    bench/bench_nav.cc
    bench/bench_store.cc
    bench/bench_calib.cc
    bench/bench_render.cc
    bench/bench_survey.cc
    bench/bench_map_match.cc
    bench/bench_map_ipin.cc)
  target_link_libraries(magmap_bench PRIVATE magmap_cli magmap_warnings)
endif()
