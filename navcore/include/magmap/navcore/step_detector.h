// Step detection from the accelerometer.
//
// The norm of the specific force, minus gravity, is independent of how the
// device is carried; walking makes it oscillate once per step (a peak near
// each heel strike). The detector low-passes it (2nd-order Butterworth,
// cutoff ~3 Hz, Bilinear transform), then accepts a peak when
//   - it rises at least `min_peak_mps2` above gravity,
//   - the swing from the preceding valley is at least `min_swing_mps2`
//     (fidgeting and turning in place move the device less than a step),
//   - at least `min_interval_s` passed since the previous step (2.2 Hz
//     walking gives 0.45 s; 0.3 s leaves room for a brisk pace),
// and confirms it once the signal falls `hysteresis_mps2` below the peak.
// The thresholds adapt to the gait: a peak must also reach
// `adaptive_fraction` of the median swing of the recent steps, which keeps
// small secondary peaks (the second bump of the double-support phase) out.
//
// The last step of a walk (the walker stops, a short step onto the other
// foot) lifts |a| much less than the steps before it: after a slow
// backward or side-step stretch its peak can stay below 0.1 m/s^2 above
// gravity, while its rise from the previous step's valley is still half a
// normal swing. A candidate in the walk's rhythm, i.e. with ongoing
// steps (`rhythm_min_steps` recent intervals) and an interval within
// [`rhythm_min_frac`, `rhythm_max_frac`] of their median, therefore needs
// only `rhythm_min_peak_mps2` above gravity; the swing tests (absolute and
// adaptive) apply as always. Only one relaxed step may follow a step that
// passed the full test, so a relaxed step never vouches for the next one
// (fidgeting after a stop does not continue the walk), and standing still
// or fidgeting without a walk never meets the relaxed test at all. Such a
// weak step means the gait is changing, so the recent swings restart
// after it (the adaptive threshold of a brisk gait would reject the first
// steps of a slower one).
//
// Per step it reports the features the step-length model and the motion
// direction classifier use: step frequency, acceleration variance and
// peak-to-peak over the step.
#pragma once

#include <deque>
#include <vector>

namespace magmap {

struct StepDetectorOptions {
  double cutoff_hz = 3.0;
  // Slow side and backward steps (0.5 m/s, 0.35 m) swing |a| by only
  // ~1 m/s^2; the adaptive fraction below keeps double-support bumps out.
  double min_peak_mps2 = 0.45;     // above gravity
  double min_swing_mps2 = 0.6;     // valley to peak
  double hysteresis_mps2 = 0.15;
  double min_interval_s = 0.3;
  double max_interval_s = 1.5;     // longer: the walker stopped; frequency not from it
  double adaptive_fraction = 0.4;  // of the median recent swing
  // A candidate in the walk's rhythm (see above).
  int rhythm_min_steps = 3;            // recent intervals that make a rhythm
  double rhythm_min_frac = 0.75;       // of the median recent interval
  double rhythm_max_frac = 1.5;
  double rhythm_min_peak_mps2 = 0.0;   // |a| above gravity: a foot still lands
  double gravity_mps2 = 9.80665;
};

struct StepEvent {
  double t_s = 0.0;           // time of the peak (filtered signal, delay compensated)
  double interval_s = 0.0;    // since the previous step (0 for the first of a walk)
  double frequency_hz = 0.0;  // 1 / interval, or the recent median for a first step
  double acc_variance = 0.0;  // (m/s^2)^2 of |a| - g over the step window
  double peak_to_peak_mps2 = 0.0;
  double acc_max_mps2 = 0.0;  // of the filtered |a| - g over the step window
  double acc_min_mps2 = 0.0;
  bool first_of_walk = false;
};

class StepDetector {
 public:
  explicit StepDetector(const StepDetectorOptions& options = {});

  // Feeds one accelerometer sample (time, norm of the specific force).
  // Returns true and fills *step when a step is confirmed.
  bool Add(double t_s, double acc_norm_mps2, StepEvent* step);

  // All steps of a whole stream (convenience for offline use and tests).
  static std::vector<StepEvent> DetectAll(const std::vector<double>& t_s,
                                          const std::vector<double>& acc_norm_mps2,
                                          const StepDetectorOptions& options = {});

 private:
  void DesignFilter(double dt_s);
  double Filter(double x);

  StepDetectorOptions options_;
  // Biquad state and coefficients.
  bool designed_ = false;
  double b0_ = 1, b1_ = 0, b2_ = 0, a1_ = 0, a2_ = 0;
  double x1_ = 0, x2_ = 0, y1_ = 0, y2_ = 0;
  double group_delay_s_ = 0.0;
  int warmup_ = 0;
  double last_t_ = -1.0;
  double dt_estimate_ = 0.0;

  // Peak search state.
  double valley_ = 1e9;
  double peak_ = -1e9;
  double peak_t_ = 0.0;
  bool rising_ = false;
  double last_step_t_ = -1e9;
  // Window statistics since the last step (raw |a| - g).
  double win_sum_ = 0.0, win_sum2_ = 0.0;
  int win_n_ = 0;
  double win_max_ = -1e9, win_min_ = 1e9;
  bool last_relaxed_ = false;  // the last step passed the relaxed test only
  std::deque<double> recent_swings_;
  std::deque<double> recent_intervals_;
};

}  // namespace magmap
