// A small synthetic survey with known truth, for the mapper tests: a field
// of a few dipoles below the walking plane on top of a uniform earth field,
// a lawnmower walk with rounded turns, a level hand-held device (Android
// axes, screen up: x right, y forward, z up) whose gyro has a constant
// vertical bias, and a magnetometer
//   m_body = S R_body_enu F(p) + h + noise        (DESIGN.md, the physics)
// with the reference trajectory (truth) at 10 Hz. Deterministic (seeded).
#pragma once

#include <cmath>
#include <random>
#include <vector>

#include <Eigen/Core>

#include "magmap/navcore/frames.h"
#include "magmap/navcore/sensor_log.h"

namespace magmap::test {

struct SynthDipole {
  Eigen::Vector3d p_enu_m;
  Eigen::Vector3d moment_Am2;
};

// A vertical line current through the walking plane (a power riser),
// upward positive.
struct SynthCurrent {
  Eigen::Vector2d p_en_m;
  double current_A = 0.0;
};

struct SynthOptions {
  Eigen::Vector3d earth_enu_uT = Eigen::Vector3d(1.2, 22.0, -42.6);
  std::vector<SynthDipole> dipoles = {
      {{5.0, 3.0, -1.2}, {40.0, -30.0, -80.0}},
      {{13.0, 6.5, -1.5}, {-60.0, 20.0, -100.0}},
      {{9.0, 1.0, -1.4}, {30.0, 50.0, 60.0}},
      {{17.5, 3.5, -1.3}, {20.0, -50.0, -40.0}}};
  std::vector<SynthCurrent> currents;
  double lane_length_m = 20.0;
  double lane_spacing_m = 1.0;
  int lanes = 8;
  double speed_mps = 1.0;
  double rate_hz = 50.0;
  double gyro_bias_z_radps = 0.004;  // ~0.23 deg/s
  double gyro_noise_radps = 0.002;
  double mag_noise_uT = 0.3;
  Eigen::Vector3d hard_iron_uT = Eigen::Vector3d(10.0, -20.0, 30.0);
  Eigen::Matrix3d soft_iron = Eigen::Matrix3d::Identity();
  unsigned seed = 7;
  // Outliers: bursts of `burst_s` seconds with a constant offset of
  // `outlier_uT` (random direction), covering `outlier_fraction` of the time.
  double outlier_fraction = 0.0;
  double outlier_uT = 30.0;
  double burst_s = 1.0;
};

// The field (uT, ENU) of a point dipole: B = mu0/(4 pi) (3 (m.r^) r^ - m) / r^3,
// mu0/(4 pi) = 1e-7 T m/A = 0.1 uT m^3/(A m^2); of an infinite vertical
// line current (Biot-Savart): B = mu0 I / (2 pi r) around it, counter-
// clockwise seen from above for an upward I, mu0 / (2 pi) = 0.2 uT m/A.
inline Eigen::Vector3d SynthField(const SynthOptions& o, const Eigen::Vector3d& p) {
  Eigen::Vector3d f = o.earth_enu_uT;
  for (const SynthDipole& d : o.dipoles) {
    const Eigen::Vector3d r = p - d.p_enu_m;
    const double n = r.norm();
    const Eigen::Vector3d u = r / n;
    f += 0.1 * (3.0 * d.moment_Am2.dot(u) * u - d.moment_Am2) / (n * n * n);
  }
  for (const SynthCurrent& c : o.currents) {
    const Eigen::Vector2d r = p.head<2>() - c.p_en_m;
    const double r2 = r.squaredNorm();
    f.head<2>() += 0.2 * c.current_A * Eigen::Vector2d(-r.y(), r.x()) / r2;
  }
  return f;
}

struct SynthSurvey {
  SensorLog log;
  std::vector<Eigen::Vector2d> path;  // truth positions at the magnetometer times
  double duration_s = 0.0;
  std::vector<double> burst_start_s;  // the outlier bursts, each SynthOptions::burst_s long
  std::vector<Eigen::Vector3d> burst_offset_body_uT;  // and their offsets
};

// The walk: lanes along east from (0, 0), `lane_spacing_m` apart to the
// north, joined by half circles. Returns position and azimuth at time t.
inline void SynthWalk(const SynthOptions& o, double t, Eigen::Vector2d* p, double* azimuth) {
  const double r = 0.5 * o.lane_spacing_m;
  const double turn = kPi * r;
  const double leg = o.lane_length_m + turn;
  double s = t * o.speed_mps;
  const int k = std::min(static_cast<int>(s / leg), o.lanes - 1);
  s -= k * leg;
  const bool east = k % 2 == 0;
  const double y0 = k * o.lane_spacing_m;
  if (s <= o.lane_length_m || k == o.lanes - 1) {
    const double x = east ? s : o.lane_length_m - s;
    *p = {x, y0};
    *azimuth = east ? kPi / 2 : -kPi / 2;
    return;
  }
  const double a = (s - o.lane_length_m) / r;  // angle turned
  const double cx = east ? o.lane_length_m : 0.0;
  const double cy = y0 + r;
  if (east) {
    *p = {cx + r * std::sin(a), cy - r * std::cos(a)};
    *azimuth = kPi / 2 - a;
  } else {
    *p = {cx - r * std::sin(a), cy - r * std::cos(a)};
    *azimuth = -kPi / 2 + a;
  }
}

inline SynthSurvey MakeSynthSurvey(const SynthOptions& o) {
  SynthSurvey out;
  SensorLog& log = out.log;
  log.source_path = "synthetic";
  log.format = "csv";
  log.axes = AxisConvention::kAndroid;
  log.start_unix_s = 1780304400.0;
  const double r = 0.5 * o.lane_spacing_m;
  out.duration_s = ((o.lanes - 1) * (o.lane_length_m + kPi * r) + o.lane_length_m) / o.speed_mps;
  std::mt19937 rng(o.seed);
  std::normal_distribution<double> n01(0.0, 1.0);
  const double dt = 1.0 / o.rate_hz;
  const int n = static_cast<int>(out.duration_s / dt);
  // Outlier bursts, placed at random, not overlapping the first 5 s.
  std::vector<std::pair<double, Eigen::Vector3d>> bursts;
  if (o.outlier_fraction > 0.0) {
    const int count = static_cast<int>(std::round(o.outlier_fraction * out.duration_s / o.burst_s));
    std::uniform_real_distribution<double> ut(5.0, out.duration_s - o.burst_s);
    for (int b = 0; b < count; ++b) {
      Eigen::Vector3d dir(n01(rng), n01(rng), n01(rng));
      bursts.push_back({ut(rng), o.outlier_uT * dir.normalized()});
      out.burst_start_s.push_back(bursts.back().first);
      out.burst_offset_body_uT.push_back(bursts.back().second);
    }
  }
  double prev_az = 0.0;
  for (int k = 0; k < n; ++k) {
    const double t = k * dt;
    Eigen::Vector2d p;
    double az = 0.0;
    SynthWalk(o, t, &p, &az);
    if (k == 0) prev_az = az;
    // Body rate about up (counter-clockwise positive) = -d(azimuth)/dt.
    const double rate = -WrapPi(az - prev_az) / dt;
    prev_az = az;
    // R_enu_body of a level device: body y along the azimuth, x to its right.
    Eigen::Matrix3d R;
    R << std::cos(az), std::sin(az), 0.0, -std::sin(az), std::cos(az), 0.0, 0.0, 0.0, 1.0;
    const Eigen::Vector3d field = SynthField(o, Eigen::Vector3d(p.x(), p.y(), 0.0));
    Eigen::Vector3d m = o.soft_iron * (R.transpose() * field) + o.hard_iron_uT;
    for (int a = 0; a < 3; ++a) m[a] += o.mag_noise_uT * n01(rng);
    for (const auto& [tb, off] : bursts)
      if (t >= tb && t < tb + o.burst_s) m += off;
    // The specific force of the walk: R^T (a + g up), a the path's own
    // acceleration (the centripetal one in the turns; a second difference
    // over +-50 ms).
    const double h = 0.05;
    Eigen::Vector2d p_prev, p_next;
    double az_unused = 0.0;
    SynthWalk(o, std::max(0.0, t - h), &p_prev, &az_unused);
    SynthWalk(o, t + h, &p_next, &az_unused);
    const Eigen::Vector2d a_en = t >= h ? Eigen::Vector2d((p_next - 2.0 * p + p_prev) / (h * h))
                                        : Eigen::Vector2d::Zero();
    const Eigen::Vector3d f_enu(a_en.x(), a_en.y(), kStandardGravity_mps2);
    Vec3Sample acc{t, R.transpose() * f_enu +
                          Eigen::Vector3d(0.02 * n01(rng), 0.02 * n01(rng), 0.02 * n01(rng))};
    Vec3Sample gyro{t, Eigen::Vector3d(o.gyro_noise_radps * n01(rng),
                                       o.gyro_noise_radps * n01(rng),
                                       rate + o.gyro_bias_z_radps + o.gyro_noise_radps * n01(rng))};
    log.acc_mps2.push_back(acc);
    log.gyro_radps.push_back(gyro);
    log.mag_uT.push_back({t, m});
    out.path.push_back(p);
    if (k % static_cast<int>(o.rate_hz / 10.0) == 0) {
      ReferencePoint rp;
      rp.t_s = t;
      rp.has_local = true;
      rp.east_m = p.x();
      rp.north_m = p.y();
      log.reference.push_back(rp);
    }
  }
  return out;
}

}  // namespace magmap::test
