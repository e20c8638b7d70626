// What the benchmark cases share: the simulator's truth as tracks and as a
// survey reference, a scenario's route, and the scoring of real logs at
// their reference points.
#pragma once

#include <string>
#include <vector>

#include "magmap/mapper/map_solver.h"
#include "magmap/navcore/accuracy.h"
#include "magmap/navcore/sensor_log.h"
#include "magmap/navcore/step_interpolation.h"
#include "magmap/navcore/trajectory_io.h"
#include "magmap/sim/simulator.h"

namespace magmap::bench {

// The scenario's route of that name (its first route when none has it).
inline const sim::RouteSpec& Route(const sim::Scenario& sc, const std::string& name) {
  for (const sim::RouteSpec& r : sc.routes)
    if (r.name == name) return r;
  return sc.routes.front();
}

// The scenario's risers through a floor (sim::RisersOnFloor), as the
// site's plans tell the map solve (MapSolverOptions::vertical_currents).
inline std::vector<CurrentLocation> PlanCurrents(const sim::Scenario& sc, int floor_index,
                                                 double floor_height_m) {
  std::vector<CurrentLocation> out;
  for (const Eigen::Vector2d& p : sim::RisersOnFloor(sc, floor_height_m))
    out.push_back({floor_index, p.x(), p.y()});
  return out;
}

// The same for the scenario's steel columns (MapSolverOptions::magnetic_columns).
inline std::vector<ColumnLocation> PlanColumns(const sim::Scenario& sc, int floor_index,
                                               double floor_height_m) {
  std::vector<ColumnLocation> out;
  for (const sim::PlanColumn& c : sim::ColumnsOnFloor(sc, floor_height_m))
    out.push_back({floor_index, c.at_m.x(), c.at_m.y(), c.bottom_m, c.top_m});
  return out;
}

// Every 10th truth sample of a simulated route (lat/lon, facing azimuth).
inline Track SimTruthTrack(const sim::RouteSimulation& rs) {
  Track truth;
  for (std::size_t i = 0; i < rs.truth.size(); i += 10) {
    TrackPoint q;
    q.t_s = rs.truth[i].t_s;
    q.has_latlon = true;
    q.lat_deg = rs.truth[i].geo.lat_deg;
    q.lon_deg = rs.truth[i].geo.lon_deg;
    q.heading_rad = rs.truth[i].pose.facing_azimuth_rad;
    truth.points.push_back(q);
  }
  return truth;
}

// The truth trajectory as the log's reference stream (10 Hz, with its
// floor), as `magmap survey import --reference truth_trajectory.csv`
// stores it.
inline void AttachTruthReference(sim::RouteSimulation* rs) {
  rs->log.reference.clear();
  double next = -1.0;
  for (const sim::TruthRow& t : rs->truth) {
    if (t.t_s < next) continue;
    next = t.t_s + 0.1;
    ReferencePoint r;
    r.t_s = t.t_s;
    r.has_local = true;
    r.east_m = t.pose.p_enu_m.x();
    r.north_m = t.pose.p_enu_m.y();
    r.up_m = t.pose.p_enu_m.z();
    r.has_floor = true;
    r.floor = t.pose.floor;
    rs->log.reference.push_back(r);
  }
}

// A trajectory as `magmap navigate` writes it: each step spread over its
// duration (InterpolateBetweenSteps), then as a Track for EvaluateTrack.
inline Track OutputTrack(std::vector<TrajectoryPoint> points) {
  InterpolateBetweenSteps(&points);
  return TrackFromTrajectory(points);
}

// A real log's navigation scored at its reference points after the first
// (the first is the start it was given; the later ones are truth only):
// the IPIN score, the checkpoint errors and the POSI on a wrong floor.
inline AccuracyReport ScoreAtLaterReferences(const std::vector<TrajectoryPoint>& points,
                                             const SensorLog& log) {
  Track est = OutputTrack(points);
  for (std::size_t i = 0; i < points.size(); ++i) {
    est.points[i].has_floor = true;
    est.points[i].floor = points[i].floor;
  }
  Track truth;
  for (std::size_t i = 1; i < log.reference.size(); ++i)
    truth.points.push_back(TrackPointFromReference(log.reference[i]));
  return EvaluateTrack(est, truth);
}

}  // namespace magmap::bench
