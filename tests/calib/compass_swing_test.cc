// The 2-D compass-swing model: the linear fit on paired headings, the
// correction, and a simulated level swing through CalibrateDevice.
#include "magmap/calib/compass_swing.h"

#include <cmath>
#include <random>

#include <gtest/gtest.h>

#include "calib/calib_synth.h"
#include "magmap/calib/device_calibration.h"
#include "magmap/navcore/frames.h"

namespace magmap {
namespace {

TEST(CompassSwingTest, FitRecoversTheDeviationCoefficients) {
  CompassDeviation truth;
  truth.b_rad = DegToRad(4.0);
  truth.c_rad = DegToRad(-2.5);
  truth.d_rad = DegToRad(1.2);
  truth.e_rad = DegToRad(-0.8);
  const double psi0 = DegToRad(37.0);  // unknown gyro offset
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-kPi, kPi);
  std::normal_distribution<double> noise(0.0, DegToRad(0.3));
  std::vector<double> compass, gyro;
  for (int i = 0; i < 720; ++i) {
    const double psi_c = u(rng);
    compass.push_back(psi_c);
    gyro.push_back(psi_c - truth.Deviation(psi_c) - psi0 + noise(rng));
  }
  const CompassSwingSummary s = FitCompassSwing(compass, gyro);
  ASSERT_TRUE(s.ok) << s.message;
  constexpr double kCoefTol_rad = DegToRad(0.1);  // 0.3 deg noise over 720 headings
  EXPECT_NEAR(s.deviation.b_rad, truth.b_rad, kCoefTol_rad);
  EXPECT_NEAR(s.deviation.c_rad, truth.c_rad, kCoefTol_rad);
  EXPECT_NEAR(s.deviation.d_rad, truth.d_rad, kCoefTol_rad);
  EXPECT_NEAR(s.deviation.e_rad, truth.e_rad, kCoefTol_rad);
  EXPECT_NEAR(s.reference_offset_rad, psi0, kCoefTol_rad);
  EXPECT_EQ(s.deviation.a_rad, 0.0);
  EXPECT_NEAR(s.residual_rms_rad, DegToRad(0.3), DegToRad(0.05));
  EXPECT_EQ(s.sectors_visited, 12);
}

TEST(CompassSwingTest, CorrectRemovesTheDeviationAcrossTheWrap) {
  CompassDeviation d;
  d.b_rad = DegToRad(5.0);
  for (double deg : {-179.0, -90.0, 0.0, 90.0, 179.5}) {
    const double psi_c = DegToRad(deg);
    EXPECT_NEAR(WrapPi(d.Correct(psi_c) - (psi_c - d.Deviation(psi_c))), 0.0, 1e-12);
    EXPECT_GT(d.Correct(psi_c), -kPi - 1e-12);
    EXPECT_LE(d.Correct(psi_c), kPi);
  }
}

TEST(CompassSwingTest, HalfATurnIsNotEnough) {
  std::vector<double> compass, gyro;
  for (int i = 0; i < 100; ++i) {
    compass.push_back(DegToRad(i * 1.0));  // 0..99 deg: 4 sectors
    gyro.push_back(DegToRad(i * 1.0));
  }
  const CompassSwingSummary s = FitCompassSwing(compass, gyro);
  EXPECT_FALSE(s.ok);
  EXPECT_NE(s.message.find("full circle"), std::string::npos);
}

TEST(CompassSwingTest, SimulatedLevelSwingCorrectsTheHeading) {
  test::SynthDevice dev;
  dev.distortion.hard_iron_uT = Eigen::Vector3d(12.0, -7.0, 40.0);
  dev.distortion.soft_iron << 1.06, 0.04, 0.0, 0.04, 0.95, 0.0, 0.0, 0.0, 1.0;
  constexpr double kRate = 0.6;  // rad/s about the vertical
  const std::vector<test::MotionSegment> motion = {
      {3.0, Eigen::Vector3d::Zero()},
      {4.0 * kPi / kRate, Eigen::Vector3d(0, 0, kRate)},  // two full turns
      {3.0, Eigen::Vector3d::Zero()}};
  const SensorLog log = test::SimulateLog(motion, Eigen::Matrix3d::Identity(), dev, 100.0, 5);
  DeviceCalibrationOptions options;
  options.two_d = true;
  options.mag.field_uT = dev.field_enu_uT.norm();
  const DeviceCalibrationResult r = CalibrateDevice(log, options);
  ASSERT_TRUE(r.has_swing) << r.swing.message;
  for (const Gate& g : r.gates) EXPECT_TRUE(g.passed) << FormatGate(g);

  // Truth: yaw theta(t) about up from R_enu_body = I, forward = body x, so
  // the magnetic heading is atan2(cos theta, sin theta) - declination.
  const double decl = std::atan2(dev.field_enu_uT.x(), dev.field_enu_uT.y());
  double ss_raw = 0.0, ss_cal = 0.0, sx = 0.0, sy = 0.0;
  std::vector<double> err;
  for (const auto& m : log.mag_uT) {
    const double theta = m.t_s < 3.0 ? 0.0 : std::min(m.t_s - 3.0, 4.0 * kPi / kRate) * kRate;
    const double truth = WrapPi(std::atan2(std::cos(theta), std::sin(theta)) - decl);
    const Eigen::Vector3d acc(0, 0, 9.8);
    const double raw = TiltCompensatedHeading(m.v, acc, Eigen::Vector3d::UnitX());
    const double psi_c =
        TiltCompensatedHeading(m.v - r.mag.calibration.hard_iron_uT, acc, Eigen::Vector3d::UnitX());
    const double e = WrapPi(r.swing.deviation.Correct(psi_c) - truth);
    err.push_back(e);
    sx += std::cos(e);
    sy += std::sin(e);
    ss_raw += std::pow(WrapPi(raw - truth), 2);
  }
  const double mean = std::atan2(sy, sx);  // A is not observable (compass_swing.h)
  for (double e : err) ss_cal += std::pow(WrapPi(e - mean), 2);
  const double rms_cal_deg = RadToDeg(std::sqrt(ss_cal / err.size()));
  const double rms_raw_deg = RadToDeg(std::sqrt(ss_raw / err.size()));
  // Noise 0.3 uT on a 21.6 uT horizontal field is 0.8 deg per sample.
  constexpr double kHeadingTol_deg = 1.2;
  EXPECT_LT(rms_cal_deg, kHeadingTol_deg);
  EXPECT_GT(rms_raw_deg, 10.0 * rms_cal_deg);
}

}  // namespace
}  // namespace magmap
