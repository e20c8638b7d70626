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
    MAGMAP_TEST_BENCH_BINARY="$<TARGET_FILE:magmap_bench>")
  gtest_discover_tests(${name}_test DISCOVERY_TIMEOUT 60
                       PROPERTIES ENVIRONMENT "MAGMAP_DATA_DIR=${PROJECT_SOURCE_DIR}/maps")
endfunction()

magmap_add_test(navcore_geo
  SOURCES navcore/geomag_test.cc navcore/geodesy_test.cc navcore/time_test.cc
  LIBS magmap::navcore)

magmap_add_test(cli
  SOURCES cli/cli_test.cc cli/cli_harness.cc
  LIBS magmap::navcore nlohmann_json::nlohmann_json)
add_dependencies(cli_test magmap magmap_bench)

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
