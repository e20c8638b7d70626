// One calibration run over a sensor log: the magnetometer (3-D, or the 2-D
// compass swing), the gyro, the step model when a distance or GNSS is
// available, the quality gates and the device profile that results.
//
// This is the order of work and the rule for which parts run; the math is
// in the files of each part. The caller supplies what comes from outside
// the log (the WMM field at the site, a walk distance) through the options,
// so this file does no I/O.
#pragma once

#include <cmath>
#include <string>
#include <vector>

#include "magmap/calib/calibration_gates.h"
#include "magmap/calib/compass_swing.h"
#include "magmap/calib/device_profile.h"
#include "magmap/calib/gyro_calibration.h"
#include "magmap/calib/mag_alignment.h"
#include "magmap/calib/mag_calibration.h"
#include "magmap/calib/step_length_calibration.h"
#include "magmap/navcore/sensor_log.h"

namespace magmap {

struct DeviceCalibrationOptions {
  MagCalibrationOptions mag;       // mag.field_uT: the WMM total intensity, NaN unknown
  double inclination_deg = NAN;    // WMM inclination at the site (for instructions)
  bool two_d = false;              // compass swing instead of the 3-D fit
  // Align the magnetometer to the gyro frame after the 3-D fit
  // (mag_alignment.h); align.gyro_* are taken from the gyro calibration.
  bool align_gyro = false;
  MagAlignmentOptions align;
  GateLimits limits;
  GyroCalibrationOptions gyro;
  StepLengthCalibrationOptions step;  // step.distance_m: the walk length, NaN unknown
  std::string device_name;         // empty: the log's device
  std::string date;                // calibration date YYYY-MM-DD (profile)
};

struct DeviceCalibrationResult {
  DeviceProfile profile;
  bool has_mag = false;
  MagCalibrationSummary mag;
  CoverageSummary coverage;
  bool has_swing = false;
  CompassSwingSummary swing;
  GyroCalibrationSummary gyro;
  bool has_alignment = false;       // align_gyro was asked for and succeeded
  MagAlignmentSummary alignment;
  bool has_step = false;
  StepLengthCalibrationSummary step;
  std::vector<Gate> gates;
  bool passed = false;
  std::vector<std::string> notes;  // model choices, parts not calibrated and why
};

// Calibrates what the log supports. Throws RuntimeError when the log has
// no magnetometer samples and no step calibration was asked for (nothing to
// calibrate), or when there are too few magnetometer samples.
DeviceCalibrationResult CalibrateDevice(const SensorLog& log,
                                        const DeviceCalibrationOptions& options);

}  // namespace magmap
