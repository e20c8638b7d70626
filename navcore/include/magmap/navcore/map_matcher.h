// Map matching: the site map's field magnitude and vertical component used
// as a position measurement, so that indoor position drift stays bounded
// (issue #9, "Beyond heading").
//
// A particle filter runs over a finished dead-reckoning trajectory (the
// navigator's NavResult, with or without the map's heading aid). Each
// particle i carries a position p_i (ENU of the map, m), a heading offset
// theta_i (rad, clockwise) and a step-length scale s_i, and, marginalised
// analytically per particle (Rao-Blackwellised, a two-state Kalman filter
// per component), the offsets b_i = (b_|F|, b_up) between this device's
// magnetometer and the map (a residual calibration error, a survey made
// with another phone) and the map's own error u_i at the particle (see the
// measurement below).
//
// Motion (between DR epochs k-1 and k, d_k the DR displacement):
//   p_i <- p_i + s_i R(theta_i) d_k,
// except for a step the DR classified as non-forward (its class and length
// are the DR's weakest guess), where each particle carries a hypothesis
// (a direction offset delta_i in {0, +-pi/2, pi}, a length factor lambda_i):
//   p_i <- p_i + s_i lambda_i R(theta_i + delta_i) d_k,
// a jump-Markov motion model: the map then tells the hypotheses apart
// (drawn only where the cloud is being weighed: see
// nonforward_max_unweighed_m). A
// stair step (the DR's height changes by `stairs_min_rise_m` or more over
// the step) keeps its direction; its length is scaled by one log-normal
// factor per flight and particle, and the map is not weighed on the flight
// (the device is between the floors' walking heights).
//   R(theta) d = (d_E cos theta + d_N sin theta, -d_E sin theta + d_N cos theta)
// (an azimuth offset theta turns the walking direction clockwise), and after
// each `update_distance_m` of DR travel L the random walks
//   p_i += N(0, Q),  s_i += N(0, q_s^2 L),
// Q the navigator's step noise summed over the DR's steps j since the last
// update (PdrFilter::PropagateStep: along the step f L_j, across
// L_j sigma_a; u_j the step's direction, v_j its normal),
//   Q = sum_j (f L_j)^2 u_j u_j^T + (L_j sigma_a)^2 v_j v_j^T
// (or q_p^2 L I with pos_noise_from_dr_steps off),
// and the heading offset follows the DR's own heading uncertainty
// sigma_k (TrajectoryPoint::sigma_heading_rad, clamped): a first-order
// Gauss-Markov process along the travel with correlation length D,
//   theta_i <- a (sigma_k / sigma_k-1) theta_i + sqrt(1 - a^2) sigma_k n,
//   a = exp(-L / D),
// whose prior at every epoch is N(0, sigma_k^2): a good DR gets a tight
// cloud, a DR whose compass was rejected for long a wide one (a DR without
// a heading sigma: theta_i += N(0, q_theta^2 L)).
// Measurement (at that epoch): the device-calibrated magnetometer
//   m = S^-1 (m_raw - h)  (NavigatorOptions' calibration),
// levelled with the attitude filter's tilt (attitude.h: R_lvl_body, yaw not
// needed), averaged over a window centred on the epoch:
//   z = ( |m|, (R_lvl_body m)_up ),
// against the map at the particle (bilinear over per-node |F| and F_U),
// per component:
//   z = h(p_i) + b_i + s(p_i) u_i + v,   v ~ N(0, sigma_meas^2),
//   s(p) = sqrt(c) sigma_map(p)   (c the map's variance scale, below),
// b_i the device-minus-map offset (a random walk along the travel), u_i the
// map's own error at the particle in units of its sigma: a first-order
// Gauss-Markov process along the particle's travel L with unit variance
// and correlation length D (`map_error_correlation_m`),
//   u_i <- a u_i + sqrt(1 - a^2) n,   a = exp(-L / D),
// so that consecutive measurements share the map's error at the place
// instead of each drawing a fresh one (a non-stationary error field
// e(p) = sigma(p) u(p) with a stationary unit field u; Rasmussen &
// Williams, "Gaussian Processes for Machine Learning", 2006, Sec. 4.2).
// (b_i, u_i) are marginalised per particle by a two-state Kalman filter
// (Rao-Blackwellised; Doucet & Johansen 2009, Sec. 5.3); with D = 0 the
// map error is drawn afresh at every update, the earlier model
//   z = h + b + N(0, sigma_map^2 + sigma_meas^2).
// Why it matters: with independent errors every update charges a place's
// map uncertainty again (the -1/2 log S of its Gaussian), so over a stretch
// where the map is vague (extrapolated beyond the survey) the cloud is
// pulled, update after update, to a neighbouring place whose map is precise
// and happens to fit (the campus bench's B floor: the corridor at y = 38 m,
// 2.25 m beyond the last survey lane and 1 m north of a column row, loses
// the cloud to the lane at 35.75 m on the row's mirrored side; the map is
// 2-3 uT off in |F| there over 8 m). With the correlated error the
// uncertainty is charged about once per correlation length and the place's
// smooth misfit is learnt by u_i.
// Per component, with the particle's predicted (b, u) and their covariance
// P, the innovation r = z - h - b - s u has variance
//   S = P_bb + 2 s P_bu + s^2 P_uu + sigma_meas^2
// and the robust likelihood is the Gaussian-uniform mixture
//   l(r) = (1 - eps) N(r; 0, S) + eps / W
// (a disturbance the map does not hold, a passing trolley, flattens the
// weights instead of collapsing the cloud; Thrun, Burgard, Fox,
// "Probabilistic Robotics", 2005, Sec. 6.3.1, the "random measurement"
// mixture). A particle outside the grid, where a field node has no value, or
// where the coverage layer says the nearest survey sample is farther than
// `max_coverage_m`, gets the likelihood of a residual of `off_map_sigmas`
// standard deviations: neutral information, slightly below a good match.
// Where the DR is anchored by GNSS (its gnss_mode epochs), the DR's
// position and covariance weigh the particles as well (a Gaussian), so a
// walk between mapped buildings keeps the cloud where GNSS puts it, and the
// heading offsets' weighted moments are moved onto N(0, sigma_k^2) (an
// affine map that keeps each particle's rank and so its ancestry): a
// position fix hardly constrains them, and without it they would diffuse
// over the outdoor stretches.
// The map's sigma, calibrated per walk (MapMatcherOptions::adapt_map_sigma):
// the map's variances sigma_map^2 are multiplied by one scale c, the maximum
// likelihood estimate from the innovations of the cloud's predictive mean
// (Mehra, "On the identification of variances and adaptive Kalman
// filtering", IEEE TAC 15(2), 1970: noise variances identified from the
// innovation sequence), per component and measurement k
//   c = argmax_c sum_k log l(r_k; a_k + c m_k),
//   r_k = z_k - E[h(p_i) + b_i],  a_k = Var[h + b] + E[P_bb] + sigma_meas^2,
//   m_k = E[sigma_map^2(p_i)]    (E, Var over the cloud on the map),
// with l the robust mixture above, searched on a log grid over [c_min, 1]:
// the marginal prediction (u_i at its prior N(0, 1)), whose innovations are
// N(0, a_k + c m_k) whatever D, a composite likelihood (Varin, Reid & Firth,
// Statistica Sinica 21, 2011); the same statistic gates and judges the
// fall-back below. The first pass weighs with the estimate so far (c = 1
// for its first adapt_map_sigma_min_updates measurements); a second pass
// (rerun_with_map_variance_scale) weighs every measurement with the first
// pass's final c, so that the walk's first metres on the map, where the
// cloud converges, do not weigh with the overstated sigma.
// Consistency: each measurement's normalised innovation squared against
// the cloud's predictive mean and variance (nis, ~1 when the map, its sigma
// and the cloud agree) gates it (`max_update_nis`); when the median over the
// walk exceeds `max_median_nis` the map does not explain this walk (a map
// from a poor survey, a device with offsets beyond the bias filters) and
// the DR is returned unchanged (`MapMatchSummary::fell_back`).
// Weights multiply the likelihoods; when the effective sample size
// N_eff = 1 / sum w_i^2 drops under `resample_ess_fraction` N, the cloud is
// resampled systematically (Kitagawa 1996; Doucet & Johansen, "A tutorial
// on particle filtering and smoothing", 2009, Sec. 3.4).
//
// Output: per DR epoch the weighted mean and covariance of the particles,
// written into the DR's TrajectoryPoint (same type, same epochs: a caller
// writes it as it would write the DR). With `smoothing_lag_m` > 0 an epoch's
// estimate uses the weights `smoothing_lag_m` of travel later, through the
// particles' ancestry (fixed-lag smoothing, Doucet & Johansen 2009,
// Sec. 5.1): the walker's position at a place is judged also by the field
// seen after it.
//
// Frames: the DR trajectory is in the navigator's ENU frame (origin
// NavSummary::origin_*); the filter runs in the map's ENU frame
// (SiteMap::origin); positions are converted exactly through geodetic
// coordinates, and the output is in the DR's frame again.
#pragma once

#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include "magmap/navcore/navigator.h"
#include "magmap/navcore/sensor_log.h"
#include "magmap/navcore/site_map.h"

namespace magmap {

struct MapMatcherOptions {
  int particles = 5000;  // 1500 left the demo walk seed-dependent (mean 1.0-2.1 m over seeds 1-4)
  std::uint64_t seed = 1;              // the same seed, the same result
  double update_distance_m = 0.5;      // DR travel between two weightings
  // Initial spread around the DR's first position. NaN: the DR's own first
  // position sigma, but at least `min_init_sigma_pos_m`.
  double init_sigma_pos_m = NAN;
  double min_init_sigma_pos_m = 1.0;
  double init_sigma_heading_rad = 0.05;
  double init_sigma_step_scale = 0.05;
  // The particles' position noise per step: the navigator's own step noise
  // (NavigatorOptions::noise: step_length_sigma_frac along the step,
  // step_azimuth_sigma_rad across; 0.035 and 0.021 m for a 0.7 m step at
  // the defaults), the white part of the DR's error that the particles'
  // heading offset and step scale do not carry. Off: a fixed isotropic
  // random walk, pos_noise_m_per_sqrt_m.
  bool pos_noise_from_dr_steps = true;
  // Random walks per square root of metre travelled.
  double pos_noise_m_per_sqrt_m = 0.05;
  double heading_rw_rad_per_sqrt_m = 0.01;  // only for a DR without a heading sigma
  double step_scale_rw_per_sqrt_m = 0.003;
  // The heading offsets follow the DR's own heading uncertainty where the DR
  // states it (TrajectoryPoint::sigma_heading_rad > 0, as Navigate does): a
  // first-order Gauss-Markov process along the travel whose stationary sigma
  // is the DR's heading sigma at each epoch, clamped to [min, max] (the DR's
  // covariance holds the map's claimed sigma, which may be overstated), with
  // this correlation length. A compass-aided DR's heading error is bounded
  // and slowly varying; a random walk would let the cloud's headings spread
  // without bound over a good DR. Off (or a DR without a heading sigma):
  // the random walk above.
  bool follow_dr_heading_sigma = true;
  double heading_offset_correlation_m = 30.0;
  double min_heading_offset_sigma_rad = 0.01;
  double max_heading_offset_sigma_rad = 0.03;
  // Measurement model: the windowed magnetometer (1 sigma of the window
  // mean: tilt error, body fields, residual calibration) and the map's
  // uncertainty (its sigma_F_* layers, else this default, per component).
  double meas_sigma_magnitude_uT = 1.0;
  double meas_sigma_up_uT = 1.0;
  double default_map_sigma_uT = 1.0;
  double map_sigma_scale = 1.0;        // multiplies the map's sigma layers (calibration)
  // The map's sigma layers are the solver's posterior, which can overstate
  // the map's error several times (the campus bench's B floor: 2.87 uT
  // claimed, 0.95 uT RMS against the truth; the likelihood then carries a
  // ninth of the map's information). With adapt_map_sigma the map's
  // variances are multiplied by one scale c per walk, estimated by maximum
  // likelihood from the innovations (see map_matcher.h's header comment),
  // within [min_map_variance_scale, 1]: the data can only tighten the map's
  // stated sigma, and by at most 1 / sqrt(min) (0.2: 2.2x). The estimate is
  // biased low (the cloud was selected by the same map, whose errors
  // correlate along the route): 0.42 on the demo walk where the map's real
  // error gives 0.72, 0.05 on the campus floor for 0.11; the floor 0.2
  // keeps the campus map's sigma above its real error (1.28 vs 0.95 uT).
  // (The solver's map of this session claims 4.5 uT for 0.62 uT real
  // along the campus route, c = 0.02; the floor leaves it 3x overstated.
  // A floor of 0.05 gave 1.10 against 1.27 m there in one trial; not
  // adopted without a wider check.)
  // Before adapt_map_sigma_min_updates measurements on the map, c = 1.
  bool adapt_map_sigma = true;
  double min_map_variance_scale = 0.2;
  int adapt_map_sigma_min_updates = 20;
  // A second pass with the first pass's estimated scale from the start (the
  // run time doubles). The campus floor is entered once, from the stairs
  // with the DR 4.8 m ahead, and its first 20 updates (10 m) are where the
  // cloud must converge: one pass weighs them with the stated sigma (4.5
  // uT claimed along the route against 0.62 uT real, the solver's working
  // copy of session 6). Mapped-floor mean error, seeds 1-3, D = 30 m, 10 m
  // lag: campus 1.55 -> 1.27 m; demo 0.60 -> 0.64 m (its map is entered at
  // the start, from a known start position).
  bool rerun_with_map_variance_scale = true;
  double max_coverage_m = 3.0;         // farther from the survey: off the map
  // The correlation length D of the map's error along a particle's travel
  // (the u_i of the header comment; 0: a fresh error at every update, the
  // earlier model). What the likelihood must not count again at every
  // 0.5-m update is the smooth misfit of a whole poorly observed stretch
  // (the campus corridor's 2-3 uT over 8 m): metres to tens of metres. The
  // map's normalised error at the true positions decorrelates faster (1/e
  // in ~2 m on the campus floor, ~0.7 m on the demo; its small-scale part),
  // but a D that short gains little. Bench, mapped-floor mean error over
  // seeds 1-3 with the second pass and a 10 m lag, on the map solver's
  // working copy of session 6 (campus B floor / demo building):
  //   D = 0: 2.75 / 1.23 m,  2: 2.32 / 0.71,  5: 2.19 / 0.61,
  //   10: 1.65 / 0.60,  20: 1.33 / 0.60,  30: 1.27 / 0.64,  50: 1.22 / 0.63
  // (DR alone 4.12 / 1.39 m): the campus floor levels off from ~20-30 m,
  // the demo from ~5 m. The synthetic test walk with a smooth 1-uT error
  // (bumps 4-8 m wide) under a 3-uT claimed sigma: 0.33 m at 30 m against
  // 1.67 m at 0. The cost: with an honest sigma (1 uT claimed for that
  // error) and a DR drifting 34 degrees in 3 minutes, 2.31 m against 2.09
  // m at D = 0 (10 m lag; the error state takes a little of the position
  // signal).
  double map_error_correlation_m = 30.0;
  bool single_floor_for_all = true;    // a one-floor map serves every floor
  // Device-minus-map offset of each component: prior and random walk.
  double bias_prior_sigma_uT = 3.0;
  double bias_rw_uT_per_sqrt_m = 0.02;
  // Robust likelihood: outlier share eps and the width W of its uniform part.
  double outlier_probability = 0.05;
  double outlier_width_uT = 60.0;
  double off_map_sigmas = 1.0;
  double resample_ess_fraction = 0.5;
  // Consistency gates on the normalised innovation squared (MapMatchUpdate::
  // nis, the mean of its two components, ~1 when consistent): an update
  // above max_update_nis is not weighed (9.21 / 2: the 99 % point of chi^2
  // with 2 dof); when the median over a walk's (at least
  // min_updates_for_fallback) updates exceeds max_median_nis (0.69 when
  // consistent; the median, so that bursts of disturbance do not count) the
  // map does not explain the walk and the DR is returned (summary.fell_back).
  double max_update_nis = 4.6;
  double max_median_nis = 2.0;
  int min_updates_for_fallback = 20;
  // Magnetometer window around an update epoch: half the time since the
  // previous update, clamped to these half-widths (s).
  double min_half_window_s = 0.1;
  double max_half_window_s = 0.75;
  // The fixed lag (DR travel; 0: a causal filter). Measurements inform an
  // earlier position as far as the errors they constrain stay correlated:
  // the heading offset (heading_offset_correlation_m) and the map's error
  // (map_error_correlation_m), both 30 m. Mapped-floor mean error, seeds
  // 1-3, campus / demo: lag 5 m 1.30 / 0.62, 10 m 1.27 / 0.64, 15 m 1.15 /
  // 0.52, 20 m 1.12 / 0.51, 30 m 1.05 / 0.49, 50 m 1.09 / 0.48 (with the
  // earlier independent map errors, on the committed solver's map, 20 m had
  // cost the campus floor 2.08 -> 2.32 m, seeds 1-3).
  double smoothing_lag_m = 30.0;
  // Steps the DR classified as non-forward (backward, side steps) are the
  // least reliable part of it: the class may be wrong and the step-length
  // model is fitted to forward walking. For them each particle keeps the
  // DR's direction with this probability, else turns it by +-90 or 180
  // degrees, and scales the length by exp(N(0, sigma^2)). Sized first
  // (0.5, 0.4) for a DR whose non-forward steps took the forward length;
  // with the navigator's backward/side factors (step_length.h) the DR's
  // class and length are mostly right. "Map matching" bench, keep / sigma
  // 0.5 / 0.4 -> 0.8 / 0.2 (-> 1 / 0, the hypotheses off): demo seeds 1-5
  // average 0.496 -> 0.474 (0.453) m, IPIN T3 score with matching Trial01
  // 5.91 -> 5.86 (5.86) m, Trial21 0.746 -> 0.774 (0.845) m, Trial51
  // 18.54 -> 17.08 (16.27) m: the real logs' misclassified steps keep a
  // use for them.
  double nonforward_keep_probability = 0.8;
  double nonforward_switch_probability = 0.2;  // per step, within a stretch
  double nonforward_length_sigma = 0.2;
  // The hypotheses are drawn only where a measurement can test them: at a
  // non-forward step within this much DR travel of the last update that
  // weighed the cloud (a map update fused, or the DR's GNSS anchor; the
  // start counts as one, the cloud starting on the DR's start position).
  // Farther (off the map, no GNSS), every particle takes the DR's class and
  // length: an untested hypothesis only pulls the cloud's mean inside the
  // DR's step (with keep 0.8 and length sigma 0.2 a backward step's mean is
  // about 0.75 of it). Judged at every step: a stretch that walks off the
  // weighed cloud stops drawing, one that reaches it draws afresh. "Map
  // matching (real logs)" bench, IPIN T3 Trial51, on its map for 3 % of
  // the updates: 17.04 m with the hypotheses drawn everywhere, 16.28 m, the
  // score without the map, with this rule. 0: never drawn; infinity:
  // everywhere (the earlier rule).
  double nonforward_max_unweighed_m = 5.0;
  // Stair steps: a step over which the DR's height changes by at least
  // stairs_min_rise_m keeps its direction, but each particle scales the
  // flight's steps by one factor exp(N(0, stairs_length_sigma^2)) (the
  // step-length model is fitted to level walking; a tread is shorter).
  // 0: off.
  double stairs_min_rise_m = 0.15;
  double stairs_length_sigma = 0.5;
  // Where the DR is anchored by GNSS (TrajectoryPoint::gnss_mode), its
  // position weighs the particles too (outdoors between mapped buildings:
  // without it the cloud would drift as the DR without GNSS would), and the
  // heading offsets are moved onto N(0, the DR's heading sigma). Moving the
  // position moments onto the DR's covariance instead was tried: the
  // campus's mapped floor got worse (2.2 -> 4.4 m; the weighing keeps the
  // particles whose step scale agrees with the GNSS-calibrated DR).
  bool use_dr_fixes = true;
  double min_fix_sigma_m = 0.5;        // floor of the DR's position sigma there

  // Empty when valid, else "field: problem" for the first bad option.
  std::string Validate() const;
};

// One weighting of the cloud (PX4-style aid-source status).
struct MapMatchUpdate {
  double t_s = 0.0;
  bool fused = false;                 // a measurement existed, particles were on the map, not gated
  bool gated = false;                 // the measurement's nis exceeded max_update_nis
  bool anchored = false;              // weighed by the DR's GNSS-anchored position
  double magnitude_uT = NAN;          // measured |m| (window mean)
  double up_uT = NAN;                 // measured levelled vertical component
  double expected_magnitude_uT = NAN; // weighted mean of h(p_i) + b_i before the update
  double expected_up_uT = NAN;
  double on_map_fraction = 0.0;       // weight share of particles on the map
  double ess_fraction = 1.0;          // N_eff / N after the weighting
  bool resampled = false;
  double sigma_pos_m = 0.0;           // sqrt(trace of the position covariance), after
  // Normalised innovation squared of (|m|, m_up) against the cloud's
  // predictive mean and variance, mean of the two components (about 1 when
  // the map, its sigma and the cloud are consistent), with the map's
  // variance scale of the moment (MapMatchSummary::map_variance_scale); the
  // marginal prediction (the map's error u_i at its prior, not conditioned
  // on the earlier measurements). NaN when not fused.
  double nis = NAN;
};

struct MapMatchSummary {
  bool success = false;
  std::string message;
  int particles = 0;
  int updates = 0;                    // weightings attempted
  int updates_fused = 0;
  int updates_gated = 0;              // measured on the map, but gated out (nis)
  bool fell_back = false;             // median nis above max_median_nis: the output is the DR
  int updates_anchored = 0;           // weighed by the DR's GNSS-anchored position
  int resamples = 0;
  double mean_ess_fraction = 0.0;     // over the fused updates
  // MapMatchUpdate::nis over the updates measured on the map, but with the
  // map's sigma as stated (scale 1): what the fall-back judges.
  double mean_nis = NAN;
  double median_nis = NAN;
  double mean_on_map_fraction = 0.0;  // over all updates
  // The corrections the output carries; after a fall-back (fell_back) the
  // DR's own: no bias, offset 0, scale 1, correction 0 (the per-update
  // diagnostics in MapMatchResult::updates stay, to show why).
  double magnitude_bias_uT = 0.0;     // final weighted mean of b_|F|
  double up_bias_uT = 0.0;
  double final_heading_offset_deg = 0.0;
  double final_step_scale = 1.0;      // multiplies the DR's step scale
  double mean_correction_m = 0.0;     // mean |output - DR| over the epochs
  // The map's variance scale c (adapt_map_sigma): the first pass's final
  // estimate, which the second pass (rerun_with_map_variance_scale) used
  // throughout; 1 when off or before enough measurements.
  double map_variance_scale = 1.0;
};

struct MapMatchResult {
  std::vector<TrajectoryPoint> points;  // the DR's epochs, corrected
  std::vector<MapMatchUpdate> updates;
  MapMatchSummary summary;
};

// Matches the dead-reckoned trajectory `dr` (Navigate(log, nav_options)) to
// the field of `map`. Uses from `nav_options`: the magnetometer calibration
// (mag_soft_iron, mag_hard_iron_uT), the gyro bias, the attitude options and
// origin_height_m (the ENU origin itself comes from dr.summary). Each output
// point is the DR's point with position, its covariance, heading (DR +
// heading offset), its sigma, step length and step scale replaced; the other
// fields (time, floor, step flag, compass decision, map_used) are the DR's.
// When the consistency test fails (summary.fell_back) the points are the DR's.
// Throws InputError when the log has no accelerometer, gyroscope or
// magnetometer samples, `dr` has no epochs or no steps, the map has no floor
// with field layers, or an option is invalid.
MapMatchResult MatchToMap(const SensorLog& log, const NavResult& dr, const SiteMap& map,
                          const NavigatorOptions& nav_options,
                          const MapMatcherOptions& options = {});

}  // namespace magmap
