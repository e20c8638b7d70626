#include "magmap/navcore/navigator.h"

#include <algorithm>
#include <cmath>
#include <deque>
#include <limits>

#include "magmap/navcore/errors.h"
#include "magmap/navcore/field_fit.h"
#include "magmap/navcore/frames.h"
#include "magmap/navcore/quiet_window.h"
#include "magmap/navcore/time.h"

namespace magmap {
namespace {

using Slot = PdrEkf::Slot;

constexpr double kFastTurn_radps = 0.5;  // ~29 deg/s
constexpr double kMaxSwing_rad = 0.1;    // ~6 deg: more than any hip yaw swing

// Gyro-integrated azimuth history, for the swing correction (mean over the
// last stride) and the straightness test of GNSS azimuths.
class YawHistory {
 public:
  void Push(double t, double psi) {
    buf_.push_back({t, psi});
    while (!buf_.empty() && buf_.front().t < t - kKeep_s) buf_.pop_front();
  }
  // Mean of psi over [t0, t1] (unwrapped values, so a plain mean).
  double Mean(double t0, double t1, double fallback) const {
    double sum = 0.0;
    int n = 0;
    for (auto it = buf_.rbegin(); it != buf_.rend() && it->t >= t0; ++it)
      if (it->t <= t1) {
        sum += it->psi;
        ++n;
      }
    return n > 0 ? sum / n : fallback;
  }
  // Largest deviation of psi from its mean over [t0, t1].
  double MaxDeviation(double t0, double t1) const {
    const double m = Mean(t0, t1, 0.0);
    double dev = 0.0;
    for (auto it = buf_.rbegin(); it != buf_.rend() && it->t >= t0; ++it)
      if (it->t <= t1) dev = std::max(dev, std::abs(it->psi - m));
    return dev;
  }
  // Least-squares fit over [t0, t1] of
  //   psi(t) = a + b (t - t1) + c sin(w t) + d cos(w t)
  // with w the stride's angular frequency: the hip swing is the sinusoid,
  // the walker's facing azimuth the trend a + b (t - t1). Unlike a stride
  // mean, the trend does not lag a turn made while walking. Returns false
  // when the window holds too few samples.
  bool FitTrend(double t0, double t1, double w, double* a, double* b) const {
    Eigen::Matrix4d N = Eigen::Matrix4d::Zero();
    Eigen::Vector4d r = Eigen::Vector4d::Zero();
    int n = 0;
    for (auto it = buf_.rbegin(); it != buf_.rend() && it->t >= t0; ++it) {
      if (it->t > t1) continue;
      const Eigen::Vector4d h(1.0, it->t - t1, std::sin(w * it->t), std::cos(w * it->t));
      N += h * h.transpose();
      r += h * it->psi;
      ++n;
    }
    if (n < 12) return false;
    const Eigen::Vector4d x = N.ldlt().solve(r);
    if (!x.allFinite()) return false;
    *a = x(0);
    *b = x(1);
    return true;
  }
  double ValueAt(double t, double fallback) const {
    for (auto it = buf_.rbegin(); it != buf_.rend(); ++it)
      if (it->t <= t) return it->psi;
    return fallback;
  }

 private:
  static constexpr double kKeep_s = 40.0;
  struct Entry {
    double t, psi;
  };
  std::deque<Entry> buf_;
};

// Level-frame accelerations for the motion-direction classifier.
class AccWindow {
 public:
  void Push(double t, double v, double f, double l) {
    buf_.push_back({t, v, f, l});
    while (!buf_.empty() && buf_.front().t < t - 4.0) buf_.pop_front();
  }
  void Extract(double t0, double t1, std::vector<double>* v, std::vector<double>* f,
               std::vector<double>* l) const {
    v->clear();
    f->clear();
    l->clear();
    for (const auto& e : buf_)
      if (e.t >= t0 && e.t <= t1) {
        v->push_back(e.v);
        f->push_back(e.f);
        l->push_back(e.l);
      }
  }

 private:
  struct Entry {
    double t, v, f, l;
  };
  std::deque<Entry> buf_;
};

// Detects still intervals from gyro and accelerometer norms over a window
// (QuietWindow), and the mean vertical rate over each.
class StillDetector {
 public:
  StillDetector(double window_s, double gyro_max, double acc_std_max)
      : window_s_(window_s), gyro_max_(gyro_max), acc_std_max_(acc_std_max) {}
  void AddGyro(double t, double norm, double rate_az) {
    if (t0_ < 0.0) t0_ = t;
    quiet_.AddGyroNorm(norm);
    up_sum_ += rate_az;
  }
  void AddAcc(double a) { quiet_.AddAccNorm(a); }
  // At the end of a window: true when still (QuietWindow); *mean_rate_az
  // the mean vertical rate, *T the window length, both set whenever the
  // window had enough samples. Resets for the next window.
  bool Check(double t, double* mean_rate_az, double* T) {
    if (t0_ < 0.0 || t - t0_ < window_s_) return false;
    const bool still = quiet_.Quiet(gyro_max_, acc_std_max_);
    if (quiet_.Enough()) {
      *mean_rate_az = up_sum_ / quiet_.gyro_samples;
      *T = t - t0_;
    }
    t0_ = t;
    quiet_ = {};
    up_sum_ = 0.0;
    return still;
  }

 private:
  double window_s_, gyro_max_, acc_std_max_;
  double t0_ = -1.0;
  QuietWindow quiet_;
  double up_sum_ = 0.0;
};

// The least-squares slope of (t, h) samples over the last `window_s`, in
// O(1) per sample: running sums of t - t0, h, (t - t0)^2 and (t - t0) h
// about the first sample's time t0, removed again as samples leave.
class SlopeWindow {
 public:
  explicit SlopeWindow(double window_s) : window_s_(window_s) {}
  void Add(double t, double h) {
    if (q_.empty() && std::isnan(t0_)) t0_ = t;
    const double x = t - t0_;
    q_.push_back({x, h});
    Accumulate(x, h, 1.0);
    // At least kMinSamples stay, so a slow barometer (1 Hz: iOS, many
    // Android phones at their normal rate) gets a longer window, not none.
    while (q_.size() > kMinSamples && q_.front().first < x - window_s_) {
      Accumulate(q_.front().first, q_.front().second, -1.0);
      q_.pop_front();
    }
  }
  // NaN with fewer than kMinSamples samples or samples spanning under half
  // the window (the start of the log, a gap).
  double Slope() const {
    if (q_.size() < kMinSamples || q_.back().first - q_.front().first < 0.5 * window_s_) return NAN;
    const double n = static_cast<double>(q_.size());
    const double sxx = st2_ - st_ * st_ / n, sxy = sth_ - st_ * sh_ / n;
    return sxx > 0.0 ? sxy / sxx : NAN;
  }

 private:
  void Accumulate(double x, double h, double sign) {
    st_ += sign * x;
    sh_ += sign * h;
    st2_ += sign * x * x;
    sth_ += sign * x * h;
  }
  static constexpr std::size_t kMinSamples = 5;
  double window_s_, t0_ = NAN;
  double st_ = 0.0, sh_ = 0.0, st2_ = 0.0, sth_ = 0.0;
  std::deque<std::pair<double, double>> q_;  // (t - t0, h)
};

// Barometric height relative to the start, and the floor it implies.
//   h = 44330.77 (1 - (p / p0)^0.190263)   (international standard
//   atmosphere, troposphere; ICAO Doc 7488)
// Floors are counted from an anchor, the height of the last level
// stretch, not from the start. While the height departs from it by more
// than (0.5 + hysteresis) floors the floor is the anchor's plus round(dh /
// floor height); a level stretch that holds settles the count (Add says
// how the anchor moves then). So a building whose floors are 3 m apart is
// counted right with the 4-m default (IPIN 2023 T3 Trial51: 0, -3.2, -6.0
// m; the start-relative count stopped at -1 on the -2 floor), and neither a
// barometer drift nor a ramp is taken for the other.
class BaroFloor {
 public:
  BaroFloor(double floor_height_m, double hysteresis_frac, int start_floor)
      : floor_height_m_(floor_height_m), hyst_(hysteresis_frac), floor_(start_floor),
        anchor_floor_(start_floor) {}
  void Add(double t, double p_hPa) {
    if (!(p_hPa > 100.0 && p_hPa < 1200.0)) return;
    if (p0_ < 0.0) {
      p0_ = p_hPa;
      t_last_ = t;
    }
    const double h = 44330.77 * (1.0 - std::pow(p_hPa / p0_, 0.190263));
    const double dt = std::max(0.0, t - t_last_);
    t_last_ = t;
    const double alpha = dt / (dt + kTau_s);
    h_ = have_ ? h_ + alpha * (h - h_) : h;
    have_ = true;
    // The raw heights' slopes: the short one tells a level stretch, the
    // long one a stair step (vertical_speed_mps).
    level_rate_.Add(t, h);
    stairs_rate_.Add(t, h);
    // A NaN slope (too few samples yet) is not taken for level.
    const double v = level_rate_.Slope();
    const bool level = std::isfinite(v) && std::abs(v) < kLevelSpeed_mps;
    if (!level) level_since_ = NAN;
    else if (std::isnan(level_since_)) level_since_ = t;
    const double d = (h_ - anchor_h_) / floor_height_m_;
    int f = floor_;
    // Settled only where the height stays put over the long window too
    // (|slope over 5 s| under kSettleSpeed_mps): on a ramp, "level" by the
    // short slope, a settle would set the anchor mid-climb and count a
    // floor too many.
    const double v_long = stairs_rate_.Slope();
    const bool settled = std::isfinite(v_long) && std::abs(v_long) < kSettleSpeed_mps;
    if (level && settled && t - level_since_ >= kLevelHold_s) {
      // Settled: a new floor beyond (0.5 + hysteresis) floors (a door's or
      // the ventilation's pressure step of half a floor is none); within a
      // quarter floor the anchor follows at drift rates only (a ramp, at
      // 0.05-0.1 m/s, is left to change the floor).
      const int n = std::abs(d) > 0.5 + hyst_ ? static_cast<int>(std::lround(d)) : 0;
      if (n != 0) {
        // The new floor's own height where it is near n floors away (floors
        // 3 m apart on the 4-m default: d = 0.75), else n nominal floors (a
        // settle in the middle of a ramp must not set the anchor there).
        anchor_floor_ += n;
        anchor_h_ = std::abs(d - n) <= 0.3 ? h_ : anchor_h_ + n * floor_height_m_;
      } else if (std::abs(d) < 0.25) {
        const double step = kDriftFollow_mps * dt;
        anchor_h_ += std::clamp(h_ - anchor_h_, -step, step);
      }
      f = anchor_floor_;
    } else if (std::abs(d) > 0.5 + hyst_) {
      f = anchor_floor_ + static_cast<int>(std::lround(d));
    } else if (std::abs(d) < 0.5 - hyst_) {
      f = anchor_floor_;
    }
    if (f != floor_) {
      changes_ += std::abs(f - floor_);
      floor_ = f;
    }
  }
  double height_m() const { return have_ ? h_ : 0.0; }
  // The vertical speed: the least-squares slope of the raw heights over
  // the last 5 s. A stair climb is 0.2-0.4 m/s. A real phone's barometer
  // on a level floor (IPIN 2023 T3 Trial01 and Trial21) wanders by tenths
  // of a metre over seconds, more than its white noise says: over 2.5 s
  // the slope exceeds 0.15 m/s 12-16 % of the time, over 5 s 0.7-1.1 %
  // (Trial51's stairs: 27 %). NaN before the window has half its span.
  double vertical_speed_mps() const { return stairs_rate_.Slope(); }
  int floor() const { return floor_; }
  int changes() const { return changes_; }

 private:
  static constexpr double kTau_s = 1.5;
  // Level: the slope over 2.5 s under 0.15 m/s for 2 s. The 5-s slope
  // would call the slow parts of a climb with landings level (the anchor
  // then follows the climb: Trial51's return to floor 0 was missed).
  static constexpr double kLevelWindow_s = 2.5;
  static constexpr double kStairsWindow_s = 5.0;
  static constexpr double kLevelSpeed_mps = 0.15;
  // The anchor's follow rate: barometric drift (weather, 0.3 hPa per
  // sqrt(hour): 2.5 m in an hour) is well under it, a ramp well over.
  static constexpr double kDriftFollow_mps = 0.02;
  static constexpr double kSettleSpeed_mps = 0.05;  // 2 sigma of the 5-s slope's noise (10 Hz)
  static constexpr double kLevelHold_s = 2.0;
  double floor_height_m_, hyst_;
  int floor_, anchor_floor_;
  double anchor_h_ = 0.0, level_since_ = NAN;
  double p0_ = -1.0, h_ = 0.0, t_last_ = 0.0;
  SlopeWindow level_rate_{kLevelWindow_s}, stairs_rate_{kStairsWindow_s};
  bool have_ = false;
  int changes_ = 0;
};

// Per-window sums of the compass samples. Each sample carries its own
// expectation (the map's deviation, magnitude and inclination at the
// walker's position at that instant), so a deviation that changes along the
// window is removed sample by sample, not smeared into the spread.
struct CompassAccumulator {
  double sum_cos = 0, sum_sin = 0, sum_mag = 0, sum_incl = 0;
  double sum_exp_mag = 0, sum_exp_incl = 0, sum_exp_mag_sigma = 0, sum_dev_var = 0, sum_fit_var = 0;
  Eigen::Vector2d sum_grad = Eigen::Vector2d::Zero();
  int n = 0, n_map = 0;
  void Add(double c, double mag, double incl, const FieldExpectation& fe, double fit_var) {
    sum_fit_var += fit_var;
    sum_cos += std::cos(c);
    sum_sin += std::sin(c);
    sum_mag += mag;
    sum_incl += incl;
    sum_exp_mag += fe.magnitude_uT;
    sum_exp_incl += fe.inclination_rad;
    sum_exp_mag_sigma += fe.magnitude_sigma_uT;
    sum_dev_var += fe.deviation_sigma_rad * fe.deviation_sigma_rad;
    sum_grad += fe.deviation_gradient_rad_per_m;
    n_map += fe.from_map;
    ++n;
  }
  CompassWindowStats Stats() const {
    CompassWindowStats s;
    s.n = n;
    if (n == 0) return s;
    s.offset_rad = std::atan2(sum_sin, sum_cos);
    const double r = std::min(1.0, std::hypot(sum_sin, sum_cos) / n);
    s.spread_rad = std::sqrt(std::max(0.0, -2.0 * std::log(std::max(r, 1e-12))));
    s.magnitude_uT = sum_mag / n;
    s.inclination_rad = sum_incl / n;
    s.expected_magnitude_uT = sum_exp_mag / n;
    s.expected_inclination_rad = sum_exp_incl / n;
    s.expected_magnitude_sigma_uT = sum_exp_mag_sigma / n;
    return s;
  }
  double MeanDeviationVar() const { return n > 0 ? sum_dev_var / n : 0.0; }
  double MeanFitVar() const { return n > 0 ? sum_fit_var / n : 0.0; }
  Eigen::Vector2d MeanGradient() const { return n > 0 ? Eigen::Vector2d(sum_grad / n) : Eigen::Vector2d::Zero(); }
  bool MostlyMap() const { return 2 * n_map > n; }
  void Reset() { *this = CompassAccumulator{}; }
};

void DefaultAxes(AxisConvention axes, Eigen::Vector3d* fwd, Eigen::Vector3d* fallback) {
  switch (axes) {
    case AxisConvention::kAndroid:
      *fwd = Eigen::Vector3d::UnitY();       // top of the screen
      *fallback = -Eigen::Vector3d::UnitZ(); // back of an upright phone faces forward
      break;
    case AxisConvention::kFrd:
      *fwd = Eigen::Vector3d::UnitX();
      *fallback = Eigen::Vector3d::UnitZ();  // down: pitched up 90 deg, z points forward
      break;
    case AxisConvention::kFlu:
    case AxisConvention::kUnknown:
      *fwd = Eigen::Vector3d::UnitX();
      *fallback = -Eigen::Vector3d::UnitZ();
      break;
  }
}

}  // namespace

NavResult Navigate(const SensorLog& log, const NavigatorOptions& opt) {
  if (log.gyro_radps.size() < 10)
    throw InputError(log.source_path, 0, "gyro", "the log has no gyroscope samples to navigate");
  if (log.acc_mps2.size() < 10)
    throw InputError(log.source_path, 0, "acc",
                     "the log has no accelerometer samples to detect steps");

  Eigen::Vector3d fwd_axis = opt.forward_axis_body, fb_axis = opt.fallback_axis_body;
  {
    Eigen::Vector3d f = Eigen::Vector3d::UnitX(), b = -Eigen::Vector3d::UnitZ();
    DefaultAxes(log.axes, &f, &b);
    if (!fwd_axis.allFinite()) fwd_axis = f;
    if (!fb_axis.allFinite()) fb_axis = b;
  }
  const Eigen::Matrix3d S_inv = opt.mag_soft_iron.inverse();
  const bool compass_on = opt.use_compass && !log.mag_uT.empty();

  // ---- start position and the ENU origin --------------------------------
  NavResult result;
  NavSummary& sum = result.summary;
  double start_t = std::numeric_limits<double>::quiet_NaN();
  double start_lat = NAN, start_lon = NAN;
  Eigen::Vector2d start_local(NAN, NAN);
  const auto gnss_usable = [&](const GnssFix& g) {
    return opt.use_gnss && g.t_s <= opt.no_gnss_after_s &&
           !(g.h_accuracy_m > opt.gnss_max_accuracy_m) && std::isfinite(g.lat_deg) &&
           std::isfinite(g.lon_deg);
  };
  std::size_t first_ref_used = std::numeric_limits<std::size_t>::max();
  if (std::isfinite(opt.start_lat_deg) && std::isfinite(opt.start_lon_deg)) {
    start_lat = opt.start_lat_deg;
    start_lon = opt.start_lon_deg;
    start_t = log.gyro_radps.front().t_s;
    sum.start_source = "option";
  } else {
    const GnssFix* first_fix = nullptr;
    for (const auto& g : log.gnss)
      if (gnss_usable(g)) {
        first_fix = &g;
        break;
      }
    if (first_fix != nullptr) {
      start_lat = first_fix->lat_deg;
      start_lon = first_fix->lon_deg;
      start_t = first_fix->t_s;
      sum.start_source = "gnss";
    } else if (!log.reference.empty()) {
      const ReferencePoint& r = log.reference.front();
      first_ref_used = 0;
      start_t = r.t_s;
      if (r.has_latlon) {
        start_lat = r.lat_deg;
        start_lon = r.lon_deg;
        sum.start_source = "reference";
      } else if (r.has_local) {
        start_local = Eigen::Vector2d(r.east_m, r.north_m);
        sum.start_source = "local";
      }
    }
  }
  if (!std::isfinite(start_t) || (!std::isfinite(start_lat) && !start_local.allFinite()))
    throw InputError(log.source_path, 0, "start",
                     "no start position: the log has no usable GNSS fix and no reference "
                     "point; give --start-lat and --start-lon");
  const double origin_lat = std::isfinite(opt.origin_lat_deg) ? opt.origin_lat_deg
                            : std::isfinite(start_lat)         ? start_lat
                                                               : 0.0;
  const double origin_lon = std::isfinite(opt.origin_lon_deg) ? opt.origin_lon_deg
                            : std::isfinite(start_lon)         ? start_lon
                                                               : 0.0;
  const LocalEnu enu(origin_lat, origin_lon, opt.origin_height_m);
  sum.origin_lat_deg = origin_lat;
  sum.origin_lon_deg = origin_lon;
  const Eigen::Vector2d start_en =
      std::isfinite(start_lat) ? Eigen::Vector2d(enu.ToEnu(start_lat, start_lon, opt.origin_height_m).head<2>())
                               : start_local;

  // ---- geomagnetic reference -------------------------------------------
  double year = opt.decimal_year;
  if (!std::isfinite(year) && std::isfinite(log.start_unix_s))
    year = DecimalYearFromUnix(log.start_unix_s);
  if (!std::isfinite(year)) year = DecimalYear(TodayUtc());
  double decl = 0.0, field_uT = 0.0, incl = 0.0;
  if (opt.model != nullptr) {
    const GeomagElements e = opt.model->Evaluate(origin_lat, origin_lon, opt.origin_height_m, year);
    decl = DegToRad(e.declination_deg);
    field_uT = e.total_nT * kUtPerNt;
    incl = DegToRad(e.inclination_deg);
  }
  sum.declination_deg = RadToDeg(decl);
  const ModelFieldReference model_ref(field_uT, incl);

  // ---- state -----------------------------------------------------------
  AttitudeEstimator attitude(opt.attitude);
  StepDetector step_detector(opt.steps);
  MotionDirectionClassifier classifier(opt.motion);
  CompassGate gate(opt.compass_gate);
  StillDetector still(opt.still_window_s, opt.still_gyro_radps, opt.still_acc_std_mps2);
  BaroFloor baro(opt.floor_height_m, opt.floor_hysteresis_frac, opt.start_floor);
  PdrFilter filter;
  filter.set_recording(opt.smooth);
  // The process noise; its GNSS error sigma follows the receiver's accuracy.
  PdrNoise noise = opt.noise;
  // The walk's heading at the last step, swing removed (gyro-integrated):
  // the turns between steps walk an uncalibrated compass's bias
  // (NavigatorOptions::compass_bias_turn_uncalibrated_rad_sqrt_rad).
  double turn_ref_psi = NAN;
  const double gnss_corr_frac = std::clamp(opt.gnss_correlated_var_frac, 0.0, 0.99);
  double last_gnss_used_t = -1e9;
  YawHistory yaw_hist;
  AccWindow acc_win;
  CompassAccumulator compass_acc;
  HorizontalFieldFit::Options fit_options;
  fit_options.block_s = opt.field_fit_block_s;
  fit_options.offset_drift_uT_sqrt_s = opt.field_fit_offset_drift_uT_sqrt_s;
  fit_options.error_drift_uT_sqrt_s = opt.field_fit_drift_uT_sqrt_s;
  fit_options.block_sigma_uT = opt.field_fit_block_sigma_uT;
  fit_options.max_rel = opt.field_fit_max_rel;
  HorizontalFieldFit field_fit(fit_options);
  const double attitude_settle_s =
      opt.attitude.gravity_tau_s + 1.0 / std::max(1e-3, opt.attitude.tilt_gain_per_s);
  bool azimuth_known = std::isfinite(opt.start_azimuth_deg);

  Eigen::Vector3d latest_acc = log.acc_mps2.front().v;
  Eigen::Vector3d init_acc_sum = Eigen::Vector3d::Zero();
  double init_acc_t0 = NAN;
  double psi_gyro = 0.0, pending_dpsi = 0.0;
  double t_prev_gyro = NAN;
  double last_step_t = -1e9, last_step_interval = 0.55;
  double last_step_model_length_m = 0.0, last_step_model_interval_s = 0.0;  // for GNSS speed
  // The last step as it was propagated (its point, class, length, the
  // azimuth it went along and the step scale then): a provisional class the
  // next step revises (MotionDirectionClassifier::RevisedPrevious) is moved
  // then. Not after a stair step (its length is the barometer's) or a
  // reference point (which measured where the step really went).
  std::size_t last_step_point = 0;
  MotionDirection last_step_dir = MotionDirection::kForward;
  double last_step_length_m = 0.0, last_step_azimuth_rad = 0.0, last_step_scale = 1.0;
  bool last_step_valid = false;
  double walk_start_t = -1e9;  // first step of the current walk
  double last_epoch_t = -1e9;
  double last_compass_t = -1e9;
  // Still before the filter starts (standing at the start point): the
  // vertical rate of the latest run of still windows seeds the gyro bias.
  double pre_still_rate_dt = 0.0, pre_still_T = 0.0;
  double last_gnss_fused_t = -1e9;
  double last_nonforward_t = -1e9;
  int gnss_rejects = 0;
  // The jump test (NavigatorOptions::gnss_jump_chi2): the previous fix
  // (-inf: none to compare with), the steps' displacement since it and the
  // growth of its covariance (the steps alone, not the updates between),
  // and the hold's start.
  bool prev_fix_jumped_through = false;  // the last fix jumped and was fused
  // The jump (fixes' displacement less the steps') of the last hold's
  // start, while no jump has undone it.
  bool hold_jump_valid = false;
  Eigen::Vector2d hold_jump_d = Eigen::Vector2d::Zero(), prev_fix_jump_d = Eigen::Vector2d::Zero();
  double prev_fix_t = -std::numeric_limits<double>::infinity(), prev_sigma = 0.0, gnss_jump_t = -1e9;
  Eigen::Vector2d prev_fix_p = Eigen::Vector2d::Zero(), dr_since_fix = Eigen::Vector2d::Zero();
  Eigen::Matrix2d dr_cov_since_fix = Eigen::Matrix2d::Zero();
  const auto propagate_step = [&](double length_m, double w_rad, const PdrNoise& n) {
    const Eigen::Vector2d p0 = filter.x().head<2>();
    const Eigen::Matrix2d P0 = filter.P().topLeftCorner<2, 2>();
    filter.PropagateStep(length_m, w_rad, n);
    dr_since_fix += filter.x().head<2>() - p0;
    dr_cov_since_fix += filter.P().topLeftCorner<2, 2>() - P0;
  };
  const auto start_fix_record = [&](double t, const Eigen::Vector2d& p, double sigma, bool jumped_through,
                                    const Eigen::Vector2d& jump_d) {
    prev_fix_jumped_through = jumped_through;
    prev_fix_jump_d = jump_d;
    prev_fix_t = t;
    prev_fix_p = p;
    prev_sigma = sigma;
    dr_since_fix.setZero();
    dr_cov_since_fix.setZero();
  };
  struct FixRecord {
    double t;
    Eigen::Vector2d p;
    double sigma;
  };
  std::deque<FixRecord> fixes;
  double azimuth_pair_end_t = -1e9;
  std::vector<double> wv, wf, wl;

  // Hip swing exists only while walking: standing or turning in place, the
  // gyro azimuth is the facing azimuth (a stride mean would lag a turn).
  // The correction is the swing-free facing azimuth (the trend of a
  // trend + sinusoid fit over the last two strides) minus the gyro azimuth,
  // averaged over the last `span_s` (a step's own interval for a step;
  // 0 for the heading at t).
  const auto swing_correction_over = [&](double t, double span_s) {
    if (t - last_step_t > 1.5) return 0.0;
    const double stride = std::min(1.5, std::max(0.6, 2.0 * last_step_interval));
    const double w = 2.0 * kPi / stride;
    // Turning fast right now (faster than any hip swing): take the gyro.
    if (std::abs(psi_gyro - yaw_hist.ValueAt(t - 0.25, psi_gyro)) > 0.25 * kFastTurn_radps)
      return 0.0;
    // Only the current walk: a turn made standing is no swing.
    const double t0 = std::max(t - 2.0 * stride, walk_start_t);
    if (t - t0 < stride) return 0.0;
    double a = 0.0, b = 0.0;
    if (yaw_hist.FitTrend(t0, t, w, &a, &b)) {
      // A fast turn (faster than any hip swing, ~17 deg/s for 3 degrees at
      // 0.9 Hz) is not a trend plus a sinusoid: take the gyro as it is.
      if (std::abs(b) > kFastTurn_radps) return 0.0;
      // The correction removes a swing; it can never be larger than one
      // (a turn that the fit mistakes for swing would otherwise lag).
      return std::clamp(a - 0.5 * b * span_s - psi_gyro, -kMaxSwing_rad, kMaxSwing_rad);
    }
    return yaw_hist.Mean(t - stride, t, psi_gyro) - psi_gyro;
  };
  const auto swing_correction = [&](double t) { return swing_correction_over(t, 0.0); };

  // The expectation at the walker's position now: the filter's position
  // carried forward along the last step's velocity (the filter moves at
  // steps; a magnetometer sample falls in between).
  Eigen::Vector2d step_velocity = Eigen::Vector2d::Zero();
  const auto field_expectation = [&](double t, FieldExpectation* fe) {
    Eigen::Vector2d p = filter.x().head<2>();
    if (t - last_step_t < 1.5) p += step_velocity * std::min(t - last_step_t, last_step_interval);
    if (opt.field_reference != nullptr && opt.field_reference->Lookup(p, baro.floor(), fe)) return;
    model_ref.Lookup(p, baro.floor(), fe);
  };

  const auto emit = [&](double t, bool step, MotionDirection dir, double length,
                        CompassDecision cd, bool map_used) {
    filter.MarkEpoch();
    const auto& x = filter.x();
    const auto& P = filter.P();
    TrajectoryPoint pt;
    pt.t_s = t;
    pt.east_m = x(Slot::kEast);
    pt.north_m = x(Slot::kNorth);
    pt.up_m = baro.height_m();
    // No heading until a compass window or a GNSS azimuth has set it.
    pt.heading_rad = azimuth_known
                         ? WrapPi(x(Slot::kAzimuth) + swing_correction(t) + opt.mounting_offset_rad)
                         : NAN;
    pt.sigma_east_m = std::sqrt(std::max(0.0, P(Slot::kEast, Slot::kEast)));
    pt.sigma_north_m = std::sqrt(std::max(0.0, P(Slot::kNorth, Slot::kNorth)));
    pt.cov_en_m2 = P(Slot::kEast, Slot::kNorth);
    pt.sigma_heading_rad = std::sqrt(std::max(0.0, P(Slot::kAzimuth, Slot::kAzimuth)));
    pt.gnss_mode = t - last_gnss_fused_t < 3.0;
    pt.step = step;
    pt.direction = dir;
    pt.step_length_m = length;
    pt.compass = cd;
    pt.map_used = map_used;
    pt.floor = baro.floor();
    pt.gyro_bias_radps = x(Slot::kGyroBias);
    pt.step_scale = x(Slot::kStepScale);
    pt.compass_bias_rad = x(Slot::kCompassBias);
    if (!result.points.empty() && !result.points.back().gnss_mode)
      sum.time_dr_s += t - result.points.back().t_s;
    result.points.push_back(pt);
    last_epoch_t = t;
  };

  // Compass window -> gate -> update, at an epoch whose propagation is done.
  const auto compass_epoch = [&](double t, bool* map_used) -> CompassDecision {
    *map_used = false;
    last_compass_t = t;
    if (!compass_on || compass_acc.n < 3) return CompassDecision::kNone;
    const CompassWindowStats w = compass_acc.Stats();
    *map_used = compass_acc.MostlyMap();
    const Eigen::Vector2d g = compass_acc.MeanGradient();
    // The window's noise, the map's deviation sigma, the field fit's own
    // uncertainty of the correction it applied (large until the walker has
    // turned through enough headings) and the position's across the
    // deviation gradient.
    const double var = opt.compass_sigma_rad * opt.compass_sigma_rad +
                       compass_acc.MeanDeviationVar() + compass_acc.MeanFitVar() +
                       g.dot(filter.P().block<2, 2>(0, 0) * g);
    compass_acc.Reset();
    // The samples' offsets already hold the map's deviation.
    const double z = WrapPi(psi_gyro + w.offset_rad);
    if (!azimuth_known) {
      field_fit.EndWindow(t, false);
      const bool usable = w.spread_rad <= opt.compass_gate.spread_max_rad;
      if (!usable) return CompassDecision::kSpread;
      filter.ResetSlot(Slot::kAzimuth, WrapPi(z - filter.x()(Slot::kCompassBias)),
                       opt.init_sigma_azimuth_rad * opt.init_sigma_azimuth_rad);
      azimuth_known = true;
      gate.Decide(t, w, true);
      return CompassDecision::kFuse;
    }
    const UpdateStatus test = filter.TestAzimuth(z, 0.0, var, true, opt.compass_gate_chi2);
    const CompassDecision d = gate.Decide(t, w, test.test_ratio <= 1.0, !*map_used);
    // Only windows the gate passed as they are teach the field fit (a
    // disturbance must not be learnt as the device's own error).
    field_fit.EndWindow(t, d == CompassDecision::kFuse);
    if (d == CompassDecision::kFuse) {
      filter.UpdateAzimuth(z, 0.0, var, true, opt.compass_gate_chi2, true);
      ++sum.compass_fused;
    } else if (d == CompassDecision::kRecover) {
      const double v = var * opt.compass_gate.recovery_var_factor;
      filter.InflateAzimuth(test.innovation * test.innovation);
      filter.UpdateAzimuth(z, 0.0, v, true, opt.compass_gate_chi2, true);
      ++sum.compass_recovered;
    } else {
      ++sum.compass_rejected;
    }
    return d;
  };

  const auto init_filter = [&](double t, const Eigen::Vector2d& p, double sigma_pos, bool from_gnss) {
    PdrFilter::Vector x = PdrFilter::Vector::Zero();
    x(Slot::kEast) = p.x();
    x(Slot::kNorth) = p.y();
    x(Slot::kStepScale) = 1.0;
    double sig_az = opt.init_sigma_azimuth_rad;
    if (azimuth_known) x(Slot::kAzimuth) = WrapPi(DegToRad(opt.start_azimuth_deg) - opt.mounting_offset_rad);
    else sig_az = kPi;
    PdrFilter::Matrix P = PdrFilter::Matrix::Zero();
    P(Slot::kEast, Slot::kEast) = P(Slot::kNorth, Slot::kNorth) = sigma_pos * sigma_pos;
    P(Slot::kAzimuth, Slot::kAzimuth) = sig_az * sig_az;
    P(Slot::kGyroBias, Slot::kGyroBias) =
        opt.init_sigma_gyro_bias_radps * opt.init_sigma_gyro_bias_radps;
    if (opt.zero_rate_updates && pre_still_T > 0.0) {
      x(Slot::kGyroBias) = pre_still_rate_dt / pre_still_T;
      P(Slot::kGyroBias, Slot::kGyroBias) =
          opt.noise.gyro_arw_rad_sqrt_s * opt.noise.gyro_arw_rad_sqrt_s / pre_still_T + 1e-4 * 1e-4;
      sum.zero_rate_updates += static_cast<int>(std::lround(pre_still_T / opt.still_window_s));
    }
    P(Slot::kStepScale, Slot::kStepScale) = opt.init_sigma_step_scale * opt.init_sigma_step_scale;
    const double sigma_cb =
        opt.mag_calibration_known ? opt.init_sigma_compass_bias_calibrated_rad : opt.init_sigma_compass_bias_rad;
    P(Slot::kCompassBias, Slot::kCompassBias) = sigma_cb * sigma_cb;
    sum.compass_bias_prior_deg = RadToDeg(sigma_cb);
    // The correlated GNSS error: stationary variance; a start on a fix z
    // (p = z - e - w) correlates p with e by -sigma_e^2.
    const double var_e = noise.gnss_error_sigma_m * noise.gnss_error_sigma_m;
    P(Slot::kGnssEast, Slot::kGnssEast) = P(Slot::kGnssNorth, Slot::kGnssNorth) = var_e;
    if (from_gnss) {
      P(Slot::kEast, Slot::kGnssEast) = P(Slot::kGnssEast, Slot::kEast) = -var_e;
      P(Slot::kNorth, Slot::kGnssNorth) = P(Slot::kGnssNorth, Slot::kNorth) = -var_e;
    }
    filter.Initialize(t, x, P);
    filter.set_recording(opt.smooth);
    pending_dpsi = 0.0;
    compass_acc.Reset();
    field_fit.EndWindow(t, false);
    emit(t, false, MotionDirection::kForward, 0.0, CompassDecision::kNone, false);
  };

  // ---- the merged pass over all streams ---------------------------------
  std::size_t ia = 0, ig = 0, im = 0, in = 0, ip = 0, ir = 0;
  const double inf = std::numeric_limits<double>::infinity();
  const auto next_t = [&](const auto& v, std::size_t i) { return i < v.size() ? v[i].t_s : inf; };
  while (true) {
    const double ta = next_t(log.acc_mps2, ia), tg = next_t(log.gyro_radps, ig);
    const double tm = compass_on ? next_t(log.mag_uT, im) : inf;
    const double tn = next_t(log.gnss, in), tp = next_t(log.pressure, ip);
    const double tr = next_t(log.reference, ir);
    const double t = std::min({ta, tg, tm, tn, tp, tr});
    if (t == inf) break;

    if (!filter.initialized() && t >= start_t && attitude.initialized() &&
        sum.start_source != "gnss") {
      init_filter(t, start_en, 0.5, false);
      if (first_ref_used == 0) ir = std::max<std::size_t>(ir, 1);
    }

    if (ta == t) {
      const Eigen::Vector3d& a = log.acc_mps2[ia++].v;
      latest_acc = a;
      const double a_norm = a.norm();
      still.AddAcc(a_norm);
      if (!attitude.initialized()) {
        // The initial tilt from the mean specific force of the first window.
        if (!std::isfinite(init_acc_t0)) init_acc_t0 = t;
        init_acc_sum += a;
        if (t - init_acc_t0 >= opt.attitude.init_window_s) attitude.InitializeFromAccel(init_acc_sum);
      }
      const Eigen::Matrix3d R = attitude.R_lvl_body();
      const Eigen::Vector3d a_lvl = R * a;
      const double beta = AxisAzimuth(R, fwd_axis, fb_axis);
      const double fwd = a_lvl.x() * std::sin(beta) + a_lvl.y() * std::cos(beta);
      const double left = -a_lvl.x() * std::cos(beta) + a_lvl.y() * std::sin(beta);
      acc_win.Push(t, a_lvl.z() - opt.attitude.gravity_mps2, fwd, left);
      StepEvent step;
      if (step_detector.Add(t, a_norm, &step) && filter.initialized()) {
        filter.PropagateGyro(t, pending_dpsi, noise);
        pending_dpsi = 0.0;
        const double interval = step.interval_s > 0.0 ? step.interval_s : last_step_interval;
        // The classifier's window spans about two steps of the current gait.
        // A step after a hesitation (a long interval, e.g. the first side
        // step after a backward stretch's last step) takes the pace of the
        // steps before it, as a first step of a walk does: twice its own
        // interval would reach back into the previous manoeuvre.
        const double win = std::min(1.5, std::max(0.6, 2.0 * std::min(interval, last_step_interval)));
        acc_win.Extract(step.t_s - win + 0.1, step.t_s + 0.1, &wv, &wf, &wl);
        const MotionDirection dir = classifier.Classify(wv, wf, wl);
        const auto direction_factor = [&](MotionDirection d) {
          return d == MotionDirection::kBackward ? opt.step_length.backward_factor
                 : d == MotionDirection::kForward ? 1.0
                                                   : opt.step_length.side_factor;
        };
        MotionDirection revised = MotionDirection::kForward;
        if (last_step_valid && classifier.RevisedPrevious(&revised)) {
          // The previous step, moved one step late: its displacement s L
          // u(a) taken back exactly (the azimuth and scale it went with,
          // whatever the updates since did to them; no noise), and put
          // along the revised class with that class's length factor (with
          // the step noise of that displacement: the taken-back step's stays
          // in P, a slight over-statement).
          PdrNoise none = noise;
          none.step_length_sigma_frac = 0.0;
          none.step_azimuth_sigma_rad = 0.0;
          const double a_now = filter.x()(Slot::kAzimuth);
          const double s_now = filter.x()(Slot::kStepScale);
          const double k = last_step_scale / s_now;
          const double new_length =
              last_step_length_m / direction_factor(last_step_dir) * direction_factor(revised);
          const Eigen::Vector2d before = filter.x().head<2>();
          propagate_step(-last_step_length_m * k, last_step_azimuth_rad - a_now, none);
          propagate_step(new_length * k,
                               last_step_azimuth_rad - MotionDirectionOffset(last_step_dir) +
                                   MotionDirectionOffset(revised) - a_now,
                               noise);
          const Eigen::Vector2d moved = filter.x().head<2>() - before;
          sum.distance_m += last_step_scale * (new_length - last_step_length_m);
          for (const auto& [d, n] : {std::pair{last_step_dir, -1}, std::pair{revised, 1}}) {
            if (d == MotionDirection::kBackward) sum.steps_backward += n;
            if (d == MotionDirection::kLeft) sum.steps_left += n;
            if (d == MotionDirection::kRight) sum.steps_right += n;
          }
          // The step's row and those after it: where the revised step put
          // them (the forward output; the smoother's rows come from its own
          // states, in which the move lies in the transition to the next
          // step).
          for (std::size_t q = last_step_point; q < result.points.size(); ++q) {
            result.points[q].east_m += moved.x();
            result.points[q].north_m += moved.y();
          }
          TrajectoryPoint& p = result.points[last_step_point];
          p.direction = revised;
          p.step_length_m = last_step_scale * new_length;
          ++sum.steps_revised;
        }
        if (step.interval_s > 0.0) last_step_interval = step.interval_s;
        if (step.first_of_walk || t - last_step_t > 1.5) walk_start_t = step.t_s;
        double length = opt.step_length.Length(step) * direction_factor(dir);
        // A stair step: the barometer's rise over the step (its vertical
        // speed times the step's interval, within a walk) times the
        // stair's run per rise (step_length.h).
        bool stair_step = false;
        const double v_up = baro.vertical_speed_mps();
        const double since_step_s = t - last_step_t;
        const double rise_m = std::abs(v_up) * since_step_s;
        if (opt.step_length.stairs_run_per_rise > 0.0 && std::isfinite(v_up) &&
            since_step_s <= opt.steps.max_interval_s &&
            std::abs(v_up) >= opt.step_length.stairs_min_vertical_speed_mps &&
            rise_m >= opt.step_length.stairs_min_rise_m) {
          // At most the level model's (factored) length, even below min_length_m.
          length = std::min(length, std::max(opt.step_length.min_length_m,
                                             opt.step_length.stairs_run_per_rise * rise_m));
          ++sum.steps_stairs;
          stair_step = true;
        }
        last_step_model_length_m = length;
        last_step_model_interval_s = step.interval_s;
        const double swing = swing_correction_over(t, interval);
        const double w = swing + opt.mounting_offset_rad + MotionDirectionOffset(dir);
        // The turn since the last step (the stride-mean heading's change,
        // so the hip swing does not count): an uncalibrated compass's bias
        // walks with it while GNSS fixes can learn it again.
        const double walk_psi = psi_gyro + swing;
        if (std::isfinite(turn_ref_psi) && !opt.mag_calibration_known &&
            t - last_gnss_fused_t <= opt.compass_bias_turn_gnss_s) {
          const double k = opt.compass_bias_turn_uncalibrated_rad_sqrt_rad;
          filter.AddCompassBiasNoise(k * k * std::abs(WrapPi(walk_psi - turn_ref_psi)));
        }
        turn_ref_psi = walk_psi;
        const Eigen::Vector2d before = filter.x().head<2>();
        const double azimuth_at_step = filter.x()(Slot::kAzimuth);
        const double scale_at_step = filter.x()(Slot::kStepScale);
        propagate_step(length, w, noise);
        step_velocity = (filter.x().head<2>() - before) / std::max(0.2, interval);
        ++sum.steps;
        if (dir == MotionDirection::kBackward) ++sum.steps_backward;
        if (dir == MotionDirection::kLeft) ++sum.steps_left;
        if (dir == MotionDirection::kRight) ++sum.steps_right;
        if (dir != MotionDirection::kForward) last_nonforward_t = t;
        sum.distance_m += filter.x()(Slot::kStepScale) * length;
        last_step_t = t;
        bool map_used = false;
        const CompassDecision cd = compass_epoch(t, &map_used);
        emit(t, true, dir, filter.x()(Slot::kStepScale) * length, cd, map_used);
        last_step_point = result.points.size() - 1;
        last_step_dir = dir;
        last_step_length_m = length;
        last_step_azimuth_rad = azimuth_at_step + w;
        last_step_scale = scale_at_step;
        last_step_valid = !stair_step;
      }
    } else if (tg == t) {
      const Eigen::Vector3d w_body = log.gyro_radps[ig++].v - opt.gyro_bias_body_radps;
      if (std::isfinite(t_prev_gyro)) {
        const double dt = t - t_prev_gyro;
        if (dt > 0.0 && dt < 1.0 && attitude.initialized()) {
          attitude.Update(w_body, latest_acc, dt);
          // Azimuth grows clockwise, i.e. about -z_up. The attitude's
          // horizontal bias estimate is removed too (it leaks into the
          // vertical rate when the device is tilted).
          const double rate_az =
              -(attitude.R_lvl_body() * (w_body - attitude.gyro_bias_body_radps())).z();
          psi_gyro += rate_az * dt;
          pending_dpsi += rate_az * dt;
          still.AddGyro(t, w_body.norm(), rate_az);
        }
      }
      t_prev_gyro = t;
      yaw_hist.Push(t, psi_gyro);
      if (filter.initialized() && t - last_epoch_t >= opt.output_interval_s) {
        filter.PropagateGyro(t, pending_dpsi, noise);
        pending_dpsi = 0.0;
        emit(t, false, MotionDirection::kForward, 0.0, CompassDecision::kNone, false);
      }
      double mean_rate = 0.0, T = 0.0;
      const bool still_now = still.Check(t, &mean_rate, &T);
      if (!filter.initialized() && T > 0.0) {
        if (still_now) {
          pre_still_rate_dt += mean_rate * T;
          pre_still_T += T;
        } else {
          pre_still_rate_dt = pre_still_T = 0.0;  // moved: only the latest still run counts
        }
      }
      if (still_now && opt.zero_rate_updates && filter.initialized() &&
          t - last_step_t > 1.0) {
        filter.PropagateGyro(t, pending_dpsi, noise);
        pending_dpsi = 0.0;
        const double var = opt.noise.gyro_arw_rad_sqrt_s * opt.noise.gyro_arw_rad_sqrt_s / T +
                           1e-4 * 1e-4;
        if (filter.UpdateSlot(Slot::kGyroBias, mean_rate, var, 25.0).fused) ++sum.zero_rate_updates;
        bool map_used = false;
        const CompassDecision cd = compass_epoch(t, &map_used);
        emit(t, false, MotionDirection::kForward, 0.0, cd, map_used);
      }
    } else if (tm == t) {
      const Eigen::Vector3d m = S_inv * (log.mag_uT[im++].v - opt.mag_hard_iron_uT);
      if (attitude.aligned()) {
        const Eigen::Matrix3d R = attitude.R_lvl_body();
        const Eigen::Vector3d m_lvl = R * m;
        const double h = std::hypot(m_lvl.x(), m_lvl.y());
        if (h > 1e-6) {
          const double beta = AxisAzimuth(R, fwd_axis, fb_axis);
          const double compass = beta - std::atan2(m_lvl.x(), m_lvl.y()) + decl;
          FieldExpectation fe;
          if (filter.initialized()) field_expectation(t, &fe);
          else model_ref.Lookup(start_en, opt.start_floor, &fe);
          double fit_correction = 0.0, fit_var = 0.0;
          if (opt.field_fit) {
            const double theta = std::atan2(m_lvl.x(), m_lvl.y()) - beta;
            const double h_exp = fe.magnitude_uT * std::cos(fe.inclination_rad);
            // Not in or just after a turn: the centripetal acceleration of
            // a turn tilts the attitude filter's level frame toward the
            // turn's centre until the filter settles (its gravity low-pass
            // plus 1 / tilt gain, 3 s by default), which moves |h| by the
            // vertical field times that tilt (dr-loop: 1 degree, 0.9 uT in
            // its right turns), and a loop's turns go mostly one way, so
            // the fit would learn the turns' tilt as the device's error.
            const bool turning =
                std::abs(psi_gyro - yaw_hist.ValueAt(t - attitude_settle_s, psi_gyro)) >
                opt.field_fit_max_turn_rad;
            // Nor, with field_fit_skip_standing, while standing: the fit is the device's error as it is
            // while walking, and a standing walker's levelled field differs
            // by more than that (the attitude's gait-induced tilt bias is
            // gone, the device sits differently; Z times a few tenths of a
            // degree is a few tenths of a uT), all at one heading. The
            // simulated dr-loop's 10-s stop before the loop taught the fit
            // 0.2 uT along the forward axis that took the loop's first
            // 500 s to unlearn (0.5 degrees of heading, 3 m north).
            // Longer without a step than the step detector's "the walker
            // stopped" (steps.max_interval_s) the walker is standing.
            const bool walking = t - last_step_t < opt.steps.max_interval_s;
            const bool teaches = !turning && (walking || !opt.field_fit_skip_standing);
            if (h_exp > 0.0) {
              field_fit.AddSample(h - h_exp, theta, teaches);
              fit_correction = field_fit.Correction(theta, h_exp);
              fit_var = field_fit.CorrectionVar(theta, h_exp);
            }
          }
          compass_acc.Add(WrapPi(compass + fit_correction + fe.deviation_rad - psi_gyro), m.norm(),
                          std::atan2(-m_lvl.z(), h), fe, fit_var);
        }
      }
      // Standing: a compass epoch once a second without steps.
      if (filter.initialized() && t - last_compass_t >= opt.compass_epoch_standing_s &&
          compass_acc.n >= 3) {
        filter.PropagateGyro(t, pending_dpsi, noise);
        pending_dpsi = 0.0;
        bool map_used = false;
        const CompassDecision cd = compass_epoch(t, &map_used);
        emit(t, false, MotionDirection::kForward, 0.0, cd, map_used);
      }
    } else if (tp == t) {
      baro.Add(t, log.pressure[ip++].pressure_hPa);
    } else if (tn == t) {
      const GnssFix& g = log.gnss[in++];
      if (!gnss_usable(g)) continue;
      const Eigen::Vector2d p = enu.ToEnu(g.lat_deg, g.lon_deg, opt.origin_height_m).head<2>();
      const double sigma = std::max(opt.gnss_min_sigma_m,
                                    std::isfinite(g.h_accuracy_m) ? g.h_accuracy_m * opt.gnss_sigma_scale
                                                                  : 5.0);
      // sigma splits into the correlated part (the filter's GNSS error
      // state) and a white part.
      const double sigma_e = sigma * std::sqrt(gnss_corr_frac);
      const double sigma_w = sigma * std::sqrt(1.0 - gnss_corr_frac);
      noise.gnss_error_sigma_m = sigma_e;
      if (!filter.initialized()) {
        if (attitude.initialized() && t >= start_t) {
          init_filter(t, p, sigma, true);
          start_fix_record(t, p, sigma, false, Eigen::Vector2d::Zero());
          last_gnss_fused_t = last_gnss_used_t = t;
          fixes.push_back({t, p, sigma});
        }
        continue;
      }
      filter.PropagateGyro(t, pending_dpsi, noise);
      pending_dpsi = 0.0;
      // After an outage the receiver's error starts afresh (new satellites,
      // a new solution): forget the correlated error.
      const bool decorrelated = t - last_gnss_used_t > opt.gnss_decorrelate_after_s;
      if (decorrelated) {
        filter.ResetSlot(Slot::kGnssEast, 0.0, sigma_e * sigma_e);
        filter.ResetSlot(Slot::kGnssNorth, 0.0, sigma_e * sigma_e);
      }
      last_gnss_used_t = t;
      // The jump test (NavigatorOptions::gnss_jump_chi2): the fixes'
      // displacement against the steps' since the last fix, over both
      // fixes' whole variance (more than two independent fixes would
      // differ by: the split into correlated and white parts is a model,
      // and a receiver's white jitter can exceed it) and the steps' own
      // variance (its diagonal).
      bool jumped = false;
      Eigen::Vector2d jump_d = Eigen::Vector2d::Zero();
      if (opt.gnss_jump_max_gap_s > 0.0 && opt.gnss_jump_hold_s > 0.0 && !decorrelated &&
          t - prev_fix_t <= opt.gnss_jump_max_gap_s) {
        jump_d = (p - prev_fix_p) - dr_since_fix;
        Eigen::Matrix2d C = Eigen::Matrix2d::Identity() * (sigma * sigma + prev_sigma * prev_sigma);
        C.diagonal() += dr_cov_since_fix.diagonal().cwiseMax(0.0);
        jumped = jump_d.dot(C.ldlt().solve(jump_d)) > opt.gnss_jump_chi2;
      }
      // A jump never forces its way in; a rejected fix that jumped, or that
      // follows a jump the gate let through, holds the forcing for
      // gnss_jump_hold_s (a running hold is not extended), and a fused fix
      // ends the hold. A jump that undoes the one that began the last hold
      // (within half its length) starts none: the end of an episode long
      // enough to have been forced in is followed.
      const bool held = t - gnss_jump_t < opt.gnss_jump_hold_s;
      const bool force = gnss_rejects >= opt.gnss_recover_after && !held && !jumped;
      const double psi_before = filter.x()(Slot::kAzimuth);
      const UpdateStatus st = filter.UpdateGnssPosition(p, Eigen::Matrix2d::Identity() * sigma_w * sigma_w,
                                                        opt.gnss_gate_chi2, force);
      if (st.fused) {
        gnss_jump_t = -1e9;
        // A jump the gate takes (a held episode's end, which the filter
        // never left) leaves nothing to undo.
        if (jumped) hold_jump_valid = false;
      } else if (!held && (jumped || prev_fix_jumped_through)) {
        const Eigen::Vector2d d = jumped ? jump_d : prev_fix_jump_d;
        if (hold_jump_valid && (d + hold_jump_d).norm() < 0.5 * hold_jump_d.norm()) {
          hold_jump_valid = false;  // the episode's end
        } else {
          gnss_jump_t = t;
          hold_jump_d = d;
          hold_jump_valid = true;
          ++sum.gnss_jumps;
        }
      }
      start_fix_record(t, p, sigma, jumped && st.fused, jump_d);
      // With the azimuth still unknown (sigma ~ pi) the linearised position
      // update would throw it around: keep it out until a compass window or
      // a GNSS azimuth sets it.
      if (!azimuth_known) filter.ResetSlot(Slot::kAzimuth, psi_before, kPi * kPi);
      if (st.fused) {
        ++sum.gnss_fused;
        gnss_rejects = 0;
        last_gnss_fused_t = t;
        // GNSS azimuth from positions far enough apart on a straight stretch.
        fixes.push_back({t, p, sigma});
        while (!fixes.empty() && fixes.front().t < t - opt.gnss_azimuth_max_window_s) fixes.pop_front();
        for (auto it = fixes.rbegin(); it != fixes.rend(); ++it) {
          if (it->t < azimuth_pair_end_t) break;
          const Eigen::Vector2d d = p - it->p;
          if (d.norm() < opt.gnss_azimuth_min_distance_m) continue;
          if (it->t < last_nonforward_t) break;
          if (yaw_hist.MaxDeviation(it->t, t) > opt.gnss_azimuth_max_turn_rad) break;
          const double z_walk = std::atan2(d.x(), d.y());
          const double z_psi =
              z_walk - opt.mounting_offset_rad + (psi_gyro - yaw_hist.Mean(it->t, t, psi_gyro));
          const double sig = opt.gnss_azimuth_sigma_inflation *
                             std::sqrt(sigma * sigma + it->sigma * it->sigma) / d.norm();
          if (!azimuth_known) {
            filter.ResetSlot(Slot::kAzimuth, WrapPi(z_psi), sig * sig);
            azimuth_known = true;
            ++sum.gnss_azimuth_fused;
          } else if (filter.UpdateAzimuth(z_psi, 0.0, sig * sig, false, 9.0).fused) {
            ++sum.gnss_azimuth_fused;
          }
          azimuth_pair_end_t = t;
          break;
        }
        // Doppler speed and course of the fix (Groves, Sec. 9.1.3: from the
        // carrier's Doppler shift, with errors of centimetres per second,
        // independent of the position error's slow drift). While walking
        // forward steadily the speed measures the step scale,
        //   z_v = s L / dt          (L, dt: the last step's model length and interval)
        // and the course the walking azimuth,
        //   z_c = psi + w           (w: swing correction and mounting offset).
        // The gait makes the device's velocity swing about the walker's
        // (a few tenths of m/s along, a few degrees across): part of sigma.
        const bool steady_walk =
            opt.use_gnss_velocity && azimuth_known && t - last_step_t < 1.0 &&
            last_step_model_interval_s > 0.0 && t - last_nonforward_t > 2.0 &&
            std::abs(psi_gyro - yaw_hist.ValueAt(t - 1.0, psi_gyro)) < opt.gnss_velocity_max_turn_rad &&
            std::isfinite(g.speed_mps) && g.speed_mps >= opt.gnss_velocity_min_speed_mps &&
            !(g.h_accuracy_m > opt.gnss_velocity_max_accuracy_m);
        if (steady_walk) {
          const double rate = last_step_model_length_m / last_step_model_interval_s;
          PdrFilter::Vector H = PdrFilter::Vector::Zero();
          H(Slot::kStepScale) = rate;
          const double sv = std::hypot(opt.gnss_speed_sigma_mps, opt.gnss_speed_rel_sigma * g.speed_mps);
          if (filter.UpdateLinear(H, g.speed_mps, sv * sv, 9.0).fused) ++sum.gnss_speed_fused;
          if (std::isfinite(g.course_deg)) {
            const double z_psi =
                WrapPi(DegToRad(g.course_deg) - opt.mounting_offset_rad - swing_correction(t));
            const double sc = std::hypot(opt.gnss_speed_sigma_mps / g.speed_mps, opt.gnss_course_gait_sigma_rad);
            if (filter.UpdateAzimuth(z_psi, 0.0, sc * sc, false, 9.0).fused) ++sum.gnss_course_fused;
          }
        }
      } else {
        ++sum.gnss_rejected;
        ++gnss_rejects;
      }
      emit(t, false, MotionDirection::kForward, 0.0, CompassDecision::kNone, false);
    } else if (tr == t) {
      const ReferencePoint& r = log.reference[ir++];
      if (!opt.use_reference_points || !filter.initialized()) continue;
      Eigen::Vector2d p;
      if (r.has_latlon) p = enu.ToEnu(r.lat_deg, r.lon_deg, opt.origin_height_m).head<2>();
      else if (r.has_local) p = Eigen::Vector2d(r.east_m, r.north_m);
      else continue;
      filter.PropagateGyro(t, pending_dpsi, noise);
      pending_dpsi = 0.0;
      filter.UpdatePosition(p, Eigen::Matrix2d::Identity() * opt.reference_sigma_m * opt.reference_sigma_m,
                            0.0, true);
      last_step_valid = false;  // the point measured where the last step went
      prev_fix_t = -std::numeric_limits<double>::infinity();  // nor does the jump test compare across it
      emit(t, false, MotionDirection::kForward, 0.0, CompassDecision::kNone, false);
    }
  }

  if (!filter.initialized())
    throw InputError(log.source_path, 0, "start",
                     "navigation never started: no usable start position within the log");

  // ---- smoothing and the summary ----------------------------------------
  if (opt.smooth && filter.epochs().size() == result.points.size()) {
    std::vector<PdrFilter::Vector> xs;
    std::vector<PdrFilter::Matrix> Ps;
    filter.Smooth(&xs, &Ps);
    for (std::size_t k = 0; k < xs.size(); ++k) {
      TrajectoryPoint& pt = result.points[k];
      const double swing = pt.heading_rad - WrapPi(filter.epochs()[k].x_filt(Slot::kAzimuth) +
                                                   opt.mounting_offset_rad);
      pt.east_m = xs[k](Slot::kEast);
      pt.north_m = xs[k](Slot::kNorth);
      pt.heading_rad = WrapPi(xs[k](Slot::kAzimuth) + opt.mounting_offset_rad + swing);
      pt.sigma_east_m = std::sqrt(std::max(0.0, Ps[k](Slot::kEast, Slot::kEast)));
      pt.sigma_north_m = std::sqrt(std::max(0.0, Ps[k](Slot::kNorth, Slot::kNorth)));
      pt.cov_en_m2 = Ps[k](Slot::kEast, Slot::kNorth);
      pt.sigma_heading_rad = std::sqrt(std::max(0.0, Ps[k](Slot::kAzimuth, Slot::kAzimuth)));
      pt.gyro_bias_radps = xs[k](Slot::kGyroBias);
      pt.step_scale = xs[k](Slot::kStepScale);
      pt.compass_bias_rad = xs[k](Slot::kCompassBias);
    }
    sum.smoothed = true;
  }
  for (auto& pt : result.points) {
    const GeodeticPoint g = enu.ToGeodetic(Eigen::Vector3d(pt.east_m, pt.north_m, pt.up_m));
    pt.lat_deg = g.lat_deg;
    pt.lon_deg = g.lon_deg;
  }
  sum.duration_s = result.points.empty() ? 0.0 : result.points.back().t_s - result.points.front().t_s;
  sum.floor_changes = baro.changes();
  const auto& xf = filter.x();
  sum.final_gyro_bias_deg_s = RadToDeg(xf(Slot::kGyroBias));
  sum.final_step_scale = xf(Slot::kStepScale);
  sum.final_compass_bias_deg = RadToDeg(xf(Slot::kCompassBias));
  return result;
}

}  // namespace magmap
