// From a scenario to simulated data: the site's magnetic scene, each route's
// trajectory and sensor log, and the truth field on the site grid. Values in,
// values out (the YAML reader and the file writers are at the edges:
// scenario_yaml.h, sim_output.h).
#pragma once

#include <cstdint>
#include <functional>
#include <vector>

#include "magmap/navcore/geodesy.h"
#include "magmap/navcore/geomag.h"
#include "magmap/sim/magnetic_field.h"
#include "magmap/sim/scenario.h"
#include "magmap/sim/sensors.h"
#include "magmap/sim/trajectory.h"

namespace magmap::sim {

// The earth field from `model` at the site and date, and every source of the
// scenario expanded into dipoles and line segments (seeded by site.seed).
MagneticScene BuildScene(const Scenario& scenario, const GeomagneticModel& model);

// The trajectory of one route (walker variability from run_seed).
Trajectory BuildTrajectory(const Scenario& scenario, const RouteSpec& route,
                           std::uint64_t run_seed);

// Simulates one route. duration_s > 0 shortens the run.
RouteSimulation SimulateScenarioRoute(const Scenario& scenario, const MagneticScene& scene,
                                      const RouteSpec& route, std::uint64_t run_seed,
                                      double duration_s,
                                      const std::function<void(double)>& progress = {});

// The static field on the site grid of one floor.
struct GridNode {
  double east_m = 0.0;
  double north_m = 0.0;
  Eigen::Vector3d field_enu_uT = Eigen::Vector3d::Zero();
  double deviation_deg = 0.0;  // atan2(F_E, F_N) - atan2(E_E, E_N) of the earth field, (-180, 180]
};
struct FloorGrid {
  int floor = 0;
  double height_m = 0.0;  // ENU up of the grid plane
  double spacing_m = 0.0;
  int nx = 0, ny = 0;
  std::vector<GridNode> nodes;  // row-major, north rows of east columns
};
// The grid bounds (given, or the routes' and buildings' bounding box + 5 m,
// spacing coarsened to at most 250k nodes per floor).
GridSpec ResolveGrid(const Scenario& scenario);
std::vector<FloorGrid> TruthGrid(const Scenario& scenario, const MagneticScene& scene);

// Where the scenario's conductors with a DC current cross the horizontal
// plane at height z_m (ENU up, m), east/north: a riser through a floor,
// as the site's plans show it (the map solve is told of those,
// MapSolverOptions::vertical_currents). Segments lying in the plane do not
// cross it; a vertex on it counts once.
std::vector<Eigen::Vector2d> ConductorCrossings(const Scenario& s, double z_m);
// The same at the survey height above a floor (site.grid.height_above_floor_m).
std::vector<Eigen::Vector2d> RisersOnFloor(const Scenario& s, double floor_height_m);

// A steel column of the scenario that stands through a floor's survey
// plane (site.grid.height_above_floor_m above the floor), as the site's
// plans show it: where, and its foot and top relative to that plane (the
// map solve is told of those, MapSolverOptions::magnetic_columns).
struct PlanColumn {
  Eigen::Vector2d at_m = Eigen::Vector2d::Zero();
  double bottom_m = 0.0;
  double top_m = 0.0;
};
std::vector<PlanColumn> ColumnsOnFloor(const Scenario& s, double floor_height_m);

}  // namespace magmap::sim
