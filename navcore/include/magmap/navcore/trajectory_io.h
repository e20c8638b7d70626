// Trajectory files: the navigator's output (CSV with covariance and flags,
// GeoJSON, GPX 1.1, KML) and the reading side used by `magmap evaluate`
// (magmap trajectory CSV, the simulator's truth trajectory, any CSV with
// t and east/north or lat/lon columns).
#pragma once

#include <string>
#include <vector>

#include "magmap/navcore/navigator.h"

namespace magmap {

enum class TrajectoryFormat { kCsv, kGeoJson, kGpx, kKml };
// Parses "csv", "geojson", "gpx", "kml"; throws InputError naming `field`.
TrajectoryFormat ParseTrajectoryFormat(const std::string& text, const std::string& field);

// Writes to PATH.tmp, then renames. Throws RuntimeError on I/O failure.
// `start_unix_s` (may be NaN) gives absolute times for GPX/KML.
void WriteTrajectory(const std::vector<TrajectoryPoint>& points, TrajectoryFormat format,
                     const std::string& path, double start_unix_s);

// A trajectory or a set of reference points read back for evaluation.
struct TrackPoint {
  double t_s = 0.0;
  bool has_latlon = false;
  double lat_deg = 0.0, lon_deg = 0.0;
  bool has_en = false;
  double east_m = 0.0, north_m = 0.0;
  double heading_rad = NAN;   // NaN when the file has none
  int floor = 0;
  bool has_floor = false;
  bool checkpoint = false;    // a surveyed point (POSI, waypoint, checkpoint)
  double step_length_m = NAN; // a navigator trajectory: the step ending here (0: none)
};
struct Track {
  std::string path;
  std::vector<TrackPoint> points;
};

// Reads a CSV with a header naming its columns: time (t_s | t | time_s),
// position (east_m, north_m | lat_deg, lon_deg), optionally heading_deg
// (or facing_azimuth_deg, walk_azimuth_deg, heading_rad: the facing azimuth is
// compared, as the navigator reports it), floor, checkpoint, step_length_m.
// Throws
// InputError naming file, line and column on bad content.
Track ReadTrackCsv(const std::string& path);

// A navigator trajectory as an estimate to evaluate: time, lat/lon, heading
// and step length of every epoch.
Track TrackFromTrajectory(const std::vector<TrajectoryPoint>& points);

// A log's reference point (POSI, waypoint) as a checkpoint of a truth track.
TrackPoint TrackPointFromReference(const ReferencePoint& r);

}  // namespace magmap
