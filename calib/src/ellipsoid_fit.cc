// Algebraic quadric fits (see ellipsoid_fit.h for the model and source).
#include "magmap/calib/ellipsoid_fit.h"

#include <cmath>

#include <Eigen/Eigenvalues>
#include <Eigen/SVD>

namespace magmap {

double EllipsoidFit::MeanRadius_uT() const {
  const double det = shape_per_uT2.determinant();
  return det > 0.0 ? 1.0 / std::sqrt(std::cbrt(det)) : NAN;
}

Eigen::Matrix3d SoftIronFromShape(const Eigen::Matrix3d& shape_per_uT2, double field_uT) {
  // M = W^2 / F^2 with W = S^-1 symmetric, so W = F sqrt(M) and S = W^-1.
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(shape_per_uT2);
  const Eigen::Vector3d inv_sqrt = eig.eigenvalues().cwiseSqrt().cwiseInverse() / field_uT;
  return eig.eigenvectors() * inv_sqrt.asDiagonal() * eig.eigenvectors().transpose();
}

EllipsoidFit FitEllipsoidAlgebraic(const std::vector<Eigen::Vector3d>& mag_uT, MagModel model) {
  EllipsoidFit fit;
  // Unknowns of m^T A m + 2 b^T m + d = 0: A (1, 3 or 6), b (3), d (1).
  const int n_quad = model == MagModel::kOffset ? 1 : model == MagModel::kDiagonal ? 3 : 6;
  const int n_par = n_quad + 4;
  const int n = static_cast<int>(mag_uT.size());
  if (n < n_par + 1) {
    fit.message = "too few samples for an algebraic fit";
    return fit;
  }
  // Centre and scale the samples: the design matrix mixes squares, linear
  // terms and a constant, whose columns differ by the square of the values
  // (hundreds of uT for a phone's hard iron) without it.
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const auto& m : mag_uT) mean += m;
  mean /= n;
  double ss = 0.0;
  for (const auto& m : mag_uT) ss += (m - mean).squaredNorm();
  const double scale = std::sqrt(ss / n);
  if (!(scale > 0.0) || !std::isfinite(scale)) {
    fit.message = "all samples are equal";
    return fit;
  }
  Eigen::MatrixXd design(n, n_par);
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector3d x = (mag_uT[i] - mean) / scale;
    int c = 0;
    if (model == MagModel::kOffset) {
      design(i, c++) = x.squaredNorm();
    } else {
      design(i, c++) = x.x() * x.x();
      design(i, c++) = x.y() * x.y();
      design(i, c++) = x.z() * x.z();
      if (model == MagModel::kFull) {
        design(i, c++) = 2.0 * x.x() * x.y();
        design(i, c++) = 2.0 * x.x() * x.z();
        design(i, c++) = 2.0 * x.y() * x.z();
      }
    }
    design(i, c++) = 2.0 * x.x();
    design(i, c++) = 2.0 * x.y();
    design(i, c++) = 2.0 * x.z();
    design(i, c++) = 1.0;
  }
  // The smallest right singular vector: via the eigenvectors of D^T D (a
  // 10x10 at most) so 1e5 samples cost one pass, not an N x N SVD.
  const Eigen::MatrixXd normal = design.transpose() * design;
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(normal);
  const Eigen::VectorXd v = eig.eigenvectors().col(0);
  Eigen::Matrix3d a = Eigen::Matrix3d::Zero();
  int c = 0;
  if (model == MagModel::kOffset) {
    a = v(c++) * Eigen::Matrix3d::Identity();
  } else {
    a(0, 0) = v(c++);
    a(1, 1) = v(c++);
    a(2, 2) = v(c++);
    if (model == MagModel::kFull) {
      a(0, 1) = a(1, 0) = v(c++);
      a(0, 2) = a(2, 0) = v(c++);
      a(1, 2) = a(2, 1) = v(c++);
    }
  }
  const Eigen::Vector3d b(v(c), v(c + 1), v(c + 2));
  const double d = v(c + 3);
  // The sign of the singular vector is arbitrary: make A's trace positive.
  double sign = a.trace() >= 0.0 ? 1.0 : -1.0;
  a *= sign;
  const Eigen::Vector3d bs = b * sign;
  const double ds = d * sign;
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig_a(a);
  if (!(eig_a.eigenvalues().minCoeff() > 0.0)) {
    fit.message = "the samples do not lie on an ellipsoid (too few directions covered)";
    return fit;
  }
  // Centre: A x + b = 0; then (x - c)^T A (x - c) = c^T A c - d = k.
  const Eigen::Vector3d center_scaled = -a.ldlt().solve(bs);
  const double k = center_scaled.dot(a * center_scaled) - ds;
  if (!(k > 0.0)) {
    fit.message = "the fitted quadric is empty (not an ellipsoid)";
    return fit;
  }
  // Back to uT: x = (m - mean) / scale.
  fit.center_uT = mean + scale * center_scaled;
  fit.shape_per_uT2 = a / (k * scale * scale);
  fit.ok = fit.center_uT.allFinite() && fit.shape_per_uT2.allFinite();
  if (!fit.ok) fit.message = "the algebraic fit is not finite";
  return fit;
}

}  // namespace magmap
