// Step-length calibration on a synthetic walk: a known distance (Weinberg
// constant, linear scale) and GNSS windows (linear a, b).
#include "magmap/calib/step_length_calibration.h"

#include <cmath>
#include <random>

#include <gtest/gtest.h>

#include "magmap/navcore/frames.h"
#include "magmap/navcore/geodesy.h"

namespace magmap {
namespace {

// A walk along north: steps with a pace that changes slowly between 1.5
// and 2.2 Hz; |acc| = g + A sin(2 pi phase) with A growing with the pace.
// True step length L = a + b f. GNSS fixes at 1 Hz from the true distance.
struct Walk {
  SensorLog log;
  double distance_m = 0.0;
  int steps = 0;
};

Walk MakeWalk(double a_m, double b_m_per_hz, double duration_s, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> n(0.0, 0.05);
  Walk w;
  const LocalEnu enu(46.52, 6.57, 0.0);
  const double dt = 0.01;
  double phase = 0.0, dist = 0.0, next_fix = 0.0;
  for (double t = 0.0; t < duration_s; t += dt) {
    const double f = 1.85 + 0.35 * std::sin(2.0 * kPi * t / 120.0);
    const double amp = 1.5 + 2.0 * (f - 1.5);
    const double length = a_m + b_m_per_hz * f;
    w.log.acc_mps2.push_back(
        {t, Eigen::Vector3d(0.0, 0.0, kStandardGravity_mps2 + amp * std::sin(2.0 * kPi * phase) + n(rng))});
    phase += f * dt;
    dist += length * f * dt;  // speed = L f
    if (t >= next_fix) {
      const GeodeticPoint p = enu.ToGeodetic(Eigen::Vector3d(0.0, dist, 0.0));
      GnssFix fix;
      fix.t_s = t;
      fix.lat_deg = p.lat_deg;
      fix.lon_deg = p.lon_deg;
      fix.h_accuracy_m = 3.0;
      w.log.gnss.push_back(fix);
      next_fix += 1.0;
    }
  }
  w.distance_m = dist;
  w.steps = static_cast<int>(phase);
  return w;
}

TEST(StepLengthCalibrationTest, GnssWindowsRecoverTheLinearModel) {
  const Walk w = MakeWalk(0.30, 0.25, 480.0, 1);
  StepLengthCalibrationOptions options;
  options.gnss_window_s = 20.0;
  const StepLengthCalibrationSummary s = CalibrateStepLength(w.log, options);
  ASSERT_TRUE(s.ok) << s.message;
  EXPECT_EQ(s.source, "gnss");
  EXPECT_TRUE(s.slope_observed);
  EXPECT_NEAR(static_cast<double>(s.steps), w.steps, 0.02 * w.steps);
  // Window ends cut steps: +-1 step in ~37 per window spreads a and b.
  constexpr double kInterceptTol_m = 0.08;
  constexpr double kSlopeTol_m_per_hz = 0.04;
  EXPECT_NEAR(s.linear.a_m, 0.30, kInterceptTol_m);
  EXPECT_NEAR(s.linear.b_m_per_hz, 0.25, kSlopeTol_m_per_hz);
  // Whatever a, b trade, the mean step length must be right (1 %).
  const double mean_true = 0.30 + 0.25 * s.mean_frequency_hz;
  EXPECT_NEAR(s.linear.a_m + s.linear.b_m_per_hz * s.mean_frequency_hz, mean_true,
              0.01 * mean_true);
}

TEST(StepLengthCalibrationTest, KnownDistanceCalibratesWeinbergAndTheLinearScale) {
  const Walk w = MakeWalk(0.30, 0.25, 120.0, 2);
  StepLengthCalibrationOptions options;
  options.distance_m = w.distance_m;
  const StepLengthCalibrationSummary s = CalibrateStepLength(w.log, options);
  ASSERT_TRUE(s.ok) << s.message;
  EXPECT_EQ(s.source, "distance");
  EXPECT_FALSE(s.slope_observed);
  // Predicting a second walk of the same walker with the calibrated models.
  const Walk w2 = MakeWalk(0.30, 0.25, 100.0, 3);
  std::vector<double> t, norm;
  for (const auto& a : w2.log.acc_mps2) {
    t.push_back(a.t_s);
    norm.push_back(a.v.norm());
  }
  double linear = 0.0, weinberg = 0.0;
  StepLengthModel wm = s.weinberg;
  wm.max_length_m = 10.0;
  for (const StepEvent& e : StepDetector::DetectAll(t, norm)) {
    linear += s.linear.Length(e);
    weinberg += wm.Length(e);
  }
  constexpr double kDistanceTol = 0.03;  // 3 % of the walk
  EXPECT_NEAR(linear, w2.distance_m, kDistanceTol * w2.distance_m);
  EXPECT_NEAR(weinberg, w2.distance_m, kDistanceTol * w2.distance_m);
}

TEST(StepLengthCalibrationTest, WithoutDistanceOrGnssSaysWhatToGive) {
  Walk w = MakeWalk(0.30, 0.25, 30.0, 4);
  w.log.gnss.clear();
  const StepLengthCalibrationSummary s = CalibrateStepLength(w.log, {});
  EXPECT_FALSE(s.ok);
  EXPECT_NE(s.message.find("--distance-m"), std::string::npos);
}

}  // namespace
}  // namespace magmap
