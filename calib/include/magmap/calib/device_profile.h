// The device profile: everything a calibration found about one device, as
// the navigation (`magmap navigate --device`) and the survey read it.
//
// JSON layout (one object; NaN is written as null; version 1):
//   format "magmap-device-profile", version 1, device, date (ISO), axes,
//   source_log, convention (the text of the magnetometer model),
//   mag_model ("offset" | "diagonal" | "full" | null), hard_iron_uT [3],
//   soft_iron [[3] x 3] (S row-major), field_uT, field_source ("wmm" |
//   "estimated"), residual_rms_uT, coverage_pct,
//   mag_alignment {r_body_mag [[3] x 3] (row-major), rotation_vector_deg [3],
//                  angle_deg} | null (magnetometer to gyro axes,
//                  mag_alignment.h; null: not aligned, R_body_mag = I),
//   compass_swing {a_deg, b_deg, c_deg, d_deg, e_deg} | null,
//   gyro {bias_radps [3], scale [3], scale_measured [3], temperature_C} | null,
//   step_model {linear {a_m, b_m_per_hz, c_m_per_var, slope_observed},
//               weinberg_k} | null,
//   gates [{name, value, limit, unit, comparison, passed, advice}], passed,
//   notes [text].
// Magnetometer convention: mag_raw = S mag_true + h, mag = S^-1 (mag_raw - h);
// with mag_alignment, mag_body = R_body_mag S^-1 (mag_raw - h).
#pragma once

#include <cmath>
#include <string>
#include <vector>

#include "magmap/calib/calibration_gates.h"
#include "magmap/calib/compass_swing.h"
#include "magmap/calib/gyro_calibration.h"
#include "magmap/calib/mag_calibration.h"
#include "magmap/navcore/step_length.h"

namespace magmap {

struct DeviceProfile {
  std::string device;             // name (from the log or --device-name)
  std::string date;               // calibration date, YYYY-MM-DD
  std::string axes = "unknown";   // body-axis convention (sensor_log.h names)
  std::string source_log;

  bool has_mag = false;
  MagCalibration mag;
  double field_uT = NAN;
  bool field_from_wmm = false;
  double residual_rms_uT = NAN;
  double coverage_pct = NAN;

  bool has_swing = false;
  CompassDeviation swing;

  bool has_gyro = false;
  GyroCalibration gyro;

  bool has_step = false;
  StepLengthModel step_linear;    // kind kLinear
  bool step_slope_observed = false;
  double weinberg_k = NAN;

  std::vector<Gate> gates;
  bool passed = false;
  std::vector<std::string> notes;
};

// The JSON text of a profile (pretty, two-space indent, ends in a newline).
std::string DeviceProfileToJson(const DeviceProfile& profile);
// Parses a profile; throws InputError naming `source` and the field when the
// text is not a profile (bad JSON, wrong format or version, a soft iron that
// is not symmetric positive definite).
DeviceProfile DeviceProfileFromJson(const std::string& text, const std::string& source);

// Writes PATH.tmp and renames it, so a failed write leaves no half file.
// Throws RuntimeError on I/O failure.
void SaveDeviceProfile(const DeviceProfile& profile, const std::string& path);
// Throws InputError when the file cannot be read or is not a profile.
DeviceProfile LoadDeviceProfile(const std::string& path);

}  // namespace magmap
