// The survey map solve: one joint least-squares problem (Ceres) that turns
// survey tracks into the site's world-fixed magnetic field per floor, the
// heading correction of every track, and optionally the device's iron.
//
// Unknowns (DESIGN.md, "Survey mode"; equations in docs/ARCHITECTURE.md):
//   F_ij      per floor, the field (ENU, uT) at each grid node; bilinear
//             between nodes (site_map.h);
//   theta_k   per body track, heading-correction knots every
//             ~knot_interval_s, linear between them: R_enu_body(t) =
//             Rz(theta(t)) R_lvl_body(t). theta(t_0) is the heading offset;
//             -dtheta/dt is the gyro's vertical bias;
//   h, S      per body track, the device hard and soft iron (optional);
//   mu        the mounting offset (optional, shared).
// Residuals: each magnetometer window against S M^T Rz^T F(p) + h (or F(p)
// for world-frame tracks) under a robust loss; thin-plate and membrane
// smoothness between neighbouring nodes; a weak per-node prior toward the
// WMM field (tighter on F_U); a random walk on the gyro bias and a weak
// prior on its size; the direction of travel, its sigma re-estimated per
// track from the walk; priors on the iron (and on the isotropic scale of
// S). Windows of body tracks that the robust solution puts far beyond the
// loss scale (bursts of corrupted samples) are dropped and the solve goes
// on a few iterations; runs of them lasting a second or more (disturbance
// episodes) then go back in, each with its own additive offset. Sparse
// normal Cholesky (SuiteSparse) for the normal equations, CGNR with a
// Jacobi preconditioner for very large grids.
//
// The result is a SiteMap with the field layers and every derived layer
// (map_layers.h) and a summary. No I/O: the caller stores it.
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "magmap/mapper/map_layers.h"
#include "magmap/mapper/survey_track.h"
#include "magmap/navcore/site_map.h"

namespace magmap {

// A floor to solve: its index, height and grid (at least 2 x 2 nodes).
struct FloorGridSpec {
  int floor_index = 0;
  double height_m = 0.0;
  GridSpec grid;
};

enum class RobustLoss { kNone, kHuber, kCauchy };
const char* RobustLossName(RobustLoss l);  // "none", "huber", "cauchy"
bool ParseRobustLoss(const std::string& text, RobustLoss* out);

// kTiled: the heading knots and iron from a global solve on a coarser grid,
// then the field (linear once they are fixed) tile by tile, overlapping
// tiles blended (docs/ARCHITECTURE.md, "Survey mode", large grids).
enum class LinearSolver { kAuto, kSparseCholesky, kCgnr, kTiled };
const char* LinearSolverName(LinearSolver s);  // "auto", "sparse_cholesky", "cgnr", "tiled"
bool ParseLinearSolver(const std::string& text, LinearSolver* out);

enum class IronEstimation {
  kAuto,      // hard and soft iron when the track's iron is not known, nothing otherwise
  kNone,      // hold the track's S and h
  kHard,      // estimate h (S held)
  kHardSoft,  // estimate h and S
};
const char* IronEstimationName(IronEstimation e);  // "auto", "none", "hard", "hard_soft"
bool ParseIronEstimation(const std::string& text, IronEstimation* out);

// Progress of one solver iteration (for the stderr report).
struct SolveIteration {
  int stage = 1;        // 1: least squares start, 2: robust loss, 3: a tile done
                        // (tiled solve: iteration = tiles done)
  int iteration = 0;
  double cost = 0.0;
  double gradient_max_norm = 0.0;
  double step_norm = 0.0;
  double elapsed_s = 0.0;
};

// A vertical current through a floor's walking plane, site frame
// (MapSolverOptions::vertical_currents).
struct CurrentLocation {
  int floor_index = 0;
  double east_m = 0.0;
  double north_m = 0.0;
};

// A magnetised steel column (or post) through a floor's walking plane, site
// frame (MapSolverOptions::magnetic_columns): where it stands and how far
// it reaches below and above the plane the survey device is carried in
// (m, up positive; a column from the slab to the ceiling, with the device
// carried 1.3 m above the floor, is about -1.6 to +2.2).
struct ColumnLocation {
  int floor_index = 0;
  double east_m = 0.0;
  double north_m = 0.0;
  double bottom_m = -1.6;
  double top_m = 2.2;
};

struct MapSolverOptions {
  // Map prior. Smoothness discretises the energies
  //   int |d2F|^2 dA / rho^2   (thin plate; rho: curvature roughness, uT/m)
  //   int |dF|^2 dA / gamma^2  (membrane; gamma: gradient roughness, uT)
  // on the grid, so their weight does not depend on the spacing.
  // 8 uT/m: on the demo survey, with the tilt smoothed (survey_track.h),
  // the residual RMS after the solve falls to about the windows' noise
  // (0.091 uT against 0.3 uT / sqrt(12 samples)), where 3 left it at 0.17,
  // twice that: the map was smoother than the data. Node field median 0.90
  // uT at 8 against 1.25 at 3 (iron estimated); docs/ARCHITECTURE.md.
  double curvature_roughness_uT_per_m = 8.0;
  // Continuation: stages 0-1 and the robust stage until the outlier windows
  // are dropped solve with this (smoother) roughness, then the map goes on
  // at curvature_roughness_uT_per_m. A rough map fitted in plain least
  // squares bends into a 2-s burst of corrupted samples (an elevator
  // passing), and the robust loss then finds no outlier to reject (demo
  // survey, 5 % corrupted, 12 uT/m: route 90th percentile 18 deg from the
  // start, 3.9 with the continuation). Body tracks only (world-frame samples
  // have no iron or heading for a burst to bend). 0, or at least
  // curvature_roughness: none.
  double start_curvature_roughness_uT_per_m = 3.0;
  double gradient_roughness_uT = 30.0;
  // The curvature roughness from the data (map_solver.cc, SelectRoughness):
  // at the robust solution, with the headings and iron held (the field is
  // then linear), the field is fitted again with every other
  // roughness_holdout_block_s of each track left out (two folds: a left-out
  // block is predicted from the lanes beside it, the situation between
  // lanes), for roughnesses a factor of 2 apart around
  // curvature_roughness_uT_per_m, at most roughness_factor_max away; the
  // hold-out score is the robust loss of the left-out windows' prediction
  // residuals, its minimum is refined by a parabola in log rho, and the
  // solve goes on with that roughness (summary: the candidates and scores).
  // Off by default: on the demo building it picks the roughest candidate,
  // better for the route's 90th percentile, worse for the field at the
  // nodes, and costs 2 factorisations per candidate (8 on the demo;
  // docs/ARCHITECTURE.md). roughness_factor_max must be 2 or more.
  bool select_roughness = false;
  double roughness_holdout_block_s = 30.0;
  double roughness_factor_max = 4.0;
  double wmm_prior_sigma_uT = 25.0;  // per node, E and N: only where data are thin does it matter
  // Per node, U, when a body track's hard iron is estimated (else U takes
  // wmm_prior_sigma_uT too). Smaller: with the hard iron estimated from a
  // level walk it is what fixes the uniform part of F_U (map_costs.h,
  // NodePriorCost); at a node with data the data still outweigh it by far.
  double wmm_prior_sigma_up_uT = 5.0;
  // The curl-free constraint dF_N/dE = dF_E/dN per cell (map_costs.h), its
  // sigma in uT over a cell; 0 leaves it out.
  double curl_sigma_uT = 0.05;
  // Vertical currents through the walking plane that the site is known to
  // have (power risers, cable bundles through the slab: from the building's
  // plans). There curl F = mu0 J is not 0, and the curl-free term would
  // spread the current's circulation (mu0 I: 15 uT m for 12 A) over the
  // unobserved cells between lanes, a ramp of several uT tens of metres
  // long (demo building: docs/ARCHITECTURE.md, "Vertical currents"). The
  // term is left out of the cells whose centre lies within
  // current_radius_m of one (on its floor) or that it touches, where the
  // solve then puts the circulation; MapSolveSummary::currents gives the
  // current the map holds (currents closer than twice the radius share
  // cells, and each one's figure then holds both; a current on the grid's
  // border has cells on one side only, and its figure is a part).
  // They are not found from the data: a magnetised column between lanes
  // leaves as much circulation in a fit without the term as a riser of a
  // few amperes does (the same docs section).
  std::vector<CurrentLocation> vertical_currents;
  double current_radius_m = 1.0;
  // Magnetised steel columns the site is known to have (the structural
  // grid of the building's plans). A column's field falls as 1/r^3: the
  // lanes beside it see its near field, and the smoothness prior carries
  // that field too far between the lanes (demo building: 2.5-2.8 uT of map
  // error 2.5 m from a column, where the route passes; docs/
  // ARCHITECTURE.md, "Magnetised columns"). A declared column is a source
  // of the solve: column_piece_m pieces from bottom_m to top_m, each with a
  // moment (3 unknowns, A m^2) and a prior of column_moment_sigma_Am2 per
  // axis toward none, whose field (within column_reach_m, tapered to 0
  // over its last third; a softened dipole line of column_core_m) the
  // smoothness, curl and prior terms take out of the grid's before they
  // apply (column_sources.h). The grid still holds the whole field, the
  // columns' included. Joint solve only: the tiled path and the roughness
  // by hold-out refuse them (InputError).
  std::vector<ColumnLocation> magnetic_columns;
  static constexpr int kMaxColumnPieces = 400;
  double column_piece_m = 0.5;
  double column_moment_sigma_Am2 = 50.0;
  double column_reach_m = 6.0;
  double column_core_m = 0.2;
  // Noise of a window beyond the sensor's: what a bilinear grid cannot
  // represent, and the field change across the position uncertainty.
  double model_sigma_uT = 0.3;
  double position_gradient_uT_per_m = 3.0;

  // Heading correction of body tracks.
  double knot_interval_s = 20.0;
  double gyro_bias_rw_radps_per_sqrt_s = 5e-5;  // random walk of the vertical bias
  double gyro_bias_sigma_radps = 0.02;          // prior on its size (~1 deg/s)
  // Rescale each track's direction-of-travel sigmas by the variance
  // component estimate from the stage-1 residuals (map_solver.cc), the
  // factor bounded to [min, max].
  bool estimate_heading_sigma = true;
  double heading_sigma_factor_min = 0.2;
  double heading_sigma_factor_max = 4.0;
  bool estimate_mounting_offset = false;
  double mounting_offset_sigma_rad = 0.2;       // prior around the tracks' value

  // Device iron.
  IronEstimation iron = IronEstimation::kAuto;
  double hard_iron_sigma_uT = 200.0;          // prior when the iron is unknown (free)
  double known_hard_iron_sigma_uT = 2.0;      // prior around a profile's h
  // Prior around S (identity or the profile's), per element. A level walk
  // observes S only through its turns and the smoothness between lanes
  // walked both ways: tighter than the few % a device may have, so that the
  // smoothness prior cannot trade the map's anisotropy for S's.
  double soft_iron_sigma = 0.01;
  // Prior on the isotropic scale tr(S)/3 of an estimated S, relative: the
  // survey cannot observe it (a scale of S is a scale of the map).
  double soft_iron_scale_sigma = 0.002;
  // Prior on the scale of an estimated S along the device's mean vertical
  // (map_costs.h, SoftIronAxisScaleCost), relative; 0 leaves it out (the
  // default: on the full demo survey 0.002 took the node field median from
  // 1.10 to 1.05 uT, iron estimated, but on its first four minutes it took
  // the F_N calibration from 94 % to 86 %; docs/ARCHITECTURE.md).
  double soft_iron_axis_scale_sigma = 0.0;

  // Robust loss on the magnetometer windows, scale in sigmas (whitened).
  RobustLoss loss = RobustLoss::kCauchy;
  double loss_scale = 3.0;
  // At the robust solution, the windows of body tracks beyond this many
  // loss scales (and their neighbours in time beyond one scale) are taken
  // out of the problem, the heading sigmas estimated again, and the solve
  // goes on for drop_outlier_iterations more (map_solver.cc,
  // DropOutlierWindows); 0 keeps them under the loss.
  double drop_outlier_scales = 10.0;
  int drop_outlier_iterations = 3;
  // Disturbance episodes (map_solver.cc, FormEpisodes). After the outlier
  // windows are dropped and the solve has gone on without them, the
  // outliers are found again at that solution, and each run of them in
  // time lasting episode_min_s or more (an elevator passing, a phone call:
  // an additive field nearly constant over its seconds) goes back into the
  // fit with its own offset o_e (3, body frame, uT; m = S M^T Rz^T F + h +
  // o_e), estimated with the map: the field's variation inside the episode
  // still informs the map, and the map's continuity along the lane and the
  // lanes beside it fix o_e. The partly corrupted windows at an episode's
  // ends stay dropped; an episode whose median window is still beyond 3 loss
  // scales with its offset fitted is dropped after all (noise, not an
  // offset), and so is any of its windows beyond drop_outlier_scales.
  // episode_offset_sigma_uT: a weak prior on o_e toward 0 (conditioning
  // only). Needs drop_outlier_scales > 0; body tracks on the joint solve
  // (the tiled path keeps all windows under the loss). Demo survey, 5 %
  // corrupted in 2-s bursts of 20-60 uT (bench "Survey map solve"): the
  // change of the navigation-route median error 17.7 % -> 3.1 % (seed 11;
  // worst of seeds 11-13 4.7 %), node deviation 4.0 -> 0.5 %, node field
  // 2.1 -> 0.4 %; the clean survey forms no episode (figures unchanged);
  // docs/ARCHITECTURE.md, "Survey mode", episodes. episode_min_s: shorter
  // runs stay dropped (on the clean 20-minute speed survey the only runs
  // are of 0.55-0.65 s, next to steel: field the grid cannot resolve, which
  // an offset would take out of the map).
  bool episode_offsets = true;
  double episode_min_s = 1.0;
  double episode_offset_sigma_uT = 100.0;

  // Solver.
  int max_iterations = 12;
  int start_iterations = 5;  // stage 1 (no robust loss) before stage 2
  // Stage 0: one linear solve of the field alone (headings and iron held)
  // before the joint stages (map_solver.cc says why).
  bool field_first = true;
  double function_tolerance = 1e-3;
  LinearSolver linear_solver = LinearSolver::kAuto;
  std::size_t cgnr_above_nodes = 400000;  // auto: CGNR above this many nodes
  // auto: the tiled solve when every window is world-frame (the field is
  // then the only unknown: one direct solve per tile, the robust loss by
  // reweighting), or when a floor has more nodes than this (before
  // CGNR is considered). Tiles: a core of tile_core_nodes^2 nodes solved
  // with tile_overlap_nodes more on every side; the global solve that fixes
  // the headings and iron of body tracks uses about tile_coarse_nodes per
  // floor.
  std::size_t tile_above_nodes = 250000;
  int tile_core_nodes = 160;
  int tile_overlap_nodes = 16;
  std::size_t tile_coarse_nodes = 40000;
  int num_threads = 2;

  UncertaintyOptions uncertainty;
  // Called after every solver iteration (stderr progress at the edge).
  std::function<void(const SolveIteration&)> progress;

  // Nothing (empty field) when every option is usable, else the first that
  // is not and what is wrong with it: what the solve divides by (the prior and
  // heading sigmas, the roughnesses, the loss scale, the knot interval)
  // must be > 0; the other numbers >= 0 and finite (curl_sigma_uT,
  // model_sigma_uT and soft_iron_axis_scale_sigma among them: 0 leaves
  // their term out; num_threads 0 is one thread); drop_outlier_scales 0
  // (off) or >= 1, roughness_factor_max >= 1, heading_sigma_factor_max >=
  // heading_sigma_factor_min, at least 8 tile core nodes, current
  // locations finite and current_radius_m > 0, column places finite with
  // top_m above bottom_m (both within 100 m), the column_* numbers > 0
  // (at most kMaxColumnPieces pieces a column, a reach of 100 m, a core of
  // 0.01-10 m), and no select_roughness or tiled linear_solver with columns
  // declared. SolveSurveyMap throws
  // InputError (field: the option) when there is a problem.
  struct Problem {
    std::string field, message;  // both empty: none
    bool empty() const { return field.empty(); }
    std::string Text() const { return empty() ? "" : field + ": " + message; }
  };
  Problem Validate() const;
};

// A disturbance episode kept in the fit with its offset
// (MapSolverOptions::episode_offsets).
struct EpisodeSolution {
  double t_begin_s = 0.0;  // first and last window of the episode (log time)
  double t_end_s = 0.0;
  std::size_t windows = 0;
  Eigen::Vector3d offset_body_uT = Eigen::Vector3d::Zero();
};

// What the solve found for one track.
struct TrackSolution {
  std::int64_t id = 0;
  std::string name;
  MagFrame frame = MagFrame::kBody;
  std::size_t windows = 0;
  std::size_t samples = 0;
  std::size_t heading_observations = 0;
  double heading_offset_deg = 0.0;     // theta at the track's start, (-180, 180]
  double mean_gyro_bias_deg_s = 0.0;   // -(theta_end - theta_start) / duration
  std::vector<double> knot_t_s;        // heading knots
  std::vector<double> knot_heading_deg;
  std::vector<double> gyro_bias_deg_s;  // per knot interval
  double heading_residual_rms_deg = NAN;
  double heading_sigma_factor = 1.0;   // the variance component estimate (1: not estimated)
  Eigen::Vector3d hard_iron_uT = Eigen::Vector3d::Zero();
  Eigen::Matrix3d soft_iron = Eigen::Matrix3d::Identity();
  bool iron_estimated = false;
  double rms_before_uT = NAN;  // magnetometer residual RMS, per axis
  double rms_after_uT = NAN;
  double outlier_share = 0.0;
  std::vector<EpisodeSolution> episodes;  // body tracks, in time order
};

// A vertical current of MapSolverOptions::vertical_currents as the map
// holds it.
struct VerticalCurrent {
  CurrentLocation at;
  // The circulation of the map's field around the current's cells over
  // mu0, upward positive (the field turns counter-clockwise seen from
  // above).
  double current_A = 0.0;
  std::size_t cells = 0;  // cells without the curl-free term
};

// A column of MapSolverOptions::magnetic_columns as the solve fitted it.
struct MagneticColumn {
  ColumnLocation at;
  Eigen::Vector3d moment_Am2 = Eigen::Vector3d::Zero();  // sum of its pieces', ENU
};

// How closely the survey covers a solved floor (SurveyCoverageOf,
// map_layers.h: the distance to the nearest sample over the surveyed area,
// median and 90th percentile).
struct FloorSurveyCoverage {
  int floor_index = 0;
  std::size_t nodes = 0;
  double p50_m = NAN;
  double p90_m = NAN;
};

struct MapSolveSummary {
  bool success = false;
  std::string message;       // Ceres' termination text or the failure
  std::string linear_solver;
  int iterations = 0;        // both stages
  double initial_cost = NAN;
  double final_cost = NAN;
  double rms_before_uT = NAN;  // magnetometer residuals, all tracks, per axis
  double rms_after_uT = NAN;
  double outlier_share = 0.0;  // windows beyond 3 loss scales (weight < 0.1)
  std::size_t dropped_windows = 0;  // taken out at the robust solution (body tracks)
  // Outlier runs kept in the fit with an offset each, and their windows
  // (MapSolverOptions::episode_offsets; not counted in dropped_windows).
  std::size_t episodes = 0;
  std::size_t episode_windows = 0;
  // The curvature roughness of the map (the option's, or the selected one),
  // and with select_roughness the candidates tried and their hold-out
  // scores (sum of the robust loss of the left-out windows, whitened).
  double curvature_roughness_uT_per_m = NAN;
  std::vector<double> roughness_candidates_uT_per_m;
  std::vector<double> roughness_holdout_scores;
  // With select_roughness, why no selection was made (empty when it was).
  std::string roughness_note;
  std::vector<VerticalCurrent> currents;  // MapSolverOptions::vertical_currents on the solved floors
  std::vector<MagneticColumn> columns;    // MapSolverOptions::magnetic_columns on the solved floors
  std::vector<FloorSurveyCoverage> coverage;  // per solved floor with samples
  std::size_t nodes = 0;
  std::size_t windows = 0;
  std::size_t samples = 0;
  std::size_t residual_blocks = 0;
  double mounting_offset_deg = 0.0;
  double setup_time_s = 0.0;
  double solve_time_s = 0.0;
  double layers_time_s = 0.0;
  double total_time_s = 0.0;
  std::vector<TrackSolution> tracks;
};

struct MapSolution {
  SiteMap map;  // floors with layers (origin left default: the caller's)
  MapSolveSummary summary;
};

// The first of `currents` that lies outside the grid of its floor among
// `floors` (a current on a floor not listed is not judged), or -1.
int CurrentOutsideItsGrid(const std::vector<CurrentLocation>& currents,
                          const std::vector<FloorGridSpec>& floors);

// The first of options.magnetic_columns on one of `floors` that the solve
// refuses because linear_solver auto solves those floors in tiles (one is
// beyond tile_above_nodes; the tiled solve has no column unknowns), or -1.
int ColumnRefusedByTiling(const MapSolverOptions& options, const std::vector<FloorGridSpec>& floors);

// Solves the map. `wmm_field_enu_uT` is the main field at the site (the
// prior, and the reference of the deviation, anomaly and inclination
// layers). Throws InputError when `options.Validate()` finds a problem
// (field: the option), a floor grid is smaller than 2 x 2, a vertical
// current of a solved floor lies outside its grid, or no track has a window
// on any of the floors; RuntimeError when the solver
// fails (non-finite cost, no usable step).
MapSolution SolveSurveyMap(const std::vector<SurveyTrack>& tracks,
                           const std::vector<FloorGridSpec>& floors,
                           const Eigen::Vector3d& wmm_field_enu_uT,
                           const MapSolverOptions& options = {});

}  // namespace magmap
