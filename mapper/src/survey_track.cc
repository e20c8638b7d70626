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
    const std::size_t k = static_cast<std::size_t>(it - t_s.begin());
    const double dt = t_s[k] - t_s[k - 1];
    const double u = dt > 0.0 ? (t - t_s[k - 1]) / dt : 0.0;
    return q_lvl_body[k - 1].slerp(u, q_lvl_body[k]);
  }
};

AttitudeTrack RunAttitude(const SensorLog& log, const AttitudeOptions& options) {
  AttitudeTrack out;
  out.t_s.reserve(log.gyro_radps.size());
  out.q_lvl_body.reserve(log.gyro_radps.size());
  // Gaps are not integrated over; the heading knots absorb the jump.
  LogAttitudeReplay att(log.acc_mps2, options);
  for (const Vec3Sample& g : log.gyro_radps) {
    att.Advance(g);
    out.t_s.push_back(g.t_s);
    out.q_lvl_body.push_back(att.estimator().q_lvl_body());
  }
  return out;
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
    if (track.gyro_bias_removed_radps.squaredNorm() > 0.0) {
      SensorLog corrected;
      corrected.acc_mps2 = log.acc_mps2;
      corrected.gyro_radps = log.gyro_radps;
      for (Vec3Sample& g : corrected.gyro_radps) g.v -= track.gyro_bias_removed_radps;
      att = RunAttitude(corrected, options.attitude);
    } else {
      att = RunAttitude(log, options.attitude);
    }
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
    Eigen::Vector3d fwd = options.forward_axis_body, fb = options.fallback_axis_body;
    if (!fwd.allFinite() || !fb.allFinite()) DefaultForwardAxes(log.axes, &fwd, &fb);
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
