// Navigation components against synthetic truth: the step detector on known
// gaits, the motion-direction classifier, the step-length models, the
// attitude filter and the compass gate.
#include <cmath>
#include <map>
#include <random>

#include <gtest/gtest.h>

#include "magmap/navcore/attitude.h"
#include "magmap/navcore/compass_gate.h"
#include "magmap/navcore/motion_direction.h"
#include "magmap/navcore/quiet_window.h"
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

// |a| - g of a slow walk (backward or side steps: ~1 m/s^2 each way at
// 1.45 Hz) of `steps` steps whose last one is weak: a foot set down to stop
// lifts |a| only `last_peak_mps2` above gravity after a normal valley, and
// |a| settles with a dip as weak as that peak. Before that dip come
// `weak_after` cycles with weak peaks and normal valleys; then standing
// with white noise. Step k's
// peak is at (k + 0.25) / f.
struct SlowWalk {
  std::vector<double> t, a;
  std::vector<double> step_t_s;
};
SlowWalk SlowWalkEndingWeakly(int steps, double last_peak_mps2, int weak_after, double stand_s,
                              double noise_mps2, unsigned seed) {
  constexpr double kRate_hz = 100.0, kStep_hz = 1.45, kAmp_mps2 = 1.0;
  std::mt19937 rng(seed);
  std::normal_distribution<double> noise(0.0, noise_mps2);
  SlowWalk w;
  const double walk_s = (steps + weak_after) / kStep_hz;
  for (int i = 0; i < static_cast<int>((walk_s + stand_s) * kRate_hz); ++i) {
    const double t = i / kRate_hz;
    const int cycle = static_cast<int>(t * kStep_hz);
    double x = 0.0;
    if (t < walk_s) {
      const double s = std::sin(2.0 * kPi * kStep_hz * t);
      // Positive half: the step's peak; negative half: the valley before the next.
      const bool weak = cycle >= steps - 1;
      x = s > 0.0 ? (weak ? last_peak_mps2 : kAmp_mps2) * s : kAmp_mps2 * s;
      // The walker comes to rest: the last valley is as weak as the peak.
      if (cycle == steps + weak_after - 1 && s < 0.0) x = last_peak_mps2 * s;
    }
    w.t.push_back(t);
    w.a.push_back(kStandardGravity_mps2 + x + noise(rng));
  }
  for (int k = 0; k < steps; ++k) w.step_t_s.push_back((k + 0.25) / kStep_hz);
  return w;
}

// The filter's delay compensation leaves a few samples of timing error.
constexpr double kStepTimeTol_s = 0.08;

TEST(StepDetectorTest, FindsTheWeakLastStepOfASlowWalk) {
  // The last step peaks only 0.1 m/s^2 above gravity (the simulator's
  // backward stretches end like this), far below min_peak_mps2.
  const SlowWalk w = SlowWalkEndingWeakly(10, 0.1, 0, 20.0, 0.02, 3);
  const auto steps = StepDetector::DetectAll(w.t, w.a);
  ASSERT_EQ(steps.size(), w.step_t_s.size());
  // The first step of a walk from rest shows no valley before it; from
  // the second on, each detection lies at its heel strike.
  for (std::size_t k = 1; k < steps.size(); ++k)
    EXPECT_NEAR(steps[k].t_s, w.step_t_s[k], kStepTimeTol_s) << "step " << k;
  // Without the rhythm test the peak threshold alone misses it.
  StepDetectorOptions no_rhythm;
  no_rhythm.rhythm_min_steps = 1000;
  EXPECT_EQ(StepDetector::DetectAll(w.t, w.a, no_rhythm).size(), w.step_t_s.size() - 1);
}

TEST(StepDetectorTest, OnlyOneWeakStepContinuesAWalk) {
  // After the weak last step the device keeps bobbing in the walk's rhythm
  // (peaks 0.1 m/s^2, valleys 1 m/s^2): fidgeting, not a walk. Only the
  // first weak cycle is taken as the last step.
  const SlowWalk w = SlowWalkEndingWeakly(10, 0.1, 5, 5.0, 0.02, 4);
  EXPECT_EQ(StepDetector::DetectAll(w.t, w.a).size(), w.step_t_s.size());
}

TEST(StepDetectorTest, NoStepsWhileStandingRestlesslyAfterASlowWalk) {
  // A restless hand after the walk (as NoStepsWhileStandingOrTurningInPlace):
  // the relaxed test of the last step must not turn noise into steps.
  const SlowWalk w = SlowWalkEndingWeakly(10, 0.1, 0, 30.0, 0.15, 5);
  const auto steps = StepDetector::DetectAll(w.t, w.a);
  EXPECT_EQ(steps.size(), w.step_t_s.size());
  for (const auto& s : steps) EXPECT_LT(s.t_s, w.step_t_s.back() + kStepTimeTol_s);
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

TEST(AttitudeTest, IntegralTermRemovesTheTiltErrorOfAHorizontalGyroBias) {
  // At rest, tilted 10 degrees, with a 0.5 deg/s bias about the body x axis
  // (horizontal): without the integral term the tilt stays off by about
  // b (1/k_p + tau_g) = 1.5 degrees; with it the bias is learnt.
  const double bias_radps = DegToRad(0.5);
  const Eigen::Matrix3d R_true =
      Eigen::AngleAxisd(DegToRad(10.0), Eigen::Vector3d::UnitY()).toRotationMatrix();
  const Eigen::Vector3d up_body = R_true.transpose() * Eigen::Vector3d::UnitZ();
  const auto tilt_error_after = [&](double k_i, double seconds, Eigen::Vector3d* bias) {
    AttitudeOptions o;
    o.bias_gain_per_s2 = k_i;
    o.still_window_s = 0.0;  // the integral term alone (stillness has its own test)
    AttitudeEstimator att(o);
    att.InitializeFromAccel(up_body * kStandardGravity_mps2);
    for (int i = 0; i < static_cast<int>(seconds * 100); ++i)
      att.Update(Eigen::Vector3d(bias_radps, 0, 0), up_body * kStandardGravity_mps2, 0.01);
    *bias = att.gyro_bias_body_radps();
    const Eigen::Vector3d up_est = att.R_lvl_body().transpose() * Eigen::Vector3d::UnitZ();
    return RadToDeg(std::acos(std::min(1.0, up_est.dot(up_body))));
  };
  Eigen::Vector3d b;
  const double without = tilt_error_after(0.0, 300.0, &b);
  EXPECT_GT(without, 1.0);  // the error the integral term exists for
  const double with = tilt_error_after(AttitudeOptions{}.bias_gain_per_s2, 300.0, &b);
  constexpr double kTiltTol_deg = 0.1;       // 300 s = 6 slow time constants
  constexpr double kBiasTol_radps = DegToRad(0.02);
  EXPECT_LT(with, kTiltTol_deg);
  EXPECT_NEAR(b.x(), bias_radps, kBiasTol_radps);
}

// A phone on a table: gyro noise of a few mrad/s, |a| at g with 0.02 m/s^2
// of noise, is quiet; one 0.05 rad/s twitch, a 0.3 m/s^2 bounce or too few
// samples is not.
TEST(QuietWindowTest, OnlyAQuietDeviceWithEnoughSamplesIsStill) {
  constexpr double kGyroMax_radps = 0.03, kAccStdMax_mps2 = 0.15;
  std::mt19937 rng(3);
  std::normal_distribution<double> n01(0.0, 1.0);
  const auto window = [&](int samples, double twitch_radps, double bounce_mps2) {
    QuietWindow w;
    for (int i = 0; i < samples; ++i) {
      w.AddGyroNorm(std::abs(0.004 * n01(rng)) + (i == samples / 2 ? twitch_radps : 0.0));
      w.AddAccNorm(9.81 + 0.02 * n01(rng) + (i % 2 == 0 ? bounce_mps2 : -bounce_mps2));
    }
    return w;
  };
  EXPECT_TRUE(window(100, 0.0, 0.0).Quiet(kGyroMax_radps, kAccStdMax_mps2));
  EXPECT_FALSE(window(100, 0.05, 0.0).Quiet(kGyroMax_radps, kAccStdMax_mps2));
  EXPECT_FALSE(window(100, 0.0, 0.3).Quiet(kGyroMax_radps, kAccStdMax_mps2));
  EXPECT_FALSE(window(5, 0.0, 0.0).Quiet(kGyroMax_radps, kAccStdMax_mps2));
  EXPECT_TRUE(window(6, 0.0, 0.0).Quiet(kGyroMax_radps, kAccStdMax_mps2));
  // Gyro samples alone (no accelerometer) cannot tell.
  QuietWindow gyro_only;
  for (int i = 0; i < 100; ++i) gyro_only.AddGyroNorm(0.001);
  EXPECT_FALSE(gyro_only.Quiet(kGyroMax_radps, kAccStdMax_mps2));
  // Nor can an accelerometer alone (a gyro dropout).
  QuietWindow acc_only;
  for (int i = 0; i < 100; ++i) acc_only.AddAccNorm(9.81);
  EXPECT_FALSE(acc_only.Quiet(kGyroMax_radps, kAccStdMax_mps2));
}

TEST(AttitudeTest, StandingStillGivesTheHorizontalGyroBiasAtOnce) {
  // At rest, tilted 10 degrees, a bias of 0.5 deg/s about body x
  // (horizontal) and 0.3 deg/s about the body's vertical. The integral
  // term is off: only the still blocks can learn the bias. They take the
  // horizontal part and leave the vertical one to the heading filter.
  const Eigen::Matrix3d R0 =
      Eigen::AngleAxisd(DegToRad(10.0), Eigen::Vector3d::UnitY()).toRotationMatrix();
  const Eigen::Vector3d up_body = R0.transpose() * Eigen::Vector3d::UnitZ();
  const Eigen::Vector3d bias = DegToRad(0.5) * Eigen::Vector3d::UnitX() + DegToRad(0.3) * up_body;
  const Eigen::Vector3d horizontal = bias - bias.dot(up_body) * up_body;
  // 10 s at 100 Hz; `shake`: a 2 Hz bounce of that amplitude; `pitch`: from
  // 2 to 4 s the device pitches at that rate about the level east axis
  // (|a| and the gyro norm stay quiet: only the turning specific force
  // tells it from stillness).
  const auto run = [&](double still_window_s, double k_i, double shake_mps2, double pitch_radps,
                       Eigen::Vector3d* b, double* still_run_s, double tilt_change_max_rad = NAN) {
    AttitudeOptions o;
    o.bias_gain_per_s2 = k_i;
    o.still_window_s = still_window_s;
    if (std::isfinite(tilt_change_max_rad)) o.still_tilt_change_max_rad = tilt_change_max_rad;
    AttitudeEstimator att(o);
    Eigen::Matrix3d R = R0;  // body to level
    att.InitializeFromAccel(R.transpose() * Eigen::Vector3d::UnitZ() * kStandardGravity_mps2);
    for (int i = 0; i < 1000; ++i) {
      const double t = i * 0.01;
      const double w = t >= 2.0 && t < 4.0 ? pitch_radps : 0.0;
      const Eigen::Vector3d w_body = R.transpose() * Eigen::Vector3d(w, 0.0, 0.0);
      R = Eigen::AngleAxisd(w * 0.01, Eigen::Vector3d::UnitX()).toRotationMatrix() * R;
      const double shake = shake_mps2 * std::sin(2.0 * kPi * 2.0 * t);
      att.Update(w_body + bias, R.transpose() * Eigen::Vector3d::UnitZ() * (kStandardGravity_mps2 + shake),
                 0.01);
    }
    *b = att.gyro_bias_body_radps();
    *still_run_s = att.still_run_s();
    const Eigen::Vector3d up_true = R.transpose() * Eigen::Vector3d::UnitZ();
    const Eigen::Vector3d up_est = att.R_lvl_body().transpose() * Eigen::Vector3d::UnitZ();
    return RadToDeg(std::acos(std::min(1.0, up_est.dot(up_true))));
  };
  // The samples are noise-free: what is left of the bias is the low-pass
  // lag of the gravity estimate while the tilt converges (~0.003 deg/s).
  constexpr double kBiasTol_radps = DegToRad(0.01);
  Eigen::Vector3d b;
  double run_s = 0.0;
  const double off = run(0.0, 0.0, 0.0, 0.0, &b, &run_s);
  EXPECT_GT(off, 1.0);  // what the bias does to the tilt without the still blocks
  const double still = run(1.0, 0.0, 0.0, 0.0, &b, &run_s);
  EXPECT_LT(still, 0.15);  // the tilt recovers within a few 1/k_p = 2 s of the run's start
  EXPECT_LT((b - horizontal).norm(), kBiasTol_radps);
  EXPECT_LT(std::abs(b.dot(up_body)), kBiasTol_radps);  // the vertical part is not taken
  EXPECT_NEAR(run_s, 9.0, 0.05);  // every block but the first (it has no predecessor)
  // With the integral term on as well (the combination a user runs).
  run(1.0, AttitudeOptions{}.bias_gain_per_s2, 0.0, 0.0, &b, &run_s);
  EXPECT_LT((b - horizontal).norm(), kBiasTol_radps);
  // A bounce of 1 m/s^2 (walking in place) is no stillness: nothing learnt.
  run(1.0, 0.0, 1.0, 0.0, &b, &run_s);
  EXPECT_LT(b.norm(), kBiasTol_radps);
  EXPECT_EQ(run_s, 0.0);
  // A slow pitch at 1 deg/s (with the bias still under the gyro threshold) breaks the run;
  // the run after it learns the bias again, free of the pitch's rate
  // (taken into the run it reads about 0.2 deg/s more).
  // The tolerance is wider here: the up direction that splits off the
  // vertical 0.3 deg/s still lags the pitch a little (0.011 deg/s left).
  constexpr double kPitchedBiasTol_radps = DegToRad(0.02);
  const double pitched = run(1.0, 0.0, 0.0, DegToRad(1.0), &b, &run_s);
  EXPECT_LT((b - horizontal).norm(), kPitchedBiasTol_radps);
  EXPECT_LT(pitched, 0.15);
  EXPECT_LT(run_s, 6.0 + 0.05);  // the run started after the pitch
  run(1.0, 0.0, 0.0, DegToRad(1.0), &b, &run_s, kPi);  // without the direction test
  EXPECT_GT((b - horizontal).norm(), 3.0 * kPitchedBiasTol_radps);
}

TEST(MotionDirectionTest, ClassifiesStepsWhoseHorizontalAccelerationIsInQuadrature) {
  // An inverted-pendulum trunk: the along-travel acceleration is a quarter
  // period from the vertical one, so their plain covariance is zero.
  MotionDirectionClassifier c;
  const double f = 1.8, dt = 0.01;
  const auto window = [&](double fwd_gain, double left_gain, std::vector<double>* v,
                          std::vector<double>* h_f, std::vector<double>* h_l) {
    v->clear();
    h_f->clear();
    h_l->clear();
    for (int i = 0; i < 110; ++i) {
      const double ph = 2.0 * kPi * f * i * dt;
      v->push_back(2.0 * std::cos(ph));
      const double along = 1.2 * std::sin(ph);
      h_f->push_back(fwd_gain * along + 0.3 * std::sin(0.5 * ph));  // plus lateral sway
      h_l->push_back(left_gain * along + 0.3 * std::cos(0.5 * ph));
    }
  };
  std::vector<double> v, hf, hl;
  for (int k = 0; k < 8; ++k) {
    window(1.0, 0.0, &v, &hf, &hl);
    EXPECT_EQ(c.Classify(v, hf, hl), MotionDirection::kForward);
  }
  window(-1.0, 0.0, &v, &hf, &hl);
  EXPECT_EQ(c.Classify(v, hf, hl), MotionDirection::kBackward);
  window(0.0, 0.8, &v, &hf, &hl);
  EXPECT_EQ(c.Classify(v, hf, hl), MotionDirection::kLeft);
  window(0.0, -0.8, &v, &hf, &hl);
  EXPECT_EQ(c.Classify(v, hf, hl), MotionDirection::kRight);
  window(1.0, 0.0, &v, &hf, &hl);
  EXPECT_EQ(c.Classify(v, hf, hl), MotionDirection::kForward);
}

// A two-step window of a hand-held phone's level-frame accelerations (a
// model independent of tools/sim): the vertical bounce with its second
// harmonic, the push along the travel, a body-locked fore-aft term (trunk
// pitch swinging the phone about the hip, the same whichever way the
// walker goes) and the hip sway toward the stance leg, which reverses
// every step when walking forward or backward and is gone when
// side-stepping (the weight then shifts along the travel). `rotate_deg`
// turns the phone in the hand (about the vertical).
struct GaitWindow {
  double along = 0.0, left = 0.0;  // travel direction in the body axes (unit)
  double push_mps2 = 1.2;          // along the travel, a quarter period from v
  double body_fore_aft_mps2 = -0.6;
  double sway_mps2 = 0.6;          // stride rate, lateral
  double rotate_deg = 0.0;
};

void MakeGaitWindow(const GaitWindow& g, int index, std::mt19937* rng, std::vector<double>* v,
                    std::vector<double>* f, std::vector<double>* l) {
  constexpr double kStepHz = 1.5, kDt = 0.01, kNoise = 0.1;
  std::normal_distribution<double> n01(0.0, 1.0);
  v->clear();
  f->clear();
  l->clear();
  const int n = static_cast<int>(2.0 / kStepHz / kDt);  // two steps
  const double sway_sign = index % 2 ? 1.0 : -1.0;       // the stance leg alternates
  const double c = std::cos(DegToRad(g.rotate_deg)), s = std::sin(DegToRad(g.rotate_deg));
  for (int i = 0; i < n; ++i) {
    const double ph = 2.0 * kPi * kStepHz * i * kDt;
    v->push_back(2.0 * std::cos(ph) + 0.8 * std::cos(2.0 * ph) + kNoise * n01(*rng));
    const double push = g.push_mps2 * std::sin(ph);
    const double fwd = g.along * push + g.body_fore_aft_mps2 * std::sin(ph) + kNoise * n01(*rng);
    const double lat = g.left * push + sway_sign * g.sway_mps2 * std::sin(0.5 * ph) + kNoise * n01(*rng);
    f->push_back(c * fwd - s * lat);
    l->push_back(s * fwd + c * lat);
  }
}

TEST(MotionDirectionTest, SideStepsAreNotTakenForBackwardStepsByABodyLockedForeAftMotion) {
  // The body-locked term turns a side step's signature to 135 degrees from
  // forward, where a sector test on the angle alone calls it backward.
  std::mt19937 rng(7);
  GaitWindow forward{1.0, 0.0}, backward{-0.8, 0.0}, left{0.0, 0.5}, right{0.0, -0.5};
  left.sway_mps2 = right.sway_mps2 = 0.1;  // no hip swing reversal
  left.push_mps2 = right.push_mps2 = 1.2;
  const std::vector<std::pair<const GaitWindow*, int>> route = {
      {&forward, 20}, {&backward, 10}, {&forward, 10}, {&left, 10},
      {&forward, 10}, {&right, 10},    {&forward, 10}};
  const MotionDirection want_of[] = {MotionDirection::kForward, MotionDirection::kBackward,
                                     MotionDirection::kForward, MotionDirection::kLeft,
                                     MotionDirection::kForward, MotionDirection::kRight,
                                     MotionDirection::kForward};
  MotionDirectionClassifier c;
  std::vector<double> v, f, l;
  int index = 0;
  std::map<MotionDirection, std::pair<int, int>> tally;  // class -> (right, total)
  for (std::size_t k = 0; k < route.size(); ++k) {
    for (int i = 0; i < route[k].second; ++i, ++index) {
      MakeGaitWindow(*route[k].first, index, &rng, &v, &f, &l);
      const MotionDirection got = c.Classify(v, f, l);
      if (index < MotionDirectionOptions{}.learn_steps) continue;  // learning: forward by definition
      auto& t = tally[want_of[k]];
      t.first += got == want_of[k];
      ++t.second;
    }
  }
  constexpr double kMinCorrectFrac = 0.9;  // the target
  for (const auto& [dir, t] : tally)
    EXPECT_GE(t.first, kMinCorrectFrac * t.second) << MotionDirectionName(dir) << ": " << t.first << " of " << t.second;
}

// 20 steps of `forward` gait through `c` (it learns the forward direction
// from them); the gait index the next step takes.
int LearnForward(const GaitWindow& forward, MotionDirectionClassifier* c, std::mt19937* rng) {
  std::vector<double> v, f, l;
  int index = 0;
  for (; index < 20; ++index) {
    MakeGaitWindow(forward, index, rng, &v, &f, &l);
    c->Classify(v, f, l);
  }
  return index;
}

// The first backward step after standing: its two-step window holds the
// stand (no lateral motion) and the step with its hip sway. The still half
// is no evidence that both halves push the same way, so the step is
// backward, not a side step, whichever leg it starts on.
TEST(MotionDirectionTest, AFirstBackwardStepFromAStandIsNotASideStep) {
  std::mt19937 rng(5);
  // Mostly backward, a little to the left (151 deg from forward): the
  // window's lateral part reaches side_min, its along part is larger.
  GaitWindow forward{1.0, 0.0}, backward{-0.8, 0.45};
  int right = 0, total = 0;
  for (int trial = 0; trial < 40; ++trial) {
    MotionDirectionClassifier c;
    std::vector<double> v, f, l;
    int index = LearnForward(forward, &c, &rng);
    MakeGaitWindow(backward, index + trial % 2, &rng, &v, &f, &l);
    std::normal_distribution<double> noise(0.0, 0.02);
    for (std::size_t i = 0; i < v.size() / 2; ++i) {  // standing: gravity only, sensor noise
      v[i] = noise(rng);
      f[i] = noise(rng);
      l[i] = noise(rng);
    }
    right += c.Classify(v, f, l) == MotionDirection::kBackward;
    ++total;
  }
  EXPECT_GE(right, 0.9 * total) << right << " of " << total;
}

// The first side step after a pause: its window's first half is quiet, so
// it is judged on its own half alone, where it looks like a first backward
// step (both push along -r and sideways). The next side step's window
// holds it and shows no reversal: the first step is revised to that side.
// The first backward step after a stand is not: its next window reverses.
TEST(MotionDirectionTest, AFirstSideStepAfterAPauseIsRevisedByTheNext) {
  std::mt19937 rng(8);
  GaitWindow forward{1.0, 0.0}, left{-0.45, 0.45}, backward{-0.8, 0.2};
  left.sway_mps2 = 0.1;  // no hip swing reversal
  std::normal_distribution<double> noise(0.0, 0.02);
  const auto quiet_first_half = [&](std::vector<double>* v, std::vector<double>* f,
                                    std::vector<double>* l) {
    for (std::size_t i = 0; i < v->size() / 2; ++i) {
      (*v)[i] = noise(rng);
      (*f)[i] = noise(rng);
      (*l)[i] = noise(rng);
    }
  };
  int side_first = 0, side_final = 0, back_final = 0, back_revised = 0, total = 0;
  for (int trial = 0; trial < 40; ++trial) {
    for (const bool side : {true, false}) {
      MotionDirectionClassifier c;
      std::vector<double> v, f, l;
      int index = LearnForward(forward, &c, &rng);
      const GaitWindow& g = side ? left : backward;
      index += trial % 2;
      MakeGaitWindow(g, index++, &rng, &v, &f, &l);
      quiet_first_half(&v, &f, &l);
      MotionDirection first = c.Classify(v, f, l);
      MotionDirection revised = MotionDirection::kForward;
      EXPECT_FALSE(c.RevisedPrevious(&revised));
      const MotionDirection before = first;
      MakeGaitWindow(g, index++, &rng, &v, &f, &l);
      c.Classify(v, f, l);
      const bool was_revised = c.RevisedPrevious(&revised);
      if (was_revised) first = revised;
      if (side) {
        side_first += before == MotionDirection::kLeft;
        side_final += first == MotionDirection::kLeft;
      } else {
        back_final += first == MotionDirection::kBackward;
        back_revised += was_revised;
      }
    }
    ++total;
  }
  std::printf("first side step: %d of %d left as classified, %d after the revision; first "
              "backward step: %d backward, %d revised\n",
              side_first, total, side_final, back_final, back_revised);
  // The revision is what makes them right (judged alone, they are not).
  EXPECT_LT(side_first, 0.5 * total);
  EXPECT_GE(side_final, 0.9 * total);
  EXPECT_GE(back_final, 0.9 * total);
  EXPECT_EQ(back_revised, 0);
}

TEST(MotionDirectionTest, LearnsTheForwardDirectionAgainWhenThePhoneTurnsInTheHand) {
  std::mt19937 rng(11);
  MotionDirectionClassifier c;
  GaitWindow g{1.0, 0.0};
  std::vector<double> v, f, l;
  int index = 0;
  for (; index < 30; ++index) {
    MakeGaitWindow(g, index, &rng, &v, &f, &l);
    c.Classify(v, f, l);
  }
  g.rotate_deg = 90.0;  // held sideways now: forward steps appear on the left axis
  const MotionDirectionOptions o;
  const int settle = o.relearn_after_steps + 3 * o.learn_steps;  // worst case
  for (int i = 0; i < settle; ++i, ++index) {
    MakeGaitWindow(g, index, &rng, &v, &f, &l);
    c.Classify(v, f, l);
  }
  int forward = 0;
  constexpr int kAfter = 20;
  for (int i = 0; i < kAfter; ++i, ++index) {
    MakeGaitWindow(g, index, &rng, &v, &f, &l);
    forward += c.Classify(v, f, l) == MotionDirection::kForward;
  }
  EXPECT_EQ(forward, kAfter);
  EXPECT_GT(std::abs(c.reference().y()), 0.9);  // r along the left axis now (r, rho up to a common sign)
}

TEST(CompassGateTest, AdaptsToAWeakerIndoorFieldButRejectsATransientDisturbance) {
  // Indoors the steel of the building holds |F| at 31 uT against the
  // model's 48 uT (IPIN 2023 Trial01), steady from window to window.
  CompassWindowStats w;
  w.n = 20;
  w.expected_magnitude_uT = 48.0;
  w.expected_inclination_rad = 1.09;
  w.magnitude_uT = 31.0;
  w.inclination_rad = 1.02;
  CompassGateOptions fixed_options;
  fixed_options.adaptive_field = false;
  CompassGate fixed(fixed_options), adaptive;
  const double window_s = 0.6;  // one step
  double t = 0.0;
  int fused_fixed = 0, fused_adaptive = 0;
  for (; t < 30.0; t += window_s) {
    w.magnitude_uT = 31.0 + 0.3 * std::sin(t);  // the small variation of a walk
    fused_fixed += IsFused(fixed.Decide(t, w, true));
    const CompassDecision d = adaptive.Decide(t, w, true);
    fused_adaptive += IsFused(d);
    if (t < adaptive.options().local_min_time_s) {
      EXPECT_EQ(d, CompassDecision::kField) << t;
    }
  }
  EXPECT_EQ(fused_fixed, 0);  // the model alone rejects everything
  const int after_learning = static_cast<int>((30.0 - adaptive.options().local_min_time_s) / window_s);
  EXPECT_GE(fused_adaptive, after_learning - 1);
  EXPECT_TRUE(adaptive.local_field_trusted());
  EXPECT_NEAR(adaptive.local_magnitude_uT(), 31.0, 0.5);
  // Walking past a steel column: |F| jumps by 20 % for two steps.
  CompassWindowStats column = w;
  column.magnitude_uT = 37.5;
  EXPECT_EQ(adaptive.Decide(t, column, true), CompassDecision::kField);
  EXPECT_EQ(adaptive.Decide(t + window_s, column, true), CompassDecision::kField);
  // Past it, the local field is still the building's: fused again.
  EXPECT_EQ(adaptive.Decide(t + 2 * window_s, w, true), CompassDecision::kFuse);
  // An inclination off by 10 degrees from the local field is rejected too.
  CompassWindowStats tilted = w;
  tilted.inclination_rad = w.inclination_rad + DegToRad(10.0);
  EXPECT_EQ(adaptive.Decide(t + 3 * window_s, tilted, true), CompassDecision::kField);
}

}  // namespace
}  // namespace magmap
