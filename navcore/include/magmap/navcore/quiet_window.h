// The test both still detectors share: over a window of samples, is the
// device at rest? At rest the gyro reads its bias and noise only (norm a
// few mrad/s) and the accelerometer's norm stays at g (its standard
// deviation is the sensor's noise, 0.01-0.05 m/s^2); walking, fidgeting or
// turning raise one of them far beyond. So a window is quiet when the
// largest gyro norm stays under one threshold and the accelerometer
// norm's standard deviation under another. The navigator's zero-rate
// updates (navigator.cc) and the attitude filter's still blocks
// (attitude.h) each keep their own window and thresholds; a handful of
// samples (6 or fewer of either) cannot tell a still window.
#pragma once

#include <algorithm>
#include <cmath>

namespace magmap {

struct QuietWindow {
  double gyro_max_radps = 0.0;
  double acc_norm_sum = 0.0, acc_norm_sum2 = 0.0;
  int gyro_samples = 0, acc_samples = 0;

  void AddGyroNorm(double norm_radps) {
    gyro_max_radps = std::max(gyro_max_radps, norm_radps);
    ++gyro_samples;
  }
  void AddAccNorm(double norm_mps2) {
    acc_norm_sum += norm_mps2;
    acc_norm_sum2 += norm_mps2 * norm_mps2;
    ++acc_samples;
  }
  // Enough samples of both, the gyro under `gyro_max` and the
  // accelerometer norm's standard deviation under `acc_std_max`.
  bool Quiet(double gyro_max, double acc_std_max) const {
    if (gyro_samples <= 5 || acc_samples <= 5) return false;
    const double m = acc_norm_sum / acc_samples;
    const double sd = std::sqrt(std::max(0.0, acc_norm_sum2 / acc_samples - m * m));
    return gyro_max_radps < gyro_max && sd < acc_std_max;
  }
};

}  // namespace magmap
