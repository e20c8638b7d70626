#include "magmap/navcore/pdr_ekf.h"

#include <algorithm>
#include <cmath>

#include <Eigen/Cholesky>
#include <Eigen/LU>

#include "magmap/navcore/frames.h"

namespace magmap {

using Vector = PdrFilter::Vector;
using Matrix = PdrFilter::Matrix;

void PdrFilter::Initialize(double t_s, const Vector& x, const Matrix& P) {
  t_ = t_s;
  x_ = x;
  P_ = P;
  initialized_ = true;
  epochs_.clear();
  F_since_epoch_.setIdentity();
  x_pred_epoch_ = x_;
  P_pred_epoch_ = P_;
  predicted_since_epoch_ = false;
}

void PdrFilter::Predict(const Matrix& F, const Matrix& Q) {
  P_ = F * P_ * F.transpose() + Q;
  P_ = 0.5 * (P_ + P_.transpose());
  if (recording_) {
    F_since_epoch_ = F * F_since_epoch_;
    x_pred_epoch_ = x_;
    P_pred_epoch_ = P_;
    predicted_since_epoch_ = true;
  }
}

void PdrFilter::PropagateGyro(double t_s, double dpsi_rad, const PdrNoise& noise) {
  const double T = std::max(0.0, t_s - t_);
  t_ = t_s;
  if (T <= 0.0 && dpsi_rad == 0.0) return;
  x_(PdrEkf::kAzimuth) = WrapPi(x_(PdrEkf::kAzimuth) + dpsi_rad - x_(PdrEkf::kGyroBias) * T);
  Matrix F = Matrix::Identity();
  F(PdrEkf::kAzimuth, PdrEkf::kGyroBias) = -T;
  Matrix Q = Matrix::Zero();
  Q(PdrEkf::kAzimuth, PdrEkf::kAzimuth) = noise.gyro_arw_rad_sqrt_s * noise.gyro_arw_rad_sqrt_s * T;
  Q(PdrEkf::kGyroBias, PdrEkf::kGyroBias) =
      noise.gyro_bias_rw_rad_s_sqrt_s * noise.gyro_bias_rw_rad_s_sqrt_s * T;
  Q(PdrEkf::kStepScale, PdrEkf::kStepScale) =
      noise.step_scale_rw_per_sqrt_s * noise.step_scale_rw_per_sqrt_s * T;
  Q(PdrEkf::kCompassBias, PdrEkf::kCompassBias) =
      noise.compass_bias_rw_rad_sqrt_s * noise.compass_bias_rw_rad_sqrt_s * T;
  // First-order Gauss-Markov GNSS error (a tau <= 0 makes it white: phi 0).
  const double phi = noise.gnss_error_tau_s > 0.0 ? std::exp(-T / noise.gnss_error_tau_s) : 0.0;
  const double q_e = noise.gnss_error_sigma_m * noise.gnss_error_sigma_m * (1.0 - phi * phi);
  for (int k : {PdrEkf::kGnssEast, PdrEkf::kGnssNorth}) {
    x_(k) *= phi;
    F(k, k) = phi;
    Q(k, k) = q_e;
  }
  Predict(F, Q);
}

void PdrFilter::PropagateStep(double length_m, double w_rad, const PdrNoise& noise) {
  const double s = x_(PdrEkf::kStepScale);
  const double a = x_(PdrEkf::kAzimuth) + w_rad;
  const double sa = std::sin(a), ca = std::cos(a);
  x_(PdrEkf::kEast) += s * length_m * sa;
  x_(PdrEkf::kNorth) += s * length_m * ca;
  Matrix F = Matrix::Identity();
  F(PdrEkf::kEast, PdrEkf::kAzimuth) = s * length_m * ca;
  F(PdrEkf::kNorth, PdrEkf::kAzimuth) = -s * length_m * sa;
  F(PdrEkf::kEast, PdrEkf::kStepScale) = length_m * sa;
  F(PdrEkf::kNorth, PdrEkf::kStepScale) = length_m * ca;
  // Along-track and cross-track noise rotated into E/N.
  const double along = noise.step_length_sigma_frac * length_m;
  const double cross = s * length_m * noise.step_azimuth_sigma_rad;
  Eigen::Matrix2d Rot;
  Rot << sa, ca, ca, -sa;  // columns: along-track (sin a, cos a), cross-track (cos a, -sin a)
  const Eigen::Matrix2d Qen =
      Rot * Eigen::Vector2d(along * along, cross * cross).asDiagonal() * Rot.transpose();
  Matrix Q = Matrix::Zero();
  Q.block<2, 2>(0, 0) = Qen;
  Predict(F, Q);
}

void PdrFilter::AddCompassBiasNoise(double variance_rad2) {
  if (!(variance_rad2 > 0.0)) return;
  Matrix Q = Matrix::Zero();
  Q(PdrEkf::kCompassBias, PdrEkf::kCompassBias) = variance_rad2;
  Predict(Matrix::Identity(), Q);
}

UpdateStatus PdrFilter::UpdatePosition(const Eigen::Vector2d& z_en_m, const Eigen::Matrix2d& R,
                                       double gate, bool force) {
  Eigen::Matrix<double, 2, PdrEkf::kSize> H = Eigen::Matrix<double, 2, PdrEkf::kSize>::Zero();
  H(0, PdrEkf::kEast) = 1.0;
  H(1, PdrEkf::kNorth) = 1.0;
  return Update2(H, z_en_m - x_.head<2>(), R, gate, force);
}

UpdateStatus PdrFilter::UpdateGnssPosition(const Eigen::Vector2d& z_en_m, const Eigen::Matrix2d& R,
                                           double gate, bool force) {
  Eigen::Matrix<double, 2, PdrEkf::kSize> H = Eigen::Matrix<double, 2, PdrEkf::kSize>::Zero();
  H(0, PdrEkf::kEast) = H(0, PdrEkf::kGnssEast) = 1.0;
  H(1, PdrEkf::kNorth) = H(1, PdrEkf::kGnssNorth) = 1.0;
  const Eigen::Vector2d pred(x_(PdrEkf::kEast) + x_(PdrEkf::kGnssEast),
                             x_(PdrEkf::kNorth) + x_(PdrEkf::kGnssNorth));
  return Update2(H, z_en_m - pred, R, gate, force);
}

UpdateStatus PdrFilter::Update2(const Eigen::Matrix<double, 2, PdrEkf::kSize>& H,
                                const Eigen::Vector2d& nu, const Eigen::Matrix2d& R, double gate,
                                bool force) {
  UpdateStatus st;
  const Eigen::Matrix2d S = H * P_ * H.transpose() + R;
  const double d2 = nu.dot(S.ldlt().solve(nu));
  st.innovation = nu.norm();
  st.innovation_var = S.trace();
  st.test_ratio = gate > 0.0 ? d2 / gate : 0.0;
  if (st.test_ratio > 1.0 && !force) return st;
  const Eigen::Matrix<double, PdrEkf::kSize, 2> K = P_ * H.transpose() * S.inverse();
  x_ += K * nu;
  x_(PdrEkf::kAzimuth) = WrapPi(x_(PdrEkf::kAzimuth));
  x_(PdrEkf::kCompassBias) = WrapPi(x_(PdrEkf::kCompassBias));
  const Matrix IKH = Matrix::Identity() - K * H;
  P_ = IKH * P_ * IKH.transpose() + K * R * K.transpose();
  P_ = 0.5 * (P_ + P_.transpose());
  Constrain();
  st.fused = true;
  return st;
}

UpdateStatus PdrFilter::UpdateScalar(const Vector& H, double innovation, double var, double gate,
                                     bool force) {
  UpdateStatus st;
  const double S = H.dot(P_ * H) + var;
  st.innovation = innovation;
  st.innovation_var = S;
  st.test_ratio = gate > 0.0 ? innovation * innovation / S / gate : 0.0;
  if (st.test_ratio > 1.0 && !force) return st;
  const Vector K = P_ * H / S;
  x_ += K * innovation;
  x_(PdrEkf::kAzimuth) = WrapPi(x_(PdrEkf::kAzimuth));
  x_(PdrEkf::kCompassBias) = WrapPi(x_(PdrEkf::kCompassBias));
  const Matrix IKH = Matrix::Identity() - K * H.transpose();
  P_ = IKH * P_ * IKH.transpose() + var * K * K.transpose();
  P_ = 0.5 * (P_ + P_.transpose());
  Constrain();
  st.fused = true;
  return st;
}

namespace {
Vector AzimuthH(bool with_compass_bias) {
  Vector H = Vector::Zero();
  H(PdrEkf::kAzimuth) = 1.0;
  if (with_compass_bias) H(PdrEkf::kCompassBias) = 1.0;
  return H;
}
}  // namespace

UpdateStatus PdrFilter::TestAzimuth(double z_rad, double offset_rad, double var_rad2,
                                    bool with_compass_bias, double gate) const {
  const Vector H = AzimuthH(with_compass_bias);
  const double pred = x_(PdrEkf::kAzimuth) + offset_rad +
                      (with_compass_bias ? x_(PdrEkf::kCompassBias) : 0.0);
  UpdateStatus st;
  st.innovation = WrapPi(z_rad - pred);
  st.innovation_var = H.dot(P_ * H) + var_rad2;
  st.test_ratio = gate > 0.0 ? st.innovation * st.innovation / st.innovation_var / gate : 0.0;
  return st;
}

UpdateStatus PdrFilter::UpdateAzimuth(double z_rad, double offset_rad, double var_rad2,
                                      bool with_compass_bias, double gate, bool force) {
  const UpdateStatus t = TestAzimuth(z_rad, offset_rad, var_rad2, with_compass_bias, gate);
  return UpdateScalar(AzimuthH(with_compass_bias), t.innovation, var_rad2, gate, force);
}

UpdateStatus PdrFilter::UpdateLinear(const Vector& H, double z, double var, double gate) {
  return UpdateScalar(H, z - H.dot(x_), var, gate, false);
}

UpdateStatus PdrFilter::UpdateSlot(int slot, double z, double var, double gate) {
  Vector H = Vector::Zero();
  H(slot) = 1.0;
  return UpdateScalar(H, z - x_(slot), var, gate, false);
}

void PdrFilter::InflateAzimuth(double var_rad2) {
  P_(PdrEkf::kAzimuth, PdrEkf::kAzimuth) += var_rad2;
}

void PdrFilter::Constrain() {
  x_(PdrEkf::kStepScale) =
      std::clamp(x_(PdrEkf::kStepScale), PdrEkf::kMinStepScale, PdrEkf::kMaxStepScale);
  x_(PdrEkf::kGyroBias) =
      std::clamp(x_(PdrEkf::kGyroBias), -PdrEkf::kMaxGyroBias_radps, PdrEkf::kMaxGyroBias_radps);
}

void PdrFilter::ResetSlot(int slot, double value, double var) {
  x_(slot) = value;
  P_.row(slot).setZero();
  P_.col(slot).setZero();
  P_(slot, slot) = var;
}

void PdrFilter::MarkEpoch() {
  if (!recording_) return;
  Epoch e;
  e.t_s = t_;
  e.x_filt = x_;
  e.P_filt = P_;
  if (predicted_since_epoch_ || epochs_.empty()) {
    e.x_pred = predicted_since_epoch_ ? x_pred_epoch_ : x_;
    e.P_pred = predicted_since_epoch_ ? P_pred_epoch_ : P_;
    e.F = F_since_epoch_;
  } else {
    e.x_pred = epochs_.back().x_filt;
    e.P_pred = epochs_.back().P_filt;
    e.F = Matrix::Identity();
  }
  epochs_.push_back(e);
  F_since_epoch_.setIdentity();
  predicted_since_epoch_ = false;
}

void PdrFilter::Smooth(std::vector<Vector>* xs, std::vector<Matrix>* Ps) const {
  const std::size_t n = epochs_.size();
  xs->assign(n, Vector::Zero());
  Ps->assign(n, Matrix::Zero());
  if (n == 0) return;
  (*xs)[n - 1] = epochs_[n - 1].x_filt;
  (*Ps)[n - 1] = epochs_[n - 1].P_filt;
  for (std::size_t k = n - 1; k-- > 0;) {
    const Epoch& cur = epochs_[k];
    const Epoch& next = epochs_[k + 1];
    // C = P_k F^T P_pred^-1 (P_pred symmetric positive definite).
    const Matrix C = next.P_pred.ldlt().solve(next.F * cur.P_filt).transpose();
    Vector dx = (*xs)[k + 1] - next.x_pred;
    dx(PdrEkf::kAzimuth) = WrapPi(dx(PdrEkf::kAzimuth));
    dx(PdrEkf::kCompassBias) = WrapPi(dx(PdrEkf::kCompassBias));
    (*xs)[k] = cur.x_filt + C * dx;
    (*xs)[k](PdrEkf::kAzimuth) = WrapPi((*xs)[k](PdrEkf::kAzimuth));
    (*Ps)[k] = cur.P_filt + C * ((*Ps)[k + 1] - next.P_pred) * C.transpose();
    (*Ps)[k] = 0.5 * ((*Ps)[k] + (*Ps)[k].transpose());
  }
}

}  // namespace magmap
