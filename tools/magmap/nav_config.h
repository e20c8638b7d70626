// The navigation config file (YAML, documented in docs/navigation.md and
// shipped with its defaults as maps/config/navigate.yaml) and the device
// profile (JSON written by `magmap calibrate`), applied to NavigatorOptions.
#pragma once

#include <string>

#include <Eigen/Core>

#include "magmap/navcore/navigator.h"
#include "magmap/navcore/sensor_log.h"

namespace magmap::cli {

// Applies the keys present in the YAML file; unknown keys and bad values
// throw InputError naming the file, line and key.
void ApplyNavConfig(const std::string& path, NavigatorOptions* options);

// Applies a device profile: hard_iron_uT (3), soft_iron (3x3 row-major, the
// S of mag_raw = S mag_true + h), mag_alignment.r_body_mag (folded into S:
// mag_body = R S^-1 (mag_raw - h)), step_model {kind, a_m, b_m_per_hz, c,
// weinberg_k}, mounting_offset_deg, and -- only with `use_gyro_bias` --
// gyro.bias_radps (3). A MEMS gyro's bias changes from one power-on to the
// next (turn-on repeatability of 0.1-1 deg/s is typical), so a bias
// calibrated in another session is more often wrong than right; by default
// the navigator finds it in the run itself (still intervals, compass, GNSS).
// The gyro scale factors the calibration measured (gyro.scale where
// gyro.scale_measured) go to `gyro_scale` when given (1 for the others): the
// scale, unlike the bias, is a property of the part that stays put.
void ApplyDeviceProfile(const std::string& path, NavigatorOptions* options,
                        bool use_gyro_bias = false, Eigen::Vector3d* gyro_scale = nullptr);

// Undoes a gyro scale on a log: gyro = k .* omega + b becomes gyro / k =
// omega + b / k, a constant bias again (the navigator estimates it).
void ApplyGyroScale(const Eigen::Vector3d& scale, SensorLog* log);

}  // namespace magmap::cli
