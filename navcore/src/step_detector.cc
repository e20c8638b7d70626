#include "magmap/navcore/step_detector.h"

#include <algorithm>
#include <cmath>

#include "magmap/navcore/frames.h"

namespace magmap {
namespace {

double MedianOf(std::deque<double> v) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

}  // namespace

StepDetector::StepDetector(const StepDetectorOptions& options) : options_(options) {}

void StepDetector::DesignFilter(double dt_s) {
  // 2nd-order Butterworth low-pass by the bilinear transform with
  // pre-warping (e.g. Smith, "Introduction to Digital Filters", Ch. 8).
  const double fs = 1.0 / dt_s;
  const double fc = std::min(options_.cutoff_hz, 0.45 * fs);
  const double k = std::tan(kPi * fc / fs);
  const double q = 1.0 / std::sqrt(2.0);
  const double norm = 1.0 / (1.0 + k / q + k * k);
  b0_ = k * k * norm;
  b1_ = 2.0 * b0_;
  b2_ = b0_;
  a1_ = 2.0 * (k * k - 1.0) * norm;
  a2_ = (1.0 - k / q + k * k) * norm;
  // Group delay of a 2nd-order Butterworth at low frequency: sqrt(2)/(2 pi fc).
  group_delay_s_ = std::sqrt(2.0) / (2.0 * kPi * fc);
  designed_ = true;
}

double StepDetector::Filter(double x) {
  const double y = b0_ * x + b1_ * x1_ + b2_ * x2_ - a1_ * y1_ - a2_ * y2_;
  x2_ = x1_;
  x1_ = x;
  y2_ = y1_;
  y1_ = y;
  return y;
}

bool StepDetector::Add(double t_s, double acc_norm_mps2, StepEvent* step) {
  const double x = acc_norm_mps2 - options_.gravity_mps2;
  if (last_t_ >= 0.0) {
    const double dt = t_s - last_t_;
    if (dt > 0.0 && dt < 1.0) dt_estimate_ = dt_estimate_ == 0.0 ? dt : 0.98 * dt_estimate_ + 0.02 * dt;
  }
  last_t_ = t_s;
  if (!designed_) {
    if (dt_estimate_ == 0.0) {
      x1_ = x2_ = y1_ = y2_ = x;  // start the filter at rest on the first value
      return false;
    }
    DesignFilter(dt_estimate_);
  }
  const double y = Filter(x);
  if (++warmup_ < 10) return false;

  win_sum_ += x;
  win_sum2_ += x * x;
  ++win_n_;
  win_max_ = std::max(win_max_, y);
  win_min_ = std::min(win_min_, y);

  bool confirmed = false;
  if (!rising_) {
    valley_ = std::min(valley_, y);
    if (y > valley_ + options_.hysteresis_mps2) {
      rising_ = true;
      peak_ = y;
      peak_t_ = t_s;
    }
  } else {
    if (y > peak_) {
      peak_ = y;
      peak_t_ = t_s;
    } else if (y < peak_ - options_.hysteresis_mps2) {
      // A candidate peak is complete: test it.
      const double swing = peak_ - valley_;
      const double t_peak = peak_t_ - group_delay_s_;
      // After a stop the gait may restart softer: forget the old swings.
      if (t_peak - last_step_t_ > options_.max_interval_s) recent_swings_.clear();
      const double adaptive =
          recent_swings_.size() >= 3 ? options_.adaptive_fraction * MedianOf(recent_swings_) : 0.0;
      // In the walk's rhythm (the header explains why): the peak test relaxes.
      const double since = t_peak - last_step_t_;
      const double median_interval = MedianOf(recent_intervals_);
      const bool in_rhythm =
          !last_relaxed_ && static_cast<int>(recent_intervals_.size()) >= options_.rhythm_min_steps &&
          since >= options_.rhythm_min_frac * median_interval &&
          since <= options_.rhythm_max_frac * median_interval;
      const bool peak_ok = peak_ >= options_.min_peak_mps2;
      const bool relaxed_ok = in_rhythm && peak_ >= options_.rhythm_min_peak_mps2;
      if ((peak_ok || relaxed_ok) && swing >= options_.min_swing_mps2 && swing >= adaptive &&
          since >= options_.min_interval_s) {
        last_relaxed_ = !peak_ok;
        StepEvent e;
        e.t_s = t_peak;
        const double interval = t_peak - last_step_t_;
        if (interval <= options_.max_interval_s) {
          e.interval_s = interval;
          e.frequency_hz = 1.0 / interval;
          recent_intervals_.push_back(interval);
          if (recent_intervals_.size() > 8) recent_intervals_.pop_front();
        } else {
          e.first_of_walk = true;
          e.interval_s = 0.0;
          const double med = MedianOf(recent_intervals_);
          e.frequency_hz = med > 0.0 ? 1.0 / med : 1.8;  // a typical pace until known
        }
        const double mean = win_n_ > 0 ? win_sum_ / win_n_ : 0.0;
        e.acc_variance = win_n_ > 1 ? std::max(0.0, win_sum2_ / win_n_ - mean * mean) : 0.0;
        e.acc_max_mps2 = win_max_;
        e.acc_min_mps2 = win_min_;
        e.peak_to_peak_mps2 = win_max_ - win_min_;
        *step = e;
        confirmed = true;
        last_step_t_ = t_peak;
        // A step that passed only the relaxed test is far weaker than the
        // gait before it: the gait is changing (a stop, a slower mode), and
        // the swings of the old gait would reject the new one's first steps.
        if (last_relaxed_) recent_swings_.clear();
        recent_swings_.push_back(swing);
        if (recent_swings_.size() > 8) recent_swings_.pop_front();
        win_sum_ = win_sum2_ = 0.0;
        win_n_ = 0;
        win_max_ = -1e9;
        win_min_ = 1e9;
      }
      rising_ = false;
      valley_ = y;
    }
  }
  return confirmed;
}

std::vector<StepEvent> StepDetector::DetectAll(const std::vector<double>& t_s,
                                               const std::vector<double>& acc_norm_mps2,
                                               const StepDetectorOptions& options) {
  StepDetector d(options);
  std::vector<StepEvent> steps;
  StepEvent e;
  for (std::size_t i = 0; i < t_s.size() && i < acc_norm_mps2.size(); ++i)
    if (d.Add(t_s[i], acc_norm_mps2[i], &e)) steps.push_back(e);
  return steps;
}

}  // namespace magmap
