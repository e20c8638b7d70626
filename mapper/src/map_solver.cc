// The survey map solve (see map_solver.h and docs/ARCHITECTURE.md, "Survey
// mode"). Order of work: assign windows to floors and cells, initialise
// (field = WMM, heading knots from the direction of travel, hard iron from
// the mean residual), build the Ceres problem, solve in stages (the field
// alone; plain least squares from the start, soft iron held; the heading
// sigmas re-estimated; then the robust loss with everything free), and
// derive the layers and the uncertainty from the solution.
#include "magmap/mapper/map_solver.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <map>
#include <memory>
#include <numeric>
#include <string>
#include <utility>

#include <ceres/ceres.h>

#include "magmap/navcore/errors.h"
#include "magmap/navcore/frames.h"
#include "column_sources.h"
#include "field_tiles.h"
#include "map_costs.h"

namespace magmap {
namespace {

using mapper_internal::BodyFieldEpisodeCost;
using mapper_internal::BodyFieldSampleCost;
using mapper_internal::CurlFreeCost;
using mapper_internal::DenseLinearCost;
using mapper_internal::LinearCombinationCost;
using mapper_internal::NodePriorCost;
using mapper_internal::SoftIronAxisScaleCost;
using mapper_internal::SoftIronScaleCost;
using mapper_internal::TravelHeadingCost;
using mapper_internal::RobustCostOf;
using mapper_internal::RobustWeightOf;
using Clock = std::chrono::steady_clock;

// Fewer direction-of-travel observations than this leave the sigma a track
// was built with (the estimate of a variance from a handful is too loose).
constexpr std::size_t kMinHeadingObservationsForSigma = 20;
// Robust iterations before that estimate: the first two take the corrupted
// windows out (their weight falls below a tenth); later ones only polish.
constexpr int kRobustIterationsBeforeSigma = 2;

double Seconds(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double>(b - a).count();
}

struct FloorState {
  FloorGridSpec spec;
  std::vector<double> F;  // 3 per node, ENU uT
  double* Node(std::size_t k) { return &F[3 * k]; }
};

struct Window {
  int track = 0;
  std::size_t sample = 0;
  int floor = 0;  // slot in floors
  BilinearWeights w;
  int knot = 0;   // theta between knots knot, knot + 1
  double u = 0.0;
  double sigma_uT = 1.0;
  int episode = -1;  // slot in its track's episodes (kept with an offset), or -1
};

// A disturbance episode of a body track (MapSolverOptions::episode_offsets):
// a run of windows in time that the robust solution called outliers, fitted
// with one additive offset (body frame, uT). The offset is a Ceres parameter
// block: the episodes of a track are sized once, before any block is added.
struct Episode {
  std::vector<std::size_t> windows;  // kept with the offset, in time order
  double offset_uT[3] = {0.0, 0.0, 0.0};
  bool dropped = false;  // its residuals stayed large with the offset fitted
};

struct TrackState {
  const SurveyTrack* track = nullptr;
  bool body = true;
  double t0 = 0.0, dt = 1.0;  // knot k at t0 + k dt
  std::vector<double> theta;
  double h[3] = {0.0, 0.0, 0.0};
  double s[6] = {1.0, 0.0, 0.0, 1.0, 0.0, 1.0};
  bool est_h = false, est_s = false;
  std::vector<std::size_t> windows;
  std::vector<Episode> episodes;
  // The direction-of-travel sigmas scaled by this factor (variance
  // component estimate after stage 1; 1 before).
  double heading_sigma_factor = 1.0;

  void Knot(double t, int* k, double* u) const {
    const int last = static_cast<int>(theta.size()) - 2;
    const double x = (t - t0) / dt;
    *k = std::clamp(static_cast<int>(std::floor(x)), 0, last);
    *u = std::clamp(x - *k, 0.0, 1.0);
  }
};

// A declared column on a solved floor (MapSolverOptions::magnetic_columns,
// column_sources.h): its model and its pieces' moments (a Ceres parameter
// block, sized before the problem is built).
struct ColumnState {
  std::size_t option = 0;  // its index in the options
  int floor = 0;           // slot in floors
  mapper_internal::ColumnModel model;
  std::vector<double> y;  // 3 per piece, A m^2 (ENU)
};

// Whether any track has device-frame windows (heading knots and iron to
// solve); without, the field is the only unknown.
bool HasBodyWindows(const std::vector<TrackState>& states) {
  for (const TrackState& st : states)
    if (st.body && !st.windows.empty()) return true;
  return false;
}

Eigen::Matrix3d SymFromSix(const double* s) {
  Eigen::Matrix3d m;
  m << s[0], s[1], s[2], s[1], s[3], s[4], s[2], s[4], s[5];
  return m;
}

class ProgressCallback : public ceres::IterationCallback {
 public:
  ProgressCallback(const std::function<void(const SolveIteration&)>* fn, int stage,
                   Clock::time_point start)
      : fn_(fn), stage_(stage), start_(start) {}
  ceres::CallbackReturnType operator()(const ceres::IterationSummary& s) override {
    if (*fn_) {
      SolveIteration it;
      it.stage = stage_;
      it.iteration = s.iteration;
      it.cost = s.cost;
      it.gradient_max_norm = s.gradient_max_norm;
      it.step_norm = s.step_norm;
      it.elapsed_s = Seconds(start_, Clock::now());
      (*fn_)(it);
    }
    return ceres::SOLVER_CONTINUE;
  }

 private:
  const std::function<void(const SolveIteration&)>* fn_;
  int stage_;
  Clock::time_point start_;
};

ceres::LossFunction* MakeLoss(RobustLoss loss, double scale) {
  switch (loss) {
    case RobustLoss::kNone: return nullptr;
    case RobustLoss::kHuber: return new ceres::HuberLoss(scale);
    case RobustLoss::kCauchy: return new ceres::CauchyLoss(scale);
  }
  return nullptr;
}

// The sigma of the per-node prior on F_U: the tighter one only when a body
// track's hard iron is estimated, the one case where a uniform F_U is not
// observed (map_costs.h, NodePriorCost); else the horizontal one.
double PriorSigmaUp_uT(const std::vector<TrackState>& states, const MapSolverOptions& options) {
  for (const TrackState& st : states)
    if (st.body && st.est_h && !st.windows.empty())
      return std::min(options.wmm_prior_sigma_uT, options.wmm_prior_sigma_up_uT);
  return options.wmm_prior_sigma_uT;
}

// The whitened residual of a window at the current values (the cost
// functors of map_costs.h evaluated without Ceres).
Eigen::Vector3d WindowResidual(const Window& w, const std::vector<TrackState>& states,
                               const std::vector<FloorState>& floors) {
  const TrackState& st = states[static_cast<std::size_t>(w.track)];
  const TrackSample& s = st.track->samples[w.sample];
  const std::vector<double>& F = floors[static_cast<std::size_t>(w.floor)].F;
  const double* n[4];
  for (int k = 0; k < 4; ++k) n[k] = &F[3 * w.w.node[static_cast<std::size_t>(k)]];
  Eigen::Vector3d r;
  if (st.body) {
    const BodyFieldEpisodeCost cost(w.w.w.data(), w.u, s.R_lvl_body, s.mag_uT, w.sigma_uT);
    static constexpr double kNoOffset[3] = {0.0, 0.0, 0.0};
    const double* offset =
        w.episode >= 0 ? st.episodes[static_cast<std::size_t>(w.episode)].offset_uT : kNoOffset;
    cost(n[0], n[1], n[2], n[3], &st.theta[static_cast<std::size_t>(w.knot)],
         &st.theta[static_cast<std::size_t>(w.knot) + 1], st.h, st.s, offset, r.data());
  } else {
    for (int a = 0; a < 3; ++a) {
      double f = 0.0;
      for (int k = 0; k < 4; ++k) f += w.w.w[static_cast<std::size_t>(k)] * n[k][a];
      r[a] = (f - s.mag_uT[a]) / w.sigma_uT;
    }
  }
  return r;
}

// Marks the windows that the robust loss has already called outliers, and
// the rest of the burst around them, as dropped (`dropped` sized to the
// windows). A corrupted stretch (an elevator passing, a phone call) is a
// run of windows offset by tens of uT in the body frame. Under the Cauchy
// loss each still pulls with rho'(s) r = c^2 / r per residual (c the loss
// scale): small, but the hundreds of them of a 5 % corruption all pull the
// device iron, which a level walk observes only weakly (the anisotropy of S
// through the turns alone), and the headings with it. Removed, the problem
// is the clean one without those windows. A window is an outlier beyond
// `drop_outlier_scales` loss scales; a window next to one in time (same
// track) joins it beyond one scale, so that the partly corrupted windows at
// a burst's edges go with it. The outliers are marked 1, the neighbours
// that join them 2.
void DropOutlierWindows(const std::vector<Window>& windows, const std::vector<TrackState>& states,
                        const std::vector<FloorState>& floors, const MapSolverOptions& options,
                        std::vector<char>* dropped) {
  dropped->assign(windows.size(), 0);
  if (options.drop_outlier_scales <= 0.0 || options.loss == RobustLoss::kNone) return;
  // World-frame windows stay under the loss: they pull only the nodes
  // around them, no parameter common to the whole survey, and a rough field
  // (Aalto: a robot above steel) leaves true windows many sigmas off.
  const double c2 = options.loss_scale * options.loss_scale;
  const double s_out = options.drop_outlier_scales * options.drop_outlier_scales * c2;
  std::vector<double> s(windows.size(), 0.0);
  for (std::size_t wi = 0; wi < windows.size(); ++wi) {
    if (!states[static_cast<std::size_t>(windows[wi].track)].body) continue;
    s[wi] = WindowResidual(windows[wi], states, floors).squaredNorm();
    (*dropped)[wi] = s[wi] > s_out ? 1 : 0;
  }
  // Grow each burst by one window on either side (same track, in time
  // order) where that window is beyond one loss scale: the partly
  // corrupted windows at its edges. One only: chained, the rule would
  // follow any stretch the solve has not yet fitted.
  std::vector<char> grown = *dropped;
  for (const TrackState& st : states) {
    const std::vector<std::size_t>& tw = st.windows;
    for (std::size_t k = 0; k < tw.size(); ++k) {
      if (!(*dropped)[tw[k]]) continue;
      if (k > 0 && s[tw[k - 1]] > c2 && !grown[tw[k - 1]]) grown[tw[k - 1]] = 2;
      if (k + 1 < tw.size() && s[tw[k + 1]] > c2 && !grown[tw[k + 1]]) grown[tw[k + 1]] = 2;
    }
  }
  *dropped = std::move(grown);
}

// Windows further apart in time than this are not one episode (a walk off
// the grid or a gap in the log between them: whatever disturbed the one
// need not have disturbed the other).
constexpr double kEpisodeMaxGap_s = 1.0;
// Two runs of outliers this close in time with mean residuals this close
// (relative to the smaller) are one episode (FormEpisodes says why). The
// bursts are tens of uT: 25 % is far beyond the noise of a mean of windows
// and far below the difference of two unrelated offsets.
constexpr double kEpisodeMergeGap_s = 3.0;
constexpr double kEpisodeMergeTol = 0.25;
// An episode whose median window stays beyond this many loss scales with
// its offset fitted is not an offset: 3 scales is where the Cauchy weight
// falls below a tenth (the summary's outlier share).
constexpr double kEpisodeOutlierScales = 3.0;

// The disturbance episodes of the outlier windows (MapSolverOptions::
// episode_offsets). An elevator passing, a phone call, a magnet clasp adds
// a field that is nearly constant over its seconds: dropped, its windows
// leave a hole of metres in a lane, which the map then interpolates from
// lanes 2.5 m away. Fitted with one offset per episode instead,
//   m = S M^T Rz(theta)^T F(p) + h + o_e,
// the episode's windows still carry the field's variation along the lane
// (everything but its mean over the episode), and o_e is fixed by the
// field the windows just before and after it measure (the map is
// continuous along the lane) and by the lanes beside it. Body frame: a
// source carried with the device (the phone's own call, a clasp) is
// constant there; an external one (an elevator) is constant in the world
// frame while it stays; on the straight 2-s stretch of a lane, the device
// held steady, the two are the same offset, and the body frame is the one
// in which the model is a temporary hard iron.
//
// An episode is a run of dropped windows of one track, successive in time
// (gaps up to kEpisodeMaxGap_s), from its first to its last outlier (marked
// 1 by DropOutlierWindows; windows of the run in between that were not
// outliers join it), or two such runs merged (below). The neighbours at the
// ends (marked 2: partly corrupted, by an unknown share) stay dropped. A
// run shorter than episode_min_s (first to last outlier) stays dropped: a
// disturbance that is an offset lasts seconds, while short runs of
// outliers are more often the field next to steel that the grid cannot
// resolve (the clean 20-minute speed survey: two runs of 0.55 and 0.65 s,
// 15-18 uT; kept with an offset they would take that field out of the
// map), and they hold too few windows to tell the map much besides their
// offset. The offset starts at the mean residual m - m_pred of its
// outliers. The windows given back to the fit have their `dropped` flag
// cleared and `Window::episode` set; `dropped` is left as it was, and
// nothing changed, when no run is an episode.
bool FormEpisodes(std::vector<Window>& windows, std::vector<TrackState>& states,
                  const std::vector<FloorState>& floors, const MapSolverOptions& options,
                  std::vector<char>* dropped) {
  bool any = false;
  // A run of outliers: positions first..last in the track's windows, the
  // sum of their residuals m - m_pred (uT) and their count.
  struct Run {
    std::size_t first = 0, last = 0;
    Eigen::Vector3d sum_uT = Eigen::Vector3d::Zero();
    std::size_t outliers = 0;
    Eigen::Vector3d Mean() const { return sum_uT / static_cast<double>(outliers); }
  };
  for (std::size_t ti = 0; ti < states.size(); ++ti) {
    TrackState& st = states[ti];
    if (!st.body) continue;
    const std::vector<std::size_t>& tw = st.windows;
    const auto t_of = [&](std::size_t k) { return st.track->samples[windows[tw[k]].sample].t_s; };
    // Whether positions j < k are joined by windows no further apart in
    // time than kEpisodeMaxGap_s (all of them dropped, when `dropped_only`).
    const auto contiguous = [&](std::size_t j, std::size_t k, bool dropped_only) {
      for (std::size_t q = j; q < k; ++q) {
        if (t_of(q + 1) - t_of(q) > kEpisodeMaxGap_s) return false;
        if (dropped_only && !(*dropped)[tw[q + 1]]) return false;
      }
      return true;
    };
    // A jump between successive outliers as large as what makes a window
    // an outlier (drop_outlier_scales loss scales) is a new offset: two
    // bursts back to back, or overlapping (their offsets add), are two
    // episodes.
    const double jump_scales = options.drop_outlier_scales * options.loss_scale;
    std::vector<Run> runs;
    Eigen::Vector3d prev_uT = Eigen::Vector3d::Zero();
    for (std::size_t k = 0; k < tw.size(); ++k) {
      if ((*dropped)[tw[k]] != 1) continue;
      const Window& w = windows[tw[k]];
      const Eigen::Vector3d d_uT = -WindowResidual(w, states, floors) * w.sigma_uT;
      if (runs.empty() || !contiguous(runs.back().last, k, true) ||
          (d_uT - prev_uT).norm() >
              jump_scales * std::max(w.sigma_uT, windows[tw[runs.back().last]].sigma_uT)) {
        runs.emplace_back();
        runs.back().first = k;
      }
      Run& r = runs.back();
      r.last = k;
      r.sum_uT += d_uT;
      ++r.outliers;
      prev_uT = d_uT;
    }
    // A map that bent into the middle of a burst, where the lane's clean
    // windows hold it least, splits the burst in two runs (demo survey, 5 %
    // corrupted, seed 13: 2 of its 21 bursts): runs of one track less than
    // kEpisodeMergeGap_s apart whose mean residuals agree (within
    // kEpisodeMergeTol of the smaller) are one episode, the windows between
    // them with it.
    std::vector<Run> merged;
    for (const Run& r : runs) {
      if (!merged.empty()) {
        Run& p = merged.back();
        const Eigen::Vector3d a = p.Mean(), b = r.Mean();
        if (t_of(r.first) - t_of(p.last) <= kEpisodeMergeGap_s &&
            contiguous(p.last, r.first, false) &&
            (a - b).norm() <= kEpisodeMergeTol * std::min(a.norm(), b.norm())) {
          p.last = r.last;
          p.sum_uT += r.sum_uT;
          p.outliers += r.outliers;
          continue;
        }
      }
      merged.push_back(r);
    }
    for (const Run& r : merged) {
      if (t_of(r.last) - t_of(r.first) < options.episode_min_s) continue;
      Episode e;
      e.windows.assign(tw.begin() + static_cast<std::ptrdiff_t>(r.first),
                       tw.begin() + static_cast<std::ptrdiff_t>(r.last) + 1);
      const Eigen::Vector3d mean_uT = r.Mean();
      for (int c = 0; c < 3; ++c) e.offset_uT[c] = mean_uT[c];
      for (std::size_t wi : e.windows) {
        windows[wi].episode = static_cast<int>(st.episodes.size());
        (*dropped)[wi] = 0;
      }
      st.episodes.push_back(std::move(e));
      any = true;
    }
  }
  return any;
}

// The summary's counts: windows dropped, episodes kept and their windows.
void CountEpisodes(const std::vector<TrackState>& states, const std::vector<Window>& windows,
                   const std::vector<char>& dropped, MapSolveSummary* sum) {
  sum->dropped_windows = 0;
  sum->episode_windows = 0;
  sum->episodes = 0;
  for (std::size_t wi = 0; wi < windows.size(); ++wi) {
    sum->dropped_windows += dropped[wi] ? 1 : 0;
    sum->episode_windows += !dropped[wi] && windows[wi].episode >= 0 ? 1 : 0;
  }
  for (const TrackState& st : states)
    for (const Episode& e : st.episodes) sum->episodes += e.dropped ? 0 : 1;
}

// A window as a linear observation of the field, the headings and the iron
// held at their current values (field_tiles.h): A = S M^T Rz(theta)^T,
// y = m - h (map_costs.h, BodyFieldSampleCost); A = I, y = m for
// world-frame tracks.
mapper_internal::LinearWindow ToLinearWindow(const Window& w,
                                             const std::vector<TrackState>& states) {
  const TrackState& st = states[static_cast<std::size_t>(w.track)];
  const TrackSample& s = st.track->samples[w.sample];
  mapper_internal::LinearWindow l;
  l.p_en_m = s.p_en_m;
  l.sigma_uT = w.sigma_uT;
  if (st.body) {
    const double th = (1.0 - w.u) * st.theta[static_cast<std::size_t>(w.knot)] +
                      w.u * st.theta[static_cast<std::size_t>(w.knot) + 1];
    Eigen::Matrix3d RzT;
    RzT << std::cos(th), std::sin(th), 0.0, -std::sin(th), std::cos(th), 0.0, 0.0, 0.0, 1.0;
    l.A = SymFromSix(st.s) * s.R_lvl_body.transpose() * RzT;
    l.y_uT = s.mag_uT - Eigen::Vector3d(st.h[0], st.h[1], st.h[2]);
    if (w.episode >= 0)
      l.y_uT -= Eigen::Map<const Eigen::Vector3d>(
          st.episodes[static_cast<std::size_t>(w.episode)].offset_uT);
  } else {
    l.A.setIdentity();
    l.y_uT = s.mag_uT;
  }
  return l;
}

// The field terms of the linear solves (field_tiles.h) from the options.
mapper_internal::FieldTerms FieldTermsOf(const MapSolverOptions& options,
                                         const std::vector<TrackState>& states,
                                         const Eigen::Vector3d& wmm_field_enu_uT) {
  mapper_internal::FieldTerms terms;
  terms.curvature_roughness_uT_per_m = options.curvature_roughness_uT_per_m;
  terms.gradient_roughness_uT = options.gradient_roughness_uT;
  terms.wmm_prior_sigma_uT = options.wmm_prior_sigma_uT;
  terms.wmm_prior_sigma_up_uT = PriorSigmaUp_uT(states, options);
  terms.curl_sigma_uT = options.curl_sigma_uT;
  terms.curl_hole_radius_m = options.current_radius_m;
  terms.prior_enu_uT = wmm_field_enu_uT;
  terms.loss = options.loss;
  terms.loss_scale = options.loss_scale;
  terms.robust_iterations = std::max(0, options.max_iterations - options.start_iterations);
  return terms;
}

// The declared vertical currents on a floor (MapSolverOptions::vertical_currents).
std::vector<Eigen::Vector2d> CurlHoles(const FloorState& fl, const MapSolverOptions& options) {
  std::vector<Eigen::Vector2d> holes;
  for (const CurrentLocation& c : options.vertical_currents)
    if (c.floor_index == fl.spec.floor_index) holes.emplace_back(c.east_m, c.north_m);
  return holes;
}

// The currents the solved map holds: the circulation around each declared
// current's cells (everywhere else the curl-free term holds it near 0)
// over mu0; overlapping currents split their cells (MeasureHoleCurrents).
void MeasureVerticalCurrents(const std::vector<FloorState>& floors,
                             const MapSolverOptions& options, MapSolveSummary* sum) {
  // Per floor, its currents in the options' order (as CurlHoles lists them).
  std::vector<std::vector<mapper_internal::HoleCurrent>> measured;
  for (const FloorState& fl : floors)
    measured.push_back(mapper_internal::MeasureHoleCurrents(fl.spec.grid, fl.F, CurlHoles(fl, options),
                                                           options.current_radius_m));
  std::vector<std::size_t> next(floors.size(), 0);
  for (const CurrentLocation& c : options.vertical_currents)
    for (std::size_t f = 0; f < floors.size(); ++f) {
      if (floors[f].spec.floor_index != c.floor_index) continue;
      const mapper_internal::HoleCurrent& m = measured[f][next[f]++];
      VerticalCurrent v;
      v.at = c;
      v.current_A = m.current_A;
      v.cells = m.cells;
      sum->currents.push_back(v);
    }
}

// Fewer left-out windows than this in a fold: no selection (the score of a
// few windows would choose by their noise).
constexpr std::size_t kMinHoldoutWindows = 50;

// The curvature roughness by hold-out (MapSolverOptions::select_roughness);
// returns it and reports the candidates and scores in `sum`.
//
// With the headings and the iron held at the robust solution the field is
// linear (ToLinearWindow), and each window keeps the robust weight rho'(s)
// it has there (sigma / sqrt(rho'): one factorisation per fit instead of a
// reweighted series; dropped windows stay out). Fold f of a track is its
// blocks b = floor((t - t_begin) / roughness_holdout_block_s) with
// b mod 2 = f; the fit without fold f predicts the windows of fold f, and
// the score of a roughness is, over both folds,
//   V(rho) = sum rho_loss(|r|^2),   r = (A F_rho(p) - y) / sigma_w,
// rho_loss the solve's robust loss: a stretch near steel that no roughness
// predicts weighs as an outlier, not as most of the score. Blocks rather
// than single windows (leave-one-out, GCV): neighbouring windows of a lane
// are a few cm apart and predict each other at any roughness, so
// leave-one-out prefers the roughest map; a left-out block is predicted
// from the lanes beside it, which is what the map must do between lanes
// (Arlot and Celisse 2010, "A survey of cross-validation procedures for
// model selection", Statistics Surveys 4, sect. 8.1: dependent data, block
// hold-out). Candidates rho0 2^e, e = -1, 0, 1, extended while the minimum
// is at an end (|2^e| <= roughness_factor_max); the minimum refined by the
// parabola through it and its neighbours in e.
double SelectRoughness(const std::vector<FloorState>& floors,
                       const std::vector<TrackState>& states, const std::vector<Window>& windows,
                       const std::vector<char>& dropped, const Eigen::Vector3d& wmm_field_enu_uT,
                       const MapSolverOptions& options, MapSolveSummary* sum) {
  const double rho0 = options.curvature_roughness_uT_per_m;
  const int e_max = static_cast<int>(
      std::floor(std::log2(std::max(1.0, options.roughness_factor_max)) + 1e-9));
  if (e_max < 1 || !(options.roughness_holdout_block_s > 0.0)) {
    sum->roughness_note = "roughness_factor_max below 2 or no hold-out block length: no candidates";
    return rho0;
  }
  // The hold-out fits solve each floor's grid whole: beyond one tile that
  // would undo the memory bound the tiles keep.
  for (const FloorState& fl : floors)
    if (fl.spec.grid.NodeCount() > static_cast<std::size_t>(options.tile_core_nodes) *
                                       static_cast<std::size_t>(options.tile_core_nodes)) {
      sum->roughness_note = "a floor's grid is larger than one tile: the roughness is the option's";
      return rho0;
    }
  // Per floor and fold: the fit windows (the other fold) and the left-out ones.
  const std::size_t nf = floors.size();
  std::vector<std::vector<mapper_internal::LinearWindow>> fit(2 * nf);
  std::vector<std::vector<std::size_t>> left_out(2 * nf);
  std::vector<mapper_internal::LinearWindow> lw(windows.size());
  std::size_t fold_count[2] = {0, 0};
  for (std::size_t wi = 0; wi < windows.size(); ++wi) {
    if (dropped[wi]) continue;
    const Window& w = windows[wi];
    const TrackState& st = states[static_cast<std::size_t>(w.track)];
    const double t = st.track->samples[w.sample].t_s - st.track->t_begin_s;
    // fmod, not an int cast: t / block may exceed any int.
    const int fold =
        std::fmod(std::floor(t / options.roughness_holdout_block_s), 2.0) == 0.0 ? 0 : 1;
    lw[wi] = ToLinearWindow(w, states);
    mapper_internal::LinearWindow weighted = lw[wi];
    const double s2 = WindowResidual(w, states, floors).squaredNorm();
    // The weight of a far outlier is tiny but not zero (Cauchy): floored so
    // that its sigma stays finite.
    weighted.sigma_uT /=
        std::sqrt(std::max(RobustWeightOf(options.loss, options.loss_scale, s2), 1e-12));
    const std::size_t slot = static_cast<std::size_t>(w.floor);
    fit[2 * slot + static_cast<std::size_t>(1 - fold)].push_back(weighted);
    left_out[2 * slot + static_cast<std::size_t>(fold)].push_back(wi);
    ++fold_count[fold];
  }
  if (fold_count[0] < kMinHoldoutWindows || fold_count[1] < kMinHoldoutWindows) {
    sum->roughness_note = "too few windows in a hold-out fold (" + std::to_string(fold_count[0]) +
                          ", " + std::to_string(fold_count[1]) + "): the roughness is the option's";
    return rho0;
  }

  mapper_internal::FieldTerms terms = FieldTermsOf(options, states, wmm_field_enu_uT);
  terms.loss = RobustLoss::kNone;  // the weights are in the sigmas
  terms.robust_iterations = 0;
  std::map<int, double> score;
  const auto evaluate = [&](int e) {
    terms.curvature_roughness_uT_per_m = rho0 * std::ldexp(1.0, e);
    double v = 0.0;
    for (std::size_t k = 0; k < 2 * nf; ++k) {
      if (left_out[k].empty()) continue;
      const GridSpec& g = floors[k / 2].spec.grid;
      terms.curl_holes_en_m = CurlHoles(floors[k / 2], options);
      const std::vector<double> F =
          mapper_internal::SolveFieldDirect(g, fit[k], terms, nullptr, nullptr);
      for (std::size_t wi : left_out[k]) {
        const Window& w = windows[wi];
        Eigen::Vector3d f = Eigen::Vector3d::Zero();
        for (std::size_t c = 0; c < 4; ++c)
          for (int a = 0; a < 3; ++a)
            f[a] += w.w.w[c] * F[3 * w.w.node[c] + static_cast<std::size_t>(a)];
        const double s2 = ((lw[wi].A * f - lw[wi].y_uT) / w.sigma_uT).squaredNorm();
        v += RobustCostOf(options.loss, options.loss_scale, s2);
      }
    }
    score[e] = v;
    sum->roughness_candidates_uT_per_m.push_back(terms.curvature_roughness_uT_per_m);
    sum->roughness_holdout_scores.push_back(v);
  };
  const auto by_score = [](const auto& a, const auto& b) { return a.second < b.second; };
  for (int e : {-1, 0, 1}) evaluate(e);
  for (;;) {
    const auto best = std::min_element(score.begin(), score.end(), by_score);
    if (best == score.begin() && best->first > -e_max) {
      evaluate(best->first - 1);
    } else if (std::next(best) == score.end() && best->first < e_max) {
      evaluate(best->first + 1);
    } else {
      break;
    }
  }
  const auto best = std::min_element(score.begin(), score.end(), by_score);
  double e_best = best->first;
  if (best != score.begin() && std::next(best) != score.end()) {
    // The vertex of the parabola through the minimum and its neighbours
    // (unit steps in e); the minimum is in between, so |shift| <= 1/2.
    const double a = std::prev(best)->second, b = best->second, c = std::next(best)->second;
    const double curv = a - 2.0 * b + c;
    if (curv > 0.0) e_best += std::clamp(0.5 * (a - c) / curv, -0.5, 0.5);
  }
  return rho0 * std::exp2(e_best);
}

// The joint nonlinear problem in Ceres (every unknown at once).
void SolveWithCeres(std::vector<FloorState>& floors, std::vector<TrackState>& states,
                    std::vector<Window>& windows, std::vector<ColumnState>& columns,
                    const Eigen::Vector3d& wmm_field_enu_uT,
                    const MapSolverOptions& options, LinearSolver ls, Clock::time_point t_start,
                    double& mount_delta, std::vector<char>& dropped, MapSolveSummary& sum) {
  // ---- The problem ----------------------------------------------------------
  ceres::Problem::Options popt;
  popt.loss_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  // Fast removal: DropOutlierWindows may take thousands of windows out, and
  // without it each RemoveResidualBlock scans the whole problem.
  popt.enable_fast_removal = true;
  ceres::Problem problem(popt);
  auto loss = std::make_unique<ceres::LossFunctionWrapper>(nullptr, ceres::TAKE_OWNERSHIP);

  // A window's residual block: a body-frame window against the headings
  // and the iron (with its episode's offset when it has one,
  // Window::episode), a world-frame one against the field alone.
  std::vector<ceres::ResidualBlockId> window_blocks(windows.size());
  const auto add_window = [&](std::size_t wi) {
    const Window& w = windows[wi];
    TrackState& st = states[static_cast<std::size_t>(w.track)];
    const TrackSample& s = st.track->samples[w.sample];
    FloorState& fl = floors[static_cast<std::size_t>(w.floor)];
    std::vector<double*> blocks = {fl.Node(w.w.node[0]), fl.Node(w.w.node[1]),
                                   fl.Node(w.w.node[2]), fl.Node(w.w.node[3])};
    if (!st.body) {
      window_blocks[wi] = problem.AddResidualBlock(
          new LinearCombinationCost({w.w.w[0], w.w.w[1], w.w.w[2], w.w.w[3]}, 3,
                                    {s.mag_uT.x(), s.mag_uT.y(), s.mag_uT.z()}, w.sigma_uT),
          loss.get(), blocks);
      return;
    }
    blocks.insert(blocks.end(), {&st.theta[static_cast<std::size_t>(w.knot)],
                                 &st.theta[static_cast<std::size_t>(w.knot) + 1], st.h, st.s});
    if (w.episode >= 0) {
      blocks.push_back(st.episodes[static_cast<std::size_t>(w.episode)].offset_uT);
      window_blocks[wi] = problem.AddResidualBlock(
          BodyFieldEpisodeCost::Create(w.w.w.data(), w.u, s.R_lvl_body, s.mag_uT, w.sigma_uT),
          loss.get(), blocks);
    } else {
      window_blocks[wi] = problem.AddResidualBlock(
          BodyFieldSampleCost::Create(w.w.w.data(), w.u, s.R_lvl_body, s.mag_uT, w.sigma_uT),
          loss.get(), blocks);
    }
  };
  for (std::size_t wi = 0; wi < windows.size(); ++wi) add_window(wi);

  // A window's block built again (for its episode, or back in after a
  // drop), in place of the one it has when `in_problem`.
  const auto rebuild_window = [&](std::size_t wi, bool in_problem) {
    if (in_problem) problem.RemoveResidualBlock(window_blocks[wi]);
    add_window(wi);
  };

  // Smoothness and the prior, per floor. The thin-plate terms share one
  // loss wrapper: a roughness chosen by hold-out rescales them (ScaledLoss
  // by (rho / rho_new)^2, the same as building them with rho_new).
  // Continuation: with a robust stage, the terms are built with the
  // smoother start roughness (MapSolverOptions::start_curvature_roughness),
  // rescaled to the map's roughness once the outliers are out.
  auto curvature_scale =
      std::make_unique<ceres::LossFunctionWrapper>(nullptr, ceres::TAKE_OWNERSHIP);
  // Stage 1's iterations, and whether a robust stage follows (if stage 1
  // succeeds); the continuation is for body tracks only: world-frame
  // samples have no iron or heading for a burst to bend, and the tiled
  // solve, their usual path, has no stages.
  const int stage1_iterations =
      std::max(1, std::min(options.start_iterations, options.max_iterations));
  const bool robust_planned =
      options.loss != RobustLoss::kNone && options.max_iterations > stage1_iterations;
  const double rho_build =
      robust_planned && HasBodyWindows(states) && options.start_curvature_roughness_uT_per_m > 0.0
          ? std::min(options.start_curvature_roughness_uT_per_m,
                     options.curvature_roughness_uT_per_m)
          : options.curvature_roughness_uT_per_m;
  const double sqrt2 = std::sqrt(2.0);
  // The declared columns: each node within reach of some gets the field
  // matrices G_c(node) (column_sources.h), and every stencil with such a
  // node applies to the field less the columns' (DenseLinearCost).
  for (ColumnState& c : columns)
    problem.AddResidualBlock(
        new LinearCombinationCost({1.0}, c.model.Parameters(), {}, options.column_moment_sigma_Am2),
        nullptr, {c.y.data()});
  for (std::size_t fi = 0; fi < floors.size(); ++fi) {
    FloorState& fl = floors[fi];
    const GridSpec& g = fl.spec.grid;
    std::vector<std::vector<std::pair<std::size_t, Eigen::MatrixXd>>> near;
    for (std::size_t ci = 0; ci < columns.size(); ++ci) {
      if (columns[ci].floor != static_cast<int>(fi)) continue;
      if (near.empty()) near.resize(g.NodeCount());
      const ColumnLocation& at = options.magnetic_columns[columns[ci].option];
      const double reach = options.column_reach_m;
      // The nodes' index range within reach (clamped as doubles first: a
      // column far off the grid reaches none).
      const auto index = [&](double x, double origin, int n, bool up) {
        const double k = (x - origin) / g.spacing_m;
        return static_cast<int>(std::clamp(up ? std::ceil(k) : std::floor(k), -1.0,
                                           static_cast<double>(n)));
      };
      const int i0 = std::max(0, index(at.east_m - reach, g.origin_east_m, g.nx, false));
      const int i1 = std::min(g.nx - 1, index(at.east_m + reach, g.origin_east_m, g.nx, true));
      const int j0 = std::max(0, index(at.north_m - reach, g.origin_north_m, g.ny, false));
      const int j1 = std::min(g.ny - 1, index(at.north_m + reach, g.origin_north_m, g.ny, true));
      for (int j = j0; j <= j1; ++j)
        for (int i = i0; i <= i1; ++i) {
          const Eigen::Vector2d p(g.origin_east_m + i * g.spacing_m, g.origin_north_m + j * g.spacing_m);
          if (columns[ci].model.Reaches(p))
            near[g.Index(i, j)].emplace_back(ci, columns[ci].model.FieldMatrix(p));
        }
    }
    // A stencil: a linear cost on 3-vector node blocks, r = sum_n L_n F_n -
    // r0 (whitened). Without a column near its nodes it goes in as it is;
    // else its L_n and r0 (its Jacobians and its residual at F = 0: the
    // cost is linear) make a DenseLinearCost on F - sum_c G_c y_c.
    const auto add_stencil = [&](const std::vector<std::size_t>& nodes,
                                 ceres::LossFunction* stencil_loss, ceres::CostFunction* cost) {
      std::vector<double*> blocks;
      for (std::size_t n : nodes) blocks.push_back(fl.Node(n));
      bool any = false;
      for (std::size_t n : nodes) any = any || (!near.empty() && !near[n].empty());
      if (!any) {
        problem.AddResidualBlock(cost, stencil_loss, blocks);
        return;
      }
      const std::unique_ptr<ceres::CostFunction> plain(cost);
      const int m = plain->num_residuals();
      const std::vector<double> zero(3, 0.0);
      std::vector<const double*> at_zero(nodes.size(), zero.data());
      std::vector<Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>> L(
          nodes.size(), Eigen::MatrixXd::Zero(m, 3));
      std::vector<double*> jac;
      for (auto& l : L) jac.push_back(l.data());
      Eigen::VectorXd r_zero(m);
      plain->Evaluate(at_zero.data(), r_zero.data(), jac.data());
      std::vector<Eigen::MatrixXd> J(L.begin(), L.end());
      std::vector<std::size_t> reached;
      std::vector<Eigen::MatrixXd> Jc;
      for (std::size_t b = 0; b < nodes.size(); ++b)
        for (const auto& [ci, G] : near[nodes[b]]) {
          const auto it = std::find(reached.begin(), reached.end(), ci);
          const std::size_t slot = static_cast<std::size_t>(it - reached.begin());
          if (it == reached.end()) {
            reached.push_back(ci);
            Jc.push_back(Eigen::MatrixXd::Zero(m, G.cols()));
          }
          Jc[slot] -= J[b] * G;
        }
      for (std::size_t k = 0; k < reached.size(); ++k) {
        J.push_back(Jc[k]);
        blocks.push_back(columns[reached[k]].y.data());
      }
      problem.AddResidualBlock(new DenseLinearCost(std::move(J), -r_zero), stencil_loss, blocks);
    };
    const std::vector<Eigen::Vector2d> holes = CurlHoles(fl, options);
    const double s = g.spacing_m;
    const double rho = rho_build;
    const double gamma = options.gradient_roughness_uT;
    const Eigen::Vector3d prior_sigma(options.wmm_prior_sigma_uT, options.wmm_prior_sigma_uT,
                                      PriorSigmaUp_uT(states, options));
    for (int j = 0; j < g.ny; ++j)
      for (int i = 0; i < g.nx; ++i) {
        const std::size_t c = g.Index(i, j);
        add_stencil({c}, nullptr, new NodePriorCost(wmm_field_enu_uT, prior_sigma));
        if (i + 1 < g.nx)
          add_stencil({c, g.Index(i + 1, j)}, nullptr,
                      new LinearCombinationCost({-1.0, 1.0}, 3, {}, gamma));
        if (j + 1 < g.ny)
          add_stencil({c, g.Index(i, j + 1)}, nullptr,
                      new LinearCombinationCost({-1.0, 1.0}, 3, {}, gamma));
        if (i > 0 && i + 1 < g.nx)
          add_stencil({g.Index(i - 1, j), c, g.Index(i + 1, j)}, curvature_scale.get(),
                      new LinearCombinationCost({1.0, -2.0, 1.0}, 3, {}, s * rho));
        if (j > 0 && j + 1 < g.ny)
          add_stencil({g.Index(i, j - 1), c, g.Index(i, j + 1)}, curvature_scale.get(),
                      new LinearCombinationCost({1.0, -2.0, 1.0}, 3, {}, s * rho));
        if (i + 1 < g.nx && j + 1 < g.ny) {
          const std::vector<std::size_t> cell = {c, g.Index(i + 1, j), g.Index(i, j + 1),
                                                 g.Index(i + 1, j + 1)};
          add_stencil(cell, curvature_scale.get(),
                      new LinearCombinationCost({1.0, -1.0, -1.0, 1.0}, 3, {}, s * rho / sqrt2));
          if (options.curl_sigma_uT > 0.0 &&
              !mapper_internal::CellInCurlHole(g, i, j, holes, options.current_radius_m))
            add_stencil(cell, nullptr, new CurlFreeCost(options.curl_sigma_uT));
        }
      }
  }

  // Heading: direction of travel, bias random walk and size; iron priors.
  // The direction-of-travel terms of a track share one loss wrapper: the
  // variance component estimate after stage 1 rescales them (ScaledLoss).
  bool any_heading = false;
  std::vector<std::unique_ptr<ceres::LossFunctionWrapper>> heading_loss(states.size());
  std::vector<std::vector<ceres::ResidualBlockId>> heading_blocks(states.size());
  for (std::size_t ti = 0; ti < states.size(); ++ti) {
    TrackState& st = states[ti];
    if (!st.body) continue;
    const SurveyTrack& t = *st.track;
    heading_loss[ti] = std::make_unique<ceres::LossFunctionWrapper>(nullptr, ceres::TAKE_OWNERSHIP);
    for (const HeadingObservation& h : t.headings) {
      int k = 0;
      double u = 0.0;
      st.Knot(h.t_s, &k, &u);
      heading_blocks[ti].push_back(problem.AddResidualBlock(
          new TravelHeadingCost(h.travel_azimuth_rad - t.mounting_offset_rad, h.level_azimuth_rad,
                                u, h.sigma_rad),
          heading_loss[ti].get(),
          {&st.theta[static_cast<std::size_t>(k)], &st.theta[static_cast<std::size_t>(k) + 1],
           &mount_delta}));
      any_heading = true;
    }
    const double dt = st.dt;
    const double rw_sigma = dt * options.gyro_bias_rw_radps_per_sqrt_s * std::sqrt(dt);
    for (std::size_t k = 0; k + 2 < st.theta.size(); ++k)
      problem.AddResidualBlock(new LinearCombinationCost({1.0, -2.0, 1.0}, 1, {}, rw_sigma),
                               nullptr, {&st.theta[k], &st.theta[k + 1], &st.theta[k + 2]});
    for (std::size_t k = 0; k + 1 < st.theta.size(); ++k)
      problem.AddResidualBlock(
          new LinearCombinationCost({-1.0, 1.0}, 1, {}, dt * options.gyro_bias_sigma_radps),
          nullptr, {&st.theta[k], &st.theta[k + 1]});
    if (st.windows.empty()) {
      // A body track with no window on these floors: its blocks may be in
      // the problem only through heading terms; hold the iron.
      continue;
    }
    if (st.est_h) {
      const double sig = t.iron_known ? options.known_hard_iron_sigma_uT : options.hard_iron_sigma_uT;
      problem.AddResidualBlock(
          new LinearCombinationCost(
              {1.0}, 3, {t.hard_iron_uT.x(), t.hard_iron_uT.y(), t.hard_iron_uT.z()}, sig),
          nullptr, {st.h});
    } else {
      problem.SetParameterBlockConstant(st.h);
    }
    if (st.est_s) {
      const Eigen::Matrix3d& S = t.soft_iron;
      problem.AddResidualBlock(
          new LinearCombinationCost({1.0}, 6,
                                    {S(0, 0), S(0, 1), S(0, 2), S(1, 1), S(1, 2), S(2, 2)},
                                    options.soft_iron_sigma),
          nullptr, {st.s});
      problem.AddResidualBlock(new SoftIronScaleCost(S.trace(), options.soft_iron_scale_sigma),
                               nullptr, {st.s});
      // The device's mean vertical (body frame) over its windows.
      Eigen::Vector3d up_body = Eigen::Vector3d::Zero();
      for (std::size_t wi : st.windows)
        up_body += t.samples[windows[wi].sample].R_lvl_body.transpose() * Eigen::Vector3d::UnitZ();
      // Only for a device with a mean vertical: held face up and face down
      // in equal shares, the mean is near zero and its axis noise.
      if (options.soft_iron_axis_scale_sigma > 0.0 &&
          up_body.norm() > 0.5 * static_cast<double>(st.windows.size()))
        problem.AddResidualBlock(
            new SoftIronAxisScaleCost(up_body, S, options.soft_iron_axis_scale_sigma), nullptr,
            {st.s});
    } else {
      problem.SetParameterBlockConstant(st.s);
    }
  }
  if (any_heading) {
    if (options.estimate_mounting_offset)
      problem.AddResidualBlock(
          new LinearCombinationCost({1.0}, 1, {}, options.mounting_offset_sigma_rad), nullptr,
          {&mount_delta});
    else
      problem.SetParameterBlockConstant(&mount_delta);
  }
  sum.residual_blocks = static_cast<std::size_t>(problem.NumResidualBlocks());

  // ---- Solve ----------------------------------------------------------------
  const Clock::time_point t_solve = Clock::now();
  sum.setup_time_s = Seconds(t_start, t_solve);
  ceres::Solver::Options sopt;
  if (ls == LinearSolver::kSparseCholesky) {
    sopt.linear_solver_type = ceres::SPARSE_NORMAL_CHOLESKY;
    if (ceres::IsSparseLinearAlgebraLibraryTypeAvailable(ceres::SUITE_SPARSE)) {
      sopt.sparse_linear_algebra_library_type = ceres::SUITE_SPARSE;
      sum.linear_solver = "sparse_normal_cholesky (SuiteSparse)";
    } else {
      sopt.sparse_linear_algebra_library_type = ceres::EIGEN_SPARSE;
      sum.linear_solver = "sparse_normal_cholesky (Eigen)";
    }
  } else {
    sopt.linear_solver_type = ceres::CGNR;
    sopt.preconditioner_type = ceres::JACOBI;
    sopt.max_linear_solver_iterations = 200;
    sum.linear_solver = "cgnr (Jacobi)";
  }
  sopt.num_threads = std::max(1, options.num_threads);
  sopt.function_tolerance = options.function_tolerance;
  // The problem is nearly linear (only the heading rotation and the robust
  // weights are not): start Levenberg-Marquardt close to Gauss-Newton so the
  // first step already solves the linear part.
  sopt.initial_trust_region_radius = 1e8;
  sopt.logging_type = ceres::SILENT;
  sopt.minimizer_progress_to_stdout = false;
  sopt.update_state_every_iteration = false;

  ceres::Solver::Summary s1, s2, s3;
  ProgressCallback cb1(&options.progress, 1, t_solve), cb2(&options.progress, 2, t_solve);
  // Stage 1: plain least squares from the start, where a robust loss would
  // take the still-unexplained field (an unknown hard iron, the heading
  // drift) for outliers and never let them in.
  // Stage 0: the field alone, the headings and the iron held at their
  // initial values. The field enters linearly, so one Gauss-Newton step
  // solves it; without it the first joint step moves the field from the
  // WMM and the headings and iron from their guesses at once, the bilinear
  // terms it neglects are large, and the next steps are rejected (each a
  // wasted factorisation).
  double initial_cost = NAN;
  int stage0_iterations = 0;
  if (options.field_first) {
    std::vector<double*> held;
    for (TrackState& st : states) {
      if (!st.body || st.windows.empty()) continue;
      for (double& th : st.theta) held.push_back(&th);
      if (st.est_h) held.push_back(st.h);
      if (st.est_s) held.push_back(st.s);
    }
    if (!held.empty()) {  // world-frame tracks only: nothing to hold
      for (double* b : held) problem.SetParameterBlockConstant(b);
      ceres::Solver::Options o0 = sopt;
      o0.max_num_iterations = 1;
      ceres::Solver::Summary s0;
      ceres::Solve(o0, &problem, &s0);
      initial_cost = s0.initial_cost;
      stage0_iterations = static_cast<int>(s0.iterations.size()) - 1;
      for (double* b : held) problem.SetParameterBlockVariable(b);
    }
  }
  // The soft iron only from stage 2: in plain least squares the windows
  // next to steel, which no grid resolves, leave residuals of many sigmas,
  // and with them the Gauss-Newton model of the product S F is poor (its
  // steps are rejected one after another); under the robust loss they
  // weigh little.
  std::vector<double*> soft_held;
  for (TrackState& st : states)
    if (st.body && !st.windows.empty() && st.est_s) soft_held.push_back(st.s);
  const bool soft_later = options.loss != RobustLoss::kNone &&
                          options.max_iterations > options.start_iterations;
  if (soft_later)
    for (double* b : soft_held) problem.SetParameterBlockConstant(b);
  sopt.max_num_iterations = stage1_iterations;
  sopt.callbacks = {&cb1};
  ceres::Solve(sopt, &problem, &s1);
  sum.iterations = stage0_iterations + static_cast<int>(s1.iterations.size()) - 1;
  sum.initial_cost = std::isnan(initial_cost) ? s1.initial_cost : initial_cost;
  ceres::Solver::Summary* last = &s1;
  // Variance component estimate of the direction-of-travel sigmas, per
  // track (Koch, "Parameter Estimation and Hypothesis Testing in Linear
  // Models", 1999, sect. 3.6.4, the iterated estimate in its simplest
  // form): the factor f^2 = sum (r_i / sigma_i)^2 / (n - k) of the
  // residuals, n observations, k the knots they determine, with the robust
  // scale 1.4826 median |r_i / sigma_i| for the root mean square. The sigma
  // a survey track is built with (gait sway, a device held off the path) is
  // a guess; the travel directions of the walk itself measure it. Taken
  // after the first robust iterations: in the plain least squares of stage 1
  // a stretch of corrupted samples bends the headings around it (on the
  // demo survey with 5 % corrupted, f = 1.12 there against 0.36 clean).
  // Bounded so that a short track cannot take its headings for exact or
  // worthless.
  const auto estimate_heading_sigma = [&]() {
    for (std::size_t ti = 0; ti < states.size(); ++ti) {
      TrackState& st = states[ti];
      const std::size_t n = heading_blocks[ti].size();
      const std::size_t k = st.theta.size();
      if (!st.body || n < 2 * k || n < kMinHeadingObservationsForSigma) continue;
      std::vector<double> abs_r;
      abs_r.reserve(n);
      for (ceres::ResidualBlockId id : heading_blocks[ti]) {
        double r = 0.0, cost = 0.0;
        problem.EvaluateResidualBlock(id, false, &cost, &r, nullptr);
        abs_r.push_back(std::abs(r));
      }
      std::nth_element(abs_r.begin(), abs_r.begin() + static_cast<std::ptrdiff_t>(n / 2),
                       abs_r.end());
      const double f = 1.4826 * abs_r[n / 2] *
                       std::sqrt(static_cast<double>(n) / static_cast<double>(n - k));
      st.heading_sigma_factor =
          std::clamp(f, options.heading_sigma_factor_min, options.heading_sigma_factor_max);
      heading_loss[ti]->Reset(
          new ceres::ScaledLoss(nullptr, 1.0 / (st.heading_sigma_factor * st.heading_sigma_factor),
                                ceres::TAKE_OWNERSHIP),
          ceres::TAKE_OWNERSHIP);
    }
  };
  constexpr double kHeadingSigmaRefit = 1.25;
  const bool robust_stage = s1.IsSolutionUsable() && robust_planned;
  if (s1.IsSolutionUsable() && options.estimate_heading_sigma && !robust_stage)
    estimate_heading_sigma();
  if (robust_stage) {
    loss->Reset(MakeLoss(options.loss, options.loss_scale), ceres::TAKE_OWNERSHIP);
    if (soft_later)
      for (double* b : soft_held) problem.SetParameterBlockVariable(b);
    int remaining = options.max_iterations - sopt.max_num_iterations;
    sopt.callbacks = {&cb2};
    if (options.estimate_heading_sigma && remaining > kRobustIterationsBeforeSigma) {
      // Stage 2a: the robust loss with the built sigmas, then the estimate.
      sopt.max_num_iterations = kRobustIterationsBeforeSigma;
      ceres::Solver::Summary s2a;
      ceres::Solve(sopt, &problem, &s2a);
      sum.iterations += static_cast<int>(s2a.iterations.size()) - 1;
      remaining -= static_cast<int>(s2a.iterations.size()) - 1;
      if (s2a.IsSolutionUsable()) estimate_heading_sigma();
    }
    sopt.max_num_iterations = std::max(1, remaining);
    ceres::Solve(sopt, &problem, &s2);
    sum.iterations += static_cast<int>(s2.iterations.size()) - 1;
    last = &s2;
    // Stage 3: the outlier windows of body tracks out, a few more
    // iterations (DropOutlierWindows says why; only at the robust
    // solution do the outliers stand out: after stage 1 the bursts have bent
    // the whole solution and a third of the windows are beyond 3 scales).
    std::size_t n_drop = 0;
    if (s2.IsSolutionUsable() && options.drop_outlier_iterations > 0) {
      DropOutlierWindows(windows, states, floors, options, &dropped);
      for (std::size_t wi = 0; wi < windows.size(); ++wi)
        if (dropped[wi]) {
          problem.RemoveResidualBlock(window_blocks[wi]);
          ++n_drop;
        }
      sum.dropped_windows = n_drop;
    }
    // The roughness by hold-out, on the windows that stay (SelectRoughness).
    double rho = options.curvature_roughness_uT_per_m;
    if (s2.IsSolutionUsable() && options.select_roughness)
      rho = SelectRoughness(floors, states, windows, dropped, wmm_field_enu_uT, options, &sum);
    const bool rho_changed = s2.IsSolutionUsable() && rho != rho_build;
    if (rho_changed) {
      const double a = rho_build / rho;
      curvature_scale->Reset(new ceres::ScaledLoss(nullptr, a * a, ceres::TAKE_OWNERSHIP),
                             ceres::TAKE_OWNERSHIP);
      sum.curvature_roughness_uT_per_m = rho;
    }
    if (n_drop > 0 || rho_changed) {
      // The travel sigmas again: the first estimate saw the headings the
      // bursts had bent.
      // (And after a roughness change: a rougher map takes up more of the
      // field, and the headings' residuals change with it.)
      if (options.estimate_heading_sigma) estimate_heading_sigma();
      // A changed roughness moves the whole field: at least three more
      // iterations toward its minimum, whatever drop_outlier_iterations is.
      sopt.max_num_iterations =
          std::max(rho_changed ? 3 : 1, options.drop_outlier_iterations);
      ceres::Solve(sopt, &problem, &s3);
      sum.iterations += static_cast<int>(s3.iterations.size()) - 1;
      last = &s3;
      // Stage 3b, the episodes (MapSolverOptions::episode_offsets;
      // FormEpisodes says why): the outliers found again at this solution,
      // every window back in, and each run of them fitted with its own
      // offset. Not at the robust solution: where its steps were rejected
      // (demo survey, 5 % corrupted, seed 13) the map there had bent into
      // whole bursts, so that only part of a burst stood out, and clean
      // windows beside it did; without the bursts the map is the clean one
      // and a burst stands out whole.
      bool episodes_dropped = false;
      // When no run of outliers is an episode, the problem stays as it is
      // (no more iterations).
      std::vector<char> redetected;
      if (options.episode_offsets && n_drop > 0 && s3.IsSolutionUsable()) {
        DropOutlierWindows(windows, states, floors, options, &redetected);
        if (!FormEpisodes(windows, states, floors, options, &redetected)) redetected.clear();
      }
      if (!redetected.empty()) {
        for (std::size_t wi = 0; wi < windows.size(); ++wi) {
          if (redetected[wi]) {
            if (!dropped[wi]) problem.RemoveResidualBlock(window_blocks[wi]);
          } else if (windows[wi].episode >= 0) {
            rebuild_window(wi, !dropped[wi]);
          } else if (dropped[wi]) {
            rebuild_window(wi, false);  // not an outlier at this solution: back in
          }
        }
        dropped = std::move(redetected);
        // A weak prior on each offset (toward none): only to keep an
        // episode that the map cannot pin (a lane's end, no lane beside it)
        // from wandering; the data decide it where they can.
        for (TrackState& st : states)
          for (Episode& e : st.episodes)
            problem.AddResidualBlock(
                new LinearCombinationCost({1.0}, 3, {}, options.episode_offset_sigma_uT), nullptr,
                {e.offset_uT});
        CountEpisodes(states, windows, dropped, &sum);
        ceres::Solver::Summary s3b;
        sopt.max_num_iterations = std::max(1, options.drop_outlier_iterations);
        ceres::Solve(sopt, &problem, &s3b);
        sum.iterations += static_cast<int>(s3b.iterations.size()) - 1;
        s3 = s3b;
        // Episodes that the offset does not explain (noise, a field that
        // changed within the episode): an episode whose median window is
        // still beyond kEpisodeOutlierScales loss scales leaves the problem
        // with its offset, and any window of a kept episode beyond
        // drop_outlier_scales goes, as an outlier without an episode would.
        if (s3.IsSolutionUsable() && sum.episodes > 0) {
          const double c2 = options.loss_scale * options.loss_scale;
          const double s_out = options.drop_outlier_scales * options.drop_outlier_scales * c2;
          const double s_episode = kEpisodeOutlierScales * kEpisodeOutlierScales * c2;
          for (TrackState& st : states)
            for (Episode& e : st.episodes) {
              if (e.dropped) continue;
              std::vector<double> s2w;
              for (std::size_t wi : e.windows)
                s2w.push_back(WindowResidual(windows[wi], states, floors).squaredNorm());
              std::vector<double> sorted = s2w;
              std::nth_element(sorted.begin(),
                               sorted.begin() + static_cast<std::ptrdiff_t>(sorted.size() / 2),
                               sorted.end());
              e.dropped = sorted[sorted.size() / 2] > s_episode;
              for (std::size_t k = 0; k < e.windows.size(); ++k) {
                const std::size_t wi = e.windows[k];
                if (!e.dropped && s2w[k] <= s_out) continue;
                problem.RemoveResidualBlock(window_blocks[wi]);
                dropped[wi] = 1;
                episodes_dropped = true;
              }
              if (e.dropped) {
                // Its offset then has only its prior left: held where it is.
                problem.SetParameterBlockConstant(e.offset_uT);
                for (std::size_t wi : e.windows) windows[wi].episode = -1;
              }
            }
        }
        CountEpisodes(states, windows, dropped, &sum);
      }
      // Iterated to a fixed point (Koch 1999, sect. 3.6.4): when the
      // solution without the bursts gives travel sigmas unlike the ones it
      // was solved with (by more than kHeadingSigmaRefit), once more. On the
      // demo survey, 5 % corrupted (seed 13), the estimate before the drop
      // was 1.63 against 0.33 clean: the robust stage's first steps had all
      // been rejected, and its headings were still those the bursts bent.
      // (Also once more when episodes were dropped above.)
      bool moved = false;
      if (options.estimate_heading_sigma && s3.IsSolutionUsable()) {
        std::vector<double> before;
        for (const TrackState& st : states) before.push_back(st.heading_sigma_factor);
        estimate_heading_sigma();
        for (std::size_t ti = 0; ti < states.size(); ++ti)
          moved = moved || std::abs(std::log(states[ti].heading_sigma_factor / before[ti])) >
                               std::log(kHeadingSigmaRefit);
      }
      if (moved || episodes_dropped) {
        ceres::Solver::Summary s4;
        ceres::Solve(sopt, &problem, &s4);
        sum.iterations += static_cast<int>(s4.iterations.size()) - 1;
        s3 = s4;
      }
    }
  }
  if (options.select_roughness && !robust_stage)
    sum.roughness_note = "no robust stage (loss none, too few iterations, or stage 1 failed): "
                         "the roughness is the option's";
  sum.final_cost = last->final_cost;
  sum.message = last->message;
  sum.solve_time_s = Seconds(t_solve, Clock::now());
  if (!last->IsSolutionUsable() || !std::isfinite(last->final_cost))
    throw RuntimeError("the map solve failed: " + last->message);
  sum.success = true;
}

// The tiled solve for large grids (field_tiles.h): the heading knots, the
// iron and the mounting offset from a global solve of the same tracks on a
// coarser grid (of about `tile_coarse_nodes` nodes per floor), then the
// field, now linear, tile by tile.
void SolveTiled(std::vector<FloorState>& floors, std::vector<TrackState>& states,
                const std::vector<Window>& windows, const std::vector<SurveyTrack>& tracks,
                const std::vector<FloorGridSpec>& floor_specs,
                const Eigen::Vector3d& wmm_field_enu_uT, const MapSolverOptions& options,
                Clock::time_point t_start, const std::vector<double>& wsq_before,
                double& mount_delta, MapSolveSummary& sum) {
  const Clock::time_point t_solve = Clock::now();
  sum.setup_time_s = Seconds(t_start, t_solve);
  const bool any_body = HasBodyWindows(states);
  std::string coarse_text;
  if (any_body) {
    std::vector<FloorGridSpec> coarse = floor_specs;
    double coarse_spacing = 0.0;
    for (FloorGridSpec& f : coarse) {
      const GridSpec& g = f.grid;
      const double factor = std::max(
          1.0, std::ceil(std::sqrt(static_cast<double>(g.NodeCount()) /
                                   static_cast<double>(std::max<std::size_t>(options.tile_coarse_nodes, 4)))));
      f.grid = GridSpec::FromExtent(g.origin_east_m, g.origin_north_m,
                                    g.origin_east_m + (g.nx - 1) * g.spacing_m,
                                    g.origin_north_m + (g.ny - 1) * g.spacing_m,
                                    g.spacing_m * factor);
      coarse_spacing = std::max(coarse_spacing, f.grid.spacing_m);
    }
    MapSolverOptions copt = options;
    copt.linear_solver = LinearSolver::kSparseCholesky;
    const MapSolution cs = SolveSurveyMap(tracks, coarse, wmm_field_enu_uT, copt);
    for (std::size_t ti = 0; ti < states.size(); ++ti) {
      TrackState& st = states[ti];
      if (!st.body) continue;
      const TrackSolution& ts = cs.summary.tracks[ti];
      for (std::size_t k = 0; k < st.theta.size() && k < ts.knot_heading_deg.size(); ++k)
        st.theta[k] = DegToRad(ts.knot_heading_deg[k]);
      for (int a = 0; a < 3; ++a) st.h[a] = ts.hard_iron_uT[a];
      const Eigen::Matrix3d& S = ts.soft_iron;
      st.s[0] = S(0, 0); st.s[1] = S(0, 1); st.s[2] = S(0, 2);
      st.s[3] = S(1, 1); st.s[4] = S(1, 2); st.s[5] = S(2, 2);
    }
    mount_delta = DegToRad(cs.summary.mounting_offset_deg);
    sum.curvature_roughness_uT_per_m = cs.summary.curvature_roughness_uT_per_m;
    sum.roughness_candidates_uT_per_m = cs.summary.roughness_candidates_uT_per_m;
    sum.roughness_holdout_scores = cs.summary.roughness_holdout_scores;
    sum.iterations += cs.summary.iterations;
    char text[32];
    std::snprintf(text, sizeof text, "%.3g m", coarse_spacing);
    coarse_text = text;
  }

  mapper_internal::FieldTerms terms = FieldTermsOf(options, states, wmm_field_enu_uT);
  // The coarse solve's roughness (selected there when select_roughness).
  terms.curvature_roughness_uT_per_m = sum.curvature_roughness_uT_per_m;
  mapper_internal::TileOptions topt;
  topt.core_nodes = options.tile_core_nodes;
  topt.overlap_nodes = options.tile_overlap_nodes;
  topt.num_threads = std::max(1, options.num_threads);
  int tiles = 0, max_iter = 0;
  std::size_t max_nodes = 0;
  double cost = 0.0;
  const auto solve_tiles = [&]() {
    tiles = 0;
    max_iter = 0;
    max_nodes = 0;
    cost = 0.0;
    for (std::size_t fi = 0; fi < floors.size(); ++fi) {
      std::vector<mapper_internal::LinearWindow> lw;
      for (const Window& w : windows) {
        if (w.floor != static_cast<int>(fi)) continue;
        lw.push_back(ToLinearWindow(w, states));
      }
      mapper_internal::TiledSolveStats ts;
      const auto progress = [&](int done, int count, double tile_cost) {
        if (!options.progress) return;
        SolveIteration it;
        it.stage = 3;
        it.iteration = done;
        it.cost = tile_cost;
        it.elapsed_s = Seconds(t_solve, Clock::now());
        (void)count;
        options.progress(it);
      };
      terms.curl_holes_en_m = CurlHoles(floors[fi], options);
      floors[fi].F = mapper_internal::SolveFieldTiled(floors[fi].spec.grid, lw, terms, topt,
                                                      progress, &ts);
      tiles += ts.tiles;
      max_iter = std::max(max_iter, ts.max_iterations);
      max_nodes = std::max(max_nodes, ts.max_tile_nodes);
      cost += ts.cost;
    }
  };
  solve_tiles();
  // World-frame tracks only: the roughness by hold-out at this solution
  // (with body tracks the coarse solve has chosen it), then the tiles again.
  if (!any_body && options.select_roughness) {
    const std::vector<char> none(windows.size(), 0);
    const double rho =
        SelectRoughness(floors, states, windows, none, wmm_field_enu_uT, options, &sum);
    if (rho != terms.curvature_roughness_uT_per_m) {
      terms.curvature_roughness_uT_per_m = rho;
      sum.curvature_roughness_uT_per_m = rho;
      solve_tiles();
    }
  }
  double c0 = 0.0;
  for (double s2 : wsq_before) c0 += 0.5 * s2;
  sum.initial_cost = c0;
  sum.final_cost = cost;
  sum.iterations += max_iter;
  sum.linear_solver = "tiled: " + std::to_string(tiles) + " tiles of up to " +
                      std::to_string(max_nodes) + " nodes, " +
                      mapper_internal::DirectFactorisationName() +
                      (coarse_text.empty() ? "" : "; headings and iron from a global solve at " +
                                                      coarse_text);
  sum.message = "tiles solved by reweighted least squares";
  sum.solve_time_s = Seconds(t_solve, Clock::now());
  sum.success = true;
}
}  // namespace

const char* RobustLossName(RobustLoss l) {
  switch (l) {
    case RobustLoss::kNone: return "none";
    case RobustLoss::kHuber: return "huber";
    case RobustLoss::kCauchy: return "cauchy";
  }
  return "none";
}
bool ParseRobustLoss(const std::string& text, RobustLoss* out) {
  for (RobustLoss l : {RobustLoss::kNone, RobustLoss::kHuber, RobustLoss::kCauchy})
    if (text == RobustLossName(l)) {
      *out = l;
      return true;
    }
  return false;
}
const char* LinearSolverName(LinearSolver s) {
  switch (s) {
    case LinearSolver::kAuto: return "auto";
    case LinearSolver::kSparseCholesky: return "sparse_cholesky";
    case LinearSolver::kCgnr: return "cgnr";
    case LinearSolver::kTiled: return "tiled";
  }
  return "auto";
}
bool ParseLinearSolver(const std::string& text, LinearSolver* out) {
  for (LinearSolver s : {LinearSolver::kAuto, LinearSolver::kSparseCholesky, LinearSolver::kCgnr,
                         LinearSolver::kTiled})
    if (text == LinearSolverName(s)) {
      *out = s;
      return true;
    }
  return false;
}
const char* IronEstimationName(IronEstimation e) {
  switch (e) {
    case IronEstimation::kAuto: return "auto";
    case IronEstimation::kNone: return "none";
    case IronEstimation::kHard: return "hard";
    case IronEstimation::kHardSoft: return "hard_soft";
  }
  return "auto";
}
bool ParseIronEstimation(const std::string& text, IronEstimation* out) {
  for (IronEstimation e : {IronEstimation::kAuto, IronEstimation::kNone, IronEstimation::kHard,
                           IronEstimation::kHardSoft})
    if (text == IronEstimationName(e)) {
      *out = e;
      return true;
    }
  return false;
}

MapSolverOptions::Problem MapSolverOptions::Validate() const {
  const std::pair<const char*, double> positive[] = {
      {"curvature_roughness_uT_per_m", curvature_roughness_uT_per_m},
      {"gradient_roughness_uT", gradient_roughness_uT},
      {"roughness_holdout_block_s", roughness_holdout_block_s},
      {"wmm_prior_sigma_uT", wmm_prior_sigma_uT},
      {"wmm_prior_sigma_up_uT", wmm_prior_sigma_up_uT},
      {"knot_interval_s", knot_interval_s},
      {"gyro_bias_rw_radps_per_sqrt_s", gyro_bias_rw_radps_per_sqrt_s},
      {"gyro_bias_sigma_radps", gyro_bias_sigma_radps},
      {"heading_sigma_factor_min", heading_sigma_factor_min},
      {"heading_sigma_factor_max", heading_sigma_factor_max},
      {"mounting_offset_sigma_rad", mounting_offset_sigma_rad},
      {"hard_iron_sigma_uT", hard_iron_sigma_uT},
      {"known_hard_iron_sigma_uT", known_hard_iron_sigma_uT},
      {"soft_iron_sigma", soft_iron_sigma},
      {"soft_iron_scale_sigma", soft_iron_scale_sigma},
      {"loss_scale", loss_scale},
      {"episode_offset_sigma_uT", episode_offset_sigma_uT},
      {"current_radius_m", current_radius_m},
      {"column_piece_m", column_piece_m},
      {"column_moment_sigma_Am2", column_moment_sigma_Am2},
      {"column_reach_m", column_reach_m},
      {"column_core_m", column_core_m}};
  for (const auto& [name, v] : positive)
    if (!(v > 0.0 && std::isfinite(v))) return {name, "must be > 0"};
  const std::pair<const char*, double> non_negative[] = {
      {"start_curvature_roughness_uT_per_m", start_curvature_roughness_uT_per_m},
      {"roughness_factor_max", roughness_factor_max},
      {"curl_sigma_uT", curl_sigma_uT},
      {"model_sigma_uT", model_sigma_uT},
      {"position_gradient_uT_per_m", position_gradient_uT_per_m},
      {"soft_iron_axis_scale_sigma", soft_iron_axis_scale_sigma},
      {"drop_outlier_scales", drop_outlier_scales},
      {"episode_min_s", episode_min_s},
      {"function_tolerance", function_tolerance},
      {"resolution_gain", uncertainty.resolution_gain}};
  for (const auto& [name, v] : non_negative)
    if (!(v >= 0.0 && std::isfinite(v))) return {name, "must be >= 0"};
  const std::pair<const char*, int> counts[] = {{"max_iterations", max_iterations},
                                                {"start_iterations", start_iterations},
                                                {"drop_outlier_iterations", drop_outlier_iterations},
                                                {"patch_radius", uncertainty.patch_radius},
                                                {"tile_overlap_nodes", tile_overlap_nodes},
                                                {"num_threads", num_threads}};  // 0: one
  for (const auto& [name, v] : counts)
    if (v < 0) return {name, "must be >= 0"};
  // The patch is inverted per node ((2r+1)^2 unknowns): 20 is already a
  // 41 x 41 patch; 100000 had run for hours.
  if (uncertainty.patch_radius > 20) return {"patch_radius", "must be within 0 .. 20 nodes"};
  // 0 switches the dropping off; below one loss scale it would drop good
  // windows (beyond one a window's neighbours already go with it).
  if (drop_outlier_scales > 0.0 && drop_outlier_scales < 1.0)
    return {"drop_outlier_scales", "must be 0 (off) or >= 1 (loss scales)"};
  // A factor: the candidates lie within [rho / f, rho f].
  if (roughness_factor_max < 1.0) return {"roughness_factor_max", "must be >= 1 (2 or more to select)"};
  if (heading_sigma_factor_max < heading_sigma_factor_min)
    return {"heading_sigma_factor_max", "must be >= heading_sigma_factor_min"};
  if (tile_core_nodes < 8) return {"tile_core_nodes", "must be >= 8"};
  for (const CurrentLocation& c : vertical_currents)
    if (!std::isfinite(c.east_m) || !std::isfinite(c.north_m))
      return {"vertical_currents", "a location is not finite"};
  for (const ColumnLocation& c : magnetic_columns) {
    if (!std::isfinite(c.east_m) || !std::isfinite(c.north_m) || !std::isfinite(c.bottom_m) ||
        !std::isfinite(c.top_m))
      return {"magnetic_columns", "a location or height is not finite"};
    if (!(c.top_m > c.bottom_m)) return {"magnetic_columns", "top_m must be above bottom_m"};
    // A column of a building, not of a mine: heights within 100 m of the
    // walking plane, and at most kMaxColumnPieces pieces.
    if (std::abs(c.bottom_m) > 100.0 || std::abs(c.top_m) > 100.0)
      return {"magnetic_columns", "bottom_m and top_m must be within 100 m of the walking plane"};
    if ((c.top_m - c.bottom_m) / column_piece_m > kMaxColumnPieces)
      return {"column_piece_m", "too small for the columns' length (at most " +
                                    std::to_string(kMaxColumnPieces) + " pieces a column)"};
  }
  if (column_reach_m > 100.0) return {"column_reach_m", "must be <= 100 m"};
  // A core below a centimetre would put a node on a piece at 1/r^3 ~ 1e6.
  if (column_core_m < 0.01 || column_core_m > 10.0)
    return {"column_core_m", "must be within 0.01-10 m"};
  if (!magnetic_columns.empty() && linear_solver == LinearSolver::kTiled)
    return {"magnetic_columns", "the tiled solve (linear_solver tiled) cannot fit columns"};
  if (!magnetic_columns.empty() && select_roughness)
    return {"magnetic_columns", "the roughness by hold-out (select_roughness) cannot fit columns"};
  return {};
}

int CurrentOutsideItsGrid(const std::vector<CurrentLocation>& currents,
                          const std::vector<FloorGridSpec>& floors) {
  for (std::size_t k = 0; k < currents.size(); ++k)
    for (const FloorGridSpec& f : floors)
      if (f.floor_index == currents[k].floor_index &&
          !f.grid.Contains(Eigen::Vector2d(currents[k].east_m, currents[k].north_m)))
        return static_cast<int>(k);
  return -1;
}

int ColumnRefusedByTiling(const MapSolverOptions& options, const std::vector<FloorGridSpec>& floors) {
  if (options.linear_solver != LinearSolver::kAuto) return -1;
  std::size_t largest = 0;
  for (const FloorGridSpec& f : floors) largest = std::max(largest, f.grid.NodeCount());
  if (largest <= options.tile_above_nodes) return -1;
  for (std::size_t k = 0; k < options.magnetic_columns.size(); ++k)
    for (const FloorGridSpec& f : floors)
      if (f.floor_index == options.magnetic_columns[k].floor_index) return static_cast<int>(k);
  return -1;
}

MapSolution SolveSurveyMap(const std::vector<SurveyTrack>& tracks,
                           const std::vector<FloorGridSpec>& floor_specs,
                           const Eigen::Vector3d& wmm_field_enu_uT,
                           const MapSolverOptions& options) {
  const Clock::time_point t_start = Clock::now();
  if (const MapSolverOptions::Problem bad = options.Validate(); !bad.empty())
    throw InputError("", 0, bad.field, bad.message);
  MapSolution out;
  MapSolveSummary& sum = out.summary;
  sum.curvature_roughness_uT_per_m = options.curvature_roughness_uT_per_m;

  // ---- Floors and windows ---------------------------------------------------
  std::vector<FloorState> floors;
  for (const FloorGridSpec& f : floor_specs) {
    if (!f.grid.IsValid() || f.grid.nx < 2 || f.grid.ny < 2)
      throw InputError("", 0, "grid",
                       "floor " + std::to_string(f.floor_index) +
                           ": the grid must have at least 2 x 2 nodes");
    FloorState s;
    s.spec = f;
    s.F.resize(3 * f.grid.NodeCount());
    for (std::size_t k = 0; k < f.grid.NodeCount(); ++k)
      for (int a = 0; a < 3; ++a) s.F[3 * k + static_cast<std::size_t>(a)] = wmm_field_enu_uT[a];
    floors.push_back(std::move(s));
    sum.nodes += f.grid.NodeCount();
  }
  if (const int k = CurrentOutsideItsGrid(options.vertical_currents, floor_specs); k >= 0) {
    const CurrentLocation& c = options.vertical_currents[static_cast<std::size_t>(k)];
    char text[160];
    std::snprintf(text, sizeof text, "(%g, %g) lies outside the grid of floor %d", c.east_m,
                  c.north_m, c.floor_index);
    throw InputError("", 0, "vertical_currents", text);
  }
  const auto floor_slot = [&](int index) {
    for (std::size_t k = 0; k < floors.size(); ++k)
      if (floors[k].spec.floor_index == index) return static_cast<int>(k);
    return -1;
  };
  // The declared columns on the solved floors (column_sources.h).
  std::vector<ColumnState> columns;
  for (std::size_t k = 0; k < options.magnetic_columns.size(); ++k) {
    const int slot = floor_slot(options.magnetic_columns[k].floor_index);
    if (slot < 0) continue;
    ColumnState c{k, slot, mapper_internal::ColumnModel(options.magnetic_columns[k], options), {}};
    c.y.assign(static_cast<std::size_t>(c.model.Parameters()), 0.0);
    columns.push_back(std::move(c));
  }

  std::vector<TrackState> states(tracks.size());
  std::vector<Window> windows;
  for (std::size_t ti = 0; ti < tracks.size(); ++ti) {
    const SurveyTrack& t = tracks[ti];
    TrackState& st = states[ti];
    st.track = &t;
    st.body = t.frame == MagFrame::kBody;
    if (st.body) {
      const double span = std::max(t.t_end_s - t.t_begin_s, 1e-3);
      const int intervals = std::max(1, static_cast<int>(std::ceil(span / options.knot_interval_s)));
      st.t0 = t.t_begin_s;
      st.dt = span / intervals;
      st.theta.assign(static_cast<std::size_t>(intervals + 1), 0.0);
    }
    for (std::size_t si = 0; si < t.samples.size(); ++si) {
      const TrackSample& s = t.samples[si];
      const int slot = floor_slot(s.floor);
      if (slot < 0) continue;
      Window w;
      w.track = static_cast<int>(ti);
      w.sample = si;
      w.floor = slot;
      w.w = ComputeBilinearWeights(floors[static_cast<std::size_t>(slot)].spec.grid, s.p_en_m);
      if (!w.w.inside) continue;
      if (st.body) st.Knot(s.t_s, &w.knot, &w.u);
      const double noise2 = t.mag_noise_uT * t.mag_noise_uT / std::max(1, s.count);
      const double pos = options.position_gradient_uT_per_m * s.sigma_pos_m;
      w.sigma_uT = std::sqrt(noise2 + options.model_sigma_uT * options.model_sigma_uT + pos * pos);
      st.windows.push_back(windows.size());
      windows.push_back(w);
      sum.samples += static_cast<std::size_t>(s.count);
    }
  }
  sum.windows = windows.size();
  if (windows.empty())
    throw InputError("", 0, "surveys",
                     "no survey sample falls inside the grid of any floor being solved");

  // ---- Initial values -------------------------------------------------------
  for (TrackState& st : states) {
    if (!st.body) continue;
    const SurveyTrack& t = *st.track;
    // Heading knots from the direction of travel: theta = psi_lvl + mu -
    // psi_travel, the circular mean of the observations within one knot
    // interval, unwrapped along the track; knots without observations are
    // interpolated (or held at the ends).
    std::vector<double> est(st.theta.size(), NAN);
    for (std::size_t k = 0; k < st.theta.size(); ++k) {
      const double tk = st.t0 + static_cast<double>(k) * st.dt;
      double c = 0.0, s = 0.0;
      for (const HeadingObservation& h : t.headings) {
        if (std::abs(h.t_s - tk) > st.dt) continue;
        const double th = h.level_azimuth_rad + t.mounting_offset_rad - h.travel_azimuth_rad;
        c += std::cos(th);
        s += std::sin(th);
      }
      if (c != 0.0 || s != 0.0) est[k] = std::atan2(s, c);
    }
    double prev = NAN;
    for (double& e : est) {
      if (std::isnan(e)) continue;
      if (!std::isnan(prev)) e = prev + WrapPi(e - prev);
      prev = e;
    }
    for (std::size_t k = 0; k < est.size(); ++k) {
      if (!std::isnan(est[k])) {
        st.theta[k] = est[k];
        continue;
      }
      std::size_t a = k, b = k;
      while (a > 0 && std::isnan(est[a])) --a;
      while (b + 1 < est.size() && std::isnan(est[b])) ++b;
      const bool ha = !std::isnan(est[a]), hb = !std::isnan(est[b]);
      if (ha && hb)
        st.theta[k] = est[a] + (est[b] - est[a]) * static_cast<double>(k - a) /
                                   static_cast<double>(b - a);
      else
        st.theta[k] = ha ? est[a] : (hb ? est[b] : 0.0);
    }
    // Iron: the track's (profile) values; the hard iron, when unknown and
    // estimated, from the mean of m - S M^T Rz^T F_WMM (the disturbance
    // averages down over the survey).
    const bool known = t.iron_known;
    IronEstimation mode = options.iron;
    if (mode == IronEstimation::kAuto)
      mode = known ? IronEstimation::kNone : IronEstimation::kHardSoft;
    st.est_h = mode == IronEstimation::kHard || mode == IronEstimation::kHardSoft;
    st.est_s = mode == IronEstimation::kHardSoft;
    const Eigen::Matrix3d S = t.soft_iron;
    st.s[0] = S(0, 0); st.s[1] = S(0, 1); st.s[2] = S(0, 2);
    st.s[3] = S(1, 1); st.s[4] = S(1, 2); st.s[5] = S(2, 2);
    Eigen::Vector3d h0 = t.hard_iron_uT;
    if (st.est_h && !known && !st.windows.empty()) {
      Eigen::Vector3d acc = Eigen::Vector3d::Zero();
      for (std::size_t wi : st.windows) {
        const Window& w = windows[wi];
        const TrackSample& s = t.samples[w.sample];
        const double th = (1.0 - w.u) * st.theta[static_cast<std::size_t>(w.knot)] +
                          w.u * st.theta[static_cast<std::size_t>(w.knot) + 1];
        const double c = std::cos(th), sn = std::sin(th);
        const Eigen::Vector3d& f = wmm_field_enu_uT;
        const Eigen::Vector3d lvl(c * f.x() + sn * f.y(), -sn * f.x() + c * f.y(), f.z());
        acc += s.mag_uT - S * (s.R_lvl_body.transpose() * lvl);
      }
      h0 = acc / static_cast<double>(st.windows.size());
    }
    for (int a = 0; a < 3; ++a) st.h[a] = h0[a];
  }

  double mount_delta = 0.0;
  // Per-window residuals (whitened, squared; and the RMS in uT) at the current
  // values, evaluated directly (the tiled solve has no Ceres problem).
  const auto window_residuals = [&](std::vector<double>* whitened_sq) {
    double sq_uT = 0.0;
    whitened_sq->assign(windows.size(), 0.0);
    for (std::size_t wi = 0; wi < windows.size(); ++wi) {
      const Eigen::Vector3d r = WindowResidual(windows[wi], states, floors);
      const double s2 = r.squaredNorm();
      (*whitened_sq)[wi] = s2;
      sq_uT += s2 * windows[wi].sigma_uT * windows[wi].sigma_uT;
    }
    return std::sqrt(sq_uT / (3.0 * static_cast<double>(windows.size())));
  };
  std::vector<double> wsq_before;
  sum.rms_before_uT = window_residuals(&wsq_before);
  std::vector<double> track_rms_before(states.size(), 0.0);
  for (std::size_t ti = 0; ti < states.size(); ++ti) {
    double sq = 0.0;
    for (std::size_t wi : states[ti].windows)
      sq += wsq_before[wi] * windows[wi].sigma_uT * windows[wi].sigma_uT;
    track_rms_before[ti] =
        states[ti].windows.empty()
            ? NAN
            : std::sqrt(sq / (3.0 * static_cast<double>(states[ti].windows.size())));
  }

  // ---- Solve ----------------------------------------------------------------
  std::size_t floor_nodes = 0;
  for (const FloorState& fl : floors) floor_nodes = std::max(floor_nodes, fl.spec.grid.NodeCount());
  std::vector<char> dropped(windows.size(), 0);  // by the robust stage (DropOutlierWindows)
  // World-frame windows only (no heading knots, no iron): the problem is
  // linear in the field apart from the robust loss, so auto takes the
  // direct reweighted solve (field_tiles.h; one tile up to
  // tile_core_nodes^2 nodes, the same minimum as Ceres' loss) instead of
  // Ceres' trust-region iterations, each of which refactorises.
  const bool world_only = !HasBodyWindows(states);
  LinearSolver ls = options.linear_solver;
  if (ls == LinearSolver::kAuto)
    ls = world_only || floor_nodes > options.tile_above_nodes ? LinearSolver::kTiled
         : sum.nodes > options.cgnr_above_nodes              ? LinearSolver::kCgnr
                                                               : LinearSolver::kSparseCholesky;
  if (!columns.empty()) {
    // The columns are parameters of the joint problem only (the tiled
    // solve's normal equations have no column unknowns): world-frame
    // surveys then take the joint solve too.
    // (A tiled solve asked for is refused by Validate; auto tiles a floor
    // beyond tile_above_nodes, which the joint solve should not take.)
    if (ColumnRefusedByTiling(options, floor_specs) >= 0)
      throw InputError("", 0, "magnetic_columns",
                       "declared columns need the joint solve, and a floor of " +
                           std::to_string(floor_nodes) + " nodes is solved in tiles "
                           "(tile_above_nodes " + std::to_string(options.tile_above_nodes) + ")");
    // Auto's own choice for the joint solve then (CGNR above cgnr_above_nodes).
    if (ls == LinearSolver::kTiled)
      ls = sum.nodes > options.cgnr_above_nodes ? LinearSolver::kCgnr : LinearSolver::kSparseCholesky;
  }
  if (ls == LinearSolver::kTiled)
    SolveTiled(floors, states, windows, tracks, floor_specs, wmm_field_enu_uT, options, t_start,
               wsq_before, mount_delta, sum);
  else
    SolveWithCeres(floors, states, windows, columns, wmm_field_enu_uT, options, ls, t_start,
                   mount_delta,
                   dropped, sum);

  // ---- Results --------------------------------------------------------------
  const Clock::time_point t_layers = Clock::now();
  MeasureVerticalCurrents(floors, options, &sum);
  for (const ColumnState& c : columns) {
    MagneticColumn m;
    m.at = options.magnetic_columns[c.option];
    for (std::size_t k = 0; k < c.y.size(); ++k) m.moment_Am2[static_cast<int>(k % 3)] += c.y[k];
    sum.columns.push_back(m);
  }
  std::vector<double> wsq;
  sum.rms_after_uT = window_residuals(&wsq);
  const double outlier_s = 9.0 * options.loss_scale * options.loss_scale;  // |r| > 3 scales
  std::size_t outliers = 0;
  for (double s : wsq) outliers += s > outlier_s ? 1 : 0;
  sum.outlier_share = static_cast<double>(outliers) / static_cast<double>(windows.size());
  sum.mounting_offset_deg = RadToDeg(mount_delta);

  double heading_var_sum = 0.0;
  std::size_t heading_var_n = 0;
  for (std::size_t ti = 0; ti < states.size(); ++ti) {
    const TrackState& st = states[ti];
    const SurveyTrack& t = *st.track;
    TrackSolution ts;
    ts.id = t.id;
    ts.name = t.name;
    ts.frame = t.frame;
    ts.windows = st.windows.size();
    for (std::size_t wi : st.windows) ts.samples += static_cast<std::size_t>(t.samples[windows[wi].sample].count);
    ts.rms_before_uT = track_rms_before[ti];
    double sq = 0.0;
    std::size_t out_n = 0;
    for (std::size_t wi : st.windows) {
      sq += wsq[wi] * windows[wi].sigma_uT * windows[wi].sigma_uT;
      out_n += wsq[wi] > outlier_s ? 1 : 0;
    }
    if (!st.windows.empty()) {
      ts.rms_after_uT = std::sqrt(sq / (3.0 * static_cast<double>(st.windows.size())));
      ts.outlier_share = static_cast<double>(out_n) / static_cast<double>(st.windows.size());
    }
    if (st.body) {
      ts.heading_observations = t.headings.size();
      ts.heading_offset_deg = RadToDeg(WrapPi(st.theta.front()));
      const double span = st.dt * static_cast<double>(st.theta.size() - 1);
      // The bias removed before the attitude, about the mean vertical of the
      // device (body frame), is part of the gyro's vertical bias too.
      Eigen::Vector3d up_body = Eigen::Vector3d::Zero();
      for (std::size_t wi : st.windows)
        up_body += t.samples[windows[wi].sample].R_lvl_body.transpose() * Eigen::Vector3d::UnitZ();
      const double removed_deg_s =
          up_body.squaredNorm() > 0.0
              ? RadToDeg(up_body.normalized().dot(t.gyro_bias_removed_radps))
              : 0.0;
      ts.mean_gyro_bias_deg_s = RadToDeg(-(st.theta.back() - st.theta.front()) / span) +
                                removed_deg_s;
      for (std::size_t k = 0; k < st.theta.size(); ++k) {
        ts.knot_t_s.push_back(st.t0 + static_cast<double>(k) * st.dt);
        ts.knot_heading_deg.push_back(RadToDeg(st.theta[k]));
        if (k + 1 < st.theta.size())
          ts.gyro_bias_deg_s.push_back(RadToDeg(-(st.theta[k + 1] - st.theta[k]) / st.dt) +
                                       removed_deg_s);
      }
      double hsq = 0.0, info = 0.0;
      for (const HeadingObservation& h : t.headings) {
        int k = 0;
        double u = 0.0;
        st.Knot(h.t_s, &k, &u);
        const double th = (1.0 - u) * st.theta[static_cast<std::size_t>(k)] +
                          u * st.theta[static_cast<std::size_t>(k) + 1];
        const double r = WrapPi(h.travel_azimuth_rad - t.mounting_offset_rad -
                                h.level_azimuth_rad + th - mount_delta);
        hsq += r * r;
        const double sig = h.sigma_rad * st.heading_sigma_factor;
        info += 1.0 / (sig * sig);
      }
      if (!t.headings.empty()) {
        ts.heading_residual_rms_deg =
            RadToDeg(std::sqrt(hsq / static_cast<double>(t.headings.size())));
        // The heading of the map's frame is fixed by the direction of
        // travel: its uncertainty is that of the mean of the observations.
        heading_var_sum += static_cast<double>(st.windows.size()) / info;
        heading_var_n += st.windows.size();
      }
      ts.heading_sigma_factor = st.heading_sigma_factor;
      for (const Episode& e : st.episodes) {
        if (e.dropped) continue;
        EpisodeSolution es;
        es.t_begin_s = t.samples[windows[e.windows.front()].sample].t_s;
        es.t_end_s = t.samples[windows[e.windows.back()].sample].t_s;
        for (std::size_t wi : e.windows) es.windows += dropped[wi] ? 0 : 1;
        es.offset_body_uT = Eigen::Vector3d(e.offset_uT[0], e.offset_uT[1], e.offset_uT[2]);
        ts.episodes.push_back(es);
      }
      ts.hard_iron_uT = Eigen::Vector3d(st.h[0], st.h[1], st.h[2]);
      ts.soft_iron = SymFromSix(st.s);
      ts.iron_estimated = st.est_h || st.est_s;
    }
    sum.tracks.push_back(ts);
  }
  const double heading_sigma_rad =
      heading_var_n > 0 ? std::sqrt(heading_var_sum / static_cast<double>(heading_var_n)) : 0.0;

  // ---- Layers ---------------------------------------------------------------
  for (std::size_t fi = 0; fi < floors.size(); ++fi) {
    FloorState& fl = floors[fi];
    const GridSpec& g = fl.spec.grid;
    const std::size_t n = g.NodeCount();
    FloorMap fm;
    fm.floor_index = fl.spec.floor_index;
    fm.height_m = fl.spec.height_m;
    fm.grid = g;
    // Copies of the field: SetLayer may move the layers it holds.
    std::vector<double> fe(n), fn(n), fu(n);
    for (std::size_t k = 0; k < n; ++k) {
      fe[k] = fl.F[3 * k];
      fn[k] = fl.F[3 * k + 1];
      fu[k] = fl.F[3 * k + 2];
    }
    fm.SetLayer(layer::kFieldEast, "uT").values = fe;
    fm.SetLayer(layer::kFieldNorth, "uT").values = fn;
    fm.SetLayer(layer::kFieldUp, "uT").values = fu;
    ComputeFieldLayers(&fm, wmm_field_enu_uT);

    // Information (node scalar), data density and position sigma per node.
    GridInformation info(g);
    std::vector<double> count(n, 0.0), pos_w(n, 0.0), pos_sum(n, 0.0);
    std::vector<char> has_data(n, 0);
    std::vector<Eigen::Vector2d> points;
    for (std::size_t wi = 0; wi < windows.size(); ++wi) {
      const Window& w = windows[wi];
      if (w.floor != static_cast<int>(fi) || dropped[wi]) continue;
      const TrackSample& s = states[static_cast<std::size_t>(w.track)].track->samples[w.sample];
      points.push_back(s.p_en_m);
      const double rw = RobustWeightOf(options.loss, options.loss_scale, wsq[wi]);
      info.AddOuter(w.w.node.data(), w.w.w.data(), 4, rw / (w.sigma_uT * w.sigma_uT));
      for (int c = 0; c < 4; ++c) {
        const std::size_t k = w.w.node[static_cast<std::size_t>(c)];
        const double wc = w.w.w[static_cast<std::size_t>(c)];
        if (wc <= 0.0) continue;
        count[k] += s.count;
        has_data[k] = 1;
        pos_w[k] += wc;
        pos_sum[k] += wc * s.sigma_pos_m;
      }
    }
    const double s = g.spacing_m;
    const double rho2 = std::pow(s * sum.curvature_roughness_uT_per_m, 2);
    const double gamma2 = std::pow(options.gradient_roughness_uT, 2);
    for (int j = 0; j < g.ny; ++j)
      for (int i = 0; i < g.nx; ++i) {
        const std::size_t c = g.Index(i, j);
        info.Add(c, c, 1.0 / (options.wmm_prior_sigma_uT * options.wmm_prior_sigma_uT));
        const double first[2] = {-1.0, 1.0};
        const double second[3] = {1.0, -2.0, 1.0};
        const double mixed[4] = {1.0, -1.0, -1.0, 1.0};
        if (i + 1 < g.nx) {
          const std::size_t nd[2] = {c, g.Index(i + 1, j)};
          info.AddOuter(nd, first, 2, 1.0 / gamma2);
        }
        if (j + 1 < g.ny) {
          const std::size_t nd[2] = {c, g.Index(i, j + 1)};
          info.AddOuter(nd, first, 2, 1.0 / gamma2);
        }
        if (i > 0 && i + 1 < g.nx) {
          const std::size_t nd[3] = {g.Index(i - 1, j), c, g.Index(i + 1, j)};
          info.AddOuter(nd, second, 3, 1.0 / rho2);
        }
        if (j > 0 && j + 1 < g.ny) {
          const std::size_t nd[3] = {g.Index(i, j - 1), c, g.Index(i, j + 1)};
          info.AddOuter(nd, second, 3, 1.0 / rho2);
        }
        if (i + 1 < g.nx && j + 1 < g.ny) {
          const std::size_t nd[4] = {c, g.Index(i + 1, j), g.Index(i, j + 1),
                                     g.Index(i + 1, j + 1)};
          info.AddOuter(nd, mixed, 4, 2.0 / rho2);
        }
      }
    const std::vector<double> var = PatchVariance(info, has_data, options.uncertainty.patch_radius);
    const std::vector<double> coverage = DistanceToNearest(g, points);
    if (!points.empty()) {
      const SurveyCoverage sc = SurveyCoverageOf(g, points, coverage);
      sum.coverage.push_back({fl.spec.floor_index, sc.nodes, sc.p50_m, sc.p90_m});
    }

    // Position term: |grad F_h| times the position sigma of the windows on
    // the node (the mean over all windows where the node has none).
    double mean_pos = 0.0;
    std::size_t npos = 0;
    for (std::size_t k = 0; k < n; ++k)
      if (pos_w[k] > 0.0) {
        mean_pos += pos_sum[k] / pos_w[k];
        ++npos;
      }
    mean_pos = npos > 0 ? mean_pos / static_cast<double>(npos) : 0.0;
    std::vector<double> grad_sigma(n, 0.0);
    for (int j = 0; j < g.ny; ++j)
      for (int i = 0; i < g.nx; ++i) {
        const std::size_t k = g.Index(i, j);
        const int i0 = std::max(0, i - 1), i1 = std::min(g.nx - 1, i + 1);
        const int j0 = std::max(0, j - 1), j1 = std::min(g.ny - 1, j + 1);
        double g2 = 0.0;
        for (const std::vector<double>* l : {&fe, &fn}) {
          const double dx = ((*l)[g.Index(i1, j)] - (*l)[g.Index(i0, j)]) / ((i1 - i0) * s);
          const double dy = ((*l)[g.Index(i, j1)] - (*l)[g.Index(i, j0)]) / ((j1 - j0) * s);
          g2 += dx * dx + dy * dy;
        }
        const double sp = pos_w[k] > 0.0 ? pos_sum[k] / pos_w[k] : mean_pos;
        grad_sigma[k] = std::sqrt(g2) * sp;
      }
    ComputeUncertaintyLayers(&fm, var, coverage, grad_sigma, heading_sigma_rad,
                             options.uncertainty);
    std::vector<double>& cov = fm.SetLayer(layer::kCoverage, "m").values;
    for (std::size_t k = 0; k < n; ++k) cov[k] = std::isfinite(coverage[k]) ? coverage[k] : NAN;
    fm.SetLayer(layer::kSampleCount, "").values = count;
    out.map.floors.push_back(std::move(fm));
  }
  sum.layers_time_s = Seconds(t_layers, Clock::now());
  sum.total_time_s = Seconds(t_start, Clock::now());
  return out;
}

}  // namespace magmap
