// A simulation scenario as values: the site (origin, date, floors, building
// outlines, truth grid), its magnetic sources, the device, the walker and
// the routes. scenario_yaml.h reads it from maps/*.yaml; simulator.h turns
// it into a MagneticScene, trajectories and sensor logs.
//
// Seeds: the site's random parts (remanent moments) come from site.seed and
// the device's constants (hard/soft iron, scale, misalignment) from
// device.seed, so they stay the same for every route and every --seed; the
// run seed (--seed) drives everything that differs between runs: walker
// variability, turn-on biases, noise, GNSS errors.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "magmap/navcore/geodesy.h"
#include "magmap/navcore/time.h"
#include "magmap/sim/sensors.h"
#include "magmap/sim/trajectory.h"

namespace magmap::sim {

struct BuildingSpec {
  std::string name;
  std::vector<Eigen::Vector2d> outline_m;  // east, north polygon (GNSS outage inside)
};

struct GridSpec {
  bool given = false;  // false: the routes' bounding box plus 5 m
  Eigen::Vector2d min_m = Eigen::Vector2d::Zero();
  Eigen::Vector2d max_m = Eigen::Vector2d::Zero();
  double spacing_m = 0.5;
  double height_above_floor_m = 1.0;
};

struct SiteSpec {
  std::string name = "site";
  GeodeticPoint origin;
  CivilDate date;
  double start_unix_s = 0.0;  // t = 0 of a route with start_offset_s = 0
  std::uint64_t seed = 1;
  std::vector<FloorLevel> floors;  // at least one (ground, 0 m)
  std::vector<BuildingSpec> buildings;
  GridSpec grid;
};

// A point dipole (machine, safe, radiator, car).
struct DipoleSpec {
  std::string name;
  Eigen::Vector3d p_enu_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d moment_Am2 = Eigen::Vector3d::Zero();
  double core_radius_m = 0.2;
};

// A row of randomly magnetised objects (parked cars, manhole covers, bins)
// along a line: a candidate place every spacing_m, occupied with
// `probability`, moment ~ N(0, moment_std^2) per axis (seeded by site.seed).
struct DipoleRowSpec {
  std::string name;
  Eigen::Vector3d from_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d to_m = Eigen::Vector3d::Zero();
  double spacing_m = 6.0;
  double probability = 0.5;
  double moment_std_Am2 = 50.0;
  double core_radius_m = 0.5;
};

// Vertical steel columns (or posts) at the given places, magnetised by the
// earth field (magnetic_field.h), plus a remanent moment per column.
struct ColumnSpec {
  std::string name;
  std::vector<Eigen::Vector2d> positions_m;
  double base_m = 0.0;     // ENU up of the foot
  double height_m = 3.0;
  double volume_m3 = 0.05; // steel volume of one column
  double chi_axial = 60.0;
  double chi_transverse = 2.0;
  double remanent_std_Am2 = 10.0;       // the whole column, per axis
  double piece_remanent_std_Am2 = 2.0;  // each dipole piece on top, per axis
  double dipole_spacing_m = 0.25;
  double core_radius_m = 0.15;
};

// A horizontal rebar mesh in a slab, as a grid of induced dipoles.
struct RebarSpec {
  std::string name;
  Eigen::Vector2d min_m = Eigen::Vector2d::Zero();
  Eigen::Vector2d max_m = Eigen::Vector2d::Zero();
  double z_m = 0.0;
  double cell_m = 1.0;
  double steel_m3_per_m2 = 0.0113;  // 12 mm bars every 0.2 m both ways
  double chi_in_plane = 30.0;
  double chi_normal = 2.0;
  double remanent_std_Am2 = 2.0;    // per cell, per axis (bar joints, welds, handling)
  double core_radius_m = 0.0;       // 0: the cell size
};

// A polyline conductor (cable tray, power line, rail).
struct ConductorSpec {
  std::string name;
  std::vector<Eigen::Vector3d> points_m;
  double current_A = 0.0;
  double ac_amplitude_A = 0.0;
  double ac_frequency_hz = 50.0;
  double core_radius_m = 0.05;
};

struct SourcesSpec {
  std::vector<DipoleSpec> dipoles;
  std::vector<DipoleRowSpec> dipole_rows;
  std::vector<ColumnSpec> columns;
  std::vector<RebarSpec> rebar;
  std::vector<ConductorSpec> conductors;
  double dipole_cutoff_m = 20.0;
  double dipole_taper_m = 4.0;
};

struct Scenario {
  std::string path;  // the file it came from (messages)
  SiteSpec site;
  SourcesSpec sources;
  DeviceModel device;
  std::uint64_t device_seed = 1;
  GaitOptions gait;
  double truth_rate_hz = 100.0;
  std::vector<RouteSpec> routes;
};

}  // namespace magmap::sim
