// The test both still detectors share: over a window of samples, is the
// device at rest? At rest the gyro reads its bias and noise only (norm a
// few mrad/s) and the accelerometer's norm stays at g (its standard
// deviation is the sensor's noise, 0.01-0.05 m/s^2); walking, fidgeting or
// turning raise one of them far beyond. So a window is quiet when the
// largest gyro norm stays under one threshold and the accelerometer
// norm's standard deviation under another. The navigator's still windows
// (navigator.cc: its zero-rate updates and the gyro-bias seed before the
// start) and the attitude filter's still blocks (attitude.h) each keep
// their own window and thresholds; a handful of samples (5 or fewer of
// either: at least kMinSamples of each are needed) cannot tell a still
// window. (calib's DetectStillIntervals is a different test: over a
// recorded log, offline.)
#pragma once

#include <algorithm>
#include <cmath>

namespace magmap {

struct QuietWindow {
  static constexpr int kMinSamples = 6;  // of each sensor

  double gyro_max_radps = 0.0;
  double acc_norm_sum_mps2 = 0.0, acc_norm_sum2_mps4 = 0.0;
  int gyro_samples = 0, acc_samples = 0;

  void AddGyroNorm(double norm_radps) {
    gyro_max_radps = std::max(gyro_max_radps, norm_radps);
    ++gyro_samples;
  }
  void AddAccNorm(double norm_mps2) {
    acc_norm_sum_mps2 += norm_mps2;
    acc_norm_sum2_mps4 += norm_mps2 * norm_mps2;
    ++acc_samples;
  }
  bool Enough() const { return gyro_samples >= kMinSamples && acc_samples >= kMinSamples; }
  // Enough samples of both, the gyro under `gyro_max_radps_limit` and the
  // accelerometer norm's standard deviation under `acc_std_max_mps2`.
  bool Quiet(double gyro_max_radps_limit, double acc_std_max_mps2) const {
    if (!Enough()) return false;
    const double m = acc_norm_sum_mps2 / acc_samples;
    // The one-pass variance can cancel below 0 by rounding.
    const double sd = std::sqrt(std::max(0.0, acc_norm_sum2_mps4 / acc_samples - m * m));
    return gyro_max_radps < gyro_max_radps_limit && sd < acc_std_max_mps2;
  }
};

}  // namespace magmap
