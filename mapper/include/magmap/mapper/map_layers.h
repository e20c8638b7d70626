// The layers derived from a solved field grid: deviation, intensity and its
// anomaly, inclination, coverage, and the uncertainty of the field and of
// the deviation.
//
// With F = (F_E, F_N, F_U) at a node and F0 the WMM field at the site:
//   deviation   delta = atan2(F_E, F_N) - atan2(F0_E, F0_N)   (deg, (-180, 180])
//   intensity   |F|;  anomaly |F| - |F0|                       (uT)
//   inclination atan2(-F_U, |F_h|)                             (deg, positive down)
//   coverage    distance from the node to the nearest survey window (m)
//
// Uncertainty (docs/ARCHITECTURE.md, "Survey mode: uncertainty"). The exact
// marginal covariance of 10^4..10^6 node blocks is out of reach (ceres::
// Covariance factors the whole problem and returns dense blocks), so it is
// approximated in three parts:
//  1. the estimation noise: the node-scalar information matrix A of the
//     linearised problem (data w w^T / sigma^2 times the robust weight, the
//     smoothness stencils, the prior) is inverted on a local patch of
//     (2r+1)^2 nodes around each node (its centre diagonal element). The
//     field's correlation length under the smoothness prior is a few nodes,
//     so the patch captures the local data density and the smoothing; it is
//     slightly optimistic because the nodes outside the patch are held
//     fixed. The same scalar A serves the three components (a rotation
//     does not change the information of an isotropic sample).
//  2. the resolution error: where the field bends faster than the grid and
//     the survey can follow, interpolating between data at distances d and
//     2D - d on either side errs by at most the bound of linear
//     interpolation, |f - L| <= f'' (x - a)(b - x) / 2:
//        sigma_res = c_res * kappa * (d (2D - d) + (s/2)^2) / 2,
//     kappa the local curvature of the solved field (second differences, uT/m^2),
//     d the coverage distance, D the half gap (the largest coverage
//     distance within the patch, at least d; beyond the data's edge D = d
//     and the bound is the one-sided Taylor remainder d^2 kappa / 2), s the
//     spacing (the bilinear error inside a cell, s^2/8 kappa, is of the
//     same form), c_res a calibration constant;
//  3. the position error: |grad F| sigma_pos of the nearby windows.
// sigma_F^2 = (1) + (2)^2 + (3)^2 per horizontal component, and
//   sigma_delta^2 = sigma_F^2 / |F_h|^2 + sigma_heading^2
// with sigma_heading the heading uncertainty of the tracks (common to the
// whole map). tests/mapper check the calibration on simulated truth.
#pragma once

#include <cmath>

#include <vector>

#include <Eigen/Core>

#include "magmap/navcore/site_map.h"

namespace magmap {

struct UncertaintyOptions {
  int patch_radius = 3;           // nodes: a 7 x 7 patch
  // c_res. 0.7 since the map's roughness went from 3 to 8 uT/m (rougher
  // solved fields have more curvature kappa): at 1.0, 99.9-100 % of the
  // demo route's points had |F_a error| <= 2 sigma (docs/ARCHITECTURE.md).
  double resolution_gain = 0.7;
  double max_sigma_deviation_deg = 90.0;  // clamp (a map with |F_h| near 0 knows nothing)
};

// Fills the deviation, intensity, anomaly and inclination layers of a floor
// from its F_E, F_N, F_U layers (which must exist).
void ComputeFieldLayers(FloorMap* floor, const Eigen::Vector3d& wmm_field_enu_uT);

// Distance (m) from every node to the nearest of `points` (ENU east/north),
// exact within kExactCells cells of a point, then propagated (a vector
// distance transform, error below a few cm on grids of 0.5 m). +inf when
// there are no points.
std::vector<double> DistanceToNearest(const GridSpec& grid,
                                      const std::vector<Eigen::Vector2d>& points);

// How closely a survey covers the area it spans: the distance to the
// nearest sample (`coverage`, DistanceToNearest's) over the nodes inside
// the convex hull of `points` and within max_m of a sample (the surveyed
// area, without a hull's unwalked bays), median and 90th percentile. Lines
// walked s apart leave the nodes between them up to s/2 from a sample
// (90th percentile ~0.45 s). nodes = 0 (and NaN) with fewer than 3 points
// or a degenerate hull.
struct SurveyCoverage {
  std::size_t nodes = 0;
  double p50_m = NAN;
  double p90_m = NAN;
};
SurveyCoverage SurveyCoverageOf(const GridSpec& grid, const std::vector<Eigen::Vector2d>& points,
                                const std::vector<double>& coverage, double max_m = 3.0);

// The node-scalar information matrix A of a floor: symmetric, coupling only
// nodes at most two apart along each axis (the widest stencil of the
// problem, the second difference, gives c c^T entries two nodes apart), so
// it is stored as 25 coefficients per node (5 x 5 offsets), 200 bytes a
// node, without the index overhead of a general sparse matrix.
class GridInformation {
 public:
  explicit GridInformation(const GridSpec& grid);
  const GridSpec& grid() const { return grid_; }
  // A(a, b) += v; the nodes must be at most two apart along each axis.
  void Add(std::size_t a, std::size_t b, double v);
  // A += scale * c c^T over the stencil nodes[0..n).
  void AddOuter(const std::size_t* nodes, const double* c, int n, double scale);
  double Get(std::size_t a, std::size_t b) const;  // 0 beyond two apart

 private:
  int Slot(std::size_t a, std::size_t b) const;  // -1 beyond two apart
  GridSpec grid_;
  std::vector<double> coeff_;  // node * 25 + (dj + 2) * 5 + (di + 2)
};

// Part 1 above: the centre diagonal of the inverse of A restricted to the
// patch around each node (A symmetric positive definite). Nodes whose patch
// holds no data (`has_data` false for the whole patch) and has the same
// shape share one value computed once.
std::vector<double> PatchVariance(const GridInformation& information,
                                  const std::vector<char>& has_data, int patch_radius);

// The local curvature kappa (uT/m^2) of the horizontal field at every node:
// sqrt(sum over E, N of F_xx^2 + 2 F_xy^2 + F_yy^2), from second
// differences (one-sided at the border).
std::vector<double> HorizontalCurvature(const FloorMap& floor);

// Layers sigma_F_{E,N,U}_uT and sigma_deviation_deg from the parts above.
// `variance_uT2` is part 1, `coverage_m` the distance to the nearest window,
// `gradient_sigma_uT` part 3 per node, `heading_sigma_rad` the tracks' one.
void ComputeUncertaintyLayers(FloorMap* floor, const std::vector<double>& variance_uT2,
                              const std::vector<double>& coverage_m,
                              const std::vector<double>& gradient_sigma_uT,
                              double heading_sigma_rad, const UncertaintyOptions& options);

}  // namespace magmap
