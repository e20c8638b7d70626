// Device profile JSON (layout in device_profile.h).
#include "magmap/calib/device_profile.h"

#include <cstdio>
#include <fstream>
#include <sstream>

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <nlohmann/json.hpp>

#include "magmap/navcore/errors.h"
#include "magmap/navcore/frames.h"

namespace magmap {
namespace {

using nlohmann::json;

constexpr const char* kFormat = "magmap-device-profile";
constexpr int kVersion = 1;
constexpr const char* kConvention =
    "mag_raw = S * mag_true + h; mag = S^-1 * (mag_raw - h); h = hard_iron_uT, S = soft_iron; "
    "with mag_alignment: mag_body = R_body_mag * S^-1 * (mag_raw - h)";

json Num(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }

json Vec(const Eigen::Vector3d& v) { return json::array({Num(v.x()), Num(v.y()), Num(v.z())}); }

json Mat(const Eigen::Matrix3d& m) {
  json rows = json::array();
  for (int r = 0; r < 3; ++r) rows.push_back(json::array({m(r, 0), m(r, 1), m(r, 2)}));
  return rows;
}

// Readers that name the field in their errors.
struct Reader {
  const std::string& source;

  [[noreturn]] void Fail(const std::string& field, const std::string& msg) const {
    throw InputError(source, 0, field, msg);
  }
  double Number(const json& j, const std::string& key, const std::string& path) const {
    if (!j.contains(key) || j.at(key).is_null()) return NAN;
    if (!j.at(key).is_number()) Fail(path + key, "must be a number or null");
    return j.at(key).get<double>();
  }
  Eigen::Vector3d Vector(const json& j, const std::string& key, const std::string& path) const {
    if (!j.contains(key) || !j.at(key).is_array() || j.at(key).size() != 3)
      Fail(path + key, "must be an array of 3 numbers");
    Eigen::Vector3d v;
    for (int i = 0; i < 3; ++i) {
      const json& e = j.at(key)[i];
      if (e.is_null()) {
        v(i) = NAN;
      } else if (e.is_number()) {
        v(i) = e.get<double>();
      } else {
        Fail(path + key, "must hold numbers");
      }
    }
    return v;
  }
  std::string Text(const json& j, const std::string& key) const {
    if (!j.contains(key) || j.at(key).is_null()) return "";
    if (!j.at(key).is_string()) Fail(key, "must be a string");
    return j.at(key).get<std::string>();
  }
};

}  // namespace

std::string DeviceProfileToJson(const DeviceProfile& p) {
  json j;
  j["format"] = kFormat;
  j["version"] = kVersion;
  j["device"] = p.device;
  j["date"] = p.date;
  j["axes"] = p.axes;
  j["source_log"] = p.source_log;
  j["convention"] = kConvention;
  if (p.has_mag) {
    j["mag_model"] = MagModelName(p.mag.model);
    j["hard_iron_uT"] = Vec(p.mag.hard_iron_uT);
    j["soft_iron"] = Mat(p.mag.soft_iron);
    j["field_uT"] = Num(p.field_uT);
    j["field_source"] = p.field_from_wmm ? "wmm" : "estimated";
    j["residual_rms_uT"] = Num(p.residual_rms_uT);
    j["coverage_pct"] = Num(p.coverage_pct);
    if (p.mag.aligned) {
      const Eigen::AngleAxisd aa(p.mag.r_body_mag);
      j["mag_alignment"] = {{"r_body_mag", Mat(p.mag.r_body_mag)},
                            {"rotation_vector_deg", Vec(RadToDeg(aa.angle()) * aa.axis())},
                            {"angle_deg", RadToDeg(aa.angle())}};
    } else {
      j["mag_alignment"] = nullptr;
    }
  } else {
    j["mag_model"] = nullptr;
    j["mag_alignment"] = nullptr;
  }
  if (p.has_swing) {
    j["compass_swing"] = {{"a_deg", RadToDeg(p.swing.a_rad)}, {"b_deg", RadToDeg(p.swing.b_rad)},
                          {"c_deg", RadToDeg(p.swing.c_rad)}, {"d_deg", RadToDeg(p.swing.d_rad)},
                          {"e_deg", RadToDeg(p.swing.e_rad)}};
  } else {
    j["compass_swing"] = nullptr;
  }
  if (p.has_gyro) {
    j["gyro"] = {{"bias_radps", Vec(p.gyro.bias_radps)},
                 {"scale", Vec(p.gyro.scale)},
                 {"scale_measured", json::array({p.gyro.scale_measured[0],
                                                 p.gyro.scale_measured[1],
                                                 p.gyro.scale_measured[2]})},
                 {"temperature_C", Num(p.gyro.temperature_C)}};
  } else {
    j["gyro"] = nullptr;
  }
  if (p.has_step) {
    j["step_model"] = {{"linear",
                        {{"a_m", Num(p.step_linear.a_m)},
                         {"b_m_per_hz", Num(p.step_linear.b_m_per_hz)},
                         {"c_m_per_var", Num(p.step_linear.c_m_per_var)},
                         {"slope_observed", p.step_slope_observed}}},
                       {"weinberg_k", Num(p.weinberg_k)}};
  } else {
    j["step_model"] = nullptr;
  }
  json gates = json::array();
  for (const Gate& g : p.gates) {
    gates.push_back({{"name", g.name},
                     {"value", Num(g.value)},
                     {"limit", Num(g.limit)},
                     {"unit", g.unit},
                     {"comparison", g.upper ? "<=" : ">="},
                     {"passed", g.passed},
                     {"advice", g.advice}});
  }
  j["gates"] = gates;
  j["passed"] = p.passed;
  j["notes"] = p.notes;
  return j.dump(2) + "\n";
}

DeviceProfile DeviceProfileFromJson(const std::string& text, const std::string& source) {
  const Reader rd{source};
  json j;
  try {
    j = json::parse(text);
  } catch (const json::exception& e) {  // parse_error, and out_of_range for a number like 1e999
    rd.Fail("", std::string("not valid JSON: ") + e.what());
  }
  if (!j.is_object() || rd.Text(j, "format") != kFormat)
    rd.Fail("format", std::string("not a device profile (expected format \"") + kFormat + "\")");
  if (!j.contains("version") || !j.at("version").is_number_integer() ||
      j.at("version").get<int>() != kVersion)
    rd.Fail("version", "unsupported profile version (this magmap reads version 1)");
  DeviceProfile p;
  p.device = rd.Text(j, "device");
  p.date = rd.Text(j, "date");
  p.axes = rd.Text(j, "axes");
  p.source_log = rd.Text(j, "source_log");
  if (j.contains("mag_model") && !j.at("mag_model").is_null()) {
    p.has_mag = true;
    if (!ParseMagModel(rd.Text(j, "mag_model"), &p.mag.model))
      rd.Fail("mag_model", "must be offset, diagonal or full");
    p.mag.hard_iron_uT = rd.Vector(j, "hard_iron_uT", "");
    if (!j.contains("soft_iron") || !j.at("soft_iron").is_array() || j.at("soft_iron").size() != 3)
      rd.Fail("soft_iron", "must be 3 rows of 3 numbers");
    for (int r = 0; r < 3; ++r) {
      const json& row = j.at("soft_iron")[r];
      if (!row.is_array() || row.size() != 3) rd.Fail("soft_iron", "must be 3 rows of 3 numbers");
      for (int c = 0; c < 3; ++c) {
        if (!row[c].is_number()) rd.Fail("soft_iron", "must be 3 rows of 3 numbers");
        p.mag.soft_iron(r, c) = row[c].get<double>();
      }
    }
    const Eigen::Matrix3d& s = p.mag.soft_iron;
    if ((s - s.transpose()).norm() > 1e-9 * s.norm())
      rd.Fail("soft_iron", "must be symmetric (S of mag_raw = S mag_true + h)");
    // Positive definite, and a gain no magnetometer has outside 1e-3..1e3
    // (a diagonal of 1e-300 had passed here and ruined the surveys solved
    // with it; navigate refused the same file as singular).
    const Eigen::Vector3d ev = Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(s).eigenvalues();
    if (!(ev.minCoeff() > 0.0)) rd.Fail("soft_iron", "must be positive definite");
    if (!(ev.minCoeff() >= 1e-3 && ev.maxCoeff() <= 1e3))
      rd.Fail("soft_iron", "its gains must lie within 1e-3 .. 1e3");
    if (!(p.mag.hard_iron_uT.allFinite() && p.mag.hard_iron_uT.cwiseAbs().maxCoeff() <= 1e4))
      rd.Fail("hard_iron_uT", "must be finite, within +-10000 uT");
    p.field_uT = rd.Number(j, "field_uT", "");
    p.field_from_wmm = rd.Text(j, "field_source") == "wmm";
    p.residual_rms_uT = rd.Number(j, "residual_rms_uT", "");
    p.coverage_pct = rd.Number(j, "coverage_pct", "");
    if (j.contains("mag_alignment") && !j.at("mag_alignment").is_null()) {
      const json& a = j.at("mag_alignment");
      if (!a.is_object() || !a.contains("r_body_mag") || !a.at("r_body_mag").is_array() ||
          a.at("r_body_mag").size() != 3)
        rd.Fail("mag_alignment.r_body_mag", "must be 3 rows of 3 numbers");
      Eigen::Matrix3d r;
      for (int i = 0; i < 3; ++i) {
        const json& row = a.at("r_body_mag")[i];
        if (!row.is_array() || row.size() != 3)
          rd.Fail("mag_alignment.r_body_mag", "must be 3 rows of 3 numbers");
        for (int c = 0; c < 3; ++c) {
          if (!row[c].is_number()) rd.Fail("mag_alignment.r_body_mag", "must be 3 rows of 3 numbers");
          r(i, c) = row[c].get<double>();
        }
      }
      // A rotation: R^T R = I and det R = +1 (to the 1e-6 a JSON round trip keeps).
      if ((r.transpose() * r - Eigen::Matrix3d::Identity()).norm() > 1e-6 ||
          !(r.determinant() > 0.0))
        rd.Fail("mag_alignment.r_body_mag", "must be a rotation matrix");
      p.mag.r_body_mag = r;
      p.mag.aligned = true;
    }
  }
  if (j.contains("compass_swing") && !j.at("compass_swing").is_null()) {
    const json& c = j.at("compass_swing");
    p.has_swing = true;
    p.swing.a_rad = DegToRad(rd.Number(c, "a_deg", "compass_swing."));
    p.swing.b_rad = DegToRad(rd.Number(c, "b_deg", "compass_swing."));
    p.swing.c_rad = DegToRad(rd.Number(c, "c_deg", "compass_swing."));
    p.swing.d_rad = DegToRad(rd.Number(c, "d_deg", "compass_swing."));
    p.swing.e_rad = DegToRad(rd.Number(c, "e_deg", "compass_swing."));
  }
  if (j.contains("gyro") && !j.at("gyro").is_null()) {
    const json& g = j.at("gyro");
    p.has_gyro = true;
    p.gyro.bias_radps = rd.Vector(g, "bias_radps", "gyro.");
    p.gyro.scale = rd.Vector(g, "scale", "gyro.");
    if (g.contains("scale_measured") && g.at("scale_measured").is_array() &&
        g.at("scale_measured").size() == 3) {
      for (int i = 0; i < 3; ++i) p.gyro.scale_measured[i] = g.at("scale_measured")[i].get<bool>();
    }
    p.gyro.temperature_C = rd.Number(g, "temperature_C", "gyro.");
  }
  if (j.contains("step_model") && !j.at("step_model").is_null()) {
    const json& s = j.at("step_model");
    p.has_step = true;
    if (s.contains("linear") && s.at("linear").is_object()) {
      const json& l = s.at("linear");
      p.step_linear.kind = StepLengthModelKind::kLinear;
      p.step_linear.a_m = rd.Number(l, "a_m", "step_model.linear.");
      p.step_linear.b_m_per_hz = rd.Number(l, "b_m_per_hz", "step_model.linear.");
      const double c = rd.Number(l, "c_m_per_var", "step_model.linear.");
      p.step_linear.c_m_per_var = std::isfinite(c) ? c : 0.0;
      p.step_slope_observed = l.value("slope_observed", false);
    }
    p.weinberg_k = rd.Number(s, "weinberg_k", "step_model.");
  }
  if (j.contains("gates") && j.at("gates").is_array()) {
    for (const json& g : j.at("gates")) {
      Gate gate;
      gate.name = rd.Text(g, "name");
      gate.value = rd.Number(g, "value", "gates.");
      gate.limit = rd.Number(g, "limit", "gates.");
      gate.unit = rd.Text(g, "unit");
      gate.upper = rd.Text(g, "comparison") != ">=";
      gate.passed = g.value("passed", false);
      gate.advice = rd.Text(g, "advice");
      p.gates.push_back(gate);
    }
  }
  p.passed = j.value("passed", false);
  if (j.contains("notes") && j.at("notes").is_array()) {
    for (const json& n : j.at("notes"))
      if (n.is_string()) p.notes.push_back(n.get<std::string>());
  }
  return p;
}

void SaveDeviceProfile(const DeviceProfile& profile, const std::string& path) {
  const std::string tmp = path + ".tmp";
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) throw RuntimeError("cannot write the device profile " + tmp);
    out << DeviceProfileToJson(profile);
    out.flush();
    if (!out) throw RuntimeError("cannot write the device profile " + tmp);
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0) {
    std::remove(tmp.c_str());
    throw RuntimeError("cannot rename " + tmp + " to " + path);
  }
}

DeviceProfile LoadDeviceProfile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path, 0, "", "cannot open the device profile");
  std::ostringstream text;
  text << in.rdbuf();
  return DeviceProfileFromJson(text.str(), path);
}

}  // namespace magmap
