// The simulator's file writers (sim_output.h). Columns are documented in
// docs/formats.md, "Simulator truth files".
#include "magmap/sim/sim_output.h"

#include <cstdio>
#include <filesystem>
#include <iterator>

#include <Eigen/Geometry>
#include <fmt/format.h>

#include "magmap/navcore/errors.h"
#include "magmap/navcore/frames.h"
#include "magmap/navcore/log_io.h"

namespace magmap::sim {
namespace {

void WriteAtomic(const std::string& path, const fmt::memory_buffer& buf) {
  const std::string tmp = path + ".tmp";
  std::FILE* f = std::fopen(tmp.c_str(), "wb");
  if (!f) throw RuntimeError("cannot write " + tmp);
  const bool ok = std::fwrite(buf.data(), 1, buf.size(), f) == buf.size();
  if (std::fclose(f) != 0 || !ok) {
    std::remove(tmp.c_str());
    throw RuntimeError("write failed: " + tmp);
  }
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  if (ec) throw RuntimeError("cannot rename " + tmp + " to " + path + ": " + ec.message());
}

void WriteText(const std::string& path, const std::string& text) {
  fmt::memory_buffer b;
  b.append(text.data(), text.data() + text.size());
  WriteAtomic(path, b);
}

nlohmann::json Mat(const Eigen::Matrix3d& m) {
  nlohmann::json j = nlohmann::json::array();
  for (int i = 0; i < 3; ++i) j.push_back({m(i, 0), m(i, 1), m(i, 2)});
  return j;
}
nlohmann::json Vec(const Eigen::Vector3d& v) { return {v.x(), v.y(), v.z()}; }

nlohmann::json TriadJson(const TriadModel& m, double to_unit) {
  return {{"noise_std", m.noise_std * to_unit},
          {"bias_rw_per_sqrt_s", m.bias_rw * to_unit},
          {"turn_on_bias_std", m.bias_std * to_unit},
          {"quantum", m.quantum * to_unit},
          {"range", m.range * to_unit}};
}

double Rate(std::size_t n, double first, double last) {
  return n >= 2 && last > first ? (n - 1) / (last - first) : 0.0;
}

template <typename S>
nlohmann::json StreamJson(const std::vector<S>& v) {
  if (v.empty()) return {{"count", 0}, {"rate_hz", 0.0}, {"duration_s", 0.0}};
  return {{"count", v.size()},
          {"rate_hz", Rate(v.size(), v.front().t_s, v.back().t_s)},
          {"duration_s", v.back().t_s - v.front().t_s}};
}

}  // namespace

nlohmann::json DeviceTruthJson(const Scenario& sc, const RouteSimulation& sim) {
  const DeviceTruth& d = sim.device;
  const DeviceModel& m = sc.device;
  nlohmann::json j;
  j["device"] = m.name;
  j["axes"] = AxisConventionName(AxesOf(m.mount.type));
  j["mount"] = {{"type", m.mount.type == MountType::kWaist ? "waist" : "handheld"},
                {"yaw_deg", m.mount.yaw_deg},
                {"pitch_deg", m.mount.pitch_deg},
                {"roll_deg", m.mount.roll_deg},
                {"waist_height_m", m.mount.waist_height_m},
                {"lever_m", Vec(m.mount.lever_m)}};
  j["mag"] = {{"convention", "mag_raw = S * mag_true + h (+ drift + noise), body axes, uT"},
              {"soft_iron_S", Mat(d.mag_soft_iron)},
              {"hard_iron_h_uT", Vec(d.mag_hard_iron_uT)},
              {"drift_at_start_uT", Vec(d.mag_bias0_uT)},
              {"model", TriadJson(m.mag, 1.0)}};
  j["acc"] = {{"convention", "acc_meas = M * f_body + b (+ noise), m/s^2"},
              {"matrix_M", Mat(d.acc_matrix)},
              {"bias_at_start_mps2", Vec(d.acc_bias0_mps2)},
              {"model", TriadJson(m.acc, 1.0)}};
  j["gyro"] = {{"convention", "gyro_meas = M * (omega_body + R_body_enu * omega_earth) + b (+ noise), rad/s"},
               {"matrix_M", Mat(d.gyro_matrix)},
               {"bias_at_start_radps", Vec(d.gyro_bias0_radps)},
               {"model", TriadJson(m.gyro, 1.0)}};
  j["baro"] = {{"bias_at_start_hPa", d.baro_bias_hPa},
               {"noise_std_hPa", m.baro.noise_std_hPa},
               {"drift_hPa_sqrt_h", m.baro.drift_hPa_sqrt_h}};
  j["gnss"] = {{"enabled", m.has_gnss},
               {"rate_hz", m.gnss.rate_hz},
               {"sigma_h_m", m.gnss.sigma_h_m},
               {"sigma_v_m", m.gnss.sigma_v_m},
               {"tau_s", m.gnss.tau_s},
               {"multipath_rate_per_h", m.gnss.multipath_rate_per_h},
               {"multipath_sigma_m", m.gnss.multipath_sigma_m}};
  j["rates_hz"] = {{"acc", m.acc_rate_hz},
                   {"gyro", m.gyro_rate_hz},
                   {"mag", m.mag_rate_hz},
                   {"pressure", m.pressure_rate_hz}};
  j["gravity_mps2"] = sim.gravity_mps2;
  j["earth_rate_enu_radps"] = Vec(sim.earth_rate_enu_radps);
  j["origin"] = {{"lat_deg", sc.site.origin.lat_deg},
                 {"lon_deg", sc.site.origin.lon_deg},
                 {"height_m", sc.site.origin.height_m}};
  return j;
}

nlohmann::json WriteRouteOutput(const std::string& dir, const Scenario& sc,
                                const RouteSpec& route, const RouteSimulation& sim) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) throw RuntimeError("cannot create " + dir + ": " + ec.message());
  auto path = [&](const char* name) { return (std::filesystem::path(dir) / name).string(); };

  WriteMagmapCsv(sim.log, path(kLogCsvName));
  WriteIpinLog(sim.log, path(kLogIpinName));

  {
    fmt::memory_buffer b;
    fmt::format_to(std::back_inserter(b),
                   "t_s,east_m,north_m,up_m,lat_deg,lon_deg,height_m,qw,qx,qy,qz,"
                   "walk_azimuth_deg,facing_azimuth_deg,floor,speed_mps,walking,mode\n");
    for (const TruthRow& r : sim.truth) {
      const Eigen::Quaterniond q(r.pose.R_enu_body);
      const Eigen::Quaterniond qc = q.w() < 0.0 ? Eigen::Quaterniond(-q.coeffs()) : q;
      fmt::format_to(std::back_inserter(b),
                     "{:.6f},{:.5f},{:.5f},{:.5f},{:.9f},{:.9f},{:.5f},{:.9f},{:.9f},{:.9f},{:.9f},"
                     "{:.4f},{:.4f},{},{:.4f},{},{}\n",
                     r.t_s, r.pose.p_enu_m.x(), r.pose.p_enu_m.y(), r.pose.p_enu_m.z(),
                     r.geo.lat_deg, r.geo.lon_deg, r.geo.height_m, qc.w(), qc.x(), qc.y(), qc.z(),
                     RadToDeg(r.pose.walk_azimuth_rad), RadToDeg(r.pose.facing_azimuth_rad),
                     r.pose.floor, r.pose.speed_mps, r.pose.walking ? 1 : 0,
                     StepModeName(r.pose.mode));
    }
    WriteAtomic(path(kTruthTrajectoryName), b);
  }
  {
    fmt::memory_buffer b;
    fmt::format_to(std::back_inserter(b), "t_s,length_m,direction,azimuth_deg,foot,frequency_hz\n");
    for (const StepEvent& s : sim.steps)
      fmt::format_to(std::back_inserter(b), "{:.6f},{:.5f},{},{:.4f},{},{:.5f}\n", s.t_s,
                     s.length_m, StepModeName(s.mode), RadToDeg(s.azimuth_rad),
                     s.left_foot ? "left" : "right", s.frequency_hz);
    WriteAtomic(path(kTruthStepsName), b);
  }
  {
    fmt::memory_buffer b;
    fmt::format_to(std::back_inserter(b),
                   "t_s,east_m,north_m,up_m,F_E_uT,F_N_uT,F_U_uT,earth_E_uT,earth_N_uT,"
                   "earth_U_uT,deviation_deg\n");
    for (const FieldRow& f : sim.field) {
      const double dev = RadToDeg(WrapPi(std::atan2(f.field_enu_uT.x(), f.field_enu_uT.y()) -
                                         std::atan2(f.earth_enu_uT.x(), f.earth_enu_uT.y())));
      fmt::format_to(std::back_inserter(b),
                     "{:.6f},{:.5f},{:.5f},{:.5f},{:.5f},{:.5f},{:.5f},{:.5f},{:.5f},{:.5f},{:.4f}\n",
                     f.t_s, f.p_enu_m.x(), f.p_enu_m.y(), f.p_enu_m.z(), f.field_enu_uT.x(),
                     f.field_enu_uT.y(), f.field_enu_uT.z(), f.earth_enu_uT.x(),
                     f.earth_enu_uT.y(), f.earth_enu_uT.z(), dev);
    }
    WriteAtomic(path(kTruthFieldName), b);
  }
  {
    fmt::memory_buffer b;
    fmt::format_to(std::back_inserter(b), "label,t_s,east_m,north_m,up_m,lat_deg,lon_deg,floor\n");
    for (std::size_t i = 0; i < sim.checkpoints.size(); ++i) {
      const Checkpoint& c = sim.checkpoints[i];
      const ReferencePoint& r = sim.log.reference[i];
      fmt::format_to(std::back_inserter(b), "{},{:.6f},{:.5f},{:.5f},{:.5f},{:.9f},{:.9f},{}\n",
                     c.label, c.t_s, c.p_enu_m.x(), c.p_enu_m.y(), c.p_enu_m.z(), r.lat_deg,
                     r.lon_deg, c.floor);
    }
    WriteAtomic(path(kTruthCheckpointsName), b);
  }
  {
    fmt::memory_buffer b;
    fmt::format_to(std::back_inserter(b),
                   "t_s,acc_bias_x_mps2,acc_bias_y_mps2,acc_bias_z_mps2,gyro_bias_x_radps,"
                   "gyro_bias_y_radps,gyro_bias_z_radps,mag_bias_x_uT,mag_bias_y_uT,mag_bias_z_uT,"
                   "baro_bias_hPa,gnss_error_E_m,gnss_error_N_m,gnss_error_U_m\n");
    for (const BiasRow& r : sim.biases)
      fmt::format_to(std::back_inserter(b),
                     "{:.3f},{:.7f},{:.7f},{:.7f},{:.9f},{:.9f},{:.9f},{:.5f},{:.5f},{:.5f},{:.5f},"
                     "{:.4f},{:.4f},{:.4f}\n",
                     r.t_s, r.acc_bias_mps2.x(), r.acc_bias_mps2.y(), r.acc_bias_mps2.z(),
                     r.gyro_bias_radps.x(), r.gyro_bias_radps.y(), r.gyro_bias_radps.z(),
                     r.mag_bias_uT.x(), r.mag_bias_uT.y(), r.mag_bias_uT.z(), r.baro_bias_hPa,
                     r.gnss_error_enu_m.x(), r.gnss_error_enu_m.y(), r.gnss_error_enu_m.z());
    WriteAtomic(path(kTruthBiasName), b);
  }
  WriteText(path(kTruthDeviceName), DeviceTruthJson(sc, sim).dump(2) + "\n");

  nlohmann::json j;
  j["route"] = route.name;
  j["type"] = route.type == RouteType::kWalk ? "walk" : "rotations";
  j["dir"] = dir;
  j["duration_s"] = sim.duration_s;
  j["start_unix_s"] = sim.log.start_unix_s;
  j["sensors"] = {{"acc", StreamJson(sim.log.acc_mps2)},
                  {"gyro", StreamJson(sim.log.gyro_radps)},
                  {"mag", StreamJson(sim.log.mag_uT)},
                  {"pressure", StreamJson(sim.log.pressure)},
                  {"gnss", StreamJson(sim.log.gnss)},
                  {"reference", {{"count", sim.log.reference.size()}}}};
  j["steps"] = sim.steps.size();
  j["checkpoints"] = sim.checkpoints.size();
  j["files"] = {kLogCsvName,          kLogIpinName,          kTruthTrajectoryName,
                kTruthStepsName,      kTruthFieldName,       kTruthCheckpointsName,
                kTruthBiasName,       kTruthDeviceName};
  return j;
}

void WriteTruthGrid(const std::string& dir, const std::vector<FloorGrid>& grids) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) throw RuntimeError("cannot create " + dir + ": " + ec.message());
  for (const FloorGrid& g : grids) {
    fmt::memory_buffer b;
    fmt::format_to(std::back_inserter(b), "east_m,north_m,F_E_uT,F_N_uT,F_U_uT,deviation_deg\n");
    for (const GridNode& n : g.nodes)
      fmt::format_to(std::back_inserter(b), "{:.3f},{:.3f},{:.5f},{:.5f},{:.5f},{:.4f}\n",
                     n.east_m, n.north_m, n.field_enu_uT.x(), n.field_enu_uT.y(),
                     n.field_enu_uT.z(), n.deviation_deg);
    WriteAtomic((std::filesystem::path(dir) / fmt::format("floor_{}.csv", g.floor)).string(), b);
  }
}

}  // namespace magmap::sim
