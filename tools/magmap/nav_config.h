// The navigation config file (YAML, documented in docs/navigation.md and
// shipped with its defaults as maps/config/navigate.yaml) and the device
// profile (JSON written by `magmap calibrate`), applied to NavigatorOptions.
#pragma once

#include <string>

#include "magmap/navcore/navigator.h"

namespace magmap::cli {

// Applies the keys present in the YAML file; unknown keys and bad values
// throw InputError naming the file, line and key.
void ApplyNavConfig(const std::string& path, NavigatorOptions* options);

// Applies a device profile: hard_iron_uT (3), soft_iron (3x3 row-major, the
// S of mag_raw = S mag_true + h), gyro_bias_radps (3) or gyro_bias_dps,
// step_model {kind, a_m, b_m_per_hz, c, weinberg_k}, mounting_offset_deg.
void ApplyDeviceProfile(const std::string& path, NavigatorOptions* options);

}  // namespace magmap::cli
