// Synthetic truth for the calibration tests: orientations, the field a
// distorted magnetometer sees, gyro and accelerometer samples of a device
// turned through a known motion. Everything from fixed seeds.
//
// Model (calib/mag_calibration.h): mag_raw = S R_body_enu F_enu + h + noise;
// gyro = omega_body + bias + noise; acc = R_body_enu (0, 0, g) + noise (the
// specific force of a device at rest, ENU up).
#pragma once

#include <cmath>
#include <random>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "magmap/calib/mag_calibration.h"
#include "magmap/navcore/frames.h"
#include "magmap/navcore/sensor_log.h"

namespace magmap::test {

// The field at Lausanne in 2026 (WMM2025, uT, ENU): |F| = 47.7 uT, I = 63 deg.
inline Eigen::Vector3d LausanneFieldEnu_uT() { return Eigen::Vector3d(0.45, 21.6, -42.5); }

// A soft iron with cross-coupling, condition ~1.1, and a phone-like offset.
inline MagCalibration TypicalDistortion() {
  MagCalibration c;
  c.hard_iron_uT = Eigen::Vector3d(35.0, -22.0, 120.0);
  c.soft_iron << 1.04, 0.03, -0.02,  //
      0.03, 0.97, 0.015,             //
      -0.02, 0.015, 1.01;
  return c;
}

// Uniformly distributed random rotations R_body_enu.
inline std::vector<Eigen::Matrix3d> RandomRotations(int n, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> g(0.0, 1.0);
  std::vector<Eigen::Matrix3d> out;
  out.reserve(n);
  for (int i = 0; i < n; ++i) {
    Eigen::Quaterniond q(g(rng), g(rng), g(rng), g(rng));
    q.normalize();
    out.push_back(q.toRotationMatrix());
  }
  return out;
}

// Rotations of a level device turned about the vertical only, headings
// spread over [0, 2 pi): R_body_enu = Rz(heading)^T-like, no tilt.
inline std::vector<Eigen::Matrix3d> FlatRotations(int n, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 2.0 * kPi);
  std::vector<Eigen::Matrix3d> out;
  for (int i = 0; i < n; ++i)
    out.push_back(Eigen::AngleAxisd(u(rng), Eigen::Vector3d::UnitZ()).toRotationMatrix());
  return out;
}

// Raw magnetometer samples for rotations R_body_enu under a distortion.
inline std::vector<Eigen::Vector3d> DistortedField(const std::vector<Eigen::Matrix3d>& r_body_enu,
                                                   const Eigen::Vector3d& field_enu_uT,
                                                   const MagCalibration& distortion,
                                                   double noise_uT, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> g(0.0, noise_uT);
  std::vector<Eigen::Vector3d> out;
  out.reserve(r_body_enu.size());
  for (const auto& r : r_body_enu) {
    const Eigen::Vector3d noise(g(rng), g(rng), g(rng));
    out.push_back(distortion.Distort(r * field_enu_uT) + noise);
  }
  return out;
}

// A device for SimulateLog: its distortions and noise levels.
struct SynthDevice {
  MagCalibration distortion = TypicalDistortion();
  Eigen::Vector3d gyro_bias_radps = Eigen::Vector3d(0.012, -0.007, 0.004);
  Eigen::Vector3d gyro_scale = Eigen::Vector3d::Ones();
  double mag_noise_uT = 0.3;
  double gyro_noise_radps = 0.002;
  double acc_noise_mps2 = 0.02;
  Eigen::Vector3d field_enu_uT = LausanneFieldEnu_uT();
};

// A piece of motion: constant body angular rate for a duration (zero: still).
struct MotionSegment {
  double duration_s = 1.0;
  Eigen::Vector3d omega_body_radps = Eigen::Vector3d::Zero();
};

// Simulates acc, gyro and mag at rate_hz (mag at rate_hz / 2) for a motion
// starting from R_enu_body0; FLU body axes (z up when level).
inline SensorLog SimulateLog(const std::vector<MotionSegment>& motion,
                             const Eigen::Matrix3d& r_enu_body0, const SynthDevice& dev,
                             double rate_hz, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> g(0.0, 1.0);
  auto noise = [&](double s) { return Eigen::Vector3d(s * g(rng), s * g(rng), s * g(rng)); };
  SensorLog log;
  log.format = "synthetic";
  log.device = "synthetic unit";
  log.axes = AxisConvention::kFlu;
  Eigen::Matrix3d r = r_enu_body0;
  const double dt = 1.0 / rate_hz;
  double t = 0.0;
  long k = 0;
  for (const auto& seg : motion) {
    const long n = std::lround(seg.duration_s * rate_hz);
    for (long i = 0; i < n; ++i, ++k) {
      const Eigen::Matrix3d r_body_enu = r.transpose();
      log.acc_mps2.push_back(
          {t, r_body_enu * Eigen::Vector3d(0, 0, kStandardGravity_mps2) + noise(dev.acc_noise_mps2)});
      log.gyro_radps.push_back({t, dev.gyro_scale.cwiseProduct(seg.omega_body_radps) +
                                       dev.gyro_bias_radps + noise(dev.gyro_noise_radps)});
      if (k % 2 == 0) {
        log.mag_uT.push_back(
            {t, dev.distortion.Distort(r_body_enu * dev.field_enu_uT) + noise(dev.mag_noise_uT)});
      }
      const double angle = seg.omega_body_radps.norm() * dt;
      if (angle > 0.0) {
        r = r * Eigen::AngleAxisd(angle, seg.omega_body_radps.normalized()).toRotationMatrix();
      }
      t += dt;
    }
  }
  return log;
}

// A calibration dance: still, then 1-s pieces of random rotation (about
// 1.5 rad/s), then still again.
inline std::vector<MotionSegment> DanceMotion(int pieces, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> g(0.0, 1.0);
  std::vector<MotionSegment> m{{3.0, Eigen::Vector3d::Zero()}};
  for (int i = 0; i < pieces; ++i) m.push_back({1.0, 1.5 * Eigen::Vector3d(g(rng), g(rng), g(rng))});
  m.push_back({3.0, Eigen::Vector3d::Zero()});
  return m;
}

// Relative Frobenius error |A - B| / |B|.
inline double RelativeError(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b) {
  return (a - b).norm() / b.norm();
}

}  // namespace magmap::test
