// Writing a simulation to files: the simulator's output edge. The sensor log
// goes through navcore's writers (the project's CSV and the IPIN layout); the
// truth files are CSV and JSON documented in docs/formats.md ("Simulator
// truth files"). Every file is written to PATH.tmp and renamed, so a failed
// run never leaves a half-written file; failures throw RuntimeError.
#pragma once

#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "magmap/sim/scenario.h"
#include "magmap/sim/sensors.h"
#include "magmap/sim/simulator.h"

namespace magmap::sim {

// File names inside a route's folder.
inline constexpr const char* kLogCsvName = "log.csv";
inline constexpr const char* kLogIpinName = "log_ipin.txt";
inline constexpr const char* kTruthTrajectoryName = "truth_trajectory.csv";
inline constexpr const char* kTruthStepsName = "truth_steps.csv";
inline constexpr const char* kTruthFieldName = "truth_field.csv";
inline constexpr const char* kTruthCheckpointsName = "truth_checkpoints.csv";
inline constexpr const char* kTruthBiasName = "truth_bias.csv";
inline constexpr const char* kTruthDeviceName = "truth_device.json";

// The device truth as JSON (S, h, matrices, biases, noise, gravity, earth rate).
nlohmann::json DeviceTruthJson(const Scenario& scenario, const RouteSimulation& sim);

// Writes the log and the truth of one route into `dir` (created if needed).
// Returns a JSON summary (counts, rates, durations, files).
nlohmann::json WriteRouteOutput(const std::string& dir, const Scenario& scenario,
                                const RouteSpec& route, const RouteSimulation& sim);

// Writes DIR/floor_<id>.csv for each floor grid.
void WriteTruthGrid(const std::string& dir, const std::vector<FloorGrid>& grids);

}  // namespace magmap::sim
