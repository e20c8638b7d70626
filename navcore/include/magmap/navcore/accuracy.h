// Accuracy metrics of a trajectory against ground truth.
//
// The estimate is interpolated linearly in time at each truth time inside
// its span; errors are horizontal distances in a common local ENU frame.
//   - horizontal error: mean, RMS, 50/75/95th percentiles (nearest rank),
//     max, and the error at the last truth point ("final");
//   - error at checkpoints (truth points marked as such, or all points of a
//     POSI set), and the IPIN competition score as the organisers' evaluator
//     computes it (evaluateCompetitor2023.m): per checkpoint the horizontal
//     error plus 15 m per floor of difference (the floor of the latest
//     estimate at or before the checkpoint), then the 75th percentile in
//     MATLAB quantile() style;
//   - distance: travelled distance of truth and estimate over the common
//     span (the estimate's step lengths when it has them, else polylines),
//     travelled-distance error % = (L_est - L_true) / L_true * 100;
//     final error as % of the truth distance;
//   - heading RMS against the truth heading (when the truth has one).
#pragma once

#include <string>
#include <vector>

#include "magmap/navcore/trajectory_io.h"

namespace magmap {

struct AccuracyReport {
  int n = 0;
  double mean_m = 0, rms_m = 0, p50_m = 0, p75_m = 0, p95_m = 0, max_m = 0, final_m = 0;
  int checkpoints = 0;
  double checkpoint_mean_m = 0, checkpoint_p75_m = 0, checkpoint_max_m = 0;
  int wrong_floors = 0;               // checkpoints on a wrong floor
  double ipin_score_m = 0;
  std::vector<double> checkpoint_errors_m;
  double truth_distance_m = 0, estimate_distance_m = 0;
  double distance_error_pct = 0;
  double final_error_pct_of_distance = 0;
  double mean_error_pct_of_distance = 0;
  int heading_n = 0;
  double heading_rms_deg = 0;
};

// Throws InputError when the two have no common frame (one only E/N and
// the other only lat/lon) or no overlap in time.
AccuracyReport EvaluateTrack(const Track& estimate, const Track& truth);

// Nearest-rank percentile (p in [0, 100]) of unsorted values; 0 if empty.
double Percentile(std::vector<double> v, double p);
// MATLAB-style quantile (p in [0, 100]): sorted sample k (1-based) at
// (k - 0.5) / n, linear in between, clamped at the ends; 0 if empty.
double MatlabQuantile(std::vector<double> v, double p);

}  // namespace magmap
