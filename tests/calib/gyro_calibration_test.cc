// Gyro calibration: bias from detected still intervals, scale from full
// turns (magnetometer reference or known turn count), temperature.
#include "magmap/calib/gyro_calibration.h"

#include <cmath>

#include <Eigen/Geometry>
#include <gtest/gtest.h>

#include "calib/calib_synth.h"
#include "magmap/navcore/frames.h"

namespace magmap {
namespace {

std::vector<test::MotionSegment> TurnsMotion(double turns, double rate_radps) {
  return {{4.0, Eigen::Vector3d::Zero()},
          {turns * 2.0 * kPi / std::fabs(rate_radps), Eigen::Vector3d(0, 0, rate_radps)},
          {4.0, Eigen::Vector3d::Zero()}};
}

TEST(GyroCalibrationTest, BiasFromTheStillIntervalsOfADance) {
  const test::SynthDevice dev;
  const SensorLog log =
      test::SimulateLog(test::DanceMotion(20, 1), Eigen::Matrix3d::Identity(), dev, 100.0, 2);
  const GyroCalibrationSummary s = CalibrateGyro(log);
  ASSERT_TRUE(s.ok) << s.message;
  ASSERT_EQ(s.still.size(), 2u);  // the rests at the start and the end
  // ~5 s of rest at 100 Hz, noise 0.002 rad/s: standard error 1e-4.
  constexpr double kBiasTol_radps = 5e-4;
  EXPECT_LT((s.calibration.bias_radps - dev.gyro_bias_radps).norm(), kBiasTol_radps);
  EXPECT_GT(s.still_time_s, 4.0);
}

TEST(GyroCalibrationTest, AGapInTheGyroEndsAStillInterval) {
  // 20 s at rest with the gyro silent from 8 to 12 s: two intervals, not
  // one across the gap (the windows with no gyro sample are not still),
  // and a gap of 1e9 s is stepped over, not walked window by window.
  const test::SynthDevice dev;
  const SensorLog rest =
      test::SimulateLog({{20.0, Eigen::Vector3d::Zero()}}, Eigen::Matrix3d::Identity(), dev, 100.0, 4);
  SensorLog gap = rest;
  gap.gyro_radps.clear();
  for (const Vec3Sample& g : rest.gyro_radps)
    if (g.t_s < 8.0 || g.t_s > 12.0) gap.gyro_radps.push_back(g);
  const std::vector<StillInterval> whole = DetectStillIntervals(rest);
  ASSERT_EQ(whole.size(), 1u);
  const std::vector<StillInterval> parts = DetectStillIntervals(gap);
  ASSERT_EQ(parts.size(), 2u);
  EXPECT_LE(parts[0].t_end_s, 8.5);
  EXPECT_GE(parts[1].t_begin_s, 11.5);
  SensorLog far = rest;
  for (Vec3Sample& g : far.gyro_radps)
    if (g.t_s > 12.0) g.t_s += 1e9;
  for (Vec3Sample& a : far.acc_mps2)
    if (a.t_s > 12.0) a.t_s += 1e9;
  EXPECT_EQ(DetectStillIntervals(far).size(), 2u);
}

TEST(GyroCalibrationTest, ASteadyTurnIsNotMistakenForRest) {
  const test::SynthDevice dev;
  const std::vector<test::MotionSegment> motion = {{20.0, Eigen::Vector3d(0, 0, 0.5)}};
  const SensorLog log = test::SimulateLog(motion, Eigen::Matrix3d::Identity(), dev, 100.0, 3);
  const GyroCalibrationSummary s = CalibrateGyro(log);
  EXPECT_FALSE(s.ok);
  EXPECT_NE(s.message.find("put the device down"), std::string::npos) << s.message;
}

TEST(GyroCalibrationTest, ScaleFromFullTurnsWithTheCompass) {
  test::SynthDevice dev;
  dev.gyro_scale = Eigen::Vector3d(1.0, 1.0, 1.02);
  const SensorLog log =
      test::SimulateLog(TurnsMotion(3.0, 1.0), Eigen::Matrix3d::Identity(), dev, 100.0, 4);
  const GyroCalibrationSummary s = CalibrateGyro(log, {}, &dev.distortion);
  ASSERT_TRUE(s.scale_ok) << s.message;
  EXPECT_TRUE(s.calibration.scale_measured[2]);
  EXPECT_FALSE(s.calibration.scale_measured[0]);
  // 3 turns, compass noise ~1 deg at each end: 2 deg / 1080 deg = 0.2 %.
  constexpr double kScaleTol = 0.003;
  EXPECT_NEAR(s.calibration.scale.z(), 1.02, kScaleTol);
  ASSERT_EQ(s.turns.size(), 1u);
  EXPECT_NEAR(s.turns[0].true_angle_rad, 6.0 * kPi, DegToRad(3.0));
}

TEST(GyroCalibrationTest, ScaleOfEveryAxisFromTumblesAndTiltedTurns) {
  // Full turns about each body axis from a tilted start: the x and y turns
  // are tumbles (axis horizontal), the z turn is about an axis 30 deg off
  // the vertical. Each is a turn about a fixed axis, so each measures its
  // axis' scale; the vertical projection alone would see none of them.
  test::SynthDevice dev;
  dev.gyro_scale = Eigen::Vector3d(0.98, 1.015, 1.02);
  const double rate = 1.2;
  const double turn_s = 2.0 * 2.0 * kPi / rate;  // two full turns
  const std::vector<test::MotionSegment> motion = {{4.0, Eigen::Vector3d::Zero()},
                                                   {turn_s, Eigen::Vector3d(rate, 0, 0)},
                                                   {4.0, Eigen::Vector3d::Zero()},
                                                   {turn_s, Eigen::Vector3d(0, -rate, 0)},
                                                   {4.0, Eigen::Vector3d::Zero()},
                                                   {turn_s, Eigen::Vector3d(0, 0, rate)},
                                                   {4.0, Eigen::Vector3d::Zero()}};
  const Eigen::Matrix3d tilted = Eigen::AngleAxisd(DegToRad(30.0), Eigen::Vector3d::UnitX())
                                     .toRotationMatrix();
  const SensorLog log = test::SimulateLog(motion, tilted, dev, 100.0, 8);
  const GyroCalibrationSummary s = CalibrateGyro(log, {}, &dev.distortion);
  ASSERT_TRUE(s.scale_ok) << s.message;
  ASSERT_EQ(s.turns.size(), 3u);
  // 2 turns, orientation error ~1 deg at each rest: 2 deg / 720 deg = 0.3 %.
  constexpr double kScaleTol = 0.004;
  for (int axis = 0; axis < 3; ++axis) {
    EXPECT_TRUE(s.calibration.scale_measured[axis]) << axis;
    EXPECT_NEAR(s.calibration.scale(axis), dev.gyro_scale(axis), kScaleTol) << axis;
    EXPECT_TRUE(s.turns[axis].fixed_axis);
    EXPECT_NEAR(s.turns[axis].true_angle_rad, 4.0 * kPi, DegToRad(3.0));
  }
}

TEST(GyroCalibrationTest, ScaleFromAKnownTurnCount) {
  test::SynthDevice dev;
  dev.gyro_scale = Eigen::Vector3d(1.0, 1.0, 0.985);
  const SensorLog log =
      test::SimulateLog(TurnsMotion(2.0, -0.8), Eigen::Matrix3d::Identity(), dev, 100.0, 5);
  GyroCalibrationOptions options;
  options.known_turns = -2;  // clockwise seen from above
  const GyroCalibrationSummary s = CalibrateGyro(log, options, nullptr);
  ASSERT_TRUE(s.scale_ok) << s.message;
  constexpr double kScaleTol = 0.003;  // one simulated sample of rotation at each end
  EXPECT_NEAR(s.calibration.scale.z(), 0.985, kScaleTol);
}

TEST(GyroCalibrationTest, NotesTheTemperatureWhenTheLogHasOne) {
  const test::SynthDevice dev;
  SensorLog log =
      test::SimulateLog(test::DanceMotion(5, 6), Eigen::Matrix3d::Identity(), dev, 100.0, 7);
  for (double t = 0.0; t < log.Duration_s(); t += 0.5) log.pressure.push_back({t, 960.0, 23.5});
  const GyroCalibrationSummary s = CalibrateGyro(log);
  ASSERT_TRUE(s.ok);
  EXPECT_DOUBLE_EQ(s.calibration.temperature_C, 23.5);
  SensorLog no_temp = log;
  no_temp.pressure.clear();
  EXPECT_TRUE(std::isnan(CalibrateGyro(no_temp).calibration.temperature_C));
}

}  // namespace
}  // namespace magmap
