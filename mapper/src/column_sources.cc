#include "column_sources.h"

#include <algorithm>
#include <cmath>

namespace magmap::mapper_internal {

namespace {
// Points per piece: one per 0.1 m (a piece seen from 1 m is then a line,
// not a dipole at its middle; its field error is below 0.5 %).
constexpr double kPointSpacing_m = 0.1;
// The taper of the reach: its last third.
constexpr double kTaperShare = 1.0 / 3.0;
}  // namespace

ColumnModel::ColumnModel(const ColumnLocation& c, const MapSolverOptions& options)
    : at_(c.east_m, c.north_m), bottom_m_(c.bottom_m), top_m_(c.top_m),
      core2_m2_(options.column_core_m * options.column_core_m), reach_m_(options.column_reach_m),
      taper_m_(options.column_reach_m * kTaperShare) {
  const double length = top_m_ - bottom_m_;
  pieces_ = std::max(1, static_cast<int>(std::lround(length / options.column_piece_m)));
  points_per_piece_ =
      std::max(1, static_cast<int>(std::ceil(length / pieces_ / kPointSpacing_m)));
}

Eigen::MatrixXd ColumnModel::FieldMatrix(const Eigen::Vector2d& p_en_m) const {
  Eigen::MatrixXd G = Eigen::MatrixXd::Zero(3, Parameters());
  const Eigen::Vector2d d = p_en_m - at_;
  const double rh = d.norm();
  if (rh >= reach_m_) return G;
  double w = 1.0;
  if (rh > reach_m_ - taper_m_) {
    const double u = (reach_m_ - rh) / taper_m_;  // 1 at the taper's start, 0 at the reach
    w = u * u * (3.0 - 2.0 * u);
  }
  const double piece = (top_m_ - bottom_m_) / pieces_;
  const double step = piece / points_per_piece_;
  const double k = w * kDipoleConstant_uT_m3_per_Am2 / points_per_piece_;
  for (int j = 0; j < pieces_; ++j) {
    Eigen::Matrix3d g = Eigen::Matrix3d::Zero();
    for (int q = 0; q < points_per_piece_; ++q) {
      // From the point (on the column's axis) to p, which lies at height 0.
      const double z = bottom_m_ + j * piece + (q + 0.5) * step;
      const Eigen::Vector3d r(d.x(), d.y(), -z);
      // A softened dipole (the core: the column's own cross-section).
      const double r2 = r.squaredNorm() + core2_m2_;
      const double inv_r = 1.0 / std::sqrt(r2);
      const double inv_r3 = inv_r * inv_r * inv_r;
      const double inv_r5 = inv_r3 * inv_r * inv_r;
      g += 3.0 * inv_r5 * (r * r.transpose()) - inv_r3 * Eigen::Matrix3d::Identity();
    }
    G.block<3, 3>(0, 3 * j) = k * g;
  }
  return G;
}

}  // namespace magmap::mapper_internal
