// Shared fixtures of the site-database tests and their writer helper: a
// scratch directory, a small site, deterministic maps and sensor logs whose
// content follows from a seed (so a reader in another process can tell
// exactly what a map of a given seed must hold), and byte-level file checks.
#pragma once

#include <sys/stat.h>
#include <unistd.h>

#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "magmap/navcore/sensor_log.h"
#include "magmap/navcore/site_map.h"
#include "magmap/store/site_database.h"
#include "scratch_dir.h"

namespace magmap::test {

inline store::SiteInfo TestSite() {
  store::SiteInfo s;
  s.name = "EPFL GC building";
  s.origin = GeodeticPoint{46.5191, 6.5668, 400.0};
  s.date = CivilDate{2026, 3, 1};
  s.notes = "test site";
  return s;
}

// Floors 0 and 1 over [-20, 20] x [-10, 15] m at 0.5 m (81 x 51 nodes).
inline std::vector<store::FloorSpec> TestFloors() {
  std::vector<store::FloorSpec> f(2);
  for (int k = 0; k < 2; ++k) {
    f[k].index = k;
    f[k].name = k == 0 ? "ground" : "first";
    f[k].height_m = 3.5 * k;
    f[k].extent = store::Extent{-20.0, -10.0, 20.0, 15.0};
    f[k].spacing_m = 0.5;
  }
  return f;
}

inline store::SiteDatabase CreateTestDb(const std::string& path,
                                        const store::OpenOptions& options = {}) {
  return store::SiteDatabase::Create(path, TestSite(), TestFloors(), options);
}

// Layer value of node k for a map seed: distinct for every seed, layer and
// node, with a NaN every 97th node (a node without data) so NaN survives too.
inline double SeedValue(int seed, int layer, std::size_t k) {
  if (k % 97 == 13) return NAN;
  return seed * 1000.0 + layer * 10.0 + std::sin(0.001 * static_cast<double>(k) + seed);
}

// A map of floor 0 of the test site with `layers` layers of the standard
// names (then "extra_N"), every node from SeedValue.
inline SiteMap SeedMap(int seed, const GridSpec& grid, int layers = 5) {
  static const char* kNames[] = {layer::kFieldEast,  layer::kFieldNorth, layer::kFieldUp,
                                 layer::kDeviation,  layer::kCoverage,   layer::kSigmaDeviation,
                                 layer::kIntensity,  layer::kAnomaly,    layer::kInclination};
  static const char* kUnits[] = {"uT", "uT", "uT", "deg", "m", "deg", "uT", "uT", "deg"};
  SiteMap m;
  FloorMap f;
  f.floor_index = 0;
  f.grid = grid;
  for (int l = 0; l < layers; ++l) {
    const bool standard = l < 9;
    MapLayer& ml = f.SetLayer(standard ? kNames[l] : "extra_" + std::to_string(l),
                              standard ? kUnits[l] : "");
    for (std::size_t k = 0; k < ml.values.size(); ++k) ml.values[k] = SeedValue(seed, l, k);
  }
  m.floors.push_back(std::move(f));
  return m;
}

inline GridSpec TestGrid(int nx, int ny) {
  GridSpec g;
  g.origin_east_m = -20.0;
  g.origin_north_m = -10.0;
  g.spacing_m = 0.5;
  g.nx = nx;
  g.ny = ny;
  return g;
}

// Whether two value arrays are identical bit for bit (NaN payloads too).
inline bool BitEqual(const std::vector<double>& a, const std::vector<double>& b) {
  return a.size() == b.size() &&
         (a.empty() || std::memcmp(a.data(), b.data(), a.size() * sizeof(double)) == 0);
}

// A sensor log with every stream filled from a fixed seed: `n` samples of
// acc, gyro and mag at 100 Hz, and a few of everything else, NaN markers
// included.
inline SensorLog SyntheticLog(std::size_t n, unsigned seed = 3) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> g(0.0, 1.0);
  SensorLog log;
  log.source_path = "/data/walk_01.csv";
  log.format = "magmap-csv";
  log.device = "Pixel 7";
  log.axes = AxisConvention::kAndroid;
  log.start_unix_s = 1772366400.125;
  log.mag_calibrated = true;
  for (std::size_t i = 0; i < n; ++i) {
    const double t = 0.01 * static_cast<double>(i) + 1e-4 * g(rng);
    log.acc_mps2.push_back({t, Eigen::Vector3d(g(rng), g(rng), 9.81 + g(rng))});
    log.gyro_radps.push_back({t + 0.002, Eigen::Vector3d(g(rng), g(rng), g(rng)) * 0.1});
    log.mag_uT.push_back({t + 0.004, Eigen::Vector3d(20 + g(rng), 5 * g(rng), -42 + g(rng))});
  }
  for (std::size_t i = 0; i < n / 10; ++i) {
    const double t = 0.1 * static_cast<double>(i);
    log.mag_raw_uT.push_back({t, Eigen::Vector3d(g(rng), g(rng), g(rng))});
    log.mag_bias_uT.push_back({t, Eigen::Vector3d(1.5, -2.25, 0.125)});
    log.pressure.push_back({t, 963.25 + 0.01 * g(rng), i % 3 == 0 ? NAN : 21.5});
  }
  for (int i = 0; i < 7; ++i) {
    GnssFix f;
    f.t_s = i;
    f.lat_deg = 46.5191 + 1e-5 * i;
    f.lon_deg = 6.5668 - 1e-5 * i;
    f.height_m = i == 3 ? NAN : 401.5;
    f.h_accuracy_m = 3.5;
    f.speed_mps = 1.2;
    f.course_deg = 87.5;
    f.satellites = i == 2 ? -1 : 9;
    f.hdop = 0.9;
    log.gnss.push_back(f);
  }
  for (int i = 0; i < 5; ++i) {
    ReferencePoint p;
    p.t_s = 10.0 * i;
    p.has_latlon = i % 2 == 0;
    p.lat_deg = p.has_latlon ? 46.5191 + 1e-5 * i : NAN;
    p.lon_deg = p.has_latlon ? 6.5668 : NAN;
    p.has_local = true;
    p.east_m = 1.5 * i;
    p.north_m = -2.0 * i;
    p.has_floor = i > 2;
    p.floor = i > 2 ? -1 : 0;
    p.label = i == 4 ? "" : "CP" + std::to_string(i);
    log.reference.push_back(p);
  }
  for (int i = 0; i < 4; ++i)
    log.orientation.push_back({0.25 * i, Eigen::Vector4d(0.5, 0.5, -0.5, 0.5)});
  log.skipped_tags["WIFI"] = 12;
  log.skipped_tags["BLUE"] = 3;
  log.problems.push_back(LogProblem{"/data/walk_01.csv", 17, "MAGN", "non_monotonic",
                                    "time went back by 0.01 s", 2});
  return log;
}

inline std::string ReadFileBytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

inline void WriteFileBytes(const std::string& path, const std::string& bytes) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out << bytes;
}

inline bool FileExists(const std::string& path) {
  struct stat st {};
  return ::stat(path.c_str(), &st) == 0;
}

}  // namespace magmap::test
