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
  // in 170 m; the "Map matching" bench), DR without the map, each step
  // spread over its duration (InterpolateBetweenSteps): mean error 1.46 m
  // at 1 / 1, 0.53 m at 0.6 / 0.5 (1.39 m as a staircase at 1 / 1).
  double backward_factor = 0.6;
  double side_factor = 0.5;
  // Stairs: a step taken while the barometer's height changes at
  // `stairs_min_vertical_speed_mps` or more (its least-squares slope over
  // the last 5 s; a stair climb is 0.2-0.4 m/s; on the IPIN logs' level
  // floors 1 % of the windows pass 0.15 m/s, 12-16 % over 2.5 s, which
  // shortened 8 % of Trial01's steps), within a walk (the previous step
  // at most steps.max_interval_s before: not the first step out of a
  // lift), is a stair step, whose horizontal length is its rise times the
  // stair's run per rise, at most the level model's length:
  //   L = clamp(k |v_up| dt_step, min_length_m, L_model).
  // The level model takes a stair step's cadence for a walking pace (0.65
  // m at 1.4 Hz for a 0.36 m tread): the campus tour's flights of 7 m came
  // out 12 m, 5 m off on every first floor. k: building codes' treads of
  // 0.28-0.32 m on risers of 0.15-0.19 m (the 2R + T = 0.63 m rule) give
  // 1.5-2.1; 1.75 is a 30-degree stair (the campus's are 27 degrees,
  // 1.94). 0: off.
  double stairs_run_per_rise = 1.75;
  double stairs_min_vertical_speed_mps = 0.15;
  // ... and that rises at least this much over the step (v_up dt): a riser
  // is 0.15-0.19 m, while a ramp or a steep street rises 0.04-0.12 m per
  // 0.7-m step at the same vertical speed and keeps the level length.
  double stairs_min_rise_m = 0.12;

  double Length(const StepEvent& step) const;
};

const char* StepLengthModelName(StepLengthModelKind k);  // "linear", "weinberg"
bool ParseStepLengthModel(const std::string& text, StepLengthModelKind* out);

}  // namespace magmap
