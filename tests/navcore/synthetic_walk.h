// A compact synthetic walker for the navcore unit tests: a waist-mounted
// FLU unit (x forward, y left, z up) walking a polyline at a steady pace,
// with step-periodic vertical / antero-posterior / lateral accelerations,
// hip yaw swing at the stride rate, gyro bias and noise, a magnetometer in
// a uniform earth field (optionally disturbed over a stretch), and GNSS
// fixes. It is independent of the scenario simulator (tools/sim) on
// purpose: the unit tests of the filter must not share the simulator's
// assumptions.
#pragma once

#include <cmath>
#include <functional>
#include <random>
#include <vector>

#include <Eigen/Geometry>

#include "magmap/navcore/frames.h"
#include "magmap/navcore/motion_direction.h"
#include "magmap/navcore/sensor_log.h"

namespace magmap::test {

struct WalkSegment {
  double azimuth_deg;   // walking direction
  int steps;
  MotionDirection direction = MotionDirection::kForward;  // of the steps, body faces azimuth
  double turn_s = 1.0;  // time to turn into this segment's azimuth
  double pause_s = 0.0; // standing still before the segment
  double step_length_m = NAN;   // this segment's horizontal step length (NaN: WalkConfig's)
  double rise_per_step_m = 0.0; // stairs: the height each step climbs (negative: down)
};

struct WalkConfig {
  double rate_hz = 100.0;
  double step_hz = 1.8;
  double step_length_m = 0.72;
  double vertical_amp_mps2 = 2.5;
  double ap_amp_mps2 = 1.5;
  double lateral_sway_mps2 = 0.6;
  double swing_amp_deg = 3.0;
  double gyro_bias_dps = 0.0;      // vertical-axis bias
  double gyro_noise_dps = 0.05;    // per sample, white
  double acc_noise_mps2 = 0.05;
  double mag_noise_uT = 0.3;
  Eigen::Vector3d field_enu_uT = Eigen::Vector3d(1.2, 22.1, -42.6);  // Lausanne-like
  // A disturbance: the horizontal field is rotated by this angle while the
  // walker is between these distances along the path.
  double disturb_deg = 0.0;
  double disturb_from_m = 0.0, disturb_to_m = 0.0;
  // A position-dependent world field (ENU uT at east, north), overriding
  // field_enu_uT and the disturbance when set.
  std::function<Eigen::Vector3d(double, double)> field_at;
  double gnss_rate_hz = 1.0;
  double gnss_sigma_m = 0.0;       // 0: no GNSS
  double gnss_until_s = 1e9;
  double baro_rate_hz = 0.0;       // 0: no barometer
  double baro_noise_hPa = 0.0;     // per sample, white
  double lat0_deg = 46.5191, lon0_deg = 6.5668;
  double start_east_m = 0.0, start_north_m = 0.0;  // where the walk starts (ENU at lat0/lon0)
  unsigned seed = 1;
};

struct WalkTruth {
  std::vector<double> t_s, east_m, north_m, heading_rad;  // at the IMU rate
  std::vector<double> step_t_s;
  std::vector<MotionDirection> step_dir;
  double distance_m = 0.0;
};

// Positions use a flat-earth conversion to lat/lon for the GNSS fixes; the
// navigator converts back exactly with LocalEnu (the tiny mismatch over a
// few hundred metres is far below the GNSS noise used in the tests).
inline SensorLog SimulateWalk(const std::vector<WalkSegment>& segments, const WalkConfig& c,
                              WalkTruth* truth) {
  std::mt19937 rng(c.seed);
  std::normal_distribution<double> n01(0.0, 1.0);
  SensorLog log;
  log.format = "synthetic";
  log.axes = AxisConvention::kFlu;
  log.start_unix_s = 1780000000.0;  // 2026-05-28
  const double dt = 1.0 / c.rate_hz;
  const double T_step = 1.0 / c.step_hz;
  double t = 0.0, e = c.start_east_m, n = c.start_north_m, dist = 0.0, h = 0.0, next_baro = 0.0;
  double facing = DegToRad(segments.front().azimuth_deg);
  const double g = kStandardGravity_mps2;
  double next_gnss = 0.0;
  const double m_per_deg_lat = 111132.0;
  const double m_per_deg_lon = 111320.0 * std::cos(DegToRad(c.lat0_deg));
  double stride_phase_t = 0.0;  // time spent walking (drives the gait phase)

  const auto emit = [&](double yaw_rate, double swing_rate, double v_acc, double ap_acc,
                        double lat_acc, double move_az) {
    const double yaw = facing + DegToRad(c.swing_amp_deg) * std::sin(kPi * c.step_hz * stride_phase_t);
    // Body axes in ENU for a level FLU unit at azimuth `yaw`.
    Eigen::Matrix3d R_enu_body;
    R_enu_body.col(0) = Eigen::Vector3d(std::sin(yaw), std::cos(yaw), 0);
    R_enu_body.col(1) = Eigen::Vector3d(-std::cos(yaw), std::sin(yaw), 0);
    R_enu_body.col(2) = Eigen::Vector3d::UnitZ();
    // Specific force: gravity reaction + the gait pattern along the motion
    // direction (ap), its left normal (lateral) and up.
    const Eigen::Vector3d u_move(std::sin(move_az), std::cos(move_az), 0);
    const Eigen::Vector3d u_left(-std::cos(move_az), std::sin(move_az), 0);
    const Eigen::Vector3d f_enu = Eigen::Vector3d(0, 0, g + v_acc) + ap_acc * u_move + lat_acc * u_left;
    Eigen::Vector3d acc = R_enu_body.transpose() * f_enu;
    for (int k = 0; k < 3; ++k) acc(k) += c.acc_noise_mps2 * n01(rng);
    Eigen::Vector3d gyro(0, 0, -(yaw_rate + swing_rate));  // body z up; azimuth is clockwise
    gyro.z() += -DegToRad(c.gyro_bias_dps);
    for (int k = 0; k < 3; ++k) gyro(k) += DegToRad(c.gyro_noise_dps) * n01(rng);
    Eigen::Vector3d field = c.field_at ? c.field_at(e, n) : c.field_enu_uT;
    if (!c.field_at && c.disturb_deg != 0.0 && dist >= c.disturb_from_m && dist <= c.disturb_to_m) {
      // Rotating the horizontal field clockwise by +d raises the magnetic
      // north azimuth, so a compass that ignores it reads azimuth - d.
      field = Eigen::AngleAxisd(-DegToRad(c.disturb_deg), Eigen::Vector3d::UnitZ()) * field;
    }
    Eigen::Vector3d mag = R_enu_body.transpose() * field;
    for (int k = 0; k < 3; ++k) mag(k) += c.mag_noise_uT * n01(rng);
    log.acc_mps2.push_back({t, acc});
    log.gyro_radps.push_back({t, gyro});
    log.mag_uT.push_back({t, mag});
    if (truth) {
      truth->t_s.push_back(t);
      truth->east_m.push_back(e);
      truth->north_m.push_back(n);
      truth->heading_rad.push_back(WrapPi(facing));
    }
    if (c.gnss_sigma_m > 0.0 && t >= next_gnss && t <= c.gnss_until_s) {
      GnssFix fix;
      fix.t_s = t;
      fix.lat_deg = c.lat0_deg + (n + c.gnss_sigma_m * n01(rng)) / m_per_deg_lat;
      fix.lon_deg = c.lon0_deg + (e + c.gnss_sigma_m * n01(rng)) / m_per_deg_lon;
      fix.height_m = 400.0;
      // Reported as a phone reports it: the radius of 68 % confidence
      // (1.51 sigma for a circular Gaussian; NavigatorOptions::gnss_sigma_scale).
      fix.h_accuracy_m = 1.51 * c.gnss_sigma_m;
      log.gnss.push_back(fix);
      next_gnss += 1.0 / c.gnss_rate_hz;
    }
    if (c.baro_rate_hz > 0.0 && t >= next_baro) {
      // International standard atmosphere from 1000 hPa at the start.
      const double p = 1000.0 * std::pow(1.0 - h / 44330.77, 1.0 / 0.190263);
      log.pressure.push_back({t, p + c.baro_noise_hPa * n01(rng)});
      next_baro += 1.0 / c.baro_rate_hz;
    }
    t += dt;
  };

  for (const auto& seg : segments) {
    // Standing still.
    for (double s = 0.0; s < seg.pause_s; s += dt) emit(0, 0, 0, 0, 0, facing);
    // Turn in place (smoothly, raised cosine in rate).
    const double target = DegToRad(seg.azimuth_deg);
    const double dpsi = WrapPi(target - facing);
    if (std::abs(dpsi) > 1e-9) {
      const int nturn = std::max(1, static_cast<int>(seg.turn_s / dt));
      for (int k = 0; k < nturn; ++k) {
        const double rate = dpsi / seg.turn_s * (1.0 - std::cos(2.0 * kPi * (k + 0.5) / nturn));
        facing += rate * dt;
        emit(rate, 0, 0, 0, 0, facing);
      }
      facing = target;
    }
    const double move_az = facing + MotionDirectionOffset(seg.direction);
    const int nper = static_cast<int>(std::round(T_step / dt));
    for (int s = 0; s < seg.steps; ++s) {
      for (int k = 0; k < nper; ++k) {
        const double ph = 2.0 * kPi * k / nper;  // 0 at heel strike
        const double v = c.vertical_amp_mps2 * std::cos(ph);
        const double ap = -c.ap_amp_mps2 * std::cos(ph - 0.3);   // braking at contact
        const double lat = c.lateral_sway_mps2 * std::sin(kPi * c.step_hz * stride_phase_t);
        const double swing_rate = DegToRad(c.swing_amp_deg) * kPi * c.step_hz *
                                  std::cos(kPi * c.step_hz * stride_phase_t);
        if (k == 0 && truth) {
          truth->step_t_s.push_back(t);
          truth->step_dir.push_back(seg.direction);
        }
        const double ds = (std::isnan(seg.step_length_m) ? c.step_length_m : seg.step_length_m) / nper;
        h += seg.rise_per_step_m / nper;
        e += ds * std::sin(move_az);
        n += ds * std::cos(move_az);
        dist += ds;
        emit(0, swing_rate, v, ap, lat, move_az);
        stride_phase_t += dt;
      }
    }
  }
  // A short stand at the end so the last step is confirmed.
  for (double s = 0.0; s < 1.0; s += dt) emit(0, 0, 0, 0, 0, facing);
  if (truth) truth->distance_m = dist;
  return log;
}

}  // namespace magmap::test
