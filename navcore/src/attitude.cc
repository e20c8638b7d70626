#include "magmap/navcore/attitude.h"

#include <algorithm>
#include <cmath>

namespace magmap {

AttitudeEstimator::AttitudeEstimator(const AttitudeOptions& options) : options_(options) {}

void AttitudeEstimator::InitializeFromAccel(const Eigen::Vector3d& acc_body_mps2) {
  // The specific force at rest points up in the level frame: find the
  // rotation that maps the measured direction onto z_up, with zero yaw.
  const Eigen::Vector3d up_body = acc_body_mps2.normalized();
  // Pick the body axis that is most horizontal as the heading reference.
  Eigen::Vector3d ref = Eigen::Vector3d::UnitX();
  if (std::abs(up_body.dot(ref)) > 0.9) ref = Eigen::Vector3d::UnitY();
  const Eigen::Vector3d north_body = (ref - ref.dot(up_body) * up_body).normalized();
  const Eigen::Vector3d east_body = north_body.cross(up_body);
  Eigen::Matrix3d R_body_lvl;  // columns: level axes (east, north, up) in body coordinates
  R_body_lvl.col(0) = east_body;
  R_body_lvl.col(1) = north_body;
  R_body_lvl.col(2) = up_body;
  q_lvl_body_ = Eigen::Quaterniond(R_body_lvl.transpose());
  q_lvl_body_.normalize();
  g_body_ = acc_body_mps2;
  bias_body_radps_.setZero();
  initialized_ = true;
  time_since_init_s_ = 0.0;
  block_ = {};
  run_ = {};
  have_prev_block_dir_ = false;
}

void AttitudeEstimator::ObserveStillness(const Eigen::Vector3d& gyro_body_radps,
                                         const Eigen::Vector3d& acc_body_mps2, double dt_s) {
  if (!(options_.still_window_s > 0.0)) return;
  StillBlock& k = block_;
  k.s += dt_s;
  ++k.n;
  k.gyro_sum += gyro_body_radps;
  k.acc_sum += acc_body_mps2;
  k.quiet.AddGyroNorm(gyro_body_radps.norm());
  k.quiet.AddAccNorm(acc_body_mps2.norm());
  if (k.s < options_.still_window_s) return;
  // Quiet gyro and accelerometer norm (QuietWindow; a block shorter than
  // the sample interval times 6 cannot tell).
  const bool quiet = k.quiet.Quiet(options_.still_gyro_max_radps, options_.still_acc_std_mps2);
  // A slow rotation about a horizontal axis keeps both quiet (|a| does not
  // change) but turns the specific force: a block is still only when its
  // mean direction stays within still_tilt_change_max_rad of the previous
  // quiet block's, so a run starts with its second block.
  const Eigen::Vector3d dir = k.acc_sum.normalized();
  const bool still = quiet && have_prev_block_dir_ &&
                     std::acos(std::clamp(dir.dot(prev_block_dir_), -1.0, 1.0)) <=
                         options_.still_tilt_change_max_rad;
  have_prev_block_dir_ = quiet && k.acc_sum.norm() > 0.0;
  prev_block_dir_ = dir;
  if (still) {
    run_.gyro_sum += k.gyro_sum;
    run_.n += k.n;
    run_.s += k.s;
    // The run's mean rate is the bias; keep the integral term's vertical
    // component (the heading filter's business) and replace the rest.
    const Eigen::Vector3d mean = run_.gyro_sum / run_.n;
    const double g_norm = g_body_.norm();
    if (g_norm > 1e-6) {
      const Eigen::Vector3d up = g_body_ / g_norm;
      bias_body_radps_ = bias_body_radps_.dot(up) * up + (mean - mean.dot(up) * up);
      const double n = bias_body_radps_.norm();
      if (n > options_.max_gyro_bias_radps) bias_body_radps_ *= options_.max_gyro_bias_radps / n;
    }
  } else {
    run_ = {};
  }
  block_ = {};
}

void AttitudeEstimator::Update(const Eigen::Vector3d& gyro_body_radps,
                               const Eigen::Vector3d& acc_body_mps2, double dt_s) {
  if (!initialized_) {
    InitializeFromAccel(acc_body_mps2);
    return;
  }
  ObserveStillness(gyro_body_radps, acc_body_mps2, dt_s);
  // Low-passed specific force, carried along with the body's rotation.
  const Eigen::Vector3d rate = gyro_body_radps - bias_body_radps_;
  const double rot = rate.norm() * dt_s;
  if (rot > 1e-12) g_body_ = Eigen::AngleAxisd(-rot, rate.normalized()) * g_body_;
  time_since_init_s_ += dt_s;
  const bool aligning = time_since_init_s_ < options_.initial_period_s;
  const double tau = aligning ? 0.25 * options_.gravity_tau_s : options_.gravity_tau_s;
  const double alpha = dt_s / (dt_s + tau);
  g_body_ += alpha * (acc_body_mps2 - g_body_);

  Eigen::Vector3d omega = rate;
  const double g_norm = g_body_.norm();
  if (g_norm > 1e-6 && std::abs(g_norm - options_.gravity_mps2) < options_.gate_acc_mps2) {
    // Predicted up direction in the body frame vs the measured one.
    const Eigen::Vector3d up_pred_body = q_lvl_body_.conjugate() * Eigen::Vector3d::UnitZ();
    const Eigen::Vector3d e = (g_body_ / g_norm).cross(up_pred_body);
    omega += (aligning ? options_.initial_gain_per_s : options_.tilt_gain_per_s) * e;
    // Integral term (Mahony Eq. 32): b <- b - k_i e dt. Not while aligning:
    // the large initial error is the start's, not a bias.
    if (!aligning && options_.bias_gain_per_s2 > 0.0) {
      bias_body_radps_ -= options_.bias_gain_per_s2 * e * dt_s;
      const double n = bias_body_radps_.norm();
      if (n > options_.max_gyro_bias_radps) bias_body_radps_ *= options_.max_gyro_bias_radps / n;
    }
  }
  // Exact exponential of the body rate over dt (right multiplication).
  const double angle = omega.norm() * dt_s;
  if (angle > 1e-12) {
    q_lvl_body_ = q_lvl_body_ * Eigen::Quaterniond(Eigen::AngleAxisd(angle, omega.normalized()));
    q_lvl_body_.normalize();
  }
}

Eigen::Matrix3d AttitudeEstimator::TiltOnly() const {
  // Remove the yaw: rotate about z so that the body's most horizontal of
  // x/y maps to the frame's north, i.e. undo the azimuth of that axis.
  const Eigen::Matrix3d R = R_lvl_body();
  const Eigen::Vector3d x = R.col(0);
  const Eigen::Vector3d y = R.col(1);
  const Eigen::Vector3d ref = std::hypot(x.x(), x.y()) > 0.3 ? x : y;
  const double yaw = std::atan2(ref.x(), ref.y());
  return Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix() * R;
}

double AxisAzimuth(const Eigen::Matrix3d& R_lvl_body, const Eigen::Vector3d& axis_body,
                   const Eigen::Vector3d& fallback_axis_body) {
  const Eigen::Vector3d a = R_lvl_body * axis_body;
  const double h = std::hypot(a.x(), a.y());
  if (h >= 0.42) return std::atan2(a.x(), a.y());  // within ~65 deg of horizontal
  // Blend toward the fallback axis as the primary one turns vertical, so
  // the azimuth is continuous while the device is pitched up or down.
  const Eigen::Vector3d b = R_lvl_body * fallback_axis_body;
  const double w = h / 0.42;  // 1 at the threshold, 0 when vertical
  const Eigen::Vector3d blend = w * a + (1.0 - w) * b;
  return std::atan2(blend.x(), blend.y());
}

void LogAttitudeReplay::Advance(const Vec3Sample& gyro) {
  if (acc_.empty()) return;
  while (ia_ + 1 < acc_.size() && acc_[ia_ + 1].t_s <= gyro.t_s) ++ia_;
  const Eigen::Vector3d& acc = acc_[ia_].v;
  if (!estimator_.initialized()) {
    estimator_.InitializeFromAccel(acc);
  } else {
    const double dt = gyro.t_s - prev_t_s_;
    if (dt > 0.0 && dt < max_gap_s_) estimator_.Update(gyro.v, acc, dt);
  }
  prev_t_s_ = gyro.t_s;
}

}  // namespace magmap
