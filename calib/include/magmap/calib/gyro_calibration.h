// Gyroscope calibration: the bias from still intervals found in the log, and
// the scale factor of each axis the device was turned about (vertical) from
// full turns.
//
// Model: gyro = k .* omega_body + b + noise (k the per-axis scale factor,
// b the bias, rad/s). While the device rests, omega_body = 0 up to the earth
// rate (7.3e-5 rad/s, below phone gyro noise; ignored), so b is the mean
// gyro reading over still intervals. Still intervals are detected, not
// given: windows where the accelerometer, the gyro and the magnetometer vary
// little (standard deviation of each axis below a threshold) and the gyro
// mean is small, merged and kept when long enough.
//
// Scale: between two still intervals the device may have been turned about
// one axis. The bias-corrected gyro integrates to the vector v = int omega dt;
// when |v| >= 98 % of int |omega| dt the axis stayed put (a rotation about a
// fixed axis keeps that axis fixed in the body too), a = v / |v| and the
// gyro's angle is theta_g = |v|. The true angle about a is
// theta = 2 pi n + r . a, with r the rotation vector of the orientation
// change between the two rests measured by the accelerometer and the
// magnetometer (TRIAD: R_i^T R_{i+1} = Exp(theta a)), and n the integer that
// brings theta closest to theta_g. To first order the gyro sees
// theta_g = theta a^T K a = theta sum_i a_i^2 k_i (K = diag(k)), so every
// full turn (|theta| >= 1.5 pi) about any fixed axis, tilted or not, is one
// row of a least-squares problem for k. An axis is measured when a turn was
// made within ~25 deg of it (a_i^2 >= 0.8); the others stay 1. Without a
// magnetometer the user may give the number of full turns about the
// vertical (known turns): the gyro projected on the vertical (tracked from
// the accelerometer direction of the first rest, propagated with the gyro)
// integrates to theta_g for segments with >= 95 % of their rotation about
// the vertical, and k of the body axis closest to the vertical is
// sum theta_g / (2 pi n).
#pragma once

#include <array>
#include <cmath>
#include <cstddef>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "magmap/calib/mag_calibration.h"
#include "magmap/navcore/sensor_log.h"

namespace magmap {

struct StillDetectionOptions {
  double window_s = 0.5;               // analysis window
  double max_acc_std_mps2 = 0.06;      // per axis; phone accelerometer noise is ~0.01-0.03
  double max_gyro_std_radps = 0.01;    // per axis; phone gyro noise is ~0.002-0.005
  double min_duration_s = 1.0;         // shorter rests are not used
  // A steady turn has a constant gyro and accelerometer too; these tell it
  // from rest: the mean rate (larger than any MEMS gyro bias, ~0.02 rad/s)
  // and, when the log has a magnetometer, its spread (a turn at 0.05 rad/s
  // moves a 50 uT field by 1.2 uT in a 0.5-s window).
  double max_gyro_mean_radps = 0.1;
  double max_mag_std_uT = 0.8;
};

struct StillInterval {
  double t_begin_s = 0.0;
  double t_end_s = 0.0;
  Eigen::Vector3d gyro_mean_radps = Eigen::Vector3d::Zero();
  Eigen::Vector3d acc_mean_mps2 = Eigen::Vector3d::Zero();
  std::size_t gyro_samples = 0;
};

// Still intervals of a log (time order). Empty when the log has no
// accelerometer or no gyro.
std::vector<StillInterval> DetectStillIntervals(const SensorLog& log,
                                                const StillDetectionOptions& options = {});

struct GyroCalibration {
  Eigen::Vector3d bias_radps = Eigen::Vector3d::Zero();
  Eigen::Vector3d scale = Eigen::Vector3d::Ones();  // k per axis (1: not measured)
  std::array<bool, 3> scale_measured = {false, false, false};
  double temperature_C = NAN;  // mean during the still intervals, when the log has it
};

struct TurnSegment {
  double t_begin_s = 0.0;          // end of the still interval before
  double t_end_s = 0.0;            // start of the one after
  Eigen::Vector3d axis_body = Eigen::Vector3d::UnitZ();  // a (unit, body frame)
  int axis = 2;                    // body axis closest to a
  double gyro_angle_rad = 0.0;     // theta_g = |int omega dt| (about a, positive)
  double true_angle_rad = NAN;     // theta about a (NaN: no reference)
  bool fixed_axis = false;         // |int omega dt| >= 98 % of int |omega| dt
  double vertical_angle_rad = 0.0; // gyro about the vertical, counter-clockwise positive
  bool about_vertical = false;     // >= 95 % of the rotation was about the vertical
  bool used = false;
};

struct GyroCalibrationOptions {
  StillDetectionOptions still;
  // Total number of full turns in the log (counter-clockwise seen from above
  // positive) when known; 0: use the magnetometer between still intervals.
  int known_turns = 0;
  // Largest plausible |k - 1|: a larger value means a wrong turn count.
  double max_scale_error = 0.1;
};

struct GyroCalibrationSummary {
  bool ok = false;              // a bias was estimated
  std::string message;
  GyroCalibration calibration;
  std::vector<StillInterval> still;
  double still_time_s = 0.0;
  // Largest distance of one interval's mean from the bias (rad/s): bias
  // instability or motion the detector missed.
  double bias_spread_radps = 0.0;
  std::vector<TurnSegment> turns;
  bool scale_ok = false;        // a scale factor was measured
};

// Calibrates the gyro of a log. `mag` (may be null) corrects the
// magnetometer for the compass reference of the scale factor; without it and
// without known_turns no scale is measured. Never throws; no still interval
// gives ok = false and a message saying to rest the device.
GyroCalibrationSummary CalibrateGyro(const SensorLog& log,
                                     const GyroCalibrationOptions& options = {},
                                     const MagCalibration* mag = nullptr);

}  // namespace magmap
