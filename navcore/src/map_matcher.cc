// The particle filter of map_matcher.h: the measurement series (levelled
// magnetometer), the map's per-node |F| and F_U, the motion and weighting of
// the cloud, systematic resampling, and the fixed-lag output.
#include "magmap/navcore/map_matcher.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <deque>
#include <limits>
#include <random>
#include <string>
#include <utility>

#include "magmap/navcore/attitude.h"
#include "magmap/navcore/errors.h"
#include "magmap/navcore/frames.h"
#include "magmap/navcore/geodesy.h"

namespace magmap {
namespace {

constexpr double kLog2Pi = 1.8378770664093453;  // log(2 pi)

// The magnetometer as prefix sums over its samples, so that a window mean is
// two look-ups: |m| for every sample, the levelled up component for the
// samples after the attitude filter's initial alignment (before it the tilt
// is not trustworthy).
struct MagSeries {
  std::vector<double> t_s;
  std::vector<double> cum_mag_uT{0.0};
  std::vector<double> cum_up_uT{0.0};
  std::vector<double> cum_up_count{0.0};

  // Window means over [t0, t1]; false when fewer than kMinSamples samples.
  bool Mean(double t0_s, double t1_s, double* mag_uT, double* up_uT) const {
    constexpr double kMinSamples = 3.0;  // one stray sample is no measurement
    const std::size_t lo = static_cast<std::size_t>(
        std::lower_bound(t_s.begin(), t_s.end(), t0_s) - t_s.begin());
    const std::size_t hi = static_cast<std::size_t>(
        std::upper_bound(t_s.begin(), t_s.end(), t1_s) - t_s.begin());
    if (hi <= lo || static_cast<double>(hi - lo) < kMinSamples) return false;
    const double n_up = cum_up_count[hi] - cum_up_count[lo];
    if (n_up < kMinSamples) return false;
    *mag_uT = (cum_mag_uT[hi] - cum_mag_uT[lo]) / static_cast<double>(hi - lo);
    *up_uT = (cum_up_uT[hi] - cum_up_uT[lo]) / n_up;
    return true;
  }
};

// One pass over acc, gyro and mag in time order with the navigator's
// attitude filter (same options, same initialisation from the mean specific
// force of the first window), the device calibration applied to each
// magnetometer sample.
MagSeries BuildMagSeries(const SensorLog& log, const NavigatorOptions& nav) {
  MagSeries s;
  s.t_s.reserve(log.mag_uT.size());
  s.cum_mag_uT.reserve(log.mag_uT.size() + 1);
  s.cum_up_uT.reserve(log.mag_uT.size() + 1);
  s.cum_up_count.reserve(log.mag_uT.size() + 1);
  const Eigen::Matrix3d S_inv = nav.mag_soft_iron.inverse();
  AttitudeEstimator attitude(nav.attitude);
  Eigen::Vector3d latest_acc = log.acc_mps2.front().v;
  Eigen::Vector3d init_acc_sum = Eigen::Vector3d::Zero();
  double init_acc_t0 = NAN, t_prev_gyro = NAN;
  std::size_t ia = 0, ig = 0, im = 0;
  const double inf = std::numeric_limits<double>::infinity();
  const auto next_t = [&](const std::vector<Vec3Sample>& v, std::size_t i) {
    return i < v.size() ? v[i].t_s : inf;
  };
  while (true) {
    const double ta = next_t(log.acc_mps2, ia), tg = next_t(log.gyro_radps, ig);
    const double tm = next_t(log.mag_uT, im);
    const double t = std::min({ta, tg, tm});
    if (t == inf) break;
    if (ta == t) {
      const Eigen::Vector3d& a = log.acc_mps2[ia++].v;
      latest_acc = a;
      if (!attitude.initialized()) {
        if (!std::isfinite(init_acc_t0)) init_acc_t0 = t;
        init_acc_sum += a;
        if (t - init_acc_t0 >= nav.attitude.init_window_s) attitude.InitializeFromAccel(init_acc_sum);
      }
    } else if (tg == t) {
      const Eigen::Vector3d w_body = log.gyro_radps[ig++].v - nav.gyro_bias_body_radps;
      if (std::isfinite(t_prev_gyro)) {
        const double dt = t - t_prev_gyro;
        // Same guard as the navigator: a gap of a second or more is not
        // integrated (the tilt correction recovers from it).
        if (dt > 0.0 && dt < 1.0 && attitude.initialized()) attitude.Update(w_body, latest_acc, dt);
      }
      t_prev_gyro = t;
    } else {
      const Eigen::Vector3d m = S_inv * (log.mag_uT[im++].v - nav.mag_hard_iron_uT);
      const double mag = m.norm();
      if (!std::isfinite(mag)) continue;
      const bool aligned = attitude.aligned();
      const double up = aligned ? (attitude.R_lvl_body() * m).z() : 0.0;
      s.t_s.push_back(t);
      s.cum_mag_uT.push_back(s.cum_mag_uT.back() + mag);
      s.cum_up_uT.push_back(s.cum_up_uT.back() + up);
      s.cum_up_count.push_back(s.cum_up_count.back() + (aligned ? 1.0 : 0.0));
    }
  }
  return s;
}

// A floor's map reduced to what the likelihood needs, per node: |F|, F_U and
// their variances (map sigma only). A node without a field value, or farther
// than max_coverage_m from the survey, is NaN (off the map).
//   var |F| = sum_c (F_c / |F|)^2 sigma_c^2   (first order in the components)
struct FloorTable {
  int floor_index = 0;
  GridSpec grid;
  std::vector<double> mag_uT, up_uT, var_mag_uT2, var_up_uT2;
};

FloorTable BuildFloorTable(const FloorMap& fm, const MapMatcherOptions& o) {
  FloorTable t;
  t.floor_index = fm.floor_index;
  t.grid = fm.grid;
  const std::size_t n = fm.grid.NodeCount();
  t.mag_uT.assign(n, NAN);
  t.up_uT.assign(n, NAN);
  t.var_mag_uT2.assign(n, NAN);
  t.var_up_uT2.assign(n, NAN);
  const MapLayer* f[3] = {fm.FindLayer(layer::kFieldEast), fm.FindLayer(layer::kFieldNorth),
                          fm.FindLayer(layer::kFieldUp)};
  if (f[0] == nullptr || f[1] == nullptr || f[2] == nullptr) return t;
  const MapLayer* sig[3] = {fm.FindLayer(layer::kSigmaFieldEast),
                            fm.FindLayer(layer::kSigmaFieldNorth),
                            fm.FindLayer(layer::kSigmaFieldUp)};
  const MapLayer* cov = fm.FindLayer(layer::kCoverage);
  const double def_var = o.default_map_sigma_uT * o.default_map_sigma_uT;
  for (std::size_t k = 0; k < n; ++k) {
    if (cov != nullptr && !(cov->values[k] <= o.max_coverage_m)) continue;
    const Eigen::Vector3d F(f[0]->values[k], f[1]->values[k], f[2]->values[k]);
    const double norm = F.norm();
    if (!F.allFinite() || norm < 1e-6) continue;  // no direction to weigh the sigmas by
    Eigen::Vector3d var = Eigen::Vector3d::Constant(def_var);
    for (int c = 0; c < 3; ++c)
      if (sig[c] != nullptr && std::isfinite(sig[c]->values[k]))
        var[c] = o.map_sigma_scale * o.map_sigma_scale * sig[c]->values[k] * sig[c]->values[k];
    const Eigen::Vector3d u = F / norm;
    t.mag_uT[k] = norm;
    t.up_uT[k] = F.z();
    t.var_mag_uT2[k] = u.cwiseAbs2().dot(var);
    t.var_up_uT2[k] = var.z();
  }
  return t;
}

// The map at a position: bilinear over the four nodes of its cell; false
// outside the grid or when a node with a non-zero weight is off the map.
struct MapValue {
  double mag_uT, up_uT, var_mag_uT2, var_up_uT2;
};

bool Sample(const FloorTable& t, double e_m, double n_m, MapValue* out) {
  const GridSpec& g = t.grid;
  const double gx = (e_m - g.origin_east_m) / g.spacing_m;
  const double gy = (n_m - g.origin_north_m) / g.spacing_m;
  if (!(gx >= 0.0 && gy >= 0.0 && gx <= g.nx - 1 && gy <= g.ny - 1)) return false;
  const int i = std::min(static_cast<int>(gx), std::max(0, g.nx - 2));
  const int j = std::min(static_cast<int>(gy), std::max(0, g.ny - 2));
  const double u = g.nx > 1 ? gx - i : 0.0, v = g.ny > 1 ? gy - j : 0.0;
  const int i1 = g.nx > 1 ? i + 1 : i, j1 = g.ny > 1 ? j + 1 : j;
  const std::size_t node[4] = {g.Index(i, j), g.Index(i1, j), g.Index(i, j1), g.Index(i1, j1)};
  const double w[4] = {(1 - u) * (1 - v), u * (1 - v), (1 - u) * v, u * v};
  MapValue m{0.0, 0.0, 0.0, 0.0};
  for (int k = 0; k < 4; ++k) {
    if (w[k] == 0.0) continue;  // a node line: the far nodes do not count
    const double f = t.mag_uT[node[k]];
    if (std::isnan(f)) return false;
    m.mag_uT += w[k] * f;
    m.up_uT += w[k] * t.up_uT[node[k]];
    m.var_mag_uT2 += w[k] * t.var_mag_uT2[node[k]];
    m.var_up_uT2 += w[k] * t.var_up_uT2[node[k]];
  }
  *out = m;
  return true;
}

// log of the mixture (1 - eps) N(r; 0, S) + eps / W.
double RobustLogLikelihood(double r, double S, double eps, double W) {
  const double log_gauss = -0.5 * (kLog2Pi + std::log(S) + r * r / S);
  const double log_unif = std::log(eps / W);
  const double log_in = std::log1p(-eps) + log_gauss;
  const double hi = std::max(log_in, log_unif), lo = std::min(log_in, log_unif);
  return hi + std::log1p(std::exp(lo - hi));
}

// Per particle, for one field component (|F| or F_U), a two-state Kalman
// filter over x = (b, u): b the device-minus-map offset (a random walk
// along the travel), u the map's own error at the particle in units of
// the map's sigma there (a first-order Gauss-Markov process along the
// travel with unit variance and correlation length D), so that
//   z = h(p) + b + s(p) u + v,   s(p) = sqrt(c) sigma_map(p),  v ~ N(0, R),
//   predict over a travel L:  b <- b + N(0, q_b),  u <- a u + N(0, 1 - a^2),
//                             a = exp(-L / D)   (a = 0 for D = 0).
// Consecutive measurements of a particle share its map error (the map is
// smooth and its error too): the likelihood charges a place's map
// uncertainty once per correlation length, not once per update. With
// a = 0 (D = 0) it is the independent-error model z = h + b + N(0, s^2 + R).
struct OffsetFilters {
  std::vector<double> b, u, P_bb, P_bu, P_uu;

  OffsetFilters(std::size_t n, double P_b0)
      : b(n, 0.0), u(n, 0.0), P_bb(n, P_b0), P_bu(n, 0.0), P_uu(n, 1.0) {}

  void Predict(double q_b, double a) {
    const double q_u = 1.0 - a * a;
    for (std::size_t i = 0; i < b.size(); ++i) {
      P_bb[i] += q_b;
      u[i] *= a;
      P_bu[i] *= a;
      P_uu[i] = a * a * P_uu[i] + q_u;
    }
  }
  // The predicted offset h + b + s u - h and its variance (without R).
  double Mean(std::size_t i, double s) const { return b[i] + s * u[i]; }
  double Var(std::size_t i, double s) const { return P_bb[i] + s * (2.0 * P_bu[i] + s * P_uu[i]); }
  // The update with the innovation r = z - h - Mean and S = Var + R.
  void Update(std::size_t i, double s, double r, double S) {
    const double k_b = (P_bb[i] + s * P_bu[i]) / S, k_u = (P_bu[i] + s * P_uu[i]) / S;
    b[i] += k_b * r;
    u[i] += k_u * r;
    // P - k k^T S; the diagonal cannot go negative in exact arithmetic
    // (S >= the state's own variance plus R > 0), rounding can.
    P_bb[i] = std::max(0.0, P_bb[i] - k_b * k_b * S);
    P_bu[i] -= k_b * k_u * S;
    P_uu[i] = std::max(0.0, P_uu[i] - k_u * k_u * S);
  }
};

// The cloud at one update epoch, in the current particle order; epochs from
// `epoch` up to the next snapshot's are this state moved deterministically
// by the DR (no noise between updates).
struct Snapshot {
  std::size_t epoch = 0;
  Eigen::Vector2d dr_ref_m = Eigen::Vector2d::Zero();  // DR position (map frame) at `epoch`
  std::vector<double> e_m, n_m, theta_rad, scale;
  std::vector<double> w;  // the weights right after this update (and its resampling)
  double theta_prior_sigma_rad = 0.0;  // the heading offsets' prior sigma here (0: random walk)
};

void Permute(const std::vector<int>& idx, std::vector<double>* v, std::vector<double>* tmp) {
  tmp->resize(v->size());
  for (std::size_t i = 0; i < idx.size(); ++i) (*tmp)[i] = (*v)[static_cast<std::size_t>(idx[i])];
  v->swap(*tmp);
}

// R(theta) d: the displacement turned clockwise by theta (azimuth sense).
inline void Rotate(double theta, double de, double dn, double* re, double* rn) {
  const double c = std::cos(theta), s = std::sin(theta);
  *re = de * c + dn * s;
  *rn = -de * s + dn * c;
}

// The prior sigma of the heading offset at a DR epoch: the DR's heading
// sigma clamped to the options' bounds; 0 when the offsets random-walk
// instead (the option is off, or the DR states no heading sigma).
double HeadingPriorSigma(const TrajectoryPoint& p, const MapMatcherOptions& o) {
  if (!o.follow_dr_heading_sigma || !(p.sigma_heading_rad > 0.0)) return 0.0;
  // A NaN sigma fails the test above; an infinite one is clamped.
  return std::clamp(p.sigma_heading_rad, o.min_heading_offset_sigma_rad, o.max_heading_offset_sigma_rad);
}

}  // namespace

std::string MapMatcherOptions::Validate() const {
  if (!(particles >= 10 && particles <= 1000000)) return "particles: must be within 10 .. 1e6";
  if (!(update_distance_m > 0.0 && std::isfinite(update_distance_m)))
    return "update_distance_m: must be positive";
  if (!(std::isnan(init_sigma_pos_m) || init_sigma_pos_m >= 0.0))
    return "init_sigma_pos_m: must be >= 0 or NaN";
  const double nonneg[] = {min_init_sigma_pos_m,     init_sigma_heading_rad,
                           init_sigma_step_scale,    pos_noise_m_per_sqrt_m,
                           heading_rw_rad_per_sqrt_m, step_scale_rw_per_sqrt_m,
                           bias_prior_sigma_uT,      bias_rw_uT_per_sqrt_m,
                           off_map_sigmas,           smoothing_lag_m,
                           max_coverage_m,           map_error_correlation_m};
  for (double v : nonneg)
    if (!(v >= 0.0 && std::isfinite(v)))
      return "noise, spread, coverage, lag and correlation options: must be >= 0";
  if (!(meas_sigma_magnitude_uT > 0.0 && meas_sigma_up_uT > 0.0 && default_map_sigma_uT > 0.0 &&
        map_sigma_scale > 0.0 && std::isfinite(map_sigma_scale)))
    return "meas_sigma_*_uT, default_map_sigma_uT, map_sigma_scale: must be positive";
  if (!(outlier_probability > 0.0 && outlier_probability < 1.0))
    return "outlier_probability: must be within (0, 1)";
  if (!(outlier_width_uT > 0.0)) return "outlier_width_uT: must be positive";
  if (!(max_update_nis > 0.0 && max_median_nis > 0.0 && min_updates_for_fallback >= 1))
    return "max_update_nis, max_median_nis: must be positive (inf: off); min_updates_for_fallback >= 1";
  if (!(resample_ess_fraction >= 0.0 && resample_ess_fraction <= 1.0))
    return "resample_ess_fraction: must be within [0, 1]";
  if (!(nonforward_keep_probability >= 0.0 && nonforward_keep_probability <= 1.0 &&
        nonforward_switch_probability >= 0.0 && nonforward_switch_probability <= 1.0))
    return "nonforward_*_probability: must be within [0, 1]";
  if (!(nonforward_length_sigma >= 0.0 && nonforward_length_sigma < 5.0))
    return "nonforward_length_sigma: must be within [0, 5)";
  if (!(nonforward_max_unweighed_m >= 0.0)) return "nonforward_max_unweighed_m: must be >= 0 (inf: everywhere)";
  if (!(stairs_length_sigma >= 0.0 && stairs_length_sigma < 5.0 && stairs_min_rise_m > 0.0 &&
        std::isfinite(stairs_min_rise_m)))
    return "stairs_length_sigma: must be within [0, 5); stairs_min_rise_m: positive";
  if (!(min_fix_sigma_m > 0.0 && std::isfinite(min_fix_sigma_m)))
    return "min_fix_sigma_m: must be positive";
  if (!(heading_offset_correlation_m > 0.0 && min_heading_offset_sigma_rad > 0.0 &&
        max_heading_offset_sigma_rad >= min_heading_offset_sigma_rad &&
        std::isfinite(heading_offset_correlation_m + max_heading_offset_sigma_rad)))
    return "heading_offset_correlation_m, min/max_heading_offset_sigma_rad: need 0 < min <= max, "
           "a positive correlation length";
  if (!(min_map_variance_scale > 0.0 && min_map_variance_scale <= 1.0 && adapt_map_sigma_min_updates >= 1))
    return "min_map_variance_scale: must be within (0, 1]; adapt_map_sigma_min_updates >= 1";
  if (!(min_half_window_s > 0.0 && max_half_window_s >= min_half_window_s))
    return "min_half_window_s, max_half_window_s: need 0 < min <= max";
  return "";
}

namespace {

// One pass of the filter over the walk; fixed_var_scale > 0: the map's
// variance scale, held from the start (no adaptation); NaN: as the options
// say.
MapMatchResult MatchPass(const SensorLog& log, const NavResult& dr, const SiteMap& map,
                         const NavigatorOptions& nav, const MapMatcherOptions& o,
                         double fixed_var_scale) {
  const std::string& src = log.source_path;
  if (const std::string bad = o.Validate(); !bad.empty())
    throw InputError(src, 0, "map matcher options", bad);
  if (log.acc_mps2.empty() || log.gyro_radps.empty())
    throw InputError(src, 0, "acc/gyro", "map matching needs the accelerometer and gyroscope (tilt)");
  if (log.mag_uT.empty())
    throw InputError(src, 0, "mag", "map matching needs magnetometer samples; the log has none");
  if (dr.points.empty())
    throw InputError(src, 0, "trajectory", "the dead-reckoning trajectory has no epochs to match");
  if (std::none_of(dr.points.begin(), dr.points.end(), [](const TrajectoryPoint& p) { return p.step; }))
    throw InputError(src, 0, "trajectory",
                     "the dead-reckoning trajectory has no steps: map matching needs travel");
  // Non-finite samples would stall the merge of the streams (a NaN time),
  // or poison the attitude and every window mean after them (a NaN acc or
  // gyro value; a non-finite magnetometer value is skipped); the readers
  // refuse them, a caller's own log is checked here.
  const auto check_finite = [&](const char* name, const std::vector<Vec3Sample>& series, bool values) {
    for (std::size_t i = 0; i < series.size(); ++i)
      if (!std::isfinite(series[i].t_s) || (values && !series[i].v.allFinite()))
        throw InputError(src, 0, name, "sample " + std::to_string(i) + " is not finite");
  };
  check_finite("acc", log.acc_mps2, true);
  check_finite("gyro", log.gyro_radps, true);
  check_finite("mag", log.mag_uT, false);
  for (std::size_t k = 0; k < dr.points.size(); ++k) {
    const TrajectoryPoint& p = dr.points[k];
    // A GNSS-anchored epoch weighs the cloud with its sigmas.
    const bool sigma_ok = !p.gnss_mode || (std::isfinite(p.sigma_east_m) && std::isfinite(p.sigma_north_m));
    if (!std::isfinite(p.t_s) || !std::isfinite(p.east_m) || !std::isfinite(p.north_m) || !sigma_ok)
      throw InputError(src, 0, "trajectory", "epoch " + std::to_string(k) + " has a non-finite time, position or sigma");
  }
  std::vector<FloorTable> floors;
  for (const FloorMap& fm : map.floors) {
    if (!fm.grid.IsValid()) continue;
    FloorTable t = BuildFloorTable(fm, o);
    if (std::any_of(t.mag_uT.begin(), t.mag_uT.end(), [](double v) { return !std::isnan(v); }))
      floors.push_back(std::move(t));
  }
  if (floors.empty())
    throw InputError(src, 0, "map",
                     "the site map has no floor with field layers (F_E_uT, F_N_uT, F_U_uT) "
                     "within the coverage limit");
  const auto floor_table = [&](int floor) -> const FloorTable* {
    for (const FloorTable& t : floors)
      if (t.floor_index == floor) return &t;
    return o.single_floor_for_all && map.floors.size() == 1 ? &floors.front() : nullptr;
  };

  const MagSeries mag = BuildMagSeries(log, nav);

  // ---- the DR in the map's frame -----------------------------------------
  const std::size_t K = dr.points.size();
  const GeodeticPoint nav_origin{dr.summary.origin_lat_deg, dr.summary.origin_lon_deg,
                                 nav.origin_height_m};
  const bool same_frame = nav_origin.lat_deg == map.origin.lat_deg &&
                          nav_origin.lon_deg == map.origin.lon_deg &&
                          nav_origin.height_m == map.origin.height_m;
  const LocalEnu nav_enu(nav_origin), map_enu(map.origin);
  std::vector<Eigen::Vector2d> dr_m(K);
  for (std::size_t k = 0; k < K; ++k) {
    const TrajectoryPoint& p = dr.points[k];
    const Eigen::Vector3d q(p.east_m, p.north_m, p.up_m);
    dr_m[k] = same_frame ? q.head<2>() : Eigen::Vector2d(map_enu.ToEnu(nav_enu.ToGeodetic(q)).head<2>());
  }

  // ---- the initial cloud ---------------------------------------------------
  const int N = o.particles;
  const std::size_t Nz = static_cast<std::size_t>(N);
  std::mt19937_64 rng(o.seed);
  std::normal_distribution<double> n01(0.0, 1.0);
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  const TrajectoryPoint& p0 = dr.points.front();
  const double dr_sigma0 = std::sqrt(0.5 * (p0.sigma_east_m * p0.sigma_east_m +
                                            p0.sigma_north_m * p0.sigma_north_m));
  const double sigma0 = std::isnan(o.init_sigma_pos_m)
                            ? std::max(o.min_init_sigma_pos_m, std::isfinite(dr_sigma0) ? dr_sigma0 : 0.0)
                            : o.init_sigma_pos_m;
  std::deque<Snapshot> snaps;
  {
    Snapshot s;
    s.epoch = 0;
    s.dr_ref_m = dr_m[0];
    s.e_m.resize(Nz);
    s.n_m.resize(Nz);
    s.theta_rad.resize(Nz);
    s.scale.resize(Nz);
    for (std::size_t i = 0; i < Nz; ++i) {
      s.e_m[i] = dr_m[0].x() + sigma0 * n01(rng);
      s.n_m[i] = dr_m[0].y() + sigma0 * n01(rng);
      s.theta_rad[i] = o.init_sigma_heading_rad * n01(rng);
      s.scale[i] = 1.0 + o.init_sigma_step_scale * n01(rng);
    }
    s.w.assign(Nz, 1.0 / N);
    s.theta_prior_sigma_rad = HeadingPriorSigma(p0, o) > 0.0 ? o.init_sigma_heading_rad : 0.0;
    snaps.push_back(std::move(s));
  }
  std::vector<double> w(Nz, 1.0 / N);
  // Per-particle filters of |F| and F_U: the offset b and the map's error u.
  const double P_b0 = o.bias_prior_sigma_uT * o.bias_prior_sigma_uT;
  OffsetFilters off_mag(Nz, P_b0), off_up(Nz, P_b0);

  MapMatchResult result;
  result.points = dr.points;
  MapMatchSummary& sum = result.summary;
  sum.particles = N;
  const bool smoothing = o.smoothing_lag_m > 0.0;
  double correction_sum = 0.0;

  // Writes the epochs [s.epoch, end) from snapshot s with weights `wt`.
  const auto finalize = [&](const Snapshot& s, std::size_t end, const std::vector<double>& wt) {
    double th = 0.0, sc = 0.0, th2 = 0.0;
    for (std::size_t i = 0; i < Nz; ++i) {
      th += wt[i] * s.theta_rad[i];
      sc += wt[i] * s.scale[i];
    }
    for (std::size_t i = 0; i < Nz; ++i) th2 += wt[i] * (s.theta_rad[i] - th) * (s.theta_rad[i] - th);
    for (std::size_t k = s.epoch; k < end; ++k) {
      const Eigen::Vector2d d = dr_m[k] - s.dr_ref_m;
      double me = 0.0, mn = 0.0, cee = 0.0, cnn = 0.0, cen = 0.0;
      for (std::size_t i = 0; i < Nz; ++i) {
        double re, rn;
        Rotate(s.theta_rad[i], d.x(), d.y(), &re, &rn);
        const double e = s.e_m[i] + s.scale[i] * re, n = s.n_m[i] + s.scale[i] * rn;
        me += wt[i] * e;
        mn += wt[i] * n;
        cee += wt[i] * e * e;
        cnn += wt[i] * n * n;
        cen += wt[i] * e * n;
      }
      // Second moments about the mean; rounding can make them slightly
      // negative for a collapsed cloud.
      cee = std::max(0.0, cee - me * me);
      cnn = std::max(0.0, cnn - mn * mn);
      cen -= me * mn;
      TrajectoryPoint& out = result.points[k];
      correction_sum += std::hypot(me - dr_m[k].x(), mn - dr_m[k].y());
      Eigen::Vector3d q(me, mn, out.up_m);
      if (!same_frame) q = nav_enu.ToEnu(map_enu.ToGeodetic(q));
      const GeodeticPoint g = nav_enu.ToGeodetic(Eigen::Vector3d(q.x(), q.y(), out.up_m));
      out.east_m = q.x();
      out.north_m = q.y();
      out.lat_deg = g.lat_deg;
      out.lon_deg = g.lon_deg;
      // The two tangent planes of one site differ by micro-radians: the
      // covariance is carried over unrotated.
      out.sigma_east_m = std::sqrt(cee);
      out.sigma_north_m = std::sqrt(cnn);
      out.cov_en_m2 = cen;
      out.heading_rad = WrapPi(out.heading_rad + th);
      out.sigma_heading_rad = std::sqrt(th2);
      out.step_length_m *= sc;
      out.step_scale *= sc;
    }
  };

  // ---- the pass over the DR epochs ----------------------------------------
  std::vector<int> idx(Nz);
  std::vector<double> tmp, loglik(Nz);
  std::vector<char> on_map(Nz);
  std::vector<double> h_mag(Nz), h_up(Nz), v_mag(Nz), v_up(Nz), s_mag(Nz), s_up(Nz);
  const double eps = o.outlier_probability, W = o.outlier_width_uT;
  const double R_mag = o.meas_sigma_magnitude_uT * o.meas_sigma_magnitude_uT;
  const double R_up = o.meas_sigma_up_uT * o.meas_sigma_up_uT;
  const double def_var = o.default_map_sigma_uT * o.default_map_sigma_uT;
  // Multiplies the weights by exp(loglik - max_ll) and normalises them.
  // The sum is at least the best particle's weight: never zero unless every
  // weight underflowed; then the cloud starts afresh uniformly.
  const auto reweigh = [&](double max_ll) {
    double wsum = 0.0;
    for (std::size_t i = 0; i < Nz; ++i) {
      w[i] *= std::exp(loglik[i] - max_ll);
      wsum += w[i];
    }
    if (!(wsum > 0.0) || !std::isfinite(wsum)) {
      std::fill(w.begin(), w.end(), 1.0 / N);
    } else {
      for (double& x : w) x /= wsum;
    }
  };
  double travel = 0.0, t_last_update = dr.points.front().t_s;
  double walked_m = 0.0;  // DR travel since the start (the smoothing lag's clock)
  double since_snap_m = 0.0;  // DR travel since the last snapshot (the random walks' clock)
  // The navigator's per-step position noise summed over the steps since the
  // last snapshot (MapMatcherOptions::pos_noise_from_dr_steps), map ENU:
  //   Q += sigma_L^2 u u^T + sigma_c^2 v v^T,
  //   sigma_L = f L, sigma_c = L sigma_a   (PdrFilter::PropagateStep),
  // u the step's unit direction, v its normal, L its length.
  Eigen::Matrix2d step_noise_cov = Eigen::Matrix2d::Zero();
  const double step_frac = nav.noise.step_length_sigma_frac, step_az = nav.noise.step_azimuth_sigma_rad;
  std::size_t last_step_epoch = 0;
  std::vector<double> snap_walked{0.0};  // walked_m at each held snapshot
  int update_count = 0;
  double ess_sum = 0.0, on_map_sum = 0.0, nis_sum = 0.0;
  std::vector<double> nis_values;
  // The map's variance scale c (MapMatcherOptions::adapt_map_sigma): its
  // robust log-likelihood, summed over the measurements on the map, on a
  // log-spaced grid over [min_map_variance_scale, 1].
  constexpr int kScaleGridSize = 25;  // steps of (1/min)^(1/24): 7 % for min 0.2
  // A scale fixed by the caller (the second pass) holds from the start.
  const bool adapt = o.adapt_map_sigma && !(fixed_var_scale > 0.0);
  double var_scale = fixed_var_scale > 0.0 ? fixed_var_scale : 1.0;
  std::vector<double> scale_grid(kScaleGridSize), scale_ll(kScaleGridSize, 0.0);
  for (int j = 0; j < kScaleGridSize; ++j)
    scale_grid[static_cast<std::size_t>(j)] =
        std::exp(std::log(o.min_map_variance_scale) * (1.0 - j / (kScaleGridSize - 1.0)));
  int scale_n = 0;
  // The non-forward step hypothesis of each particle: a direction offset
  // (0, +-pi/2, pi) and a length factor, drawn at the start of a stretch of
  // steps the DR classified as non-forward and redrawn within it with
  // probability `nonforward_switch_probability` per step.
  std::vector<double> mode_offset_rad(Nz, 0.0), mode_length(Nz, 1.0);
  bool in_nonforward = false;
  double weighed_walked_m = 0.0;  // walked_m at the last update that weighed the cloud
  bool stretch_tested = true;     // the last non-forward step drew hypotheses
  const auto draw_mode = [&](std::size_t i) {
    const double u = u01(rng);
    const double p_other = (1.0 - o.nonforward_keep_probability) / 3.0;
    mode_offset_rad[i] = u < o.nonforward_keep_probability             ? 0.0
                         : u < o.nonforward_keep_probability + p_other ? 0.5 * kPi
                         : u < o.nonforward_keep_probability + 2 * p_other ? -0.5 * kPi
                                                                            : kPi;
    // Log-normal: the factor stays positive.
    mode_length[i] = std::exp(o.nonforward_length_sigma * n01(rng));
  };
  // Stair steps (the DR's height changes by at least stairs_min_rise_m over
  // the step): the walking direction is kept, the length is the weak part
  // (the model is fitted to level walking; a tread is shorter than a level
  // step), so each particle draws one log-normal length factor per flight.
  std::vector<double> stair_length(Nz, 1.0);
  bool in_stairs = false;
  double up_last_step_m = dr.points.front().up_m;
  for (std::size_t k = 1; k < K; ++k) {
    const double step_m = (dr_m[k] - dr_m[k - 1]).norm();
    travel += step_m;
    walked_m += step_m;
    since_snap_m += step_m;
    if (o.pos_noise_from_dr_steps && dr.points[k].step) {
      // The step: the DR's travel since the previous step (a navigator
      // moves only at steps; a DR that moves between them is summed).
      // Under GNSS that travel holds the fixes' pulls too, which are no
      // step: there the step's model length (times the filter's scale)
      // along the facing azimuth (once the heading is known).
      const Eigen::Vector2d d = dr_m[k] - dr_m[last_step_epoch];
      const TrajectoryPoint& ps = dr.points[k];
      const bool pulled =
          ps.gnss_mode && ps.step_length_m > 0.0 && std::isfinite(ps.heading_rad);
      const double L = pulled ? ps.step_length_m * ps.step_scale : d.norm();
      last_step_epoch = k;
      if (L > 0.0) {
        const Eigen::Vector2d u =
            pulled ? Eigen::Vector2d(std::sin(ps.heading_rad), std::cos(ps.heading_rad)) : d / L;
        const Eigen::Vector2d v(u.y(), -u.x());
        const double var_l = step_frac * L * step_frac * L, var_c = L * step_az * L * step_az;
        step_noise_cov += var_l * u * u.transpose() + var_c * v * v.transpose();
      }
    }
    const TrajectoryPoint& pk = dr.points[k];
    const bool nonforward = pk.step && pk.direction != MotionDirection::kForward && step_m > 0.0;
    const bool stair = pk.step && !nonforward && step_m > 0.0 && o.stairs_length_sigma > 0.0 &&
                       std::abs(pk.up_m - up_last_step_m) >= o.stairs_min_rise_m;
    if (pk.step) up_last_step_m = pk.up_m;
    const bool special = nonforward || stair;  // the last increment moves under a hypothesis
    const bool measure = travel >= o.update_distance_m;
    if (pk.step && !stair) in_stairs = false;
    if (stair && !in_stairs) {
      in_stairs = true;
      // exp(sigma n - sigma^2 / 2): the factor's mean is 1 (the DR's length).
      const double sig = o.stairs_length_sigma;
      for (std::size_t i = 0; i < Nz; ++i) stair_length[i] = std::exp(sig * n01(rng) - 0.5 * sig * sig);
    }
    if (!measure && !special) {
      if (pk.step) in_nonforward = false;
      continue;
    }
    if (nonforward) {
      const bool start = !in_nonforward;
      in_nonforward = true;
      // Judged at every step of the stretch: a stretch that walks off the
      // weighed cloud stops drawing, one that reaches it draws afresh.
      const bool tested = walked_m - weighed_walked_m <= o.nonforward_max_unweighed_m;
      if (tested) {
        const bool fresh = start || !stretch_tested;
        for (std::size_t i = 0; i < Nz; ++i)
          if (fresh || u01(rng) < o.nonforward_switch_probability) draw_mode(i);
      } else if (start || stretch_tested) {
        // Untested: every particle takes the DR's step as it is.
        std::fill(mode_offset_rad.begin(), mode_offset_rad.end(), 0.0);
        std::fill(mode_length.begin(), mode_length.end(), 1.0);
      }
      stretch_tested = tested;
    } else if (pk.step) {
      in_nonforward = false;
    }
    const double L = travel;
    if (measure) travel = 0.0;
    const double t = pk.t_s;
    // Move the cloud to epoch k, then the random walks of this stretch: the
    // DR's motion up to epoch k-1 as it is, the last increment (a
    // non-forward step) under each particle's hypothesis.
    const Snapshot& prev = snaps.back();
    Snapshot s;
    s.epoch = k;
    s.dr_ref_m = dr_m[k];
    s.e_m.resize(Nz);
    s.n_m.resize(Nz);
    s.theta_rad.resize(Nz);
    s.scale.resize(Nz);
    const Eigen::Vector2d d = (special ? dr_m[k - 1] : dr_m[k]) - prev.dr_ref_m;
    const Eigen::Vector2d d_step = special ? Eigen::Vector2d(dr_m[k] - dr_m[k - 1]) : Eigen::Vector2d::Zero();
    const double sq = std::sqrt(since_snap_m);
    // The position noise of this stretch as L n (L L^T = Q, Cholesky of the
    // 2 x 2): the DR's step noise, or the fixed random walk q_p^2 L I.
    double l11 = o.pos_noise_m_per_sqrt_m * sq, l21 = 0.0, l22 = l11;
    if (o.pos_noise_from_dr_steps) {
      const Eigen::Matrix2d& Q = step_noise_cov;
      // No step since the last snapshot (a stand, a GNSS shift): no noise.
      l11 = Q(0, 0) > 0.0 ? std::sqrt(Q(0, 0)) : 0.0;
      l21 = l11 > 0.0 ? Q(1, 0) / l11 : 0.0;
      l22 = std::sqrt(std::max(0.0, Q(1, 1) - l21 * l21));  // rounding of a rank-1 Q
      step_noise_cov.setZero();
    }
    // The heading offsets: a first-order Gauss-Markov process whose
    // stationary sigma follows the DR's heading sigma sigma_k,
    //   theta_k = a (sigma_k / sigma_k-1) theta_k-1 + sqrt(1 - a^2) sigma_k n,
    //   a = exp(-L / D)   (L the travel since the last snapshot, D the
    //                      correlation length),
    // so that the prior of theta_k is N(0, sigma_k^2) at every epoch (the
    // ratio carries the DR's own gains and losses of heading certainty), or
    // the random walk theta_k = theta_k-1 + q_theta sqrt(L) n.
    const double sig_k = HeadingPriorSigma(pk, o);
    const bool gauss_markov = sig_k > 0.0 && prev.theta_prior_sigma_rad > 0.0;
    const double a_theta = gauss_markov ? std::exp(-since_snap_m / o.heading_offset_correlation_m) : 1.0;
    const double theta_gain = gauss_markov ? a_theta * sig_k / prev.theta_prior_sigma_rad : 1.0;
    const double theta_noise = gauss_markov ? std::sqrt(1.0 - a_theta * a_theta) * sig_k
                                            : o.heading_rw_rad_per_sqrt_m * sq;
    s.theta_prior_sigma_rad = sig_k;
    since_snap_m = 0.0;
    for (std::size_t i = 0; i < Nz; ++i) {
      double re, rn;
      Rotate(prev.theta_rad[i], d.x(), d.y(), &re, &rn);
      double se = 0.0, sn = 0.0;
      if (special) {
        Rotate(prev.theta_rad[i] + (nonforward ? mode_offset_rad[i] : 0.0), d_step.x(), d_step.y(), &se, &sn);
        const double f = nonforward ? mode_length[i] : stair_length[i];
        se *= f;
        sn *= f;
      }
      const double n1 = n01(rng), n2 = n01(rng);
      s.e_m[i] = prev.e_m[i] + prev.scale[i] * (re + se) + l11 * n1;
      s.n_m[i] = prev.n_m[i] + prev.scale[i] * (rn + sn) + l21 * n1 + l22 * n2;
      s.theta_rad[i] = theta_gain * prev.theta_rad[i] + theta_noise * n01(rng);
      s.scale[i] = prev.scale[i] + o.step_scale_rw_per_sqrt_m * sq * n01(rng);
    }
    if (!measure) {
      // A motion-only snapshot (the non-forward step moved each particle
      // its own way); the weights are unchanged.
      s.w = w;
      snaps.push_back(std::move(s));
      snap_walked.push_back(walked_m);
      continue;
    }
    // The offsets' random walk and the map errors' decay over the travel
    // since the last measurement.
    const double q_b = o.bias_rw_uT_per_sqrt_m * o.bias_rw_uT_per_sqrt_m * L;
    const double a_map = o.map_error_correlation_m > 0.0 ? std::exp(-L / o.map_error_correlation_m) : 0.0;
    off_mag.Predict(q_b, a_map);
    off_up.Predict(q_b, a_map);

    MapMatchUpdate up;
    up.t_s = t;
    ++sum.updates;
    if (o.use_dr_fixes && pk.gnss_mode) {
      // The DR anchored by GNSS: its position and covariance weigh the
      // particles (a Gaussian in the particle's position),
      //   l_i = exp(-1/2 d_i^T C^-1 d_i),  d_i = p_i - p_DR,
      // C the DR's position covariance, its diagonal at least
      // min_fix_sigma_m^2 (a DR that claims centimetres would collapse the
      // cloud onto one particle), its correlation below 1 (C positive
      // definite). Weighed at every update, the cloud keeps the particles
      // whose step scale agrees with the GNSS-calibrated DR's.
      const double f2 = o.min_fix_sigma_m * o.min_fix_sigma_m;
      const double cee = std::max(pk.sigma_east_m * pk.sigma_east_m, f2);
      const double cnn = std::max(pk.sigma_north_m * pk.sigma_north_m, f2);
      const double lim = 0.99 * std::sqrt(cee * cnn);
      const double cen = std::isfinite(pk.cov_en_m2) ? std::clamp(pk.cov_en_m2, -lim, lim) : 0.0;
      const double det = cee * cnn - cen * cen;
      double max_ll = -std::numeric_limits<double>::infinity();
      for (std::size_t i = 0; i < Nz; ++i) {
        const double de = s.e_m[i] - dr_m[k].x(), dn = s.n_m[i] - dr_m[k].y();
        loglik[i] = -0.5 * (cnn * de * de - 2.0 * cen * de * dn + cee * dn * dn) / det;
        max_ll = std::max(max_ll, loglik[i]);
      }
      reweigh(max_ll);
      // The heading offsets: the GNSS-calibrated DR's heading is the prior,
      // N(0, sigma_k^2). A position fix says little about the offsets, so
      // weighing alone would let them diffuse over the outdoor stretches;
      // their weighted moments are moved onto the prior by the affine map
      //   theta_i <- (sigma_k / sd) (theta_i - mean),
      // which keeps each particle's rank (its ancestry stays meaningful for
      // the smoother).
      const double sig_theta = sig_k > 0.0 ? sig_k : o.init_sigma_heading_rad;
      double th = 0.0, th2 = 0.0;
      for (std::size_t i = 0; i < Nz; ++i) th += w[i] * s.theta_rad[i];
      for (std::size_t i = 0; i < Nz; ++i) th2 += w[i] * (s.theta_rad[i] - th) * (s.theta_rad[i] - th);
      // A collapsed cloud (one particle left) has no spread to rescale:
      // 1e-6 rad stands in for it.
      const double g = sig_theta / std::sqrt(th2 + 1e-12);
      for (std::size_t i = 0; i < Nz; ++i) s.theta_rad[i] = g * (s.theta_rad[i] - th);
      up.anchored = true;
      weighed_walked_m = walked_m;
      ++sum.updates_anchored;
    }
    const double half = std::clamp(0.5 * (t - t_last_update), o.min_half_window_s, o.max_half_window_s);
    t_last_update = t;
    double z_mag = NAN, z_up = NAN;
    const FloorTable* ft = floor_table(dr.points[k].floor);
    // On a stair flight the device is between the floors' walking heights,
    // where the field differs from both maps: no map measurement there.
    const bool have_z = ft != nullptr && !in_stairs && mag.Mean(t - half, t + half, &z_mag, &z_up);
    if (have_z) {
      up.magnitude_uT = z_mag;
      up.up_uT = z_up;
      double on_w = 0.0, exp_mag = 0.0, exp_up = 0.0;
      for (std::size_t i = 0; i < Nz; ++i) {
        MapValue mv;
        on_map[i] = Sample(*ft, s.e_m[i], s.n_m[i], &mv);
        if (on_map[i]) {
          h_mag[i] = mv.mag_uT;
          h_up[i] = mv.up_uT;
          v_mag[i] = mv.var_mag_uT2;
          v_up[i] = mv.var_up_uT2;
          s_mag[i] = std::sqrt(var_scale * mv.var_mag_uT2);
          s_up[i] = std::sqrt(var_scale * mv.var_up_uT2);
          on_w += w[i];
          exp_mag += w[i] * (mv.mag_uT + off_mag.b[i]);
          exp_up += w[i] * (mv.up_uT + off_up.b[i]);
        }
      }
      up.on_map_fraction = on_w;
      if (on_w > 0.0) {
        up.expected_magnitude_uT = exp_mag / on_w;
        up.expected_up_uT = exp_up / on_w;
        // The predictive variance of z over the cloud on the map (spread of
        // h + b across the particles plus each particle's own S): the
        // normalised innovation squared of the measurement, per component.
        // These consistency statistics (the gate, the fall-back, the map's
        // variance scale) use each measurement's marginal prediction: the
        // map's error at its prior variance, u_i not conditioned on the
        // earlier measurements (u_i's marginal is N(0, 1) whatever D), as
        // for D = 0. Each innovation is then N(0, a + c b) under the model
        // whatever the correlation between them, so the scale's estimate
        // is a composite (independence) likelihood (Varin, Reid & Firth,
        // "An overview of composite likelihood methods", Statistica Sinica
        // 21, 2011: unbiased estimating equations, less efficient); the
        // innovations conditioned on u_i would feed the current scale back
        // into its estimate (on the synthetic test walk with an honest map
        // they drive it to the floor).
        // The variance is split into the part that does not scale with the
        // map's sigma (a: the spread of h + b over the cloud, the offset
        // variance, the measurement noise) and the map's own (b).
        double a_m = 0.0, a_u = 0.0, b_m = 0.0, b_u = 0.0;
        for (std::size_t i = 0; i < Nz; ++i) {
          if (!on_map[i]) continue;
          const double dm = h_mag[i] + off_mag.b[i] - up.expected_magnitude_uT;
          const double du = h_up[i] + off_up.b[i] - up.expected_up_uT;
          a_m += w[i] * (dm * dm + off_mag.P_bb[i] + R_mag);
          a_u += w[i] * (du * du + off_up.P_bb[i] + R_up);
          b_m += w[i] * v_mag[i];
          b_u += w[i] * v_up[i];
        }
        a_m /= on_w;
        a_u /= on_w;
        b_m /= on_w;
        b_u /= on_w;
        const double rm = z_mag - up.expected_magnitude_uT, ru = z_up - up.expected_up_uT;
        // The fall-back judges the map as it states its sigma (scale 1).
        const double nis1 = 0.5 * (rm * rm / (a_m + b_m) + ru * ru / (a_u + b_u));
        nis_sum += nis1;
        nis_values.push_back(nis1);
        up.nis = 0.5 * (rm * rm / (a_m + var_scale * b_m) + ru * ru / (a_u + var_scale * b_u));
        if (adapt) {
          for (std::size_t j = 0; j < scale_grid.size(); ++j)
            scale_ll[j] += RobustLogLikelihood(rm, a_m + scale_grid[j] * b_m, eps, W) +
                           RobustLogLikelihood(ru, a_u + scale_grid[j] * b_u, eps, W);
          ++scale_n;
        }
      }
      // The gate: a measurement the whole cloud cannot explain (a
      // disturbance the map does not hold, a map that does not fit this
      // place) weighs nothing; the robust likelihood alone would still let
      // it reorder the particles by their distance to the outlier.
      up.gated = on_w > 0.0 && up.nis > o.max_update_nis;
      if (up.gated) ++sum.updates_gated;
      if (on_w > 0.0 && !up.gated) {
        double max_ll = -std::numeric_limits<double>::infinity();
        for (std::size_t i = 0; i < Nz; ++i) {
          if (on_map[i]) {
            const double S_m = off_mag.Var(i, s_mag[i]) + R_mag;
            const double S_u = off_up.Var(i, s_up[i]) + R_up;
            const double r_m = z_mag - h_mag[i] - off_mag.Mean(i, s_mag[i]);
            const double r_u = z_up - h_up[i] - off_up.Mean(i, s_up[i]);
            loglik[i] = RobustLogLikelihood(r_m, S_m, eps, W) + RobustLogLikelihood(r_u, S_u, eps, W);
            // The offset filters learn only from inliers (3 sigma): a
            // disturbance must not drag the offset along.
            if (r_m * r_m < 9.0 * S_m) off_mag.Update(i, s_mag[i], r_m, S_m);
            if (r_u * r_u < 9.0 * S_u) off_up.Update(i, s_up[i], r_u, S_u);
          } else {
            const double S_m = off_mag.P_bb[i] + var_scale * def_var + R_mag;
            const double S_u = off_up.P_bb[i] + var_scale * def_var + R_up;
            loglik[i] = RobustLogLikelihood(o.off_map_sigmas * std::sqrt(S_m), S_m, eps, W) +
                        RobustLogLikelihood(o.off_map_sigmas * std::sqrt(S_u), S_u, eps, W);
          }
          max_ll = std::max(max_ll, loglik[i]);
        }
        reweigh(max_ll);
        up.fused = true;
        weighed_walked_m = walked_m;
        ++sum.updates_fused;
      }
      // The next updates weigh with the scale of highest likelihood so far
      // (causal: the smoother's output does not change it afterwards).
      if (adapt && scale_n >= o.adapt_map_sigma_min_updates) {
        std::size_t best = 0;
        for (std::size_t j = 1; j < scale_grid.size(); ++j)
          if (scale_ll[j] > scale_ll[best]) best = j;
        var_scale = scale_grid[best];
      }
    }
    double w2 = 0.0;
    for (double x : w) w2 += x * x;
    up.ess_fraction = 1.0 / (w2 * N);
    if (up.fused) ess_sum += up.ess_fraction;
    on_map_sum += up.on_map_fraction;
    s.w = w;
    snaps.push_back(std::move(s));
    snap_walked.push_back(walked_m);
    ++update_count;

    // Finalise what the lag releases (before this update's resampling, so
    // the weights and every snapshot share one particle order): a snapshot
    // whose successor is more than the lag behind in DR travel.
    while (snaps.size() >= 2 &&
           (!smoothing || walked_m - snap_walked[1] > o.smoothing_lag_m)) {
      const Snapshot& old = snaps.front();
      finalize(old, snaps[1].epoch, smoothing ? w : old.w);
      snaps.pop_front();
      snap_walked.erase(snap_walked.begin());
    }

    if (up.ess_fraction < o.resample_ess_fraction) {
      // Systematic resampling: one uniform offset, N evenly spaced pointers
      // through the cumulative weights.
      const double step = 1.0 / N;
      double u = u01(rng) * step, c = w[0];
      std::size_t j = 0;
      for (std::size_t i = 0; i < Nz; ++i) {
        while (u > c && j + 1 < Nz) c += w[++j];
        idx[i] = static_cast<int>(j);
        u += step;
      }
      for (Snapshot& sn : snaps) {
        Permute(idx, &sn.e_m, &tmp);
        Permute(idx, &sn.n_m, &tmp);
        Permute(idx, &sn.theta_rad, &tmp);
        Permute(idx, &sn.scale, &tmp);
      }
      for (OffsetFilters* f : {&off_mag, &off_up})
        for (std::vector<double>* v : {&f->b, &f->u, &f->P_bb, &f->P_bu, &f->P_uu}) Permute(idx, v, &tmp);
      Permute(idx, &mode_offset_rad, &tmp);
      Permute(idx, &mode_length, &tmp);
      Permute(idx, &stair_length, &tmp);
      std::fill(w.begin(), w.end(), 1.0 / N);
      snaps.back().w = w;
      up.resampled = true;
      ++sum.resamples;
    }
    {
      const Snapshot& sn = snaps.back();
      double me = 0, mn = 0, v = 0;
      for (std::size_t i = 0; i < Nz; ++i) {
        me += w[i] * sn.e_m[i];
        mn += w[i] * sn.n_m[i];
      }
      for (std::size_t i = 0; i < Nz; ++i)
        v += w[i] * ((sn.e_m[i] - me) * (sn.e_m[i] - me) + (sn.n_m[i] - mn) * (sn.n_m[i] - mn));
      up.sigma_pos_m = std::sqrt(v);
    }
    result.updates.push_back(up);
  }
  // The rest: every snapshot still held, with the final weights (smoother)
  // or its own (filter).
  for (std::size_t q = 0; q < snaps.size(); ++q) {
    const std::size_t end = q + 1 < snaps.size() ? snaps[q + 1].epoch : K;
    finalize(snaps[q], end, smoothing ? w : snaps[q].w);
  }

  double bm = 0, bu = 0, th = 0, sc = 0;
  for (std::size_t i = 0; i < Nz; ++i) {
    bm += w[i] * off_mag.b[i];
    bu += w[i] * off_up.b[i];
    th += w[i] * snaps.back().theta_rad[i];
    sc += w[i] * snaps.back().scale[i];
  }
  sum.map_variance_scale = var_scale;
  sum.magnitude_bias_uT = bm;
  sum.up_bias_uT = bu;
  sum.final_heading_offset_deg = RadToDeg(th);
  sum.final_step_scale = sc;
  sum.mean_ess_fraction = sum.updates_fused > 0 ? ess_sum / sum.updates_fused : 0.0;
  const std::size_t n_nis = nis_values.size();
  sum.mean_nis = n_nis > 0 ? nis_sum / static_cast<double>(n_nis) : NAN;
  if (n_nis > 0) {
    std::nth_element(nis_values.begin(), nis_values.begin() + n_nis / 2, nis_values.end());
    sum.median_nis = nis_values[n_nis / 2];
  }
  sum.mean_on_map_fraction = update_count > 0 ? on_map_sum / update_count : 0.0;
  sum.mean_correction_m = correction_sum / static_cast<double>(K);
  sum.success = sum.updates_fused > 0;
  char buf[240];
  std::snprintf(buf, sizeof buf, "%d of %d updates weighed against the map (%d gated), %d resamplings",
                sum.updates_fused, sum.updates, sum.updates_gated, sum.resamples);
  sum.message = sum.success ? buf : "no update could use the map (off the map or no magnetometer data)";
  if (static_cast<int>(n_nis) >= o.min_updates_for_fallback && sum.median_nis > o.max_median_nis) {
    // The map does not explain this walk's field (a map solved from a poor
    // survey, another device's offsets beyond the bias filters): the match
    // would only add its errors to the DR's. The DR is returned unchanged.
    result.points = dr.points;
    sum.fell_back = true;
    sum.success = false;
    sum.mean_correction_m = 0.0;
    sum.magnitude_bias_uT = 0.0;
    sum.up_bias_uT = 0.0;
    sum.final_heading_offset_deg = 0.0;
    sum.final_step_scale = 1.0;
    std::snprintf(buf, sizeof buf,
                  "the map does not explain the field along this walk (median normalised "
                  "innovation %.1f > %.1f): the dead reckoning is kept",
                  sum.median_nis, o.max_median_nis);
    sum.message = buf;
  }
  return result;
}

}  // namespace

MapMatchResult MatchToMap(const SensorLog& log, const NavResult& dr, const SiteMap& map,
                          const NavigatorOptions& nav, const MapMatcherOptions& o) {
  MapMatchResult first = MatchPass(log, dr, map, nav, o, NAN);
  // The scale is a property of the map along this walk, one number: a
  // causal estimate leaves the first adapt_map_sigma_min_updates updates at
  // the stated sigma, and they are where the cloud must converge (the
  // campus floor's entry from the stairs, 4.8 m off). The second pass
  // weighs every update with the first pass's estimate (one step of the
  // fixed-point iteration: estimate the parameter, filter with it).
  if (!o.adapt_map_sigma || !o.rerun_with_map_variance_scale || first.summary.fell_back ||
      !(first.summary.map_variance_scale < 1.0))
    return first;
  return MatchPass(log, dr, map, nav, o, first.summary.map_variance_scale);
}

}  // namespace magmap
