// Step-length model calibration from a walk of known length or with GNSS.
//
// Models (navcore/step_length.h): linear L = a + b f (+ c var), Weinberg
// L = K (a_max - a_min)^(1/4). Steps come from navcore's StepDetector.
//   - Known distance D (one number for the whole walk): Weinberg
//     K = D / sum_k (a_max,k - a_min,k)^(1/4) is determined. The linear model
//     has two unknowns and one equation, so its shape is kept from the prior
//     (StepLengthModel defaults) and only its scale is fitted:
//     (a, b) = s (a0, b0), s = D / sum_k (a0 + b0 f_k); b_observed = false.
//   - GNSS: the walk is cut into windows of `gnss_window_s`; in each, the
//     distance between the interpolated GNSS positions at the window ends
//     (local ENU, navcore/geodesy.h) equals the sum of the window's step
//     lengths, sum_k L_k = d_w: linear in (a, b[, c]) and in K, solved by
//     least squares over the windows. Straight walking keeps the chord close
//     to the path; windows with poor fixes are left out.
#pragma once

#include <cmath>
#include <cstddef>
#include <string>
#include <vector>

#include "magmap/navcore/sensor_log.h"
#include "magmap/navcore/step_detector.h"
#include "magmap/navcore/step_length.h"

namespace magmap {

struct StepLengthCalibrationOptions {
  double distance_m = NAN;          // known walk length; NaN: use GNSS
  double gnss_window_s = 10.0;
  double max_gnss_accuracy_m = 10.0;  // fixes reporting worse are not used
  bool fit_variance_term = false;   // also fit c (needs varied paces)
  StepDetectorOptions detector;
};

// One equation of the GNSS fit: steps [first, end) covered distance_m.
struct DistanceWindow {
  std::size_t first_step = 0;
  std::size_t end_step = 0;
  double distance_m = 0.0;
};

struct StepLengthCalibrationSummary {
  bool ok = false;
  std::string message;
  std::string source;               // "distance" or "gnss"
  std::size_t steps = 0;
  std::size_t windows = 0;          // GNSS windows used
  double distance_m = NAN;          // known or GNSS-measured total
  StepLengthModel linear;           // kind kLinear
  bool slope_observed = false;      // b fitted (GNSS), not only scaled from the prior
  StepLengthModel weinberg;         // kind kWeinberg
  double linear_rms_m = NAN;        // RMS window residual (GNSS only)
  double weinberg_rms_m = NAN;
  double mean_frequency_hz = NAN;
};

// The fits on detected steps (see the header comment). Fewer than 10 steps
// give ok = false with a message.
StepLengthCalibrationSummary FitStepLengthToDistance(const std::vector<StepEvent>& steps,
                                                     double distance_m);
StepLengthCalibrationSummary FitStepLengthToWindows(const std::vector<StepEvent>& steps,
                                                    const std::vector<DistanceWindow>& windows,
                                                    bool fit_variance_term);

// Detects the steps of a log and fits with the known distance or, without
// one, with the log's GNSS. ok = false (with what to do) when the log has
// neither, or too few steps.
StepLengthCalibrationSummary CalibrateStepLength(const SensorLog& log,
                                                 const StepLengthCalibrationOptions& options);

}  // namespace magmap
