// A survey track prepared for the map solve: the magnetometer samples of one
// log, averaged over short windows, each with its reference position, floor,
// the gyro-referenced attitude of the device and the noise of the mean;
// plus the direction-of-travel observations that fix the absolute heading.
//
// Two kinds of track:
//   body  - a hand-held or worn device: m_body = S R_body_enu F(p) + h.
//           The attitude R_lvl_body comes from the gyro with tilt from the
//           accelerometer (attitude.h); its yaw is the gyro's, so
//           R_enu_body = Rz(theta(t)) R_lvl_body, theta the heading
//           correction the solve estimates (offset + integrated bias).
//   world - field samples already in the world frame with positions (the
//           Aalto data set: the authors rotated them): m = F(p). No attitude.
//
// Windows. Consecutive samples are averaged while the position moves less
// than `window_max_move_m` and the window lasts less than `window_max_s`.
// The average is exact for the model: over a window, with theta and the cell
// fixed, mean(S R_i^T Rz^T F(p_i) + h) = S (mean R_i)^T Rz^T F(mean p) + h,
// because the bilinear F(p) is linear in p within a cell and the model is
// linear in R_i. So the window keeps the mean rotation matrix M (not
// re-orthonormalised) and the mean position. A sample that differs from
// its window's median (in the level frame) by more than `spike_threshold_uT`
// is dropped as a spike before averaging (an isolated glitch would
// otherwise contaminate every window it falls in).
//
// Direction of travel. Over windows of `heading_window_s` in which the
// reference moved at least `heading_min_speed_mps` * window and the level
// heading of the forward axis varied little (a straight stretch), the
// travel azimuth psi_travel and the mean level azimuth psi_lvl give
//   psi_travel = psi_lvl - theta(t) + mounting_offset   (+ noise)
// (a rotation by theta counter-clockwise lowers a clockwise azimuth).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "magmap/mapper/reference_trajectory.h"
#include "magmap/navcore/attitude.h"
#include "magmap/navcore/geodesy.h"
#include "magmap/navcore/sensor_log.h"

namespace magmap {

enum class MagFrame { kAuto, kBody, kWorld };
const char* MagFrameName(MagFrame f);  // "auto", "body", "world"
MagFrame ParseMagFrame(const std::string& text, const std::string& field);

// One window of averaged magnetometer samples.
struct TrackSample {
  double t_s = 0.0;                      // mean time
  Eigen::Vector2d p_en_m = Eigen::Vector2d::Zero();  // mean reference position
  double sigma_pos_m = 0.0;              // reference position sigma
  int floor = 0;
  Eigen::Vector3d mag_uT = Eigen::Vector3d::Zero();  // mean measurement (body or world frame)
  Eigen::Matrix3d R_lvl_body = Eigen::Matrix3d::Identity();  // mean attitude (body tracks)
  int count = 0;                         // raw samples averaged
};

// One direction-of-travel observation.
struct HeadingObservation {
  double t_s = 0.0;                 // window centre
  double travel_azimuth_rad = 0.0;  // from the reference positions
  double level_azimuth_rad = 0.0;   // forward axis in the gyro-yaw level frame
  double sigma_rad = 0.0;
};

struct TrackStats {
  std::size_t mag_samples = 0;       // in the log
  std::size_t used_samples = 0;      // averaged into windows
  std::size_t no_position = 0;       // no reference position at their time
  std::size_t spikes = 0;            // dropped by the window median test
  std::size_t not_on_floor = 0;      // no floor of the site for them
  double mag_noise_uT = NAN;         // per raw sample (estimated or given)
};

struct SurveyTrack {
  std::int64_t id = 0;  // the survey id in the site database (0: none)
  std::string name;
  MagFrame frame = MagFrame::kBody;
  ReferenceKind reference = ReferenceKind::kTrajectory;
  std::vector<TrackSample> samples;
  std::vector<HeadingObservation> headings;
  double t_begin_s = 0.0;  // first and last window time
  double t_end_s = 0.0;
  double mag_noise_uT = 0.5;  // per raw sample, 1 sigma per axis

  // The device (body tracks): mag_raw = S mag_true + h (calib/ convention).
  // The solver starts from these and estimates them when asked.
  Eigen::Matrix3d soft_iron = Eigen::Matrix3d::Identity();
  Eigen::Vector3d hard_iron_uT = Eigen::Vector3d::Zero();
  bool iron_known = false;  // from a device profile (or the log is calibrated)
  double mounting_offset_rad = 0.0;  // walking direction minus forward-axis azimuth
  // Gyro bias (body, rad/s) taken out before the attitude was computed: the
  // mean rate over the still intervals of the log (zero when it has none).
  // The heading knots then hold what remains of the vertical bias.
  Eigen::Vector3d gyro_bias_removed_radps = Eigen::Vector3d::Zero();
  std::size_t still_intervals = 0;
  TrackStats stats;
};

struct TrackOptions {
  MagFrame frame = MagFrame::kAuto;  // auto: world when the log has no gyro
  ReferenceKind reference = ReferenceKind::kAuto;
  ReferenceOptions reference_options;
  AttitudeOptions attitude;
  Eigen::Vector3d forward_axis_body = Eigen::Vector3d::Constant(NAN);  // NaN: from log.axes
  Eigen::Vector3d fallback_axis_body = Eigen::Vector3d::Constant(NAN);
  double mounting_offset_rad = 0.0;
  // Remove the gyro bias measured over the log's still intervals (calib/
  // DetectStillIntervals) before the attitude: a Mahony filter without an
  // integral term tilts by b / k_p under a horizontal bias b (0.2 deg for
  // 2 mrad/s at k_p = 0.5/s), and a 1-degree tilt error turns the vertical
  // field into ~0.7 uT of horizontal error, two degrees of deviation.
  bool remove_still_gyro_bias = true;
  // Smooth the attitude filter's tilt offline (survey_track.cc, SmoothTilt):
  // the up direction from the specific force averaged over a Hann window of
  // this half-width, rotated by the gyro, less the reference trajectory's
  // acceleration. 0: the filter's causal tilt.
  double tilt_half_window_s = 2.0;

  double window_max_s = 0.25;
  double window_max_move_m = 0.125;  // a quarter of a 0.5-m grid
  double spike_threshold_uT = 15.0;  // deviation from the window median
  double mag_noise_uT = NAN;         // NaN: estimated from successive differences
  double min_mag_noise_uT = 0.05;    // floor of the estimate (quantisation)

  double heading_window_s = 2.0;
  double heading_min_speed_mps = 0.4;
  double heading_max_spread_rad = 0.2;  // std of the level azimuth in the window
  double heading_sigma_rad = 0.07;      // per window: gait sway, device held off the path

  // Floors: the floor of a sample is the reference's when it has one, else
  // `floor` when set (the survey's floor), else from the barometer relative
  // to `start_floor` with the floor heights below.
  bool has_floor = false;
  int floor = 0;
  int start_floor = 0;
  std::vector<std::pair<int, double>> floor_heights_m;  // (index, height) of the site's floors
  // Only samples on these floors are kept (empty: all).
  std::vector<int> floors;
};

// Builds a track from a log. Throws InputError when the log has no
// magnetometer, no usable reference, or (body frame) no gyro/accelerometer.
SurveyTrack BuildSurveyTrack(const SensorLog& log, const TrackOptions& options,
                             const LocalEnu* enu);

// The per-axis noise of a magnetometer stream (uT) from successive
// differences: 1.4826 median |m_k+1 - m_k| / sqrt(2), the robust standard
// deviation of white noise (the field itself moves little in 1/50 s).
double EstimateMagNoise_uT(const std::vector<Vec3Sample>& mag);

}  // namespace magmap
