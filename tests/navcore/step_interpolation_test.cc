// InterpolateBetweenSteps (step_interpolation.h): the output stage that spreads each
// step's displacement over the step's duration. A trajectory built as the
// navigator holds it (moved at the step events only) against the walker's
// continuous motion.
#include <cmath>
#include <vector>

#include <gtest/gtest.h>

#include "magmap/navcore/step_interpolation.h"

namespace magmap {
namespace {

constexpr double kEpoch_s = 0.02;     // the navigator's output rate (50 Hz)
constexpr double kSpeed_mps = 1.3;
constexpr double kInterval_s = 0.55;  // 1.8 steps per second
constexpr double kDegPerMetre = 1.0 / 111320.0;

// A walk east at kSpeed_mps from t = 0 to `walk_end_s`, a stand until
// `stand_end_s`, then walking again until `end_s`; a step event (detected
// at the end of its step) every kInterval_s of walking. The navigator's
// points hold the position of the last step event; `truth_east_m` gets the
// walker's position at each epoch.
std::vector<TrajectoryPoint> StaircaseWalk(double walk_end_s, double stand_end_s, double end_s,
                                           std::vector<double>* truth_east_m) {
  std::vector<TrajectoryPoint> pts;
  double held_east_m = 0.0, walked_s = 0.0, next_step_s = kInterval_s;
  for (int i = 0; i * kEpoch_s <= end_s + 1e-9; ++i) {
    const double t = i * kEpoch_s;
    const bool walking = t <= walk_end_s + 1e-9 || t > stand_end_s + 1e-9;
    if (walking && i > 0) walked_s += kEpoch_s;
    TrajectoryPoint p;
    p.t_s = t;
    if (walked_s >= next_step_s - 1e-9) {
      held_east_m = kSpeed_mps * walked_s;
      p.step = true;
      p.step_length_m = kSpeed_mps * kInterval_s;
      next_step_s += kInterval_s;
    }
    p.east_m = held_east_m;
    p.lon_deg = held_east_m * kDegPerMetre;
    pts.push_back(p);
    truth_east_m->push_back(kSpeed_mps * walked_s);
  }
  return pts;
}

double MeanAbsError(const std::vector<TrajectoryPoint>& pts, const std::vector<double>& truth) {
  double s = 0.0;
  for (std::size_t i = 0; i < pts.size(); ++i) s += std::abs(pts[i].east_m - truth[i]);
  return s / static_cast<double>(pts.size());
}

TEST(StepInterpolationTest, FollowsAContinuousWalkBetweenTheSteps) {
  std::vector<double> truth;
  const double end_s = 54 * kInterval_s;  // the walk ends with a step
  std::vector<TrajectoryPoint> pts = StaircaseWalk(end_s, end_s, end_s, &truth);
  const double staircase_m = MeanAbsError(pts, truth);
  // The held position lags by half a step on average.
  EXPECT_NEAR(staircase_m, 0.5 * kSpeed_mps * kInterval_s, 0.05);
  InterpolateBetweenSteps(&pts);
  // Epoch-exact on a uniform gait (rounding of the 20-ms epochs aside);
  // the first step's own duration is the next interval.
  EXPECT_LT(MeanAbsError(pts, truth), 0.01);
  for (std::size_t i = 0; i < pts.size(); ++i) {
    ASSERT_NEAR(pts[i].east_m, truth[i], 0.03) << "t " << pts[i].t_s;
    ASSERT_NEAR(pts[i].lon_deg, pts[i].east_m * kDegPerMetre, 1e-12);  // lat/lon move alike
  }
}

TEST(StepInterpolationTest, KeepsTheStepEpochsAStandAndOtherJumps) {
  std::vector<double> truth;
  // 18 steps, 5 s standing, 18 steps.
  const double walk_end_s = 18 * kInterval_s, stand_end_s = walk_end_s + 5.0;
  std::vector<TrajectoryPoint> pts =
      StaircaseWalk(walk_end_s, stand_end_s, stand_end_s + 18 * kInterval_s, &truth);
  // A GNSS fix pulls the filter 2 m north in the middle of a step.
  std::size_t fix = 0;
  while (pts[fix].t_s < stand_end_s + 5.3 * kInterval_s) ++fix;
  ASSERT_FALSE(pts[fix].step);
  for (std::size_t i = fix; i < pts.size(); ++i) pts[i].north_m += 2.0;
  const std::vector<TrajectoryPoint> before = pts;
  InterpolateBetweenSteps(&pts);
  for (std::size_t i = 0; i < pts.size(); ++i) {
    if (pts[i].step) {
      EXPECT_EQ(pts[i].east_m, before[i].east_m) << "t " << pts[i].t_s;
    }
    // Standing: the epochs before the first step after the stand's last
    // interval hold the position of the stand.
    if (pts[i].t_s > walk_end_s && pts[i].t_s < stand_end_s - 1e-9) {
      EXPECT_EQ(pts[i].east_m, before[i].east_m) << "t " << pts[i].t_s;
    }
    EXPECT_EQ(pts[i].north_m, before[i].north_m);  // the fix's jump is the filter's, kept
  }
  // After the stand the first step's motion is spread over the next
  // interval, as the walker's is.
  for (std::size_t i = 0; i < pts.size(); ++i) {
    if (pts[i].t_s > stand_end_s) {
      ASSERT_NEAR(pts[i].east_m, truth[i], 0.03) << "t " << pts[i].t_s;
    }
  }
  EXPECT_LT(MeanAbsError(pts, truth), 0.01);
}

}  // namespace
}  // namespace magmap
