// The tiled field solve for large grids (docs/ARCHITECTURE.md, "Survey
// mode", "Large grids"). Once the heading knots and the device iron are
// fixed (by a coarse global solve), every magnetometer window is linear in
// the field nodes:
//   r = (A F(p) - y) / sigma,   A = S M^T Rz(theta)^T (body; I for world
//   tracks),  y = m - h,  F(p) = sum_k w_k F_k (bilinear),
// and so are the smoothness, curl-free and prior terms of map_costs.h. The
// normal equations of one tile (its nodes, the windows whose cell lies in
// it, the same terms restricted to it) are assembled directly and solved by
// a sparse LDL^T factorisation; the robust loss by iteratively reweighted
// least squares (the weight rho'(s) of each window at the last solution:
// the same minimum as Ceres' loss function, Triggs et al. 2000, "Bundle
// Adjustment - A Modern Synthesis", Sec. 3.3). Tiles overlap by a margin
// so that the truncated smoothness at a tile's edge does not reach its core,
// and are blended by a partition of unity across the core boundaries.
// Private to the mapper.
#pragma once

#include <cstddef>
#include <functional>
#include <vector>

#include <Eigen/Core>

#include "magmap/mapper/map_solver.h"
#include "magmap/navcore/frames.h"
#include "magmap/navcore/site_map.h"

namespace magmap::mapper_internal {

// The robust weight rho'(s) of a squared whitened residual s (the factor by
// which the loss scales the window's information), and rho(s) itself
// (Ceres' definitions): the reweighted solves here and the map solver's
// layers and hold-out scores use both.
double RobustWeightOf(RobustLoss loss, double scale, double s);
double RobustCostOf(RobustLoss loss, double scale, double s);

// One window, linear in the field once heading and iron are fixed.
struct LinearWindow {
  Eigen::Vector2d p_en_m = Eigen::Vector2d::Zero();
  Eigen::Matrix3d A = Eigen::Matrix3d::Identity();  // prediction = A F(p) + (m - y)
  Eigen::Vector3d y_uT = Eigen::Vector3d::Zero();   // m - h
  double sigma_uT = 1.0;
};

// The map-prior terms (MapSolverOptions' meaning and units).
struct FieldTerms {
  double curvature_roughness_uT_per_m = 3.0;
  double gradient_roughness_uT = 30.0;
  double wmm_prior_sigma_uT = 25.0;     // E and N
  double wmm_prior_sigma_up_uT = 25.0;  // U
  double curl_sigma_uT = 0.05;  // 0: no curl term
  // Vertical currents: cells near them have no curl term (CellInCurlHole).
  std::vector<Eigen::Vector2d> curl_holes_en_m;
  double curl_hole_radius_m = 1.0;
  Eigen::Vector3d prior_enu_uT = Eigen::Vector3d::Zero();
  RobustLoss loss = RobustLoss::kCauchy;
  double loss_scale = 3.0;
  int robust_iterations = 6;  // reweighted solves after the plain one
};

// mu0 in uT m / A.
inline constexpr double kMu0_uT_m_per_A = 4e-7 * kPi * 1e6;

// Whether cell (i, j) of g (nodes (i, j) .. (i + 1, j + 1)) has no
// curl-free term: its centre within radius_m of one of the holes (the
// vertical currents of MapSolverOptions), or a hole inside it or on its
// border (so a grid coarser than the radius still frees the cells around
// the current).
bool CellInCurlHole(const GridSpec& g, int i, int j, const std::vector<Eigen::Vector2d>& holes_en_m,
                    double radius_m);

// The circulation of the bilinear field F (3 values per node, ENU uT)
// around cell (i, j), uT m:
//   s [(N_10 - N_00) + (N_11 - N_01) - (E_01 - E_00) - (E_11 - E_10)] / 2,
// the cell's mean curl (CurlFreeCost) times its area. Summed over cells it
// is the circulation around their outline (Stokes): mu0 I around a
// vertical current I.
double CellCirculation_uT_m(const GridSpec& g, const std::vector<double>& F, int i, int j);

// The current each of the holes (vertical currents on one grid) carries in
// the field F: the circulation over its cells (CellInCurlHole with its own
// location) divided by mu0, upward positive. A cell within the radius of
// two currents counts for the nearer one only (the cell's centre; the
// first of equals), so overlapping holes split their cells and the total
// circulation is counted once.
struct HoleCurrent {
  double current_A = 0.0;
  std::size_t cells = 0;
};
std::vector<HoleCurrent> MeasureHoleCurrents(const GridSpec& g, const std::vector<double>& F,
                                             const std::vector<Eigen::Vector2d>& holes_en_m,
                                             double radius_m);

struct TileOptions {
  int core_nodes = 160;    // core side of a tile (nodes)
  int overlap_nodes = 16;  // margin solved around the core on each side
  int num_threads = 2;     // tiles solved at once
};

struct TiledSolveStats {
  int tiles = 0;
  int max_iterations = 0;         // solves of the busiest tile (plain + reweighted)
  std::size_t max_tile_nodes = 0;
  double cost = 0.0;              // sum of the tiles' final costs (their cores overlap)
};

// Solves the field on `grid` (3 values per node, ENU uT) from the windows
// (positions outside the grid are ignored). `progress(tile, tiles)` is called
// after every tile (from the solving threads, serialised). Throws
// RuntimeError when a tile's normal matrix cannot be factorised.
std::vector<double> SolveFieldTiled(const GridSpec& grid, const std::vector<LinearWindow>& windows,
                                    const FieldTerms& terms, const TileOptions& tiles,
                                    const std::function<void(int, int, double)>& progress,
                                    TiledSolveStats* stats);

// The factorisation SolveFieldDirect uses (for the solve report).
const char* DirectFactorisationName();

// One grid solved whole (a single tile without margins); the tiles use it.
// `iterations` (may be null) gets the number of factorisations.
std::vector<double> SolveFieldDirect(const GridSpec& grid, const std::vector<LinearWindow>& windows,
                                     const FieldTerms& terms, int* iterations, double* cost);

}  // namespace magmap::mapper_internal
