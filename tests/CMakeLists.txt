# GoogleTest suites, one per library, plus end-to-end CLI tests through the
# built binary and a consumer of the installed package.
find_package(GTest REQUIRED)
include(GoogleTest)

# magmap_add_test(<name> SOURCES ... LIBS ...): one GoogleTest executable,
# its cases registered with ctest. Tests find the source tree, the shared
# data and the built binary through compile definitions.
function(magmap_add_test name)
  cmake_parse_arguments(ARG "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name}_test ${ARG_SOURCES})
  target_link_libraries(${name}_test PRIVATE ${ARG_LIBS} GTest::gtest GTest::gtest_main
                        magmap_warnings)
  target_include_directories(${name}_test PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_compile_definitions(${name}_test PRIVATE
    MAGMAP_TEST_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    MAGMAP_TEST_SHARED_DATA_DIR="${MAGMAP_SHARED_DATA_DIR}"
    MAGMAP_TEST_BINARY="$<TARGET_FILE:magmap>"
    MAGMAP_TEST_BENCH_BINARY="$<$<TARGET_EXISTS:magmap_bench>:$<TARGET_FILE:magmap_bench>>")
  gtest_discover_tests(${name}_test DISCOVERY_TIMEOUT 60
                       PROPERTIES ENVIRONMENT "MAGMAP_DATA_DIR=${PROJECT_SOURCE_DIR}/maps")
endfunction()

magmap_add_test(navcore_geo
  SOURCES navcore/geomag_test.cc navcore/geodesy_test.cc navcore/time_test.cc
  LIBS magmap::navcore)

magmap_add_test(navcore_site_map SOURCES navcore/site_map_test.cc LIBS magmap::navcore)

# Sensor-log core of issue #3 part A: detection, the magmap CSV, IPIN and
# ILC 2020 readers and writers, validation, and the bounded fuzz tests.
magmap_add_test(navcore_log
  SOURCES navcore/log_io_test.cc navcore/log_magmap_csv_test.cc navcore/log_ipin_test.cc
          navcore/log_ilc2020_test.cc navcore/log_validation_test.cc navcore/log_fuzz_test.cc
  LIBS magmap::navcore)
magmap_add_test(log_cli
  SOURCES cli/log_cli_test.cc cli/cli_harness.cc
  LIBS magmap::navcore nlohmann_json::nlohmann_json)
add_dependencies(log_cli_test magmap)

# Sensor-log readers of issue #3 part B (NMEA, GPX, column maps).
magmap_add_test(navcore_log_nmea SOURCES navcore/log_nmea_test.cc LIBS magmap::navcore)
magmap_add_test(navcore_log_gpx SOURCES navcore/log_gpx_test.cc LIBS magmap::navcore)
magmap_add_test(navcore_log_columns SOURCES navcore/log_columns_test.cc LIBS magmap::navcore)

# The site database; process tests spawn store_writer_helper and kill it.
add_executable(store_writer_helper store/store_writer_helper.cc)
target_include_directories(store_writer_helper PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(store_writer_helper PRIVATE magmap::store magmap_warnings)
magmap_add_test(store
  SOURCES store/schema_test.cc store/round_trip_test.cc store/bad_file_test.cc
          store/process_test.cc
  LIBS magmap::store SQLite::SQLite3 nlohmann_json::nlohmann_json)
target_compile_definitions(store_test PRIVATE
  MAGMAP_TEST_STORE_WRITER="$<TARGET_FILE:store_writer_helper>")
add_dependencies(store_test store_writer_helper)
magmap_add_test(store_cli
  SOURCES store/store_cli_test.cc cli/cli_harness.cc
  LIBS magmap::store nlohmann_json::nlohmann_json)
add_dependencies(store_cli_test magmap)

magmap_add_test(calib
  SOURCES calib/calibration_gates_test.cc calib/compass_swing_test.cc
          calib/device_profile_test.cc calib/gyro_calibration_test.cc
          calib/mag_alignment_test.cc calib/mag_calibration_test.cc
          calib/step_length_calibration_test.cc
  LIBS magmap::calib magmap_sim)
magmap_add_test(calibrate_cli
  SOURCES calib/calibrate_cli_test.cc cli/cli_harness.cc
  LIBS magmap::calib nlohmann_json::nlohmann_json)
add_dependencies(calibrate_cli_test magmap)

magmap_add_test(navcore_nav
  SOURCES navcore/nav_components_test.cc navcore/pdr_filter_test.cc navcore/map_aided_test.cc
          navcore/step_interpolation_test.cc
  LIBS magmap::navcore)
magmap_add_test(navcore_field_fit SOURCES navcore/field_fit_test.cc LIBS magmap::navcore)
magmap_add_test(navcore_map_matcher SOURCES navcore/map_matcher_test.cc LIBS magmap::navcore)

magmap_add_test(navigate_cli
  SOURCES cli/navigate_cli_test.cc cli/cli_harness.cc
  LIBS magmap::navcore nlohmann_json::nlohmann_json)
add_dependencies(navigate_cli_test magmap)
magmap_add_test(navigate_site_cli
  SOURCES cli/navigate_site_cli_test.cc cli/cli_harness.cc
  LIBS magmap::store nlohmann_json::nlohmann_json)
add_dependencies(navigate_site_cli_test magmap)
magmap_add_test(demo_cli
  SOURCES cli/demo_cli_test.cc cli/cli_harness.cc
  LIBS nlohmann_json::nlohmann_json)
add_dependencies(demo_cli_test magmap)

magmap_add_test(cli
  SOURCES cli/cli_test.cc cli/cli_harness.cc
  LIBS magmap::navcore nlohmann_json::nlohmann_json)
add_dependencies(cli_test magmap)
if(MAGMAP_BUILD_BENCH)
  add_dependencies(cli_test magmap_bench)
endif()

# Heatmap rendering (issue #9): the renderer, and `magmap render` end to end.
magmap_add_test(mapper_heatmap SOURCES mapper/heatmap_test.cc LIBS magmap::mapper magmap_dep::opencv)
magmap_add_test(render_cli
  SOURCES cli/render_cli_test.cc cli/cli_harness.cc
  LIBS magmap::store magmap_dep::opencv nlohmann_json::nlohmann_json)
add_dependencies(render_cli_test magmap)

# Survey mode (issue #8): the cost functors, the solve against known truth,
# and `magmap survey import` / `map solve` end to end.
magmap_add_test(mapper_survey
  SOURCES mapper/map_costs_test.cc mapper/map_solver_test.cc
  LIBS magmap::mapper magmap_sim Ceres::ceres)
target_include_directories(mapper_survey_test PRIVATE ${PROJECT_SOURCE_DIR}/mapper/src)
magmap_add_test(survey_cli
  SOURCES mapper/survey_cli_test.cc cli/cli_harness.cc
  LIBS magmap::store nlohmann_json::nlohmann_json)
add_dependencies(survey_cli_test magmap)

magmap_add_test(sim
  SOURCES sim/magnetic_field_test.cc sim/walker_sensors_test.cc sim/scenario_test.cc
  LIBS magmap_sim)
magmap_add_test(sim_cli
  SOURCES cli/sim_cli_test.cc cli/cli_harness.cc
  LIBS magmap::navcore nlohmann_json::nlohmann_json)
add_dependencies(sim_cli_test magmap)

# Install the tree into a scratch prefix and build a tiny program against it
# with find_package(magmap). Skipped in sanitizer builds (nothing new to learn).
if(NOT MAGMAP_SANITIZE)
  add_test(NAME install_consumer
           COMMAND ${CMAKE_COMMAND}
             -DBUILD_DIR=${PROJECT_BINARY_DIR}
             -DSOURCE_DIR=${CMAKE_CURRENT_SOURCE_DIR}/install/consumer
             -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/install_consumer
             -P ${CMAKE_CURRENT_SOURCE_DIR}/install/run_consumer.cmake)
  set_tests_properties(install_consumer PROPERTIES TIMEOUT 300)
endif()
