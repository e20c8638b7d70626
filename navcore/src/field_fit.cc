// The online fit of the device's residual horizontal field error: the
// Kalman filter of field_fit.h (random-walk states, one scalar measurement
// per block of accepted compass windows).
#include "magmap/navcore/field_fit.h"

#include <algorithm>
#include <cmath>

namespace magmap {

HorizontalFieldFit::HorizontalFieldFit(const Options& o) : o_(o) {
  P_ = Eigen::Vector3d(o.prior_offset_sigma_uT * o.prior_offset_sigma_uT,
                       o.prior_error_sigma_uT * o.prior_error_sigma_uT,
                       o.prior_error_sigma_uT * o.prior_error_sigma_uT)
           .asDiagonal();
}

void HorizontalFieldFit::AddSample(double residual_uT, double theta_rad, bool teaches) {
  ++win_all_;
  if (!teaches) return;
  win_h_ += Eigen::Vector3d(1.0, std::cos(theta_rad), std::sin(theta_rad));
  win_r_ += residual_uT;
}

void HorizontalFieldFit::EndWindow(double t_s, bool accepted) {
  if (accepted && win_h_(0) > 0.0) {
    if (block_t0_ < 0.0) block_t0_ = t_s;
    block_h_ += win_h_;
    block_r_ += win_r_;
    block_all_ += win_all_;
    if (t_s - block_t0_ >= o_.block_s) Update(t_s);
  } else if (accepted) {
    // All of the window's samples were in a turn: it teaches nothing, but
    // the block it falls in holds that many fewer taught samples.
    if (block_t0_ >= 0.0) block_all_ += win_all_;
  } else {
    ResetBlock();
  }
  win_h_.setZero();
  win_r_ = 0.0;
  win_all_ = 0;
}

double HorizontalFieldFit::Correction(double theta_rad, double H_uT) const {
  if (!usable_ || H_uT <= 0.0) return 0.0;
  const double e_y = x_(1), e_x = x_(2);
  // A fit beyond max_rel H is no residual error (a disturbance the gate
  // let through, a wrong expectation): bounded to it.
  const double k = std::min(1.0, o_.max_rel * H_uT / std::max(1e-9, std::hypot(e_x, e_y)));
  return k * (e_x * std::cos(theta_rad) - e_y * std::sin(theta_rad)) / H_uT;
}

double HorizontalFieldFit::CorrectionVar(double theta_rad, double H_uT) const {
  if (!usable_ || H_uT <= 0.0) return 0.0;
  const Eigen::Vector3d J(0.0, -std::sin(theta_rad) / H_uT, std::cos(theta_rad) / H_uT);
  return J.dot(P_ * J);
}

void HorizontalFieldFit::ResetBlock() {
  block_h_.setZero();
  block_r_ = 0.0;
  block_all_ = 0;
  block_t0_ = -1.0;
}

void HorizontalFieldFit::Update(double t_s) {
  if (last_t_ >= 0.0) {
    const double dt = std::max(0.0, t_s - last_t_);
    const double qc = o_.offset_drift_uT_sqrt_s, qe = o_.error_drift_uT_sqrt_s;
    P_ += Eigen::Vector3d(qc * qc * dt, qe * qe * dt, qe * qe * dt).asDiagonal();
  }
  last_t_ = t_s;
  const double n = block_h_(0);  // > 0: Update runs only on a block with taught samples
  const Eigen::Vector3d H = block_h_ / n;
  const double z = block_r_ / n;
  // sigma_b is a full block's noise; one the turn filter thinned to n of
  // its block_all_ samples averages over that much less.
  const double R = o_.block_sigma_uT * o_.block_sigma_uT *
                   std::max(1.0, static_cast<double>(block_all_) / n);
  ResetBlock();
  const double S = H.dot(P_ * H) + R;
  const Eigen::Vector3d K = P_ * H / S;
  x_ += K * (z - H.dot(x_));
  // Joseph form: stays symmetric positive definite.
  const Eigen::Matrix3d IKH = Eigen::Matrix3d::Identity() - K * H.transpose();
  P_ = IKH * P_ * IKH.transpose() + R * K * K.transpose();
  usable_ = x_.allFinite();
  if (!usable_) x_.setZero();
  ++updates_;
}

}  // namespace magmap
