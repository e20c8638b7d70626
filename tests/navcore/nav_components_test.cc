// Navigation components against synthetic truth: the step detector on known
// gaits, the motion-direction classifier, the step-length models, the
// attitude filter and the compass gate.
#include <cmath>
#include <random>

#include <gtest/gtest.h>

#include "magmap/navcore/attitude.h"
#include "magmap/navcore/compass_gate.h"
#include "magmap/navcore/motion_direction.h"
#include "magmap/navcore/step_detector.h"
#include "magmap/navcore/step_length.h"
#include "navcore/synthetic_walk.h"

namespace magmap {
namespace {

std::vector<StepEvent> DetectSteps(const SensorLog& log) {
  std::vector<double> t, a;
  for (const auto& s : log.acc_mps2) {
    t.push_back(s.t_s);
    a.push_back(s.v.norm());
  }
  return StepDetector::DetectAll(t, a);
}

// The target: step count within 1 % of the truth.
constexpr double kStepCountTolFrac = 0.01;

TEST(StepDetectorTest, CountsStepsAtWalkingPaces) {
  for (double hz : {1.4, 1.8, 2.2}) {
    for (double amp : {1.2, 2.5, 4.0}) {  // hand-held .. waist
      test::WalkConfig c;
      c.step_hz = hz;
      c.vertical_amp_mps2 = amp;
      c.ap_amp_mps2 = 0.6 * amp;
      c.seed = static_cast<unsigned>(hz * 10 + amp);
      test::WalkTruth truth;
      const SensorLog log =
          test::SimulateWalk({{0.0, 150}, {90.0, 50}, {-30.0, 100}}, c, &truth);
      const auto steps = DetectSteps(log);
      const double n_true = static_cast<double>(truth.step_t_s.size());
      EXPECT_NEAR(steps.size(), n_true, kStepCountTolFrac * n_true + 0.5)
          << hz << " Hz, amplitude " << amp;
      // Reported frequency close to the pace (steady walking).
      int near = 0;
      for (const auto& s : steps) near += std::abs(s.frequency_hz - hz) < 0.1 * hz;
      EXPECT_GT(near, 0.9 * steps.size());
    }
  }
}

TEST(StepDetectorTest, StepTimesMatchHeelStrikes) {
  test::WalkConfig c;
  test::WalkTruth truth;
  const SensorLog log = test::SimulateWalk({{0.0, 60}}, c, &truth);
  const auto steps = DetectSteps(log);
  // Each detected step lies within a few samples (100 Hz) of a heel strike;
  // the walk starts at a heel strike from rest, which the filter cannot see.
  int matched = 0;
  for (const auto& s : steps) {
    double best = 1e9;
    for (double t : truth.step_t_s) best = std::min(best, std::abs(s.t_s - t));
    matched += best < 0.06;
  }
  EXPECT_GE(matched, static_cast<int>(truth.step_t_s.size()) - 1);
  EXPECT_LE(steps.size(), truth.step_t_s.size());
}

TEST(StepDetectorTest, NoStepsWhileStandingOrTurningInPlace) {
  test::WalkConfig c;
  c.acc_noise_mps2 = 0.15;  // a restless hand
  test::WalkTruth truth;
  // Only pauses and turns: zero steps of walking.
  const SensorLog log = test::SimulateWalk(
      {{0.0, 0, MotionDirection::kForward, 1.0, 20.0}, {180.0, 0, MotionDirection::kForward, 2.0},
       {-90.0, 0, MotionDirection::kForward, 1.5, 10.0}},
      c, &truth);
  EXPECT_EQ(DetectSteps(log).size(), 0u);
}

TEST(StepDetectorTest, FidgetingBelowTheSwingThresholdIsNotAStep) {
  // Small 2 Hz wobbles of 0.4 m/s^2 (a phone turned in the hand).
  std::vector<double> t, a;
  for (int i = 0; i < 3000; ++i) {
    t.push_back(i * 0.01);
    a.push_back(kStandardGravity_mps2 + 0.4 * std::sin(2 * kPi * 2.0 * i * 0.01));
  }
  EXPECT_EQ(StepDetector::DetectAll(t, a).size(), 0u);
}

TEST(StepLengthTest, LinearAndWeinbergModels) {
  StepLengthModel lin;
  StepEvent e;
  e.frequency_hz = 1.8;
  EXPECT_NEAR(lin.Length(e), 0.30 + 0.25 * 1.8, 1e-12);
  StepLengthModel w;
  w.kind = StepLengthModelKind::kWeinberg;
  w.weinberg_k = 0.5;
  e.acc_max_mps2 = 3.0;
  e.acc_min_mps2 = -1.0;
  EXPECT_NEAR(w.Length(e), 0.5 * std::pow(4.0, 0.25), 1e-12);
  e.frequency_hz = 50.0;  // a glitch: clamped
  EXPECT_DOUBLE_EQ(lin.Length(e), lin.max_length_m);
  StepLengthModelKind k;
  EXPECT_TRUE(ParseStepLengthModel("weinberg", &k));
  EXPECT_FALSE(ParseStepLengthModel("magic", &k));
}

// Runs the classifier the way the navigator does: level-frame accelerations
// in the body's forward/left axes over a stride window ending at each step.
std::vector<MotionDirection> ClassifySteps(const SensorLog& log,
                                           const std::vector<StepEvent>& steps) {
  MotionDirectionClassifier cls;
  std::vector<MotionDirection> out;
  AttitudeEstimator att;
  std::vector<double> tt, vv, ff, ll;
  for (std::size_t i = 0; i < log.acc_mps2.size(); ++i) {
    const auto& a = log.acc_mps2[i];
    if (!att.initialized()) att.InitializeFromAccel(a.v);
    if (i > 0) att.Update(log.gyro_radps[i].v, a.v, a.t_s - log.acc_mps2[i - 1].t_s);
    const Eigen::Matrix3d R = att.R_lvl_body();
    const Eigen::Vector3d al = R * a.v;
    const double beta = AxisAzimuth(R, Eigen::Vector3d::UnitX(), -Eigen::Vector3d::UnitZ());
    tt.push_back(a.t_s);
    vv.push_back(al.z() - kStandardGravity_mps2);
    ff.push_back(al.x() * std::sin(beta) + al.y() * std::cos(beta));
    ll.push_back(-al.x() * std::cos(beta) + al.y() * std::sin(beta));
  }
  double prev = -1.0;
  for (const auto& s : steps) {
    const double win = std::min(1.5, std::max(0.6, 2.0 * (s.interval_s > 0 ? s.interval_s : 0.55)));
    std::vector<double> v, f, l;
    for (std::size_t i = 0; i < tt.size(); ++i)
      if (tt[i] >= s.t_s - win + 0.1 && tt[i] <= s.t_s + 0.1) {
        v.push_back(vv[i]);
        f.push_back(ff[i]);
        l.push_back(ll[i]);
      }
    out.push_back(cls.Classify(v, f, l));
    prev = s.t_s;
  }
  (void)prev;
  return out;
}

TEST(MotionDirectionTest, ClassifiesForwardBackwardAndSideSteps) {
  test::WalkConfig c;
  test::WalkTruth truth;
  const SensorLog log = test::SimulateWalk(
      {{0.0, 20}, {0.0, 12, MotionDirection::kBackward, 1.0, 1.0},
       {0.0, 12, MotionDirection::kLeft, 1.0, 1.0}, {0.0, 12, MotionDirection::kRight, 1.0, 1.0},
       {90.0, 20}, {90.0, 12, MotionDirection::kBackward, 1.0, 1.0}},
      c, &truth);
  const auto steps = DetectSteps(log);
  ASSERT_EQ(steps.size(), truth.step_t_s.size());
  const auto classes = ClassifySteps(log, steps);
  int correct = 0;
  for (std::size_t i = 0; i < classes.size(); ++i) correct += classes[i] == truth.step_dir[i];
  // The target: >= 90 % of the classes right.
  EXPECT_GE(correct, 0.9 * classes.size()) << correct << " of " << classes.size();
}

TEST(AttitudeTest, GyroIntegratesAndTiltConverges) {
  AttitudeOptions o;
  AttitudeEstimator att(o);
  // Device tilted 20 degrees about x, at rest, then rotated about the vertical.
  const Eigen::Matrix3d R_true =
      Eigen::AngleAxisd(DegToRad(20.0), Eigen::Vector3d::UnitX()).toRotationMatrix();
  const Eigen::Vector3d up_body = R_true.transpose() * Eigen::Vector3d::UnitZ();
  att.InitializeFromAccel(Eigen::Vector3d(0, 0, kStandardGravity_mps2));  // wrong start: level
  for (int i = 0; i < 2000; ++i)
    att.Update(Eigen::Vector3d::Zero(), up_body * kStandardGravity_mps2, 0.01);
  const Eigen::Vector3d up_est = att.R_lvl_body().transpose() * Eigen::Vector3d::UnitZ();
  EXPECT_LT(std::acos(std::min(1.0, up_est.dot(up_body))), DegToRad(0.5));
  // A 90-degree turn about the vertical (expressed in the body frame).
  const double yaw0 = AxisAzimuth(att.R_lvl_body(), Eigen::Vector3d::UnitY(), Eigen::Vector3d::UnitZ());
  for (int i = 0; i < 100; ++i)
    att.Update(up_body * (-DegToRad(90.0)), up_body * kStandardGravity_mps2, 0.01);
  const double yaw1 = AxisAzimuth(att.R_lvl_body(), Eigen::Vector3d::UnitY(), Eigen::Vector3d::UnitZ());
  EXPECT_NEAR(RadToDeg(WrapPi(yaw1 - yaw0)), 90.0, 0.5);  // clockwise: about -up
}

TEST(CompassGateTest, RejectsBadFieldSpreadAndChangeThenRecovers) {
  CompassGate gate;
  CompassWindowStats w;
  w.n = 20;
  w.expected_magnitude_uT = w.magnitude_uT = 48.0;
  w.expected_inclination_rad = w.inclination_rad = 1.09;
  EXPECT_EQ(gate.Decide(0.0, w, true), CompassDecision::kFuse);
  CompassWindowStats bad = w;
  bad.magnitude_uT = 60.0;  // 25 % too strong: steel nearby
  EXPECT_EQ(gate.Decide(1.0, bad, true), CompassDecision::kField);
  bad = w;
  bad.spread_rad = 0.2;
  EXPECT_EQ(gate.Decide(2.0, bad, true), CompassDecision::kSpread);
  bad = w;
  bad.offset_rad = 0.3;  // the compass moved 17 degrees against the gyro
  EXPECT_EQ(gate.Decide(3.0, bad, true), CompassDecision::kChange);
  // The compass settles at the new offset: rejected until recovery_s passes.
  CompassDecision d = CompassDecision::kNone;
  double t = 3.0;
  for (; t < 100.0 && !IsFused(d); t += 1.0) d = gate.Decide(t, bad, false);
  EXPECT_EQ(d, CompassDecision::kRecover);
  EXPECT_NEAR(t - 3.0, gate.options().recovery_s + 1.0, 1.01);
  // Accepted at the new offset from now on.
  EXPECT_EQ(gate.Decide(t + 1.0, bad, true), CompassDecision::kFuse);
}

}  // namespace
}  // namespace magmap
