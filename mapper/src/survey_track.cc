// Preparing a survey track for the map solve (see survey_track.h).
#include "magmap/mapper/survey_track.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include <Eigen/Geometry>

#include "magmap/calib/gyro_calibration.h"
#include "magmap/navcore/errors.h"
#include "magmap/navcore/frames.h"

namespace magmap {
namespace {

double Median(std::vector<double> v) {
  if (v.empty()) return NAN;
  const std::size_t mid = v.size() / 2;
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(mid), v.end());
  return v[mid];
}

// Spherical interpolation of the orientations q at stamps t_s within
// [t_s[k], t_s[k + 1]].
Eigen::Quaterniond SlerpWithin(const std::vector<double>& t_s,
                               const std::vector<Eigen::Quaterniond>& q, std::size_t k,
                               double t) {
  const double dt = t_s[k + 1] - t_s[k];
  return q[k].slerp(dt > 0.0 ? (t - t_s[k]) / dt : 0.0, q[k + 1]);
}

// Gyro-referenced attitude at the gyro time stamps.
struct AttitudeTrack {
  std::vector<double> t_s;
  std::vector<Eigen::Quaterniond> q_lvl_body;

  // Spherical interpolation between the two surrounding attitudes; the end
  // values outside the stream.
  Eigen::Quaterniond At(double t) const {
    if (t <= t_s.front()) return q_lvl_body.front();
    if (t >= t_s.back()) return q_lvl_body.back();
    const auto it = std::upper_bound(t_s.begin(), t_s.end(), t);
    return SlerpWithin(t_s, q_lvl_body, static_cast<std::size_t>(it - t_s.begin()) - 1, t);
  }
};

AttitudeTrack RunAttitude(const std::vector<Vec3Sample>& acc, const std::vector<Vec3Sample>& gyro,
                          const AttitudeOptions& options) {
  AttitudeTrack out;
  out.t_s.reserve(gyro.size());
  out.q_lvl_body.reserve(gyro.size());
  // Gaps are not integrated over; the heading knots absorb the jump.
  LogAttitudeReplay att(acc, options);
  for (const Vec3Sample& g : gyro) {
    att.Advance(g);
    out.t_s.push_back(g.t_s);
    out.q_lvl_body.push_back(att.estimator().q_lvl_body());
  }
  return out;
}

// The tilt of a body track, smoothed offline (TrackOptions::
// tilt_half_window_s). The attitude filter is causal and first order: its
// tilt follows the low-frequency part of the walking accelerations (0.85
// deg RMS on the demo survey, correlated over ~3 s, where a 1-degree tilt
// error puts ~0.7 uT of the vertical field into the horizontal). Offline,
// at each epoch t_k the up direction is the mean specific force over a
// symmetric window, rotated into the level frame of t_k by the gyro alone,
// less the reference trajectory's own acceleration there:
//   m_k = sum_j w_j ( L_k Q_j f_j - Rz(theta_j)^T a_ref(t_j) ) / sum_j w_j,
//   L_k = R_lvl_body(t_k) Q_k^T,
// with Q_j the gyro-integrated orientation (body to an arbitrary frame), f_j
// the accelerometer's specific force, w_j a Hann window of half-width T,
// a_ref the second difference of the reference positions (ENU) and theta
// the heading offset of the level frame (R_enu_body = Rz(theta) R_lvl_body),
// a running circular mean of the forward axis' level azimuth minus the
// reference's direction of travel. Over whole strides the walking
// accelerations average out (the Hann window's sidelobes fall as f^-3,
// where the filter's response falls as f^-1); a gyro bias b turns the
// relative rotations by b (t_j - t_k), whose symmetric mean is zero; the
// turns' centripetal acceleration is in a_ref. The rotation taking m_k to
// the vertical then corrects R_lvl_body(t_k), interpolated between epochs.
// A sample enters a window only with a reference whose acceleration
// means something: a trajectory of sigma <= kTiltRefSigmaMax_m (the second
// difference divides a position error by 0.25 s^2: a trajectory or GNSS
// reference with metres of independent error would tilt it by degrees) or
// checkpoints (joined by the dead-reckoned shape: off by their sigma, but
// smooth; GNSS references are not used at all), a finite reading, and in the same gyro segment as t_k (no gyro gap
// between them). An epoch is corrected only when each half of its window
// holds at least kTiltMinHalfShare of its ideal weight (log ends, gaps),
// |m_k| is within kTiltMaxForceDev of g and the correction is below
// kTiltMaxCorrection; between corrected epochs the correction is
// interpolated, next to them held for at most a half window, elsewhere
// the filter's tilt stays.
constexpr double kTiltRefSigmaMax_m = 0.1;
constexpr double kTiltMinHalfShare = 0.8;
constexpr double kTiltMaxForceDev_mps2 = 1.0;
constexpr double kTiltMaxCorrection_rad = 5.0 * kPi / 180.0;
constexpr double kTiltGyroGap_s = 0.5;

void SmoothTilt(const std::vector<Vec3Sample>& acc, const std::vector<Vec3Sample>& gyro,
                const ReferenceTrajectory& ref, const Eigen::Vector3d& fwd,
                const Eigen::Vector3d& fb, double mounting_offset_rad, double half_window_s,
                AttitudeTrack* att) {
  if (att->t_s.size() < 2 || acc.size() < 2 || gyro.size() != att->t_s.size()) return;
  // GNSS fixes are independent metres: no acceleration from them.
  if (ref.kind() == ReferenceKind::kGnss) return;
  // Checkpoints are joined by the dead-reckoned shape: metres off in
  // position (their sigma) but smooth, its turns the walk's own.
  const bool smooth_shape = ref.kind() == ReferenceKind::kCheckpoints;
  // Gyro-only orientation at the gyro stamps (rate held over the interval)
  // and its segments: a gap of kTiltGyroGap_s or more starts a new one.
  std::vector<Eigen::Quaterniond> q(gyro.size());
  std::vector<int> segment(gyro.size(), 0);
  q[0].setIdentity();
  for (std::size_t i = 1; i < gyro.size(); ++i) {
    const double dt = gyro[i].t_s - gyro[i - 1].t_s;
    const bool gap = !(dt > 0.0 && dt < kTiltGyroGap_s) || !gyro[i - 1].v.allFinite();
    segment[i] = segment[i - 1] + (gap ? 1 : 0);
    const Eigen::Vector3d w = gap ? Eigen::Vector3d::Zero() : Eigen::Vector3d(gyro[i - 1].v * dt);
    const double a = w.norm();
    const Eigen::Quaterniond dq =
        a > 0.0 ? Eigen::Quaterniond(Eigen::AngleAxisd(a, w / a)) : Eigen::Quaterniond::Identity();
    q[i] = (q[i - 1] * dq).normalized();
  }
  // The gyro interval holding t: index k - 1 of [t_{k-1}, t_k], -1 outside
  // the stream or across a gap.
  const auto interval_of = [&](double t) -> std::ptrdiff_t {
    if (t < att->t_s.front() || t > att->t_s.back()) return -1;
    const auto it = std::upper_bound(att->t_s.begin(), att->t_s.end(), t);
    const std::size_t k = std::min<std::size_t>(static_cast<std::size_t>(it - att->t_s.begin()),
                                                att->t_s.size() - 1);
    if (k == 0 || segment[k] != segment[k - 1]) return -1;
    return static_cast<std::ptrdiff_t>(k - 1);
  };
  const auto q_at = [&](double t, std::ptrdiff_t i) {
    return SlerpWithin(att->t_s, q, static_cast<std::size_t>(i), t);
  };

  // Heading offset of the level frame against the reference, every 0.5 s
  // where the reference moves, then a running circular mean over +-15 s.
  const double t0 = att->t_s.front(), t1 = att->t_s.back();
  const double dt_theta = 0.5, theta_half_s = 15.0, d_ref = 0.5;
  std::vector<double> theta_t, theta_c, theta_s;
  for (double t = t0 + d_ref; t + d_ref <= t1; t += dt_theta) {
    const PositionEstimate a = ref.At(t - d_ref), b = ref.At(t + d_ref);
    if (!a.valid || !b.valid) continue;
    const Eigen::Vector2d d = b.p_en_m - a.p_en_m;
    if (d.norm() < 0.3 * 2.0 * d_ref) continue;
    const double psi_lvl = AxisAzimuth(att->At(t).toRotationMatrix(), fwd, fb);
    const double th = WrapPi(psi_lvl - AzimuthOf(d.x(), d.y()) + mounting_offset_rad);
    theta_t.push_back(t);
    theta_c.push_back(std::cos(th));
    theta_s.push_back(std::sin(th));
  }
  if (theta_t.empty()) return;  // no motion: the filter's tilt has no walking error to remove
  const auto theta_at = [&](double t) {
    const auto lo = std::lower_bound(theta_t.begin(), theta_t.end(), t - theta_half_s);
    const auto hi = std::upper_bound(theta_t.begin(), theta_t.end(), t + theta_half_s);
    double c = 0.0, s = 0.0;
    for (auto it = lo; it != hi; ++it) {
      const std::size_t i = static_cast<std::size_t>(it - theta_t.begin());
      c += theta_c[i];
      s += theta_s[i];
    }
    if (lo == hi) {  // none within the span: the nearest estimate
      const std::size_t n = static_cast<std::size_t>(lo - theta_t.begin());
      std::size_t i = std::min(n, theta_t.size() - 1);
      if (n > 0 && (n == theta_t.size() || t - theta_t[n - 1] < theta_t[n] - t)) i = n - 1;
      c = theta_c[i];
      s = theta_s[i];
    }
    return std::atan2(s, c);
  };

  // Per accelerometer sample: the specific force in the gyro frame, the
  // reference's acceleration in the level frame, its gyro segment, and
  // whether it may enter a window at all.
  std::vector<Eigen::Vector3d> f_g(acc.size()), a_lvl(acc.size());
  std::vector<int> acc_segment(acc.size(), -1);
  for (std::size_t j = 0; j < acc.size(); ++j) {
    const double t = acc[j].t_s;
    const std::ptrdiff_t i = interval_of(t);
    if (i < 0 || !acc[j].v.allFinite()) continue;
    // Centred where it can be; at the reference's ends one-sided (the
    // acceleration half a step earlier or later: a log that stops in a turn).
    PositionEstimate a = ref.At(t - d_ref), b = ref.At(t), c = ref.At(t + d_ref);
    if (b.valid && a.valid && !c.valid) {
      c = b;
      b = a;
      a = ref.At(t - 2.0 * d_ref);
    } else if (b.valid && !a.valid && c.valid) {
      a = b;
      b = c;
      c = ref.At(t + 2.0 * d_ref);
    }
    if (!a.valid || !b.valid || !c.valid || !(smooth_shape || std::max({a.sigma_m, b.sigma_m,
                                                                         c.sigma_m}) <=
                                                                    kTiltRefSigmaMax_m))
      continue;
    const Eigen::Vector2d a_en = (a.p_en_m - 2.0 * b.p_en_m + c.p_en_m) / (d_ref * d_ref);
    const double th = theta_at(t);
    // a_lvl = Rz(theta)^T a_enu
    a_lvl[j] << std::cos(th) * a_en.x() + std::sin(th) * a_en.y(),
        -std::sin(th) * a_en.x() + std::cos(th) * a_en.y(), 0.0;
    f_g[j] = q_at(t, i) * acc[j].v;
    acc_segment[j] = segment[static_cast<std::size_t>(i)];
  }
  // The ideal weight of a half window at the accelerometer's rate: the
  // Hann window's half integrates to T/2.
  std::vector<double> dts;
  for (std::size_t j = 1; j < acc.size(); ++j)
    if (acc[j].t_s > acc[j - 1].t_s) dts.push_back(acc[j].t_s - acc[j - 1].t_s);
  if (dts.empty()) return;
  const double dt_acc = Median(dts);
  const double w_need = kTiltMinHalfShare * 0.5 * half_window_s / dt_acc;

  // The correction (a rotation vector in the level frame) every 0.1 s; NaN
  // where the epoch keeps the filter's tilt.
  const double dt_corr = 0.1;
  std::vector<double> corr_t;
  std::vector<Eigen::Vector3d> corr;
  std::size_t j0 = 0;
  for (double t = t0; t <= t1; t += dt_corr) {
    corr_t.push_back(t);
    corr.push_back(Eigen::Vector3d::Constant(NAN));
    while (j0 < acc.size() && acc[j0].t_s < t - half_window_s) ++j0;
    const std::ptrdiff_t i = interval_of(t);
    if (i < 0) continue;
    const int seg = segment[static_cast<std::size_t>(i)];
    const Eigen::Matrix3d L = (att->At(t) * q_at(t, i).conjugate()).toRotationMatrix();
    Eigen::Vector3d m = Eigen::Vector3d::Zero();
    double w_before = 0.0, w_after = 0.0;
    for (std::size_t j = j0; j < acc.size() && acc[j].t_s <= t + half_window_s; ++j) {
      if (acc_segment[j] != seg) continue;  // across a gap, no precise reference, a bad sample
      const double u = (acc[j].t_s - t) / half_window_s;
      const double w = 0.5 * (1.0 + std::cos(kPi * u));
      m += w * (L * f_g[j] - a_lvl[j]);
      (u < 0.0 ? w_before : w_after) += w;
    }
    if (w_before < w_need || w_after < w_need) continue;
    m /= w_before + w_after;
    if (std::abs(m.norm() - kStandardGravity_mps2) > kTiltMaxForceDev_mps2) continue;
    const Eigen::Vector3d u = m.normalized();
    const Eigen::Vector3d axis = u.cross(Eigen::Vector3d::UnitZ());
    const double sn = axis.norm(), angle = std::atan2(sn, u.z());
    if (angle > kTiltMaxCorrection_rad) continue;
    corr.back() = sn > 1e-12 ? Eigen::Vector3d(axis / sn * angle) : Eigen::Vector3d::Zero();
  }
  // Applied between two corrected neighbouring epochs (interpolated);
  // elsewhere the nearest corrected epoch's, held for at most a half
  // window (the correction is correlated over seconds, and at a log's end
  // or a gap the filter's own tilt can be degrees off in a turn: the demo
  // survey cut at 180 s ends in one, 2.5-3.3 deg); beyond, the filter's.
  std::vector<std::size_t> valid;
  for (std::size_t e = 0; e < corr.size(); ++e)
    if (corr[e].allFinite()) valid.push_back(e);
  if (valid.empty()) return;
  std::size_t c = 0;
  for (std::size_t i = 0; i < att->t_s.size(); ++i) {
    const double t = att->t_s[i];
    while (c + 1 < corr_t.size() && corr_t[c + 1] <= t) ++c;
    Eigen::Vector3d v = Eigen::Vector3d::Zero();
    if (corr[c].allFinite() && c + 1 < corr_t.size() && corr[c + 1].allFinite()) {
      const double u = std::clamp((t - corr_t[c]) / (corr_t[c + 1] - corr_t[c]), 0.0, 1.0);
      v = (1.0 - u) * corr[c] + u * corr[c + 1];
    } else {
      const auto it = std::lower_bound(valid.begin(), valid.end(), c + 1);
      double best = std::numeric_limits<double>::infinity();
      if (it != valid.end() && corr_t[*it] - t < best) {
        best = corr_t[*it] - t;
        v = corr[*it];
      }
      if (it != valid.begin() && t - corr_t[*(it - 1)] < best) {
        best = t - corr_t[*(it - 1)];
        v = corr[*(it - 1)];
      }
      if (!(best <= half_window_s)) continue;
    }
    const double a = v.norm();
    if (a > 0.0)
      att->q_lvl_body[i] =
          (Eigen::Quaterniond(Eigen::AngleAxisd(a, v / a)) * att->q_lvl_body[i]).normalized();
  }
}

// Height (m) from pressure relative to p0 (ISA troposphere, the barometric
// formula h = 44330 (1 - (p/p0)^(1/5.255))).
double PressureHeight_m(double p_hPa, double p0_hPa) {
  return 44330.0 * (1.0 - std::pow(p_hPa / p0_hPa, 1.0 / 5.255));
}

// The floor of a sample: the reference's, the track's, or the barometer's.
class FloorAssigner {
 public:
  FloorAssigner(const SensorLog& log, const TrackOptions& o) : log_(log), o_(o) {
    use_baro_ = !o.has_floor && !log.pressure.empty() && o.floor_heights_m.size() > 1;
    if (use_baro_) {
      // Median of the first 2 s as the start pressure.
      std::vector<double> p;
      for (const PressureSample& s : log.pressure)
        if (s.t_s <= log.pressure.front().t_s + 2.0) p.push_back(s.pressure_hPa);
      p0_hPa_ = Median(p);
      start_height_m_ = 0.0;
      for (const auto& [index, h] : o.floor_heights_m)
        if (index == o.start_floor) start_height_m_ = h;
    }
  }
  int Floor(double t_s, const PositionEstimate& pos) {
    if (pos.has_floor) return pos.floor;
    if (o_.has_floor || !use_baro_) return o_.has_floor ? o_.floor : o_.start_floor;
    while (ip_ + 1 < log_.pressure.size() && log_.pressure[ip_ + 1].t_s <= t_s) ++ip_;
    const double h = start_height_m_ + PressureHeight_m(log_.pressure[ip_].pressure_hPa, p0_hPa_);
    int best = o_.start_floor;
    double best_d = std::numeric_limits<double>::infinity();
    for (const auto& [index, fh] : o_.floor_heights_m) {
      if (std::abs(h - fh) < best_d) {
        best_d = std::abs(h - fh);
        best = index;
      }
    }
    return best;
  }

 private:
  const SensorLog& log_;
  const TrackOptions& o_;
  bool use_baro_ = false;
  double p0_hPa_ = 1013.25;
  double start_height_m_ = 0.0;
  std::size_t ip_ = 0;
};

struct RawSample {
  double t_s;
  Eigen::Vector2d p;
  double sigma_m;
  int floor;
  Eigen::Vector3d m;
  Eigen::Matrix3d R;
};

// Averages one window into a TrackSample, dropping spikes first.
void CloseWindow(std::vector<RawSample>& win, double spike_uT, MagFrame frame,
                 SurveyTrack* track) {
  if (win.empty()) return;
  // The window median of the level-frame (or world-frame) vector.
  std::vector<Eigen::Vector3d> lvl(win.size());
  for (std::size_t i = 0; i < win.size(); ++i)
    lvl[i] = frame == MagFrame::kBody ? Eigen::Vector3d(win[i].R * win[i].m) : win[i].m;
  Eigen::Vector3d med;
  for (int a = 0; a < 3; ++a) {
    std::vector<double> c(win.size());
    for (std::size_t i = 0; i < win.size(); ++i) c[i] = lvl[i][a];
    med[a] = Median(c);
  }
  TrackSample s;
  s.R_lvl_body.setZero();
  double sigma = 0.0;
  for (std::size_t i = 0; i < win.size(); ++i) {
    // With fewer than 3 samples the median is no test (it is one of them).
    if (win.size() >= 3 && (lvl[i] - med).norm() > spike_uT) {
      ++track->stats.spikes;
      continue;
    }
    s.t_s += win[i].t_s;
    s.p_en_m += win[i].p;
    sigma += win[i].sigma_m;
    s.mag_uT += win[i].m;
    s.R_lvl_body += win[i].R;
    ++s.count;
  }
  if (s.count > 0) {
    const double n = s.count;
    s.t_s /= n;
    s.p_en_m /= n;
    s.sigma_pos_m = sigma / n;
    s.mag_uT /= n;
    s.R_lvl_body /= n;
    s.floor = win.front().floor;
    track->samples.push_back(s);
    track->stats.used_samples += static_cast<std::size_t>(s.count);
  }
  win.clear();
}

// Circular mean and spread (std of the deviations from it) of angles.
void CircularStats(const std::vector<double>& a, double* mean, double* spread) {
  double c = 0.0, s = 0.0;
  for (double x : a) {
    c += std::cos(x);
    s += std::sin(x);
  }
  *mean = std::atan2(s, c);
  double ss = 0.0;
  for (double x : a) ss += std::pow(WrapPi(x - *mean), 2);
  *spread = a.empty() ? NAN : std::sqrt(ss / static_cast<double>(a.size()));
}

}  // namespace

const char* MagFrameName(MagFrame f) {
  switch (f) {
    case MagFrame::kAuto: return "auto";
    case MagFrame::kBody: return "body";
    case MagFrame::kWorld: return "world";
  }
  return "auto";
}

MagFrame ParseMagFrame(const std::string& text, const std::string& field) {
  for (MagFrame f : {MagFrame::kAuto, MagFrame::kBody, MagFrame::kWorld})
    if (text == MagFrameName(f)) return f;
  throw InputError("", 0, field, "unknown frame '" + text + "' (expected auto, body or world)");
}

double EstimateMagNoise_uT(const std::vector<Vec3Sample>& mag) {
  std::vector<double> d;
  d.reserve(3 * mag.size());
  for (std::size_t k = 1; k < mag.size(); ++k) {
    // Only close samples: across a gap the field has moved.
    if (mag[k].t_s - mag[k - 1].t_s > 0.1) continue;
    for (int a = 0; a < 3; ++a) d.push_back(std::abs(mag[k].v[a] - mag[k - 1].v[a]));
  }
  if (d.empty()) return NAN;
  return 1.4826 * Median(d) / std::sqrt(2.0);
}

SurveyTrack BuildSurveyTrack(const SensorLog& log, const TrackOptions& options,
                             const LocalEnu* enu) {
  const std::string& src = log.source_path;
  if (log.mag_uT.empty()) throw InputError(src, 0, "mag", "the log has no magnetometer samples");
  SurveyTrack track;
  track.frame = options.frame == MagFrame::kAuto
                    ? (log.gyro_radps.empty() ? MagFrame::kWorld : MagFrame::kBody)
                    : options.frame;
  if (track.frame == MagFrame::kBody && (log.gyro_radps.size() < 2 || log.acc_mps2.empty()))
    throw InputError(src, 0, "gyro",
                     "a body-frame survey needs the gyroscope and the accelerometer "
                     "(use --frame world for field samples already in the world frame)");
  track.mounting_offset_rad = options.mounting_offset_rad;
  track.stats.mag_samples = log.mag_uT.size();

  ReferenceOptions ropt = options.reference_options;
  ropt.attitude = options.attitude;
  if (options.forward_axis_body.allFinite()) ropt.forward_axis_body = options.forward_axis_body;
  if (options.fallback_axis_body.allFinite()) ropt.fallback_axis_body = options.fallback_axis_body;
  const ReferenceTrajectory ref = BuildReferenceTrajectory(log, options.reference, enu, ropt);
  track.reference = ref.kind();

  const double noise = std::isfinite(options.mag_noise_uT) ? options.mag_noise_uT
                                                           : EstimateMagNoise_uT(log.mag_uT);
  track.mag_noise_uT = std::max(std::isfinite(noise) ? noise : 0.5, options.min_mag_noise_uT);
  track.stats.mag_noise_uT = track.mag_noise_uT;

  // The forward axis (and its fallback) in the body frame, for the tilt
  // smoothing's heading offset and the direction-of-travel observations.
  Eigen::Vector3d fwd = options.forward_axis_body, fb = options.fallback_axis_body;
  if (!fwd.allFinite() || !fb.allFinite()) DefaultForwardAxes(log.axes, &fwd, &fb);

  AttitudeTrack att;
  if (track.frame == MagFrame::kBody) {
    if (options.remove_still_gyro_bias) {
      const std::vector<StillInterval> still = DetectStillIntervals(log);
      Eigen::Vector3d sum = Eigen::Vector3d::Zero();
      std::size_t n = 0;
      for (const StillInterval& s : still) {
        sum += s.gyro_mean_radps * static_cast<double>(s.gyro_samples);
        n += s.gyro_samples;
      }
      track.still_intervals = still.size();
      if (n > 0) track.gyro_bias_removed_radps = sum / static_cast<double>(n);
    }
    // The gyro with the still intervals' bias out (a copy only then).
    std::vector<Vec3Sample> gyro_corrected;
    if (track.gyro_bias_removed_radps.squaredNorm() > 0.0) {
      gyro_corrected = log.gyro_radps;
      for (Vec3Sample& g : gyro_corrected) g.v -= track.gyro_bias_removed_radps;
    }
    const std::vector<Vec3Sample>& gyro = gyro_corrected.empty() ? log.gyro_radps : gyro_corrected;
    att = RunAttitude(log.acc_mps2, gyro, options.attitude);
    if (options.tilt_half_window_s > 0.0)
      SmoothTilt(log.acc_mps2, gyro, ref, fwd, fb, options.mounting_offset_rad,
                 options.tilt_half_window_s, &att);
  }

  FloorAssigner floors(log, options);
  std::vector<RawSample> win;
  win.reserve(64);
  for (const Vec3Sample& m : log.mag_uT) {
    if (!m.v.allFinite()) continue;
    const PositionEstimate pos = ref.At(m.t_s);
    if (!pos.valid) {
      ++track.stats.no_position;
      continue;
    }
    const int floor = floors.Floor(m.t_s, pos);
    if (!options.floors.empty() &&
        std::find(options.floors.begin(), options.floors.end(), floor) == options.floors.end()) {
      ++track.stats.not_on_floor;
      continue;
    }
    RawSample r{m.t_s, pos.p_en_m, pos.sigma_m, floor, m.v, Eigen::Matrix3d::Identity()};
    if (track.frame == MagFrame::kBody) r.R = att.At(m.t_s).toRotationMatrix();
    if (!win.empty() &&
        (r.floor != win.front().floor || r.t_s - win.front().t_s > options.window_max_s ||
         (r.p - win.front().p).norm() > options.window_max_move_m))
      CloseWindow(win, options.spike_threshold_uT, track.frame, &track);
    win.push_back(r);
  }
  CloseWindow(win, options.spike_threshold_uT, track.frame, &track);
  if (track.samples.empty())
    throw InputError(src, 0, "mag", "no magnetometer sample has a reference position");
  track.t_begin_s = track.samples.front().t_s;
  track.t_end_s = track.samples.back().t_s;

  // Direction of travel on straight stretches (body tracks only).
  if (track.frame == MagFrame::kBody) {
    const double w = options.heading_window_s;
    std::size_t ig = 0;
    for (double ta = track.t_begin_s; ta + w <= track.t_end_s; ta += w) {
      const double tb = ta + w;
      const PositionEstimate pa = ref.At(ta), pb = ref.At(tb), pm = ref.At(0.5 * (ta + tb));
      if (!pa.valid || !pb.valid || !pm.valid) continue;
      const Eigen::Vector2d d = pb.p_en_m - pa.p_en_m;
      const double dist = d.norm();
      if (dist < options.heading_min_speed_mps * w) continue;
      // Straight: the midpoint lies near the chord.
      const Eigen::Vector2d mid = pm.p_en_m - 0.5 * (pa.p_en_m + pb.p_en_m);
      if (mid.norm() > 0.1 * dist) continue;
      // The position error of the ends turns the chord: sigma_pos sqrt(2)/d.
      const double pos_sigma_rad =
          std::sqrt(pa.sigma_m * pa.sigma_m + pb.sigma_m * pb.sigma_m) / dist;
      std::vector<double> psi;
      while (ig < att.t_s.size() && att.t_s[ig] < ta) ++ig;
      for (std::size_t k = ig; k < att.t_s.size() && att.t_s[k] <= tb; ++k)
        psi.push_back(AxisAzimuth(att.q_lvl_body[k].toRotationMatrix(), fwd, fb));
      if (psi.size() < 5) continue;
      double mean = 0.0, spread = 0.0;
      CircularStats(psi, &mean, &spread);
      if (spread > options.heading_max_spread_rad) continue;
      HeadingObservation h;
      h.t_s = 0.5 * (ta + tb);
      h.travel_azimuth_rad = AzimuthOf(d.x(), d.y());
      h.level_azimuth_rad = mean;
      h.sigma_rad = std::sqrt(options.heading_sigma_rad * options.heading_sigma_rad +
                              pos_sigma_rad * pos_sigma_rad);
      track.headings.push_back(h);
    }
  }
  return track;
}

}  // namespace magmap
