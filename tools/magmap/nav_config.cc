#include "nav_config.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <functional>
#include <iterator>
#include <map>
#include <set>

#include <nlohmann/json.hpp>
#include <yaml-cpp/yaml.h>

#include "magmap/navcore/errors.h"
#include "magmap/navcore/frames.h"

namespace magmap::cli {
namespace {


template <typename T>
T As(const YAML::Node& n, const std::string& path, const std::string& key) {
  try {
    return n.as<T>();
  } catch (const YAML::Exception&) {
    throw InputError(path, static_cast<std::size_t>(n.Mark().line + 1), key,
                     "bad value for this key");
  }
}

// key -> setter; degrees at the interface, radians inside.
std::map<std::string, std::function<void(double, NavigatorOptions*)>> NumericKeys() {
  std::map<std::string, std::function<void(double, NavigatorOptions*)>> k;
  auto& m = k;
  m["attitude.tilt_gain_per_s"] = [](double v, NavigatorOptions* o) { o->attitude.tilt_gain_per_s = v; };
  m["attitude.gravity_tau_s"] = [](double v, NavigatorOptions* o) { o->attitude.gravity_tau_s = v; };
  m["attitude.gate_acc_mps2"] = [](double v, NavigatorOptions* o) { o->attitude.gate_acc_mps2 = v; };
  m["attitude.bias_gain_per_s2"] = [](double v, NavigatorOptions* o) { o->attitude.bias_gain_per_s2 = v; };
  m["attitude.still_window_s"] = [](double v, NavigatorOptions* o) { o->attitude.still_window_s = v; };
  m["attitude.still_gyro_max_deg_s"] = [](double v, NavigatorOptions* o) {
    o->attitude.still_gyro_max_radps = DegToRad(v);
  };
  m["attitude.still_acc_std_mps2"] = [](double v, NavigatorOptions* o) { o->attitude.still_acc_std_mps2 = v; };
  m["attitude.still_tilt_change_max_deg"] = [](double v, NavigatorOptions* o) {
    o->attitude.still_tilt_change_max_rad = DegToRad(v);
  };
  m["steps.cutoff_hz"] = [](double v, NavigatorOptions* o) { o->steps.cutoff_hz = v; };
  m["steps.min_peak_mps2"] = [](double v, NavigatorOptions* o) { o->steps.min_peak_mps2 = v; };
  m["steps.min_swing_mps2"] = [](double v, NavigatorOptions* o) { o->steps.min_swing_mps2 = v; };
  m["steps.min_interval_s"] = [](double v, NavigatorOptions* o) { o->steps.min_interval_s = v; };
  m["steps.max_interval_s"] = [](double v, NavigatorOptions* o) { o->steps.max_interval_s = v; };
  m["steps.rhythm_min_steps"] = [](double v, NavigatorOptions* o) { o->steps.rhythm_min_steps = static_cast<int>(v); };
  m["steps.rhythm_min_frac"] = [](double v, NavigatorOptions* o) { o->steps.rhythm_min_frac = v; };
  m["steps.rhythm_max_frac"] = [](double v, NavigatorOptions* o) { o->steps.rhythm_max_frac = v; };
  m["steps.rhythm_min_peak_mps2"] = [](double v, NavigatorOptions* o) { o->steps.rhythm_min_peak_mps2 = v; };
  m["step_length.a_m"] = [](double v, NavigatorOptions* o) { o->step_length.a_m = v; };
  m["step_length.b_m_per_hz"] = [](double v, NavigatorOptions* o) { o->step_length.b_m_per_hz = v; };
  m["step_length.c_m_per_var"] = [](double v, NavigatorOptions* o) { o->step_length.c_m_per_var = v; };
  m["step_length.weinberg_k"] = [](double v, NavigatorOptions* o) { o->step_length.weinberg_k = v; };
  m["step_length.backward_factor"] = [](double v, NavigatorOptions* o) { o->step_length.backward_factor = v; };
  m["step_length.side_factor"] = [](double v, NavigatorOptions* o) { o->step_length.side_factor = v; };
  m["step_length.stairs_run_per_rise"] = [](double v, NavigatorOptions* o) { o->step_length.stairs_run_per_rise = v; };
  m["step_length.stairs_min_vertical_speed_mps"] = [](double v, NavigatorOptions* o) { o->step_length.stairs_min_vertical_speed_mps = v; };
  m["step_length.stairs_min_rise_m"] = [](double v, NavigatorOptions* o) { o->step_length.stairs_min_rise_m = v; };
  m["noise.gyro_arw_deg_sqrt_s"] = [](double v, NavigatorOptions* o) { o->noise.gyro_arw_rad_sqrt_s = DegToRad(v); };
  m["noise.gyro_bias_rw_deg_s_sqrt_s"] = [](double v, NavigatorOptions* o) { o->noise.gyro_bias_rw_rad_s_sqrt_s = DegToRad(v); };
  m["noise.step_scale_rw_per_sqrt_s"] = [](double v, NavigatorOptions* o) { o->noise.step_scale_rw_per_sqrt_s = v; };
  m["noise.compass_bias_rw_deg_sqrt_s"] = [](double v, NavigatorOptions* o) { o->noise.compass_bias_rw_rad_sqrt_s = DegToRad(v); };
  m["noise.compass_bias_turn_uncalibrated_deg_sqrt_rad"] = [](double v, NavigatorOptions* o) { o->compass_bias_turn_uncalibrated_rad_sqrt_rad = DegToRad(v); };
  m["noise.compass_bias_turn_gnss_s"] = [](double v, NavigatorOptions* o) { o->compass_bias_turn_gnss_s = v; };
  m["noise.step_length_sigma_frac"] = [](double v, NavigatorOptions* o) { o->noise.step_length_sigma_frac = v; };
  m["noise.step_azimuth_sigma_deg"] = [](double v, NavigatorOptions* o) { o->noise.step_azimuth_sigma_rad = DegToRad(v); };
  m["noise.gnss_error_tau_s"] = [](double v, NavigatorOptions* o) { o->noise.gnss_error_tau_s = v; };
  m["compass.sigma_deg"] = [](double v, NavigatorOptions* o) { o->compass_sigma_rad = DegToRad(v); };
  m["compass.gate_chi2"] = [](double v, NavigatorOptions* o) { o->compass_gate_chi2 = v; };
  m["compass.magnitude_tol_frac"] = [](double v, NavigatorOptions* o) { o->compass_gate.magnitude_tol_frac = v; };
  m["compass.inclination_tol_deg"] = [](double v, NavigatorOptions* o) { o->compass_gate.inclination_tol_rad = DegToRad(v); };
  m["compass.spread_max_deg"] = [](double v, NavigatorOptions* o) { o->compass_gate.spread_max_rad = DegToRad(v); };
  m["compass.change_max_deg"] = [](double v, NavigatorOptions* o) { o->compass_gate.change_max_rad = DegToRad(v); };
  m["compass.change_rate_deg_per_s"] = [](double v, NavigatorOptions* o) { o->compass_gate.change_rate_rad_per_s = DegToRad(v); };
  m["compass.recovery_s"] = [](double v, NavigatorOptions* o) { o->compass_gate.recovery_s = v; };
  m["compass.local_field_tau_s"] = [](double v, NavigatorOptions* o) { o->compass_gate.local_field_tau_s = v; };
  m["compass.local_min_time_s"] = [](double v, NavigatorOptions* o) { o->compass_gate.local_min_time_s = v; };
  m["compass.local_max_rel_std"] = [](double v, NavigatorOptions* o) { o->compass_gate.local_max_rel_std = v; };
  m["compass.local_magnitude_tol_frac"] = [](double v, NavigatorOptions* o) { o->compass_gate.local_magnitude_tol_frac = v; };
  m["compass.field_fit_block_s"] = [](double v, NavigatorOptions* o) { o->field_fit_block_s = v; };
  m["compass.field_fit_drift_uT_sqrt_s"] = [](double v, NavigatorOptions* o) { o->field_fit_drift_uT_sqrt_s = v; };
  m["compass.field_fit_offset_drift_uT_sqrt_s"] = [](double v, NavigatorOptions* o) { o->field_fit_offset_drift_uT_sqrt_s = v; };
  m["compass.field_fit_block_sigma_uT"] = [](double v, NavigatorOptions* o) { o->field_fit_block_sigma_uT = v; };
  m["compass.field_fit_max_rel"] = [](double v, NavigatorOptions* o) { o->field_fit_max_rel = v; };
  m["compass.field_fit_max_turn_deg"] = [](double v, NavigatorOptions* o) { o->field_fit_max_turn_rad = DegToRad(v); };
  m["compass.local_inclination_tol_deg"] = [](double v, NavigatorOptions* o) { o->compass_gate.local_inclination_tol_rad = DegToRad(v); };
  m["gnss.min_sigma_m"] = [](double v, NavigatorOptions* o) { o->gnss_min_sigma_m = v; };
  m["gnss.sigma_scale"] = [](double v, NavigatorOptions* o) { o->gnss_sigma_scale = v; };
  m["gnss.max_accuracy_m"] = [](double v, NavigatorOptions* o) { o->gnss_max_accuracy_m = v; };
  m["gnss.gate_chi2"] = [](double v, NavigatorOptions* o) { o->gnss_gate_chi2 = v; };
  m["gnss.recover_after"] = [](double v, NavigatorOptions* o) { o->gnss_recover_after = static_cast<int>(v); };
  m["gnss.jump_chi2"] = [](double v, NavigatorOptions* o) { o->gnss_jump_chi2 = v; };
  m["gnss.jump_max_gap_s"] = [](double v, NavigatorOptions* o) { o->gnss_jump_max_gap_s = v; };
  m["gnss.jump_hold_s"] = [](double v, NavigatorOptions* o) { o->gnss_jump_hold_s = v; };
  m["gnss.azimuth_min_distance_m"] = [](double v, NavigatorOptions* o) { o->gnss_azimuth_min_distance_m = v; };
  m["gnss.azimuth_max_turn_deg"] = [](double v, NavigatorOptions* o) { o->gnss_azimuth_max_turn_rad = DegToRad(v); };
  m["gnss.azimuth_sigma_inflation"] = [](double v, NavigatorOptions* o) { o->gnss_azimuth_sigma_inflation = v; };
  m["gnss.correlated_var_frac"] = [](double v, NavigatorOptions* o) { o->gnss_correlated_var_frac = v; };
  m["gnss.decorrelate_after_s"] = [](double v, NavigatorOptions* o) { o->gnss_decorrelate_after_s = v; };
  m["gnss.velocity_min_speed_mps"] = [](double v, NavigatorOptions* o) { o->gnss_velocity_min_speed_mps = v; };
  m["gnss.velocity_max_accuracy_m"] = [](double v, NavigatorOptions* o) { o->gnss_velocity_max_accuracy_m = v; };
  m["gnss.velocity_max_turn_deg"] = [](double v, NavigatorOptions* o) { o->gnss_velocity_max_turn_rad = DegToRad(v); };
  m["gnss.speed_sigma_mps"] = [](double v, NavigatorOptions* o) { o->gnss_speed_sigma_mps = v; };
  m["gnss.speed_rel_sigma"] = [](double v, NavigatorOptions* o) { o->gnss_speed_rel_sigma = v; };
  m["gnss.course_gait_sigma_deg"] = [](double v, NavigatorOptions* o) { o->gnss_course_gait_sigma_rad = DegToRad(v); };
  m["baro.floor_height_m"] = [](double v, NavigatorOptions* o) { o->floor_height_m = v; };
  m["baro.floor_hysteresis_frac"] = [](double v, NavigatorOptions* o) { o->floor_hysteresis_frac = v; };
  m["still.window_s"] = [](double v, NavigatorOptions* o) { o->still_window_s = v; };
  m["still.gyro_max_deg_s"] = [](double v, NavigatorOptions* o) { o->still_gyro_radps = DegToRad(v); };
  m["still.acc_std_max_mps2"] = [](double v, NavigatorOptions* o) { o->still_acc_std_mps2 = v; };
  m["device.mounting_offset_deg"] = [](double v, NavigatorOptions* o) { o->mounting_offset_rad = DegToRad(v); };
  m["init.sigma_pos_m"] = [](double v, NavigatorOptions* o) { o->init_sigma_pos_m = v; };
  m["init.sigma_azimuth_deg"] = [](double v, NavigatorOptions* o) { o->init_sigma_azimuth_rad = DegToRad(v); };
  m["init.sigma_gyro_bias_deg_s"] = [](double v, NavigatorOptions* o) { o->init_sigma_gyro_bias_radps = DegToRad(v); };
  m["init.sigma_step_scale"] = [](double v, NavigatorOptions* o) { o->init_sigma_step_scale = v; };
  m["init.sigma_compass_bias_deg"] = [](double v, NavigatorOptions* o) { o->init_sigma_compass_bias_rad = DegToRad(v); };
  m["init.sigma_compass_bias_calibrated_deg"] = [](double v, NavigatorOptions* o) {
    o->init_sigma_compass_bias_calibrated_rad = DegToRad(v);
  };
  return k;
}

// The range a key's value must lie in, checked before it is applied: a
// negative sigma, time constant or gate is a typing error, not a setting
// (the filter would square it, divide by it or never pass a test). Empty:
// the value is fine. Signed keys: the step model's coefficients (a fitted
// intercept or slope may be negative) and the mounting offset. Strictly
// positive: what the filter divides by or needs to be open (time
// constants, windows, the cutoff, sigmas of measurements, gates, scale
// factors, the attitude's still-block thresholds, which at 0 would never
// pass). Fractions of a variance or of a floor lie in [0, 1]. All the
// others (noise densities, thresholds, tolerances, initial sigmas) are >= 0;
// so are attitude.still_window_s, a window whose 0 turns the blocks off,
// and gnss.jump_max_gap_s / gnss.jump_hold_s, whose 0 turns the GNSS jump
// hold off.
std::string RangeProblem(const std::string& key, double v) {
  static const std::set<std::string> kSigned = {"step_length.a_m", "step_length.b_m_per_hz",
                                                "step_length.c_m_per_var",
                                                "device.mounting_offset_deg"};
  static const std::set<std::string> kPositive = {
      "attitude.gravity_tau_s",  "steps.cutoff_hz",          "steps.min_interval_s",
      "steps.max_interval_s",    "step_length.weinberg_k",   "step_length.backward_factor",
      "step_length.side_factor", "step_length.stairs_min_vertical_speed_mps",
      "noise.gnss_error_tau_s",   "compass.sigma_deg",
      "compass.gate_chi2",       "compass.local_field_tau_s", "compass.field_fit_block_s",
      "compass.field_fit_block_sigma_uT", "gnss.min_sigma_m", "gnss.sigma_scale",
      "gnss.max_accuracy_m",     "gnss.gate_chi2",           "gnss.jump_chi2",           "baro.floor_height_m",
      "still.window_s",          "attitude.still_gyro_max_deg_s", "attitude.still_acc_std_mps2",
      "attitude.still_tilt_change_max_deg"};
  static const std::set<std::string> kFraction = {"gnss.correlated_var_frac",
                                                  "baro.floor_hysteresis_frac"};
  if (!std::isfinite(v)) return "must be a finite number";
  if (kSigned.count(key) != 0) return "";
  if (kPositive.count(key) != 0) return v > 0.0 ? "" : "must be greater than 0";
  if (key == "baro.floor_hysteresis_frac")  // 0.5 or more: no level below it settles back
    return v >= 0.0 && v < 0.5 ? "" : "must lie in 0 to 0.5 (exclusive)";
  if (kFraction.count(key) != 0) return v >= 0.0 && v <= 1.0 ? "" : "must lie in 0 to 1";
  return v >= 0.0 ? "" : "must not be negative";
}

Eigen::Vector3d Vec3(const nlohmann::json& j, const std::string& path, const char* key) {
  if (!j.is_array() || j.size() != 3)
    throw InputError(path, 0, key, "expected an array of 3 numbers");
  Eigen::Vector3d v;
  for (int i = 0; i < 3; ++i) {
    if (!j[i].is_number()) throw InputError(path, 0, key, "expected numbers");
    v(i) = j[i].get<double>();
  }
  return v;
}

}  // namespace

void ApplyNavConfig(const std::string& path, NavigatorOptions* o) {
  YAML::Node root;
  try {
    root = YAML::LoadFile(path);
  } catch (const YAML::BadFile&) {
    throw InputError(path, 0, "", "cannot open the config file");
  } catch (const YAML::Exception& e) {
    throw InputError(path, static_cast<std::size_t>(e.mark.line + 1), "", e.msg);
  }
  if (!root.IsMap()) throw InputError(path, 1, "", "expected a mapping of sections");
  const auto keys = NumericKeys();
  for (const auto& section : root) {
    const std::string s = section.first.as<std::string>();
    if (!section.second.IsMap())
      throw InputError(path, static_cast<std::size_t>(section.first.Mark().line + 1), s,
                       "expected a section of key: value pairs");
    for (const auto& kv : section.second) {
      const std::string key = s + "." + kv.first.as<std::string>();
      const std::size_t line = static_cast<std::size_t>(kv.first.Mark().line + 1);
      if (key == "gnss.use_velocity" || key == "compass.adaptive_field") {
        const bool b = As<bool>(kv.second, path, key);
        (key == "gnss.use_velocity" ? o->use_gnss_velocity : o->compass_gate.adaptive_field) = b;
        continue;
      }
      if (key == "compass.field_fit" || key == "compass.field_fit_skip_standing") {
        (key == "compass.field_fit" ? o->field_fit : o->field_fit_skip_standing) =
            As<bool>(kv.second, path, key);
        continue;
      }
      if (key == "step_length.model") {
        if (!ParseStepLengthModel(As<std::string>(kv.second, path, key), &o->step_length.kind))
          throw InputError(path, line, key, "expected linear or weinberg");
        continue;
      }
      auto it = keys.find(key);
      if (it == keys.end()) throw InputError(path, line, key, "unknown key");
      const double v = As<double>(kv.second, path, key);
      const std::string range = RangeProblem(key, v);
      if (!range.empty()) throw InputError(path, line, key, range);
      it->second(v, o);
    }
  }
}

void ApplyDeviceProfile(const std::string& path, NavigatorOptions* o, bool use_gyro_bias,
                        Eigen::Vector3d* gyro_scale) {
  std::ifstream in(path);
  if (!in) throw InputError(path, 0, "", "cannot open the device profile");
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(in);
  } catch (const nlohmann::json::exception& e) {  // parse_error, and out_of_range for a number like 1e999
    throw InputError(path, 0, "", std::string("not valid JSON: ") + e.what());
  }
  // Another JSON file given by mistake (the simulator's truth_device.json,
  // a map export) must not pass as a profile that calibrates nothing.
  if (!j.is_object()) throw InputError(path, 0, "", "not a device profile: expected a JSON object");
  if (j.contains("format") && j["format"] != "magmap-device-profile")
    throw InputError(path, 0, "format", "not a device profile (expected \"magmap-device-profile\")");
  static const char* kProfileKeys[] = {"hard_iron_uT", "soft_iron", "mag_alignment",
                                       "gyro_bias_radps", "mounting_offset_deg", "step_model"};
  const bool gyro_keys = j.contains("gyro") && j["gyro"].is_object() &&
                         (j["gyro"].contains("bias_radps") || j["gyro"].contains("scale"));
  if (!gyro_keys && std::none_of(std::begin(kProfileKeys), std::end(kProfileKeys),
                                 [&j](const char* k) { return j.contains(k) && !j[k].is_null(); }))
    throw InputError(path, 0, "",
                     "not a device profile: none of hard_iron_uT, soft_iron, mag_alignment, gyro, "
                     "gyro_bias_radps, mounting_offset_deg, step_model");
  if (j.contains("hard_iron_uT")) o->mag_hard_iron_uT = Vec3(j["hard_iron_uT"], path, "hard_iron_uT");
  if (j.contains("soft_iron")) {
    const auto& s = j["soft_iron"];
    if (!s.is_array() || s.size() != 3) throw InputError(path, 0, "soft_iron", "expected a 3x3 array");
    for (int r = 0; r < 3; ++r) o->mag_soft_iron.row(r) = Vec3(s[r], path, "soft_iron").transpose();
    if (std::abs(o->mag_soft_iron.determinant()) < 1e-6)
      throw InputError(path, 0, "soft_iron", "the soft-iron matrix is singular");
  }
  // A magnetometer calibration (calib/device_profile.cc writes hard_iron_uT
  // and soft_iron together, also for an offset-only model, whose S = I:
  // the hard iron is what biases a heading) tightens the compass-bias prior.
  o->mag_calibration_known = j.contains("hard_iron_uT") && j.contains("soft_iron");
  // The magnetometer-to-IMU alignment (calibrate --align-gyro):
  // mag_body = R S^-1 (mag_raw - h) = (S R^T)^-1 (mag_raw - h), so it folds
  // into the soft-iron matrix the navigator inverts.
  if (j.contains("mag_alignment") && j["mag_alignment"].is_object() &&
      j["mag_alignment"].contains("r_body_mag")) {
    const auto& r = j["mag_alignment"]["r_body_mag"];
    if (!r.is_array() || r.size() != 3)
      throw InputError(path, 0, "mag_alignment.r_body_mag", "expected a 3x3 array");
    Eigen::Matrix3d R;
    for (int i = 0; i < 3; ++i) R.row(i) = Vec3(r[i], path, "mag_alignment.r_body_mag").transpose();
    if ((R * R.transpose() - Eigen::Matrix3d::Identity()).norm() > 1e-6 || R.determinant() < 0.0)
      throw InputError(path, 0, "mag_alignment.r_body_mag", "not a rotation matrix");
    o->mag_soft_iron = o->mag_soft_iron * R.transpose();
  }
  const nlohmann::json* gyro = j.contains("gyro") ? &j["gyro"] : &j;
  Eigen::Vector3d bias = Eigen::Vector3d::Zero();
  if (gyro->contains("bias_radps")) bias = Vec3((*gyro)["bias_radps"], path, "gyro.bias_radps");
  if (j.contains("gyro_bias_radps")) bias = Vec3(j["gyro_bias_radps"], path, "gyro_bias_radps");
  if (use_gyro_bias) o->gyro_bias_body_radps = bias;
  if (gyro_scale != nullptr) {
    *gyro_scale = Eigen::Vector3d::Ones();
    if (gyro->contains("scale") && gyro->contains("scale_measured")) {
      const Eigen::Vector3d k = Vec3((*gyro)["scale"], path, "gyro.scale");
      const auto& measured = (*gyro)["scale_measured"];
      if (!measured.is_array() || measured.size() != 3)
        throw InputError(path, 0, "gyro.scale_measured", "expected 3 booleans");
      for (int axis = 0; axis < 3; ++axis) {
        if (!measured[axis].is_boolean())
          throw InputError(path, 0, "gyro.scale_measured", "expected 3 booleans");
        if (!measured[axis].get<bool>()) continue;
        if (!(k(axis) > 0.5 && k(axis) < 2.0))
          throw InputError(path, 0, "gyro.scale", "a scale factor outside 0.5-2");
        (*gyro_scale)(axis) = k(axis);
      }
    }
  }
  if (j.contains("mounting_offset_deg") && j["mounting_offset_deg"].is_number())
    o->mounting_offset_rad = DegToRad(j["mounting_offset_deg"].get<double>());
  if (j.contains("step_model") && j["step_model"].is_object()) {
    const auto& s = j["step_model"];
    if (s.contains("kind") && s["kind"].is_string() &&
        !ParseStepLengthModel(s["kind"].get<std::string>(), &o->step_length.kind))
      throw InputError(path, 0, "step_model.kind", "expected linear or weinberg");
    // `magmap calibrate` writes the linear model's coefficients under
    // "linear" (calib/device_profile.cc); flat keys are read as well. A
    // coefficient the calibration could not observe is null: the default
    // stays.
    const auto number = [&](const nlohmann::json& obj, const char* key, const std::string& field,
                            double* out) {
      if (!obj.contains(key) || obj[key].is_null()) return;
      if (!obj[key].is_number()) throw InputError(path, 0, field, "expected a number");
      *out = obj[key].get<double>();
    };
    const nlohmann::json& lin = s.contains("linear") && s["linear"].is_object() ? s["linear"] : s;
    const std::string pre = &lin == &s ? "step_model." : "step_model.linear.";
    number(lin, "a_m", pre + "a_m", &o->step_length.a_m);
    number(lin, "b_m_per_hz", pre + "b_m_per_hz", &o->step_length.b_m_per_hz);
    number(lin, "c_m_per_var", pre + "c_m_per_var", &o->step_length.c_m_per_var);
    number(s, "weinberg_k", "step_model.weinberg_k", &o->step_length.weinberg_k);
  }
}

void ApplyGyroScale(const Eigen::Vector3d& scale, SensorLog* log) {
  if (scale == Eigen::Vector3d::Ones()) return;
  for (Vec3Sample& g : log->gyro_radps) g.v = g.v.cwiseQuotient(scale);
}

}  // namespace magmap::cli
