// Helpers of the sensor-log tests: scratch files, a random SensorLog with
// every stream and awkward values, bit-exact comparison, and simple
// independent scans of the real files (the expected values come from the
// file text by plain string splitting, not from the reader under test).
#pragma once

#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "magmap/navcore/log_io.h"
#include "magmap/navcore/sensor_log.h"

namespace magmap::test {

// A path in the test's scratch directory, unique per process.
inline std::string ScratchPath(const std::string& name) {
  return ::testing::TempDir() + "magmap_log_" + std::to_string(getpid()) + "_" + name;
}

inline std::string WriteScratch(const std::string& name, const std::string& text) {
  const std::string path = ScratchPath(name);
  std::ofstream out(path, std::ios::binary);
  out << text;
  return path;
}

inline std::string ReadText(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

inline std::vector<std::string> Lines(const std::string& text) {
  std::vector<std::string> out;
  std::stringstream ss(text);
  for (std::string line; std::getline(ss, line);) {
    if (!line.empty() && line.back() == '\r') line.pop_back();
    out.push_back(line);
  }
  return out;
}

inline std::vector<std::string> Split(const std::string& s, char sep) {
  std::vector<std::string> out;
  std::string cur;
  for (char c : s) {
    if (c == sep) {
      out.push_back(cur);
      cur.clear();
    } else {
      cur += c;
    }
  }
  out.push_back(cur);
  return out;
}

// Bit equality of doubles (NaN with the same payload is equal, -0 != +0).
inline bool SameBits(double a, double b) { return std::memcmp(&a, &b, sizeof(double)) == 0; }

inline bool HasProblem(const SensorLog& log, const std::string& kind, const std::string& field) {
  for (const LogProblem& p : log.problems)
    if (p.kind == kind && p.field == field) return true;
  return false;
}

inline const LogProblem* FindProblem(const SensorLog& log, const std::string& kind) {
  for (const LogProblem& p : log.problems)
    if (p.kind == kind) return &p;
  return nullptr;
}

inline std::string ProblemList(const SensorLog& log) {
  std::string s;
  for (const LogProblem& p : log.problems)
    s += p.file + ":" + std::to_string(p.line) + " [" + p.field + "] " + p.kind + " x" +
         std::to_string(p.count) + ": " + p.message + "\n";
  return s;
}

// A log with every stream, sorted, and values that stress a text round
// trip: full-precision doubles, tiny and huge magnitudes, negative zero,
// subnormals, absent optional fields, labels with commas and quotes.
inline SensorLog RandomLog(std::uint32_t seed, std::size_t n) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  auto awkward = [&](std::size_t i) -> double {
    switch (i % 11) {
      case 0:
        return -0.0;
      case 1:
        return 5e-324;  // smallest subnormal
      case 2:
        return 1.0 / 3.0;
      case 3:
        return 1e4 * u(rng);  // the validation keeps IMU values up to 1e4 (huge ones: east_m below)
      case 4:
        return 1e-300 * u(rng);
      default:
        return 50.0 * u(rng);
    }
  };
  SensorLog log;
  log.device = "ACME Phone 3, rev \"b\"";
  log.axes = AxisConvention::kFlu;
  log.start_unix_s = 1767225600.0 + u(rng);
  log.mag_calibrated = (seed % 2) == 0;
  double t = -0.25;
  for (std::size_t i = 0; i < n; ++i) {
    t += 0.01 + 1e-3 * std::abs(u(rng));
    Vec3Sample s;
    s.t_s = t;
    s.v = Eigen::Vector3d(awkward(i), u(rng), 9.81 + u(rng));
    log.acc_mps2.push_back(s);
    s.v = Eigen::Vector3d(u(rng), awkward(i + 3), u(rng));
    log.gyro_radps.push_back(s);
    s.v = Eigen::Vector3d(30 * u(rng), 30 * u(rng), awkward(i + 5));
    log.mag_uT.push_back(s);
    s.v = Eigen::Vector3d(300 * u(rng), 300 * u(rng), 300 * u(rng));
    log.mag_raw_uT.push_back(s);
    s.v = Eigen::Vector3d(-56.3, -90.86, -301.5 + u(rng));
    log.mag_bias_uT.push_back(s);
    PressureSample p;
    p.t_s = t;
    p.pressure_hPa = 976.0 + u(rng);
    p.temperature_C = i % 3 == 0 ? NAN : 20.0 + u(rng);
    log.pressure.push_back(p);
    GnssFix g;
    g.t_s = t;
    g.lat_deg = 90.0 * u(rng);
    g.lon_deg = 180.0 * u(rng);
    if (i % 4 != 0) {
      g.height_m = 400.0 * u(rng);
      g.h_accuracy_m = 5.0 + u(rng);
      g.speed_mps = std::abs(u(rng));
      g.course_deg = 180.0 + 180.0 * u(rng);
      g.satellites = static_cast<int>(i % 30);
      g.hdop = 1.0 + std::abs(u(rng));
    }
    log.gnss.push_back(g);
    ReferencePoint r;
    r.t_s = t;
    r.has_latlon = i % 3 != 1;
    if (r.has_latlon) {
      r.lat_deg = 45.0 + u(rng);
      r.lon_deg = 6.0 + u(rng);
    }
    r.has_local = i % 3 != 0;
    if (r.has_local) {
      r.east_m = i % 11 == 3 ? 1e300 * u(rng) : 100.0 * u(rng);  // huge magnitudes in text
      r.north_m = 100.0 * u(rng);
      if (i % 2 == 0) r.up_m = u(rng);
    }
    r.has_floor = i % 5 != 0;
    r.floor = r.has_floor ? static_cast<int>(i % 7) - 3 : 0;
    const char* labels[] = {"", "7", "gate, north", "say \"hi\"", " padded ", "plain"};
    r.label = labels[i % 6];
    log.reference.push_back(r);
    OrientationSample o;
    o.t_s = t;
    Eigen::Vector4d q(u(rng), u(rng), u(rng), u(rng));
    o.q_wxyz = q.normalized();
    log.orientation.push_back(o);
  }
  return log;
}

template <typename Sample, typename Eq>
void ExpectStreamsEqual(const std::vector<Sample>& a, const std::vector<Sample>& b,
                        const char* name, Eq eq) {
  ASSERT_EQ(a.size(), b.size()) << name;
  for (std::size_t i = 0; i < a.size(); ++i) ASSERT_TRUE(eq(a[i], b[i])) << name << " sample " << i;
}

inline bool SameVec3(const Vec3Sample& a, const Vec3Sample& b) {
  return SameBits(a.t_s, b.t_s) && SameBits(a.v.x(), b.v.x()) && SameBits(a.v.y(), b.v.y()) &&
         SameBits(a.v.z(), b.v.z());
}

// Exact equality of everything the magmap CSV holds.
inline void ExpectLogsBitEqual(const SensorLog& a, const SensorLog& b) {
  EXPECT_EQ(a.device, b.device);
  EXPECT_EQ(a.axes, b.axes);
  EXPECT_TRUE(SameBits(a.start_unix_s, b.start_unix_s) ||
              (std::isnan(a.start_unix_s) && std::isnan(b.start_unix_s)));
  EXPECT_EQ(a.mag_calibrated, b.mag_calibrated);
  ExpectStreamsEqual(a.acc_mps2, b.acc_mps2, "acc", SameVec3);
  ExpectStreamsEqual(a.gyro_radps, b.gyro_radps, "gyro", SameVec3);
  ExpectStreamsEqual(a.mag_uT, b.mag_uT, "mag", SameVec3);
  ExpectStreamsEqual(a.mag_raw_uT, b.mag_raw_uT, "mag_raw", SameVec3);
  ExpectStreamsEqual(a.mag_bias_uT, b.mag_bias_uT, "mag_bias", SameVec3);
  auto same_opt = [](double x, double y) {
    return SameBits(x, y) || (std::isnan(x) && std::isnan(y));
  };
  ExpectStreamsEqual(a.pressure, b.pressure, "pressure",
                     [&](const PressureSample& x, const PressureSample& y) {
                       return SameBits(x.t_s, y.t_s) && SameBits(x.pressure_hPa, y.pressure_hPa) &&
                              same_opt(x.temperature_C, y.temperature_C);
                     });
  ExpectStreamsEqual(a.gnss, b.gnss, "gnss", [&](const GnssFix& x, const GnssFix& y) {
    return SameBits(x.t_s, y.t_s) && SameBits(x.lat_deg, y.lat_deg) &&
           SameBits(x.lon_deg, y.lon_deg) && same_opt(x.height_m, y.height_m) &&
           same_opt(x.h_accuracy_m, y.h_accuracy_m) && same_opt(x.speed_mps, y.speed_mps) &&
           same_opt(x.course_deg, y.course_deg) && x.satellites == y.satellites &&
           same_opt(x.hdop, y.hdop);
  });
  ExpectStreamsEqual(
      a.reference, b.reference, "reference", [&](const ReferencePoint& x, const ReferencePoint& y) {
        return SameBits(x.t_s, y.t_s) && x.has_latlon == y.has_latlon &&
               same_opt(x.lat_deg, y.lat_deg) && same_opt(x.lon_deg, y.lon_deg) &&
               x.has_local == y.has_local && same_opt(x.east_m, y.east_m) &&
               same_opt(x.north_m, y.north_m) && same_opt(x.up_m, y.up_m) && x.floor == y.floor &&
               x.has_floor == y.has_floor && x.label == y.label;
      });
  ExpectStreamsEqual(a.orientation, b.orientation, "orientation",
                     [&](const OrientationSample& x, const OrientationSample& y) {
                       for (int k = 0; k < 4; ++k)
                         if (!SameBits(x.q_wxyz[k], y.q_wxyz[k])) return false;
                       return SameBits(x.t_s, y.t_s);
                     });
}

}  // namespace magmap::test
