// Declared magnetised columns as sources of the map solve (docs/
// ARCHITECTURE.md, "Survey mode", "Magnetised columns";
// MapSolverOptions::magnetic_columns). Private to the mapper.
//
// A steel column is magnetised by the earth field (strongly along its
// axis) and carries remanence of its own and of its welds and joints. Its
// field falls as 1/r^3 of the distance to its pieces: between survey lanes
// 2.5 m apart, with the column midway, the lanes see it at 1.25 m and a
// line 2.5 m away sees a fraction of that, which no smoothness prior of the
// grid can carry from the lanes (it interpolates, the field decays). So the
// column is a source: a vertical line of pieces (column_piece_m) from bottom_m to
// top_m (relative to the walking plane), each a uniformly magnetised piece
// with an unknown moment (3, A m^2, ENU), and the map's smoothness, curl
// and prior terms apply to the grid's field less the columns' field:
//   F_node = F_smooth,node + sum_c G_c(node) y_c,
// G_c (3 x 3K) the field per unit moment of each piece. The windows see the
// grid's total field, as before; only what the prior calls smooth changes.
#pragma once

#include <vector>

#include <Eigen/Core>

#include "magmap/mapper/map_solver.h"

namespace magmap::mapper_internal {

// mu0 / (4 pi) in uT m^3 / (A m^2): a dipole's field constant.
inline constexpr double kDipoleConstant_uT_m3_per_Am2 = 0.1;

// One column's field, linear in its pieces' moments.
class ColumnModel {
 public:
  ColumnModel(const ColumnLocation& c, const MapSolverOptions& options);

  int Pieces() const { return pieces_; }
  int Parameters() const { return 3 * pieces_; }
  // Whether a point of the walking plane (site E, N) lies within reach.
  bool Reaches(const Eigen::Vector2d& p_en_m) const {
    return (p_en_m - at_).squaredNorm() < reach_m_ * reach_m_;
  }
  // The field at p (ENU, uT) per unit moment of each piece (3 x 3K, piece
  // k's moment in columns 3k..3k+2), tapered by a smooth step to 0 over the
  // last taper_m of the reach (beyond it the grid carries what is left).
  Eigen::MatrixXd FieldMatrix(const Eigen::Vector2d& p_en_m) const;

 private:
  Eigen::Vector2d at_;
  double bottom_m_, top_m_;
  int pieces_;
  int points_per_piece_;
  double core2_m2_;
  double reach_m_, taper_m_;
};

}  // namespace magmap::mapper_internal
