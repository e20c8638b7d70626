// The one in-memory model of a sensor recording that every reader produces
// and every consumer (calibration, survey, navigation) reads.
//
// Streams are time-ordered vectors, one per sensor, each sample with its own
// time t_s (seconds from the log's start; multi-rate and irregular sampling
// is normal). Units: acceleration m/s^2 (including gravity, the specific
// force as an accelerometer reports it), angular rate rad/s, magnetic field
// uT, pressure hPa. Vectors are in the device's body frame as the device
// reports it; `axes` says which convention that is.
//
// Memory: a 3-axis sample is 32 bytes (t + 3 doubles), its binary size; the
// readers shrink the vectors after reading so a log costs at most ~1.5x the
// binary size of its samples.
#pragma once

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include <Eigen/Core>

namespace magmap {

// One timed 3-axis sample (acc, gyro, mag, or a reported bias).
struct Vec3Sample {
  double t_s = 0.0;
  Eigen::Vector3d v = Eigen::Vector3d::Zero();
};

struct PressureSample {
  double t_s = 0.0;
  double pressure_hPa = 0.0;
  double temperature_C = NAN;  // NaN when the log has none
};

struct GnssFix {
  double t_s = 0.0;
  double lat_deg = 0.0;
  double lon_deg = 0.0;
  double height_m = NAN;         // ellipsoidal when known; NaN when absent
  double h_accuracy_m = NAN;     // reported horizontal accuracy (1 sigma / CEP as given)
  double speed_mps = NAN;
  double course_deg = NAN;       // clockwise from true north
  int satellites = -1;           // in use; -1 unknown
  double hdop = NAN;
};

// A reference position: a checkpoint the walker passed at a known time, or
// one sample of a ground-truth trajectory. Either geodetic (has_latlon) or
// local east/north in the data set's own metric frame (has_local), or both.
struct ReferencePoint {
  double t_s = 0.0;
  bool has_latlon = false;
  double lat_deg = NAN;
  double lon_deg = NAN;
  bool has_local = false;
  double east_m = NAN;
  double north_m = NAN;
  double up_m = NAN;             // NaN when not given
  int floor = 0;                 // 0 ground; negative below
  bool has_floor = false;
  std::string label;             // counter or name when the format gives one
};

// Device orientation reported by the device's own fusion (Android rotation
// vector, an AHRS), or a ground-truth attitude: unit quaternion w,x,y,z
// rotating body coordinates into the reporter's world frame.
struct OrientationSample {
  double t_s = 0.0;
  Eigen::Vector4d q_wxyz = Eigen::Vector4d(1.0, 0.0, 0.0, 0.0);
};

// The body-axis convention of a device.
enum class AxisConvention {
  kUnknown,
  kAndroid,  // x right, y up along the screen, z out of the screen (Android, iOS-like)
  kFlu,      // x forward, y left, z up (a waist unit mounted upright; magmap's simulator)
  kFrd,      // x forward, y right, z down (aerospace / PX4 body)
};
const char* AxisConventionName(AxisConvention a);
// Parses "android", "flu", "frd", "unknown"; returns false when unknown text.
bool ParseAxisConvention(const std::string& text, AxisConvention* out);

// One problem found while reading: where, what, how often (repeats of the
// same kind on consecutive lines are counted, not listed one by one).
struct LogProblem {
  std::string file;
  std::size_t line = 0;      // first line where it was seen (1-based)
  std::string field;         // column / field name, or the sensor
  std::string kind;          // short id: "non_monotonic", "nan", "malformed", "gap", ...
  std::string message;       // one line for the user
  std::size_t count = 1;     // how many lines had it
};

struct SensorLog {
  std::string source_path;
  std::string format;               // reader that produced it: LogFormatName(), "csv", "ipin", ...
  std::string device;               // make/model when the file says
  AxisConvention axes = AxisConvention::kUnknown;
  double start_unix_s = NAN;        // UTC epoch of t_s = 0 (Unix seconds); NaN unknown

  std::vector<Vec3Sample> acc_mps2;
  std::vector<Vec3Sample> gyro_radps;
  // The magnetometer as the primary stream for consumers: the device's
  // calibrated values when mag_calibrated, else raw.
  std::vector<Vec3Sample> mag_uT;
  bool mag_calibrated = false;
  // Optional second magnetometer stream: raw (uncalibrated) values, and the
  // hard-iron bias the device reported for them (Android's
  // TYPE_MAGNETIC_FIELD_UNCALIBRATED gives both).
  std::vector<Vec3Sample> mag_raw_uT;
  std::vector<Vec3Sample> mag_bias_uT;
  std::vector<PressureSample> pressure;
  std::vector<GnssFix> gnss;
  std::vector<ReferencePoint> reference;
  std::vector<OrientationSample> orientation;

  // Lines of kinds the reader knows but does not model, or does not know.
  std::map<std::string, std::size_t> skipped_tags;
  std::vector<LogProblem> problems;

  // Bytes of sample data held (for the memory budget).
  std::size_t SampleBytes() const;
  // Duration from the first to the last sample of any stream (s); 0 empty.
  double Duration_s() const;
  bool Empty() const;
  // Releases the spare capacity of every stream.
  void ShrinkToFit();
};

}  // namespace magmap
