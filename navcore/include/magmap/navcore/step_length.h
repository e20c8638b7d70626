// Step-length models.
//
// Linear (the classic pedestrian-navigation model; Ladetto, "On foot
// navigation: continuous step calibration using both complementary
// recursive prediction and adaptive Kalman filtering", ION GPS 2000):
//   L = a + b f + c var(|a|)        (m; f step frequency in Hz)
// with personal parameters a, b, c calibrated from GNSS; the navigation
// filter also carries a scale state s so that the length used is s L.
//
// Weinberg ("Using the ADXL202 in pedometer and personal navigation
// applications", Analog Devices AN-602, 2002):
//   L = K (a_max - a_min)^(1/4)
// over the step's filtered vertical (here: norm) acceleration.
#pragma once

#include <string>

#include "magmap/navcore/step_detector.h"

namespace magmap {

enum class StepLengthModelKind { kLinear, kWeinberg };

struct StepLengthModel {
  StepLengthModelKind kind = StepLengthModelKind::kLinear;
  // Linear model: typical adult values (L = 0.75 m at 1.8 Hz).
  double a_m = 0.30;
  double b_m_per_hz = 0.25;
  double c_m_per_var = 0.0;
  // Weinberg constant (m / (m/s^2)^(1/4)).
  double weinberg_k = 0.45;
  // Bounds that keep a misdetected step from moving the walker absurdly.
  double min_length_m = 0.2;
  double max_length_m = 1.6;
  // Backward and side steps are shorter than forward ones at the same
  // cadence (about 30-40 % shorter backward, about half sideways, in gait
  // studies; the simulator's walker takes 0.6 and 0.5); the model's length
  // is scaled by these for them. The demo walk (7 backward, 10 side steps
  // in 170 m), DR without the map, mean error 1.46 m at 1 / 1, 0.53 m at
  // 0.6 / 0.5 (each step spread over its duration, InterpolateBetweenSteps).
  double backward_factor = 0.6;
  double side_factor = 0.5;

  double Length(const StepEvent& step) const;
};

const char* StepLengthModelName(StepLengthModelKind k);  // "linear", "weinberg"
bool ParseStepLengthModel(const std::string& text, StepLengthModelKind* out);

}  // namespace magmap
