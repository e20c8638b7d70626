# magmap_sim: the scenario simulator (sites, magnetic sources, walkers,
# sensors). The physics and the walker take and return values; the YAML
# reader (scenario_yaml.cc) and the file writers (sim_output.cc) are its
# edges. Static: it is a tool's library, linked into magmap_cli, the
# benchmark runner and the tests.
add_library(magmap_sim STATIC
  src/magnetic_field.cc
  src/scenario_yaml.cc
  src/sensors.cc
  src/sim_output.cc
  src/simulator.cc
  src/trajectory.cc)
target_include_directories(magmap_sim PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(magmap_sim PUBLIC magmap::navcore Eigen3::Eigen nlohmann_json::nlohmann_json
                      PRIVATE yaml-cpp fmt::fmt magmap_warnings)
