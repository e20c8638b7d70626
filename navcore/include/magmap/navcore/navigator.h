// Pedestrian dead reckoning over a whole sensor log: attitude, steps, step
// length, motion direction, heading fusion and the EKF, with GNSS,
// compass, barometer and (optionally) reference-point updates. Produces
// the trajectory with its covariance and a summary.
//
// Data flow per sample, in time order over all streams:
//   gyro  -> attitude (tilt from acc), vertical rate -> psi_gyro; filter
//            propagation is accumulated and applied at the next epoch
//   acc   -> step detector; level-frame accelerations for the motion
//            direction classifier
//   mag   -> device-calibrated, tilt-compensated compass azimuth of the
//            device's forward axis, declination (+ map deviation) added,
//            the online fit of the device's residual horizontal field
//            error (hard iron, tilt error) removed;
//            c = compass - psi_gyro collected for the compass gate
//   step  -> epoch: propagate, PropagateStep, compass window -> gate ->
//            update, record
//   GNSS  -> epoch: position update (receiver accuracy, chi^2 gate with
//            recovery), GNSS azimuth from positions >= min distance apart
//            on a straight stretch (sigma = sqrt(2) sigma_pos / distance)
//   baro  -> height (relative), floor changes
// Inputs are values; no file I/O here.
#pragma once

#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "magmap/navcore/attitude.h"
#include "magmap/navcore/compass_gate.h"
#include "magmap/navcore/field_reference.h"
#include "magmap/navcore/geodesy.h"
#include "magmap/navcore/geomag.h"
#include "magmap/navcore/motion_direction.h"
#include "magmap/navcore/pdr_ekf.h"
#include "magmap/navcore/sensor_log.h"
#include "magmap/navcore/step_detector.h"
#include "magmap/navcore/step_length.h"

namespace magmap {

struct NavigatorOptions {
  AttitudeOptions attitude;
  StepDetectorOptions steps;
  StepLengthModel step_length;
  MotionDirectionOptions motion;
  PdrNoise noise;
  CompassGateOptions compass_gate;

  // The device: its forward axis in body coordinates (the azimuth the
  // compass measures), a fallback for when that axis is vertical, and the
  // walking direction minus the forward axis azimuth (mounting offset).
  // NaN axes: chosen from the log's axis convention (Android: +y, fallback
  // -z; FLU/FRD: +x, fallback +z / -z).
  Eigen::Vector3d forward_axis_body = Eigen::Vector3d::Constant(NAN);
  Eigen::Vector3d fallback_axis_body = Eigen::Vector3d::Constant(NAN);
  double mounting_offset_rad = 0.0;
  // Device magnetometer calibration: mag = S^-1 (mag_raw - h).
  Eigen::Matrix3d mag_soft_iron = Eigen::Matrix3d::Identity();
  Eigen::Vector3d mag_hard_iron_uT = Eigen::Vector3d::Zero();
  // Whether S and h above are this device's calibration (a device profile):
  // the compass-bias state then starts at init_sigma_compass_bias_calibrated_rad.
  bool mag_calibration_known = false;
  // Gyro bias known from calibration (body frame, rad/s).
  Eigen::Vector3d gyro_bias_body_radps = Eigen::Vector3d::Zero();

  bool use_compass = true;
  bool use_gnss = true;
  double no_gnss_after_s = std::numeric_limits<double>::infinity();
  bool use_reference_points = false;  // after the first one
  bool smooth = false;                // RTS smoother over the recorded epochs
  double output_interval_s = 0.1;     // an epoch at least this often (turns in place)

  // Start: NaN -> from GNSS, else the first reference point.
  double start_lat_deg = NAN;
  double start_lon_deg = NAN;
  double start_azimuth_deg = NAN;     // NaN -> from the compass or GNSS
  int start_floor = 0;
  // Site origin of the ENU frame; NaN -> the start position.
  double origin_lat_deg = NAN;
  double origin_lon_deg = NAN;
  double origin_height_m = 0.0;

  // Geomagnetic reference: model and date (NaN -> the log's start time).
  const GeomagneticModel* model = nullptr;  // nullptr: declination 0, no field gate
  double decimal_year = NAN;
  const FieldReference* field_reference = nullptr;  // the site map, or nullptr

  // Online fit of the device's residual horizontal field error (hard iron
  // left by the calibration or drifted since, accelerometer tilt error)
  // from the field magnitude against the field's azimuth in the device
  // frame (field_fit.h, HorizontalFieldFit, a Kalman filter of the error
  // and the local magnitude offset as random walks): one measurement per
  // block of accepted compass windows (s), the drift of the error and of
  // the offset (uT/sqrt(s)), a block's noise (uT), the bound of the error
  // as a fraction of the horizontal field, and the gyro turn over the
  // attitude filter's settling time (attitude.gravity_tau_s + 1 /
  // tilt_gain_per_s) above which a magnetometer sample does not teach the
  // fit (a turn's centripetal acceleration tilts the level frame until it
  // settles); with field_fit_skip_standing, nor does one taken standing
  // (1.5 s or more after a step). Off by default: it takes 0.03 % off the
  // dr-loop closure (worst of seeds 1-3: 0.141 -> 0.111 %) but costs the
  // campus tour's mapped floor its heading (DR alone 1.47 -> 2.90 deg RMS;
  // with the map and matching 1.15 -> 2.22 deg, over the 2-deg target):
  // docs/navigation.md.
  bool field_fit = true;
  bool field_fit_skip_standing = false;
  double field_fit_block_s = 10.0;
  // The error's random walk: 0.015 uT/sqrt(s) is 0.9 uT in an hour, a
  // magnetometer offset drifting with the phone's temperature plus the
  // tilt error's drift (field_fit.h). What the compass needs of e at a
  // heading (e . u'(theta)) is what the magnitude on that leg cannot see
  // (e . u(theta)): it is learnt on the legs across it, and a fit that
  // forgets too slowly carries a drift of it from one such leg to the
  // next. dr-loop closure with the standing rule on, worst of seeds 1-3
  // (held-out 4-6 worst):
  // 0.01: 0.139 % (0.080 %); 0.015: 0.111 % (0.086 %); 0.02: 0.114 %
  // (0.094 %).
  double field_fit_drift_uT_sqrt_s = 0.015;
  double field_fit_offset_drift_uT_sqrt_s = 0.003;
  double field_fit_block_sigma_uT = 0.2;
  double field_fit_max_rel = 0.05;
  double field_fit_max_turn_rad = 0.1;

  // Measurement noise and gates.
  double compass_sigma_rad = 0.05;        // per window (~3 degrees)
  double compass_gate_chi2 = 9.0;         // 1 dof, 3 sigma
  double compass_epoch_standing_s = 1.0;  // compass window while standing
  double gnss_min_sigma_m = 1.5;
  // Reported accuracy * scale = the 1-sigma error per horizontal axis. A
  // phone's accuracy (Android Location.getAccuracy, and the IPIN logs'
  // GNSS lines) is the radius of 68 % confidence; for a circular Gaussian
  // with sigma per axis P(r <= k sigma) = 1 - exp(-k^2 / 2) = 0.68 gives
  // k = 1.51, so sigma = accuracy / 1.51. Taking the radius as the
  // per-axis sigma overstated the fixes' noise 1.5 times (residential-loop
  // RTS smoother, worst of seeds 1-3: 4.29 -> 3.46 m, before the field
  // fit became a Kalman filter; 3.97 m with it).
  double gnss_sigma_scale = 0.66;
  double gnss_max_accuracy_m = 50.0;      // fixes worse than this are ignored
  double gnss_gate_chi2 = 13.8;           // 2 dof, 99.9 %
  // Share of the fix's variance that is correlated in time (the filter's
  // Gauss-Markov GNSS error state, correlation time noise.gnss_error_tau_s);
  // the rest is white. An outage longer than gnss_decorrelate_after_s
  // restarts the correlated error.
  double gnss_correlated_var_frac = 0.8;
  double gnss_decorrelate_after_s = 10.0;
  int gnss_recover_after = 5;             // consecutive rejections -> fuse anyway
  // A jump in the fix stream: two fixes at most gnss_jump_max_gap_s apart
  // (and no outage between) whose displacement differs from the steps'
  // displacement by more than two independent fixes would (chi^2, 2 dof,
  // over both fixes' whole variance and the steps' variance). A multipath
  // or NLOS episode starts that way; a filter that has drifted off does not
  // (its rejections grow out of fused fixes). A jumping fix is never forced
  // in, and a rejected jump (or a rejection right after a jump the gate let
  // through) holds the forced recovery for gnss_jump_hold_s, so the
  // episode's fixes are not forced in after every gnss_recover_after
  // rejections; a fused fix ends the hold, and a jump that undoes the one
  // that began the last hold starts none (the end of an episode long
  // enough to have been forced in is followed; a jump the gate takes
  // clears that memory). In 30 s (about 40 m of walking) the DR drifts of order a
  // metre at most (1 degree of heading error: 0.7 m), against the 10-20 m
  // of such a jump. gnss_jump_max_gap_s 0 or gnss_jump_hold_s 0: no jump
  // test (the earlier rule).
  double gnss_jump_chi2 = 13.8;
  double gnss_jump_max_gap_s = 3.0;
  double gnss_jump_hold_s = 30.0;
  double gnss_azimuth_min_distance_m = 10.0;
  double gnss_azimuth_max_window_s = 20.0;
  double gnss_azimuth_max_turn_rad = 0.12;
  double gnss_azimuth_sigma_inflation = 2.0;  // GNSS errors are correlated in time
  // Doppler speed (-> step scale) and course (-> azimuth) of accepted fixes
  // while walking forward steadily.
  bool use_gnss_velocity = true;
  double gnss_velocity_min_speed_mps = 0.8;     // course is noise below
  double gnss_velocity_max_accuracy_m = 15.0;   // worse fixes: velocity not trusted either
  double gnss_velocity_max_turn_rad = 0.1;      // gyro turn over the last second
  double gnss_speed_sigma_mps = 0.15;           // Doppler noise + gait swing of the velocity
  double gnss_speed_rel_sigma = 0.04;           // step-to-step length variation
  double gnss_course_gait_sigma_rad = 0.1;      // lateral sway of the device's velocity
  double reference_sigma_m = 0.5;
  // Zero-rate updates of the gyro bias while the device is still.
  bool zero_rate_updates = true;
  double still_window_s = 1.0;
  double still_gyro_radps = 0.03;
  double still_acc_std_mps2 = 0.15;
  // Barometer: floor height and the hysteresis of a floor change.
  double floor_height_m = 4.0;
  double floor_hysteresis_frac = 0.1;  // while climbing; a level stretch settles the count (navigator.cc BaroFloor)

  // Initial uncertainties.
  double init_sigma_pos_m = 3.0;
  double init_sigma_azimuth_rad = 0.35;
  double init_sigma_gyro_bias_radps = 0.01;
  double init_sigma_step_scale = 0.15;
  // The compass bias: the device's residual heading error after its
  // calibration plus the declination model's error. Without a calibration
  // of this device's magnetometer it can be several degrees (8.6). With one
  // it is about the calibration's residual hard iron over the horizontal
  // field (0.2 uT / 21 uT: 0.5 degrees) plus WMM's declination error (0.3-0.5
  // degrees): 1 degree. The loose prior let the campus tour's compass-bias
  // state learn -4 degrees in the first 40 s of GNSS walking, from a tilt
  // error (the horizontal gyro bias not yet learnt, attitude.h) and the
  // GNSS azimuths, and carry it into building A: heading RMS 2.78 degrees
  // over the tour, 1.88 with the calibrated prior (the dr-loop,
  // residential and athletic runs within their noise).
  double init_sigma_compass_bias_rad = 0.15;
  double init_sigma_compass_bias_calibrated_rad = 0.017453292519943295;  // 1 degree
  // Without a calibration of this device's magnetometer, and while GNSS
  // fixes are fused (the last within compass_bias_turn_gnss_s), the compass
  // bias also walks with every turn: k^2 |turn| of variance at each step,
  // the turn the swing-free heading made since the last one
  // (PdrFilter::AddCompassBiasNoise; the hip swing does not count, else a
  // straight walk would count 0.2 rad a stride). The uncalibrated hard iron's
  // deviation depends on the heading, and a bias held to its time random
  // walk was learnt on one leg and carried, with a claimed 1-degree sigma,
  // into the next (residential loop without a profile: heading RMS 7.7
  // deg, mean error 11.9 m against the GNSS fixes' 4.3; docs/navigation.md).
  // Only with GNSS: its course and azimuth learn the bias again after the
  // turn; without (indoors, dead reckoning or the site map's corrected
  // compass) the compass is the absolute heading, and a bias free to walk
  // at every turn would leave it none (synthetic map-aided walk: heading
  // RMS 13 deg against 1.2).
  double compass_bias_turn_uncalibrated_rad_sqrt_rad = 0.17453292519943295;  // 10 deg/sqrt(rad)
  double compass_bias_turn_gnss_s = 10.0;
};

// One epoch of the output trajectory.
struct TrajectoryPoint {
  double t_s = 0.0;
  double lat_deg = 0.0, lon_deg = 0.0;
  double east_m = 0.0, north_m = 0.0, up_m = 0.0;
  double heading_rad = 0.0;           // walker's facing azimuth (swing removed)
  double sigma_east_m = 0.0, sigma_north_m = 0.0, cov_en_m2 = 0.0;
  double sigma_heading_rad = 0.0;
  bool gnss_mode = false;             // a GNSS fix fused within the last 3 s
  bool step = false;
  MotionDirection direction = MotionDirection::kForward;
  double step_length_m = 0.0;
  CompassDecision compass = CompassDecision::kNone;
  bool map_used = false;              // the compass used the site map here
  int floor = 0;
  double gyro_bias_radps = 0.0;
  double step_scale = 1.0;
  double compass_bias_rad = 0.0;
};

struct NavSummary {
  double duration_s = 0.0;
  double distance_m = 0.0;
  int steps = 0;
  int steps_backward = 0, steps_left = 0, steps_right = 0;
  // Provisional classes (a first step after a pause) the next step revised
  // (MotionDirectionClassifier::RevisedPrevious); the counts above are the
  // revised ones.
  int steps_revised = 0;
  int steps_stairs = 0;               // lengths from the barometer's rise (StepLengthModel)
  double time_dr_s = 0.0;             // time without a GNSS fix in the last 3 s
  int compass_fused = 0, compass_rejected = 0, compass_recovered = 0;
  int gnss_fused = 0, gnss_rejected = 0, gnss_azimuth_fused = 0;
  int gnss_jumps = 0;                 // holds started by a jump (NavigatorOptions::gnss_jump_hold_s)
  int gnss_speed_fused = 0, gnss_course_fused = 0;
  int zero_rate_updates = 0;
  int floor_changes = 0;
  double final_gyro_bias_deg_s = 0.0;
  double final_step_scale = 1.0;
  double final_compass_bias_deg = 0.0;
  // The compass-bias state's initial sigma: the calibrated magnetometer's
  // or the loose one (NavigatorOptions::mag_calibration_known).
  double compass_bias_prior_deg = 0.0;
  double origin_lat_deg = 0.0, origin_lon_deg = 0.0;
  double declination_deg = 0.0;
  std::string start_source;           // "gnss", "reference", "option", "local"
  bool smoothed = false;
};

struct NavResult {
  std::vector<TrajectoryPoint> points;
  NavSummary summary;
};

// Runs the navigator over a log. Throws InputError when the log cannot be
// navigated (no gyro or accelerometer, no start position).
NavResult Navigate(const SensorLog& log, const NavigatorOptions& options);

}  // namespace magmap
