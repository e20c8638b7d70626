#include "magmap/navcore/trajectory_io.h"

#include <cmath>
#include <cstring>
#include <cerrno>
#include <cstdio>
#include <fstream>
#include <map>
#include <sstream>

#include "magmap/navcore/errors.h"
#include "magmap/navcore/frames.h"
#include "magmap/navcore/time.h"

namespace magmap {
namespace {

std::string IsoTime(double unix_s) {
  if (!std::isfinite(unix_s)) unix_s = 0.0;
  const long days = static_cast<long>(std::floor(unix_s / 86400.0));
  const CivilDate d = CivilFromDays(days);
  double sec = unix_s - days * 86400.0;
  const int h = static_cast<int>(sec / 3600.0);
  sec -= h * 3600.0;
  const int m = static_cast<int>(sec / 60.0);
  sec -= m * 60.0;
  char buf[64];
  std::snprintf(buf, sizeof buf, "%04d-%02d-%02dT%02d:%02d:%06.3fZ", d.year, d.month, d.day, h, m,
                sec);
  return buf;
}

// The temporary is removed on every failure: a failed write leaves
// neither a half file under the final name nor PATH.tmp beside it.
void Commit(const std::string& tmp, const std::string& path, std::ofstream& out) {
  out.flush();
  const bool ok = static_cast<bool>(out);
  const int saved = errno;
  out.close();
  if (!ok) {
    std::remove(tmp.c_str());
    throw RuntimeError("cannot write '" + path + "': " + std::strerror(saved));
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0) {
    const int err = errno;
    std::remove(tmp.c_str());
    throw RuntimeError("cannot write '" + path + "': " + std::strerror(err));
  }
}

}  // namespace

TrajectoryFormat ParseTrajectoryFormat(const std::string& text, const std::string& field) {
  if (text == "csv") return TrajectoryFormat::kCsv;
  if (text == "geojson") return TrajectoryFormat::kGeoJson;
  if (text == "gpx") return TrajectoryFormat::kGpx;
  if (text == "kml") return TrajectoryFormat::kKml;
  throw InputError("", 0, field, "unknown trajectory format '" + text +
                                     "' (expected csv, geojson, gpx or kml)");
}

void WriteTrajectory(const std::vector<TrajectoryPoint>& points, TrajectoryFormat format,
                     const std::string& path, double start_unix_s) {
  const std::string tmp = path + ".tmp";
  std::ofstream out(tmp);
  if (!out) throw RuntimeError("cannot write '" + path + "': " + std::strerror(errno));
  char buf[512];
  switch (format) {
    case TrajectoryFormat::kCsv:
      out << "t_s,lat_deg,lon_deg,east_m,north_m,up_m,heading_deg,sigma_east_m,sigma_north_m,"
             "cov_en_m2,sigma_heading_deg,mode,step,direction,step_length_m,compass,map_used,"
             "floor,gyro_bias_deg_s,step_scale,compass_bias_deg\n";
      for (const auto& p : points) {
        // An unknown heading (before the first azimuth) is an empty cell.
        char heading[32] = "";
        if (std::isfinite(p.heading_rad))
          std::snprintf(heading, sizeof heading, "%.3f", RadToDeg(Wrap2Pi(p.heading_rad)));
        std::snprintf(buf, sizeof buf,
                      "%.3f,%.9f,%.9f,%.3f,%.3f,%.2f,%s,%.3f,%.3f,%.4f,%.3f,%s,%d,%s,%.3f,%s,%d,"
                      "%d,%.5f,%.5f,%.3f\n",
                      p.t_s, p.lat_deg, p.lon_deg, p.east_m, p.north_m, p.up_m,
                      heading, p.sigma_east_m, p.sigma_north_m,
                      p.cov_en_m2, RadToDeg(p.sigma_heading_rad), p.gnss_mode ? "gnss" : "dr",
                      p.step ? 1 : 0, p.step ? MotionDirectionName(p.direction) : "",
                      p.step_length_m, CompassDecisionName(p.compass), p.map_used ? 1 : 0,
                      p.floor, RadToDeg(p.gyro_bias_radps), p.step_scale,
                      RadToDeg(p.compass_bias_rad));
        out << buf;
      }
      break;
    case TrajectoryFormat::kGeoJson: {
      out << "{\"type\":\"FeatureCollection\",\"features\":[{\"type\":\"Feature\","
             "\"properties\":{\"name\":\"magmap trajectory\",\"points\":"
          << points.size() << "},\"geometry\":{\"type\":\"LineString\",\"coordinates\":[";
      for (std::size_t i = 0; i < points.size(); ++i) {
        std::snprintf(buf, sizeof buf, "%s[%.9f,%.9f,%.2f]", i ? "," : "", points[i].lon_deg,
                      points[i].lat_deg, points[i].up_m);
        out << buf;
      }
      out << "]}}]}\n";
      break;
    }
    case TrajectoryFormat::kGpx:
      out << "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n"
             "<gpx version=\"1.1\" creator=\"magmap\" xmlns=\"http://www.topografix.com/GPX/1/1\">\n"
             "<trk><name>magmap trajectory</name><trkseg>\n";
      for (const auto& p : points) {
        std::snprintf(buf, sizeof buf, "<trkpt lat=\"%.9f\" lon=\"%.9f\"><ele>%.2f</ele>",
                      p.lat_deg, p.lon_deg, p.up_m);
        out << buf;
        if (std::isfinite(start_unix_s)) out << "<time>" << IsoTime(start_unix_s + p.t_s) << "</time>";
        out << "</trkpt>\n";
      }
      out << "</trkseg></trk>\n</gpx>\n";
      break;
    case TrajectoryFormat::kKml:
      out << "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n"
             "<kml xmlns=\"http://www.opengis.net/kml/2.2\"><Document><name>magmap trajectory</name>\n"
             "<Placemark><name>trajectory</name><LineString><tessellate>1</tessellate><coordinates>\n";
      for (const auto& p : points) {
        std::snprintf(buf, sizeof buf, "%.9f,%.9f,%.2f\n", p.lon_deg, p.lat_deg, p.up_m);
        out << buf;
      }
      out << "</coordinates></LineString></Placemark></Document></kml>\n";
      break;
  }
  Commit(tmp, path, out);
}

Track TrackFromTrajectory(const std::vector<TrajectoryPoint>& points) {
  Track t;
  t.points.reserve(points.size());
  for (const TrajectoryPoint& p : points) {
    TrackPoint q;
    q.t_s = p.t_s;
    q.has_latlon = true;
    q.lat_deg = p.lat_deg;
    q.lon_deg = p.lon_deg;
    q.heading_rad = p.heading_rad;
    q.step_length_m = p.step_length_m;
    t.points.push_back(q);
  }
  return t;
}

TrackPoint TrackPointFromReference(const ReferencePoint& r) {
  TrackPoint p;
  p.t_s = r.t_s;
  p.has_latlon = r.has_latlon;
  p.lat_deg = r.lat_deg;
  p.lon_deg = r.lon_deg;
  p.has_en = r.has_local;
  p.east_m = r.east_m;
  p.north_m = r.north_m;
  p.floor = r.floor;
  p.has_floor = r.has_floor;
  p.checkpoint = true;
  return p;
}

Track ReadTrackCsv(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw InputError(path, 0, "", "cannot open the trajectory file");
  Track track;
  track.path = path;
  std::string line;
  std::size_t line_no = 0;
  std::vector<std::string> header;
  std::map<std::string, int> col;
  const auto find = [&](std::initializer_list<const char*> names) {
    for (const char* n : names) {
      auto it = col.find(n);
      if (it != col.end()) return it->second;
    }
    return -1;
  };
  int c_t = -1, c_e = -1, c_n = -1, c_lat = -1, c_lon = -1, c_hd = -1, c_hr = -1, c_floor = -1,
      c_cp = -1, c_sl = -1;
  while (std::getline(in, line)) {
    ++line_no;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty() || line[0] == '#') continue;
    std::vector<std::string> cells;
    std::stringstream ss(line);
    for (std::string cell; std::getline(ss, cell, ',');) cells.push_back(cell);
    if (!line.empty() && line.back() == ',') cells.emplace_back();
    if (header.empty()) {
      header = cells;
      for (std::size_t i = 0; i < header.size(); ++i) col[header[i]] = static_cast<int>(i);
      c_t = find({"t_s", "t", "time_s"});
      c_e = find({"east_m", "e_m", "x_m"});
      c_n = find({"north_m", "n_m", "y_m"});
      c_lat = find({"lat_deg", "lat"});
      c_lon = find({"lon_deg", "lon"});
      c_hd = find({"heading_deg", "facing_azimuth_deg", "walk_azimuth_deg", "azimuth_deg"});
      c_hr = find({"heading_rad"});
      c_floor = find({"floor"});
      c_cp = find({"checkpoint"});
      c_sl = find({"step_length_m"});
      if (c_t < 0) throw InputError(path, line_no, "t_s", "no time column (t_s) in the header");
      if ((c_e < 0 || c_n < 0) && (c_lat < 0 || c_lon < 0))
        throw InputError(path, line_no, "east_m",
                         "no position columns (east_m,north_m or lat_deg,lon_deg) in the header");
      continue;
    }
    const auto num = [&](int c, const char* what, bool required) -> double {
      if (c < 0) return NAN;
      if (c >= static_cast<int>(cells.size())) {
        if (required) throw InputError(path, line_no, header[c], "missing value (line too short)");
        return NAN;
      }
      const std::string& s = cells[c];
      if (s.empty()) {
        if (required) throw InputError(path, line_no, header[c], "empty value");
        return NAN;
      }
      char* end = nullptr;
      const double v = std::strtod(s.c_str(), &end);
      if (end != s.c_str() + s.size() || !std::isfinite(v))
        throw InputError(path, line_no, header[c], std::string("not a number: '") + s + "' (" + what + ")");
      return v;
    };
    TrackPoint p;
    p.t_s = num(c_t, "time", true);
    if (c_e >= 0 && c_n >= 0) {
      p.east_m = num(c_e, "east", true);
      p.north_m = num(c_n, "north", true);
      p.has_en = true;
    }
    if (c_lat >= 0 && c_lon >= 0) {
      p.lat_deg = num(c_lat, "latitude", true);
      p.lon_deg = num(c_lon, "longitude", true);
      p.has_latlon = true;
    }
    if (c_hd >= 0) p.heading_rad = DegToRad(num(c_hd, "heading", false));
    else if (c_hr >= 0) p.heading_rad = num(c_hr, "heading", false);
    if (c_floor >= 0) {
      const double f = num(c_floor, "floor", false);
      if (std::isfinite(f)) {
        p.floor = static_cast<int>(std::lround(f));
        p.has_floor = true;
      }
    }
    if (c_sl >= 0) p.step_length_m = num(c_sl, "step length", false);
    if (c_cp >= 0) {
      const double f = num(c_cp, "checkpoint", false);
      p.checkpoint = std::isfinite(f) && f != 0.0;
    }
    if (!track.points.empty() && p.t_s < track.points.back().t_s)
      throw InputError(path, line_no, header[c_t], "time goes backwards");
    track.points.push_back(p);
  }
  if (track.points.empty()) throw InputError(path, line_no, "", "the trajectory file has no points");
  return track;
}

}  // namespace magmap
