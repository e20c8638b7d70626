// Algebraic (linear least-squares) fits of a quadric to magnetometer
// samples: the starting point of the magnetometer calibration.
//
// Samples m_i of a field of constant magnitude seen through hard and soft
// iron lie on an ellipsoid
//   (m - c)^T M (m - c) = 1,   M symmetric positive definite,
// with centre c = h (the hard iron) and M = (S S^T)^-1 / F^2 for the model
// mag_raw = S mag_true + h of mag_calibration.h (S symmetric: M = S^-2 / F^2).
// Writing the quadric as m^T A m + 2 b^T m + d = 0 makes it linear in
// (A, b, d); the fit minimises the algebraic residual sum (m^T A m + 2 b^T m + d)^2
// under ||(A, b, d)|| = 1 (the smallest right singular vector of the design
// matrix), on samples centred and scaled to unit RMS so the design matrix is
// well conditioned. This is the general quadric fit (e.g. Markovsky, Kukush
// and Van Huffel 2004, "Consistent least squares fitting of ellipsoids",
// Eq. 2, without their bias correction: Ceres refines the result with a
// geometric residual anyway). Smaller models constrain A: diagonal (axis
// gains only) or isotropic (a sphere: offset only).
#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>

#include "magmap/calib/mag_calibration.h"

namespace magmap {

struct EllipsoidFit {
  bool ok = false;
  std::string message;                          // why not ok (not an ellipsoid, too few samples)
  Eigen::Vector3d center_uT = Eigen::Vector3d::Zero();   // c (the hard iron h), body frame
  Eigen::Matrix3d shape_per_uT2 = Eigen::Matrix3d::Identity();  // M in (m-c)^T M (m-c) = 1 (1/uT^2)
  // Mean radius sqrt(1 / cbrt(det M)) (uT): the field magnitude for det S = 1.
  double MeanRadius_uT() const;
};

// Fits the quadric of `model` (offset: a sphere; diagonal: an axis-aligned
// ellipsoid; full: any ellipsoid) to samples in uT. Returns ok = false with a
// message when there are fewer samples than unknowns or the fitted quadric
// is not an ellipsoid (M not positive definite: typical for samples that
// cover a plane or a narrow cone of directions). Never throws.
EllipsoidFit FitEllipsoidAlgebraic(const std::vector<Eigen::Vector3d>& mag_uT, MagModel model);

// The soft iron S (symmetric positive definite) of an ellipsoid for a field
// of magnitude field_uT: S = (field_uT * sqrt(M))^-1, sqrt the symmetric
// square root. Precondition: M positive definite, field_uT > 0.
Eigen::Matrix3d SoftIronFromShape(const Eigen::Matrix3d& shape_per_uT2, double field_uT);

}  // namespace magmap
