// Alignment of the magnetometer to the gyro (IMU) frame: the rotation that
// the magnitude-only fit (mag_calibration.h) cannot see.
//
// A general magnetometer distortion D (mag_raw = D m_body + h) factors as
// D = S R_mag_body with S symmetric positive definite (the polar
// decomposition); |S^-1 (mag_raw - h)| = |m_body| for every rotation, so the
// hard/soft-iron fit finds S and h and leaves the corrected field in the
// magnetometer's own axes, c = S^-1 (mag_raw - h) = R_mag_body m_body. The
// gyro sees the rotation: with the earth's field constant over the capture,
//   m_body(t_b) = dR_ab^T m_body(t_a),   R_enu_body(t_b) = R_enu_body(t_a) dR_ab,
// dR_ab the body rotation from t_a to t_b integrated from the (bias- and
// scale-corrected) gyro. The residual of a pair of magnetometer samples
// (uT, body frame) is
//   r_ab = dR_ab^T R_body_mag c_a - R_body_mag c_b,
// minimised over R_body_mag (3 parameters, R <- R Exp(delta)) by Gauss-
// Newton with Huber weights. Its Jacobian for R Exp(delta):
//   J_r_delta = R [c_b]x - dR_ab^T R [c_a]x.
// This is the inertial-aided idea of Kok and Schoen, "Magnetometer
// calibration using inertial sensors", IEEE Sensors J. 16(14), 2016, Sec. III
// (the gyro-predicted rotation of the field must match the measured
// sequence), reduced to a second stage after the magnitude fit: their
// maximum-likelihood problem estimates the orientation trajectory jointly
// with a non-symmetric D; here the relative rotations over short lags come
// from the gyro alone (a bias error of 1e-3 rad/s over a 0.5-s lag is
// 5e-4 rad, far below the misalignments of interest) and only R_body_mag is
// free. Pairs are samples `lag_s` apart; a pair that turned by less than
// `min_rotation_rad` carries no information (the residual is ~ angle x
// misalignment x F) and is skipped.
//
// Observability: a rotation about one fixed axis a turns c about R_mag_body a,
// so a flat turn leaves the misalignment about the turn axis undetermined;
// the device must turn about at least two axes. The summary gives the
// 1-sigma uncertainty of each rotation-vector component from (J^T J)^-1
// scaled by the residual variance, which the gate turns into an instruction.
#pragma once

#include <cmath>
#include <cstddef>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "magmap/navcore/sensor_log.h"

namespace magmap {

struct MagAlignmentOptions {
  // Gyro corrections (gyro_calibration.h): omega = (gyro - bias) / scale.
  Eigen::Vector3d gyro_bias_radps = Eigen::Vector3d::Zero();
  Eigen::Vector3d gyro_scale = Eigen::Vector3d::Ones();
  double lag_s = 0.5;              // time between the samples of a pair
  double min_rotation_rad = 0.2;   // pairs that turned less are skipped
  // Pairs whose gyro coverage has a gap longer than this (s) are skipped:
  // integration across a gap is not a rotation measurement.
  double max_gyro_gap_s = 0.1;
  double huber_delta_uT = 0.0;     // 0: 3 x the RMS residual of the unaligned start, >= 0.1 uT
  int max_iterations = 20;
};

struct MagAlignmentSummary {
  bool ok = false;
  std::string message;
  // c in magnetometer axes to the body (gyro) frame: m_body = R_body_mag c.
  Eigen::Matrix3d r_body_mag = Eigen::Matrix3d::Identity();
  Eigen::Vector3d rotation_vector_rad = Eigen::Vector3d::Zero();  // log(R_body_mag)
  double angle_rad = 0.0;                                         // |rotation_vector|
  // 1-sigma uncertainty of each rotation-vector component (rad); the
  // largest is what the gate judges.
  Eigen::Vector3d std_rad = Eigen::Vector3d::Constant(NAN);
  std::size_t pairs = 0;
  double residual_rms_uT = NAN;            // per residual component, aligned
  double residual_rms_unaligned_uT = NAN;  // the same with R_body_mag = I
  int iterations = 0;
};

// Estimates R_body_mag from corrected magnetometer samples (c = S^-1
// (mag_raw - h), uT, time order) and gyro samples (rad/s, body frame, time
// order). ok = false with a message when there are fewer than 20 usable
// pairs (the device did not turn, or the streams do not overlap). Never
// throws.
MagAlignmentSummary AlignMagToGyro(const std::vector<Vec3Sample>& mag_corrected_uT,
                                   const std::vector<Vec3Sample>& gyro_radps,
                                   const MagAlignmentOptions& options = {});

// The orthogonal factor R of a distortion D = S R (S symmetric positive
// definite): the true R_mag_body of a simulated magnetometer whose matrix is
// D. D must be invertible.
Eigen::Matrix3d OrthogonalFactor(const Eigen::Matrix3d& d);

}  // namespace magmap
