// Tracks the benchmark cases evaluate against: the simulator's truth.
#pragma once

#include "magmap/navcore/trajectory_io.h"
#include "magmap/sim/simulator.h"

namespace magmap::bench {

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

}  // namespace magmap::bench
