// The residuals of the survey map solve (docs/ARCHITECTURE.md, "Survey
// mode"), one cost functor per kind. Private to the mapper (Ceres stays out
// of the public headers); tests include it from mapper/src.
//
// Parameter blocks: a node of the field grid F_ij (3: ENU, uT); a heading
// knot theta_k (1: rad, counter-clockwise about up, the correction from the
// gyro-yaw level frame to ENU: R_enu_body = Rz(theta) R_lvl_body); the
// device hard iron h (3: body, uT) and soft iron S (6: the upper triangle
// s00 s01 s02 s11 s12 s22 of the symmetric S); the mounting offset mu (1:
// rad, walking direction minus forward-axis azimuth).
#pragma once

#include <cmath>
#include <vector>

#include <Eigen/Core>
#include <ceres/ceres.h>

#include "magmap/navcore/frames.h"

namespace magmap::mapper_internal {

// Body-frame magnetometer window (survey_track.h):
//   m_pred = S M^T Rz(theta)^T F(p) + h,   F(p) = sum_k w_k F_k,
//   theta  = (1 - u) theta_a + u theta_b   (heading knots around t),
//   r      = (m_pred - m) / sigma          (3 residuals, whitened)
// M: the window's mean R_lvl_body, w_k: the bilinear weights of p
// (site_map.h), Rz(theta)^T v = (c v_E + s v_N, -s v_E + c v_N, v_U).
// Source: DESIGN.md, "The physics the map models": m_B = S R_BW F_W(p) + h.
struct BodyFieldSampleCost {
  BodyFieldSampleCost(const double w[4], double u, const Eigen::Matrix3d& M_lvl_body,
                      const Eigen::Vector3d& mag_body_uT, double sigma_uT)
      : u_(u), M_(M_lvl_body), m_(mag_body_uT), inv_sigma_(1.0 / sigma_uT) {
    for (int k = 0; k < 4; ++k) w_[k] = w[k];
  }

  template <typename T>
  bool operator()(const T* f0, const T* f1, const T* f2, const T* f3, const T* theta_a,
                  const T* theta_b, const T* h, const T* s, T* residual) const {
    T f[3];
    for (int a = 0; a < 3; ++a) f[a] = w_[0] * f0[a] + w_[1] * f1[a] + w_[2] * f2[a] + w_[3] * f3[a];
    const T theta = (1.0 - u_) * theta_a[0] + u_ * theta_b[0];
    const T c = cos(theta), sn = sin(theta);
    const T lvl[3] = {c * f[0] + sn * f[1], -sn * f[0] + c * f[1], f[2]};
    T body[3];
    for (int r = 0; r < 3; ++r)
      body[r] = M_(0, r) * lvl[0] + M_(1, r) * lvl[1] + M_(2, r) * lvl[2];  // M^T lvl
    const T sm[3][3] = {{s[0], s[1], s[2]}, {s[1], s[3], s[4]}, {s[2], s[4], s[5]}};
    for (int r = 0; r < 3; ++r) {
      const T pred = sm[r][0] * body[0] + sm[r][1] * body[1] + sm[r][2] * body[2] + h[r];
      residual[r] = (pred - m_[r]) * inv_sigma_;
    }
    return true;
  }

  static ceres::CostFunction* Create(const double w[4], double u, const Eigen::Matrix3d& M,
                                     const Eigen::Vector3d& m, double sigma_uT) {
    return new ceres::AutoDiffCostFunction<BodyFieldSampleCost, 3, 3, 3, 3, 3, 1, 1, 3, 6>(
        new BodyFieldSampleCost(w, u, M, m, sigma_uT));
  }

  double w_[4];
  double u_;
  Eigen::Matrix3d M_;
  Eigen::Vector3d m_;
  double inv_sigma_;
};

// A body-frame window inside a disturbance episode (an elevator passing, a
// phone call: map_solver.h, MapSolverOptions::episode_offsets), whose
// additive offset o_e (body frame, uT; one per episode) is a parameter:
//   m_pred = S M^T Rz(theta)^T F(p) + h + o_e,   r = (m_pred - m) / sigma,
// BodyFieldSampleCost with the hard iron h + o_e: the episode is a
// temporary hard iron (a body-fixed source is constant in the body frame).
struct BodyFieldEpisodeCost {
  BodyFieldEpisodeCost(const double w[4], double u, const Eigen::Matrix3d& M_lvl_body,
                       const Eigen::Vector3d& mag_body_uT, double sigma_uT)
      : window_(w, u, M_lvl_body, mag_body_uT, sigma_uT) {}

  template <typename T>
  bool operator()(const T* f0, const T* f1, const T* f2, const T* f3, const T* theta_a,
                  const T* theta_b, const T* h, const T* s, const T* offset, T* residual) const {
    const T h_total[3] = {h[0] + offset[0], h[1] + offset[1], h[2] + offset[2]};
    return window_(f0, f1, f2, f3, theta_a, theta_b, h_total, s, residual);
  }

  static ceres::CostFunction* Create(const double w[4], double u, const Eigen::Matrix3d& M,
                                     const Eigen::Vector3d& m, double sigma_uT) {
    return new ceres::AutoDiffCostFunction<BodyFieldEpisodeCost, 3, 3, 3, 3, 3, 1, 1, 3, 6, 3>(
        new BodyFieldEpisodeCost(w, u, M, m, sigma_uT));
  }

  BodyFieldSampleCost window_;
};

// A linear combination of equally sized blocks against an offset:
//   r = (sum_b c_b x_b - offset) / sigma
// It serves every linear residual of the problem:
//   world-frame sample    c = bilinear weights w_k, offset = m   (F(p) = m)
//   second difference     c = (1, -2, 1)          thin-plate energy, see below
//   mixed difference      c = (1, -1, -1, 1)      (the cross term of it)
//   first difference      c = (-1, 1)             membrane energy
//   prior                 c = (1), offset = F_WMM (tiled solve; NodePriorCost
//                         in the joint one)
//   heading random walk   c = (1, -2, 1) on knots (bias change)
//   heading rate          c = (-1, 1) on knots (bias magnitude)
//   hard/soft iron prior  c = (1), offset = the profile's value
// Analytic Jacobians: J_r_xb = c_b / sigma I.
class LinearCombinationCost : public ceres::CostFunction {
 public:
  LinearCombinationCost(std::vector<double> coefficients, int block_size,
                        std::vector<double> offset, double sigma)
      : c_(std::move(coefficients)), offset_(std::move(offset)), d_(block_size),
        inv_sigma_(1.0 / sigma) {
    set_num_residuals(d_);
    for (std::size_t b = 0; b < c_.size(); ++b) mutable_parameter_block_sizes()->push_back(d_);
    if (offset_.empty()) offset_.assign(static_cast<std::size_t>(d_), 0.0);
  }

  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override {
    for (int a = 0; a < d_; ++a) {
      double v = -offset_[static_cast<std::size_t>(a)];
      for (std::size_t b = 0; b < c_.size(); ++b) v += c_[b] * parameters[b][a];
      residuals[a] = v * inv_sigma_;
    }
    if (jacobians != nullptr) {
      for (std::size_t b = 0; b < c_.size(); ++b) {
        if (jacobians[b] == nullptr) continue;
        for (int r = 0; r < d_; ++r)
          for (int col = 0; col < d_; ++col)
            jacobians[b][r * d_ + col] = r == col ? c_[b] * inv_sigma_ : 0.0;
      }
    }
    return true;
  }

 private:
  std::vector<double> c_;
  std::vector<double> offset_;
  int d_;
  double inv_sigma_;
};

// A linear residual with dense Jacobians, r = sum_b J_b x_b - r0 (J_b and
// r0 whitened): a smoothness, curl or prior stencil whose nodes lie within
// reach of declared columns (column_sources.h). The stencil L applies to
// the grid's field less the columns' field, r = sum_n L_n (F_n - sum_c
// G_c(n) y_c) - r0, so its node blocks keep their L_n and each column c
// reached gets the block J_c = -sum_n L_n G_c(n).
class DenseLinearCost : public ceres::CostFunction {
 public:
  DenseLinearCost(std::vector<Eigen::MatrixXd> jacobians, Eigen::VectorXd r0)
      : J_(std::move(jacobians)), r0_(std::move(r0)) {
    set_num_residuals(static_cast<int>(r0_.size()));
    for (const Eigen::MatrixXd& J : J_)
      mutable_parameter_block_sizes()->push_back(static_cast<int>(J.cols()));
  }

  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override {
    Eigen::Map<Eigen::VectorXd> r(residuals, r0_.size());
    r = -r0_;
    for (std::size_t b = 0; b < J_.size(); ++b)
      r += J_[b] * Eigen::Map<const Eigen::VectorXd>(parameters[b], J_[b].cols());
    if (jacobians != nullptr)
      for (std::size_t b = 0; b < J_.size(); ++b)
        if (jacobians[b] != nullptr)
          Eigen::Map<Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(
              jacobians[b], J_[b].rows(), J_[b].cols()) = J_[b];
    return true;
  }

 private:
  std::vector<Eigen::MatrixXd> J_;
  Eigen::VectorXd r0_;
};

// The prior of a node toward the main (WMM) field, a sigma per axis:
//   r_a = (F_a - F0_a) / sigma_a,   a = E, N, U.
// The vertical sigma is the smaller one: with the hard iron estimated from
// a level walk, a uniform F_U and the hard iron along the device's up axis
// trade one for the other (m = S M^T (F + c e_U) + h - c S M^T e_U, M^T e_U
// nearly constant), and only this prior fixes c (the mean vertical
// disturbance of a floor, which the field of dipoles averages down).
class NodePriorCost : public ceres::SizedCostFunction<3, 3> {
 public:
  NodePriorCost(const Eigen::Vector3d& prior_enu_uT, const Eigen::Vector3d& sigma_uT)
      : f0_(prior_enu_uT), inv_sigma_(sigma_uT.cwiseInverse()) {}

  bool Evaluate(double const* const* p, double* residuals, double** jacobians) const override {
    for (int a = 0; a < 3; ++a) residuals[a] = (p[0][a] - f0_[a]) * inv_sigma_[a];
    if (jacobians != nullptr && jacobians[0] != nullptr)
      for (int r = 0; r < 3; ++r)
        for (int c = 0; c < 3; ++c) jacobians[0][r * 3 + c] = r == c ? inv_sigma_[r] : 0.0;
    return true;
  }

 private:
  Eigen::Vector3d f0_;
  Eigen::Vector3d inv_sigma_;
};

// The isotropic scale of the soft iron, (tr S - tr S0) / 3, against that of
// the prior S0 (identity or the profile's):
//   r = (s00 + s11 + s22 - tr S0) / (3 sigma),   sigma relative.
// The samples m = S M^T F + h cannot tell (k S, F / k) from (S, F): a
// scale of S is a scale of the whole map. Left free, the smoothness prior,
// which penalises the field's variation, would shrink the map and grow S;
// this prior holds the scale where the device's calibration put it.
class SoftIronScaleCost : public ceres::SizedCostFunction<1, 6> {
 public:
  SoftIronScaleCost(double trace0, double sigma) : trace0_(trace0), k_(1.0 / (3.0 * sigma)) {}

  bool Evaluate(double const* const* p, double* residuals, double** jacobians) const override {
    residuals[0] = (p[0][0] + p[0][3] + p[0][5] - trace0_) * k_;
    if (jacobians != nullptr && jacobians[0] != nullptr) {
      static constexpr double kDiag[6] = {1.0, 0.0, 0.0, 1.0, 0.0, 1.0};
      for (int c = 0; c < 6; ++c) jacobians[0][c] = kDiag[c] * k_;
    }
    return true;
  }

 private:
  double trace0_;
  double k_;
};

// The scale of the soft iron along the device's mean vertical axis v (body
// frame, unit), against that of the prior S0:
//   r = (v^T S v - v^T S0 v) / sigma,   sigma relative,
//   v^T S v = s00 v0^2 + s11 v1^2 + s22 v2^2 + 2 (s01 v0 v1 + s02 v0 v2 + s12 v1 v2).
// A level walk cannot tell how a scale of S splits between the vertical
// axis and the horizontal plane: m = S M^T F + h with M^T e_U nearly
// constant, so (v^T S v) scales the vertical anomaly of the map and the
// horizontal scale of S that of its horizontal field (and tr S, held by
// SoftIronScaleCost, only their sum). Left free, the smoothness prior
// shrinks the horizontal map and grows S's horizontal scale (demo
// building: +4.5 %, F_N 0.4 uT low on the lanes); this prior holds the
// split where the device's calibration put it.
class SoftIronAxisScaleCost : public ceres::SizedCostFunction<1, 6> {
 public:
  SoftIronAxisScaleCost(const Eigen::Vector3d& v_body, const Eigen::Matrix3d& S0, double sigma)
      : k_(1.0 / sigma) {
    const Eigen::Vector3d v = v_body.normalized();
    c_[0] = v[0] * v[0];
    c_[1] = 2.0 * v[0] * v[1];
    c_[2] = 2.0 * v[0] * v[2];
    c_[3] = v[1] * v[1];
    c_[4] = 2.0 * v[1] * v[2];
    c_[5] = v[2] * v[2];
    scale0_ = v.dot(S0 * v);
  }

  bool Evaluate(double const* const* p, double* residuals, double** jacobians) const override {
    double vsv = 0.0;
    for (int c = 0; c < 6; ++c) vsv += c_[c] * p[0][c];
    residuals[0] = (vsv - scale0_) * k_;
    if (jacobians != nullptr && jacobians[0] != nullptr)
      for (int c = 0; c < 6; ++c) jacobians[0][c] = c_[c] * k_;
    return true;
  }

 private:
  double c_[6];
  double scale0_;
  double k_;
};

// Absolute heading from the direction of travel (survey_track.h):
//   r = wrap(psi_travel - psi_lvl + theta(t) - mu) / sigma,
//   theta(t) = (1 - u) theta_a + u theta_b,
// wrap to (-pi, pi]: the residual is an angle. Analytic Jacobians
// (1 - u, u, -1) / sigma; the wrap is locally the identity.
class TravelHeadingCost : public ceres::SizedCostFunction<1, 1, 1, 1> {
 public:
  TravelHeadingCost(double travel_azimuth_rad, double level_azimuth_rad, double u,
                    double sigma_rad)
      : travel_(travel_azimuth_rad), level_(level_azimuth_rad), u_(u),
        inv_sigma_(1.0 / sigma_rad) {}

  bool Evaluate(double const* const* p, double* residuals, double** jacobians) const override {
    const double theta = (1.0 - u_) * p[0][0] + u_ * p[1][0];
    residuals[0] = WrapPi(travel_ - level_ + theta - p[2][0]) * inv_sigma_;
    if (jacobians != nullptr) {
      if (jacobians[0] != nullptr) jacobians[0][0] = (1.0 - u_) * inv_sigma_;
      if (jacobians[1] != nullptr) jacobians[1][0] = u_ * inv_sigma_;
      if (jacobians[2] != nullptr) jacobians[2][0] = -inv_sigma_;
    }
    return true;
  }

 private:
  double travel_, level_, u_, inv_sigma_;
};

// The horizontal field is curl-free in the air above and below the
// walking plane (Ampere's law without currents: curl F = 0, so its
// vertical component dF_N/dE - dF_E/dN = 0). Over the cell (i, j) ..
// (i+1, j+1) with nodes 00, 10, 01, 11, its mean is
//   c = [(N_10 - N_00) + (N_11 - N_01) - (E_01 - E_00) - (E_11 - E_10)] / (2 s)
// and the residual r = c s / sigma = [...] / (2 sigma), sigma in uT: the
// discretised energy int c^2 dA / sigma^2. Exact physics, so a strong
// weight: it carries the across-lane derivative of F_E, which no lane
// samples, from the along-lane derivative of F_N, which they do.
class CurlFreeCost : public ceres::SizedCostFunction<1, 3, 3, 3, 3> {
 public:
  explicit CurlFreeCost(double sigma_uT) : k_(0.5 / sigma_uT) {}

  bool Evaluate(double const* const* p, double* residuals, double** jacobians) const override {
    // Blocks: 00, 10, 01, 11; components 0 = E, 1 = N.
    residuals[0] = k_ * ((p[1][1] - p[0][1]) + (p[3][1] - p[2][1]) - (p[2][0] - p[0][0]) -
                         (p[3][0] - p[1][0]));
    if (jacobians != nullptr) {
      // dr/dE and dr/dN per block.
      static constexpr double kE[4] = {1.0, 1.0, -1.0, -1.0};
      static constexpr double kN[4] = {-1.0, 1.0, -1.0, 1.0};
      for (int b = 0; b < 4; ++b) {
        if (jacobians[b] == nullptr) continue;
        jacobians[b][0] = k_ * kE[b];
        jacobians[b][1] = k_ * kN[b];
        jacobians[b][2] = 0.0;
      }
    }
    return true;
  }

 private:
  double k_;
};

}  // namespace magmap::mapper_internal
