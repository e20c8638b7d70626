// 2-D (horizontal) compass calibration for units that are only turned about
// the vertical (a walk in circles, a vehicle, a waist unit): the classic
// compass-swing deviation model.
//
// Model (Archibald Smith's approximate coefficients, as in Bowditch, "The
// American Practical Navigator", the chapter on magnetic compass adjustment;
// Gebre-Egziabher, Elkaim, Powell and Parkinson 2006, "Calibration of
// strapdown magnetometers in magnetic field domain", J. Aerospace Eng. 19(2),
// relate the coefficients to hard and soft iron):
//   delta(psi_c) = A + B sin psi_c + C cos psi_c + D sin 2 psi_c + E cos 2 psi_c
// with psi_c the compass (measured magnetic) heading and delta the deviation
// psi_c - psi_m (psi_m the magnetic heading of the device). The corrected
// heading is psi_m = psi_c - delta(psi_c). B, C come from hard iron, D, E
// from soft iron; A from asymmetric soft iron and mounting.
//
// Reference: the gyro-integrated heading psi_g = psi_m - psi_0 with an
// unknown constant psi_0, so psi_c - psi_g = (A + psi_0) + B sin psi_c + ...
// is linear in (A + psi_0, B, C, D, E); A and psi_0 cannot be told apart
// without an absolute azimuth, so A is reported as 0 (by convention the
// deviation has zero mean over a full turn) and the constant is kept as
// `reference_offset_rad`. Headings are clockwise from north, radians.
#pragma once

#include <cmath>
#include <cstddef>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "magmap/navcore/sensor_log.h"

namespace magmap {

struct CompassDeviation {
  double a_rad = 0.0, b_rad = 0.0, c_rad = 0.0, d_rad = 0.0, e_rad = 0.0;

  // delta(psi_c) (rad) at a compass heading (rad).
  double Deviation(double compass_heading_rad) const;
  // The corrected heading psi_c - delta(psi_c), wrapped to (-pi, pi].
  double Correct(double compass_heading_rad) const;
};

struct CompassSwingSummary {
  bool ok = false;
  std::string message;
  CompassDeviation deviation;
  double reference_offset_rad = 0.0;  // A + psi_0: gyro reference offset (see above)
  double residual_rms_rad = NAN;      // of the fit, after outlier rejection
  double max_deviation_rad = NAN;     // max |delta| over a full turn
  int sectors_total = 12;             // 30-degree heading sectors
  int sectors_visited = 0;
  double heading_coverage_pct = 0.0;
  std::size_t samples = 0;
  std::size_t outliers = 0;           // samples rejected (|r| > 3 sigma)
};

// Fits the deviation model to paired headings (compass, gyro reference; rad,
// same length). Fewer than 20 samples, or fewer than 6 of the 12 sectors
// visited, give ok = false with the reason (the model needs headings all
// round). One pass of 3-sigma outlier rejection follows the first fit.
CompassSwingSummary FitCompassSwing(const std::vector<double>& compass_heading_rad,
                                    const std::vector<double>& gyro_heading_rad);

// The attitude R_world_body (rows: east, north, up seen in the body) from a
// specific-force sample (up, at rest) and a field sample (magnetic north
// from its horizontal part): TRIAD. All NaN when the specific force is zero
// or the field within ~0.1 % of the vertical.
Eigen::Matrix3d TriadAttitude(const Eigen::Vector3d& acc_body, const Eigen::Vector3d& mag_body);

// Tilt-compensated heading (rad, clockwise from magnetic north) of the body
// axis `forward_body` from a field and a specific-force sample (body frame,
// any units; the specific force at rest points up): the azimuth of the axis
// in TriadAttitude's frame. NaN when the field is parallel to the vertical.
double TiltCompensatedHeading(const Eigen::Vector3d& mag_body, const Eigen::Vector3d& acc_body,
                              const Eigen::Vector3d& forward_body);

// The body axis that points forward for heading purposes: +y (top edge) for
// Android phones, +x otherwise.
Eigen::Vector3d ForwardAxis(AxisConvention axes);

// Hard iron of a unit turned about the vertical only. The field samples
// projected on the plane normal to `up_body` (the mean specific force) lie
// on a circle whose centre is the horizontal hard iron (Kasa's algebraic
// circle fit, x^2 + y^2 = 2 a x + 2 b y + c, linear least squares). The
// vertical part is h . up = mean(m . up) - field_up_uT, with field_up_uT the
// up component of the earth's field (-F sin I; from the WMM); NaN leaves it
// at 0 (a flat turn cannot see it; harmless while the unit stays level).
// Returns false (h untouched) when the samples do not determine a circle.
bool FitHorizontalHardIron(const std::vector<Eigen::Vector3d>& mag_uT,
                           const Eigen::Vector3d& up_body, double field_up_uT,
                           Eigen::Vector3d* hard_iron_uT, double* circle_rms_uT);

struct CompassSwingOptions {
  // Gyro bias (rad/s, body) removed before integration (gyro_calibration.h).
  Eigen::Vector3d gyro_bias_radps = Eigen::Vector3d::Zero();
  // Hard iron removed from the magnetometer first (uT); zero: raw.
  Eigen::Vector3d hard_iron_uT = Eigen::Vector3d::Zero();
  // Accelerometer low-pass time constant for the vertical (s).
  double gravity_tau_s = 0.5;
};

// Builds both heading series from a log (the magnetometer's time base; gyro
// integrated about the accelerometer's vertical) and fits the model.
// Throws RuntimeError when the log lacks magnetometer, gyro or accelerometer.
CompassSwingSummary CalibrateCompassSwing(const SensorLog& log,
                                          const CompassSwingOptions& options = {});

}  // namespace magmap
