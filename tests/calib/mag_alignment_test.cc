// Magnetometer-to-gyro alignment against synthetic truth: a known rotation
// between the magnetometer and the gyro recovered from a dance (calib_synth.h
// and the simulator's calibration dance with a drawn misalignment), no false
// alignment when there is none, the flat turn that cannot determine it, and
// the profile round trip.
#include "magmap/calib/mag_alignment.h"

#include <cmath>

#include <gtest/gtest.h>
#include <Eigen/Geometry>

#include "calib/calib_synth.h"
#include "magmap/calib/device_calibration.h"
#include "magmap/calib/device_profile.h"
#include "magmap/navcore/errors.h"
#include "magmap/navcore/frames.h"
#include "magmap/navcore/geomag.h"
#include "magmap/sim/scenario_yaml.h"
#include "magmap/sim/simulator.h"
#include "test_paths.h"

namespace magmap {
namespace {

// Angle (deg) of the rotation between two rotation matrices.
double AngleBetweenDeg(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b) {
  return RadToDeg(Eigen::AngleAxisd(a.transpose() * b).angle());
}

Eigen::Matrix3d KnownMisalignment() {
  // 3 deg about an oblique axis: larger than a phone's (~1 deg), so that
  // the error budget below is a small part of it.
  return Eigen::AngleAxisd(DegToRad(3.0), Eigen::Vector3d(1.0, -2.0, 0.5).normalized())
      .toRotationMatrix();
}

DeviceCalibrationResult CalibrateAligned(const SensorLog& log, double field_uT) {
  DeviceCalibrationOptions o;
  o.mag.field_uT = field_uT;
  o.align_gyro = true;
  return CalibrateDevice(log, o);
}

TEST(MagAlignmentTest, OrthogonalFactorOfSTimesR) {
  const MagCalibration d = test::TypicalDistortion();
  const Eigen::Matrix3d r = KnownMisalignment();
  constexpr double kExactTol = 1e-12;  // SVD round-off
  EXPECT_LT((OrthogonalFactor(d.soft_iron * r) - r).norm(), kExactTol);
  EXPECT_LT((OrthogonalFactor(d.soft_iron) - Eigen::Matrix3d::Identity()).norm(), kExactTol);
}

TEST(MagAlignmentTest, RecoversAKnownMisalignmentFromADance) {
  test::SynthDevice dev;
  dev.distortion.r_body_mag = KnownMisalignment();
  const SensorLog log =
      test::SimulateLog(test::DanceMotion(60, 1), Eigen::Matrix3d::Identity(), dev, 100.0, 2);
  const DeviceCalibrationResult r = CalibrateAligned(log, dev.field_enu_uT.norm());
  ASSERT_TRUE(r.has_alignment) << r.alignment.message;
  const double error_deg = AngleBetweenDeg(r.alignment.r_body_mag, dev.distortion.r_body_mag);
  // Noise 0.3 uT on a 47.7-uT field over ~3000 pairs turned ~0.75 rad:
  // the statistical error is ~0.02 deg; 0.1 deg leaves room for the gyro
  // noise and the residual bias.
  constexpr double kAlignmentTol_deg = 0.1;
  EXPECT_LT(error_deg, kAlignmentTol_deg);
  EXPECT_NEAR(RadToDeg(r.alignment.angle_rad), 3.0, kAlignmentTol_deg);
  // The stated uncertainty is honest: the error lies within 4 sigma (plus
  // a floor for the gyro's own errors, which the sigma does not hold).
  EXPECT_LT(error_deg, 4.0 * RadToDeg(r.alignment.std_rad.maxCoeff()) + 0.03);
  // The residual shrinks from misalignment plus noise to noise.
  EXPECT_LT(r.alignment.residual_rms_uT, 0.8 * r.alignment.residual_rms_unaligned_uT);
  // The calibration carries the rotation: corrected samples are in the
  // gyro's axes.
  EXPECT_TRUE(r.profile.mag.aligned);
  const Eigen::Vector3d m_body(10.0, -20.0, 40.0);
  constexpr double kCorrectTol_uT = 0.1;  // h, S and R estimation errors on a 46-uT vector
  EXPECT_LT((r.profile.mag.Correct(dev.distortion.Distort(m_body)) - m_body).norm(),
            kCorrectTol_uT);
  int gates = 0;
  for (const Gate& g : r.gates) {
    if (g.name == "alignment_uncertainty" || g.name == "alignment_consistency") {
      ++gates;
      EXPECT_TRUE(g.passed) << FormatGate(g);
    }
    // The consistent model's pair residual is the noise of two samples.
    if (g.name == "alignment_consistency") {
      EXPECT_NEAR(g.value, 1.0, 0.2);
    }
  }
  EXPECT_EQ(gates, 2);
  EXPECT_TRUE(r.passed);
}

// Magnetometer time stamps 60 ms late against the gyro (an unsynchronised
// phone): the gyro no longer predicts the field's rotation, and the
// consistency gate says so instead of trusting the rotation.
TEST(MagAlignmentTest, AClockOffsetFailsTheConsistencyGate) {
  test::SynthDevice dev;
  dev.distortion.r_body_mag = KnownMisalignment();
  SensorLog log =
      test::SimulateLog(test::DanceMotion(60, 8), Eigen::Matrix3d::Identity(), dev, 100.0, 9);
  for (auto& m : log.mag_uT) m.t_s += 0.06;
  const DeviceCalibrationResult r = CalibrateAligned(log, dev.field_enu_uT.norm());
  bool failed = false;
  for (const Gate& g : r.gates) {
    if (g.name == "alignment_consistency") {
      failed = !g.passed;
      EXPECT_NE(g.advice.find("one clock"), std::string::npos) << g.advice;
    }
  }
  EXPECT_TRUE(failed);
  EXPECT_FALSE(r.passed);
}

TEST(MagAlignmentTest, NoMisalignmentGivesTheIdentity) {
  const test::SynthDevice dev;  // r_body_mag = I
  const SensorLog log =
      test::SimulateLog(test::DanceMotion(60, 3), Eigen::Matrix3d::Identity(), dev, 100.0, 4);
  const DeviceCalibrationResult r = CalibrateAligned(log, dev.field_enu_uT.norm());
  ASSERT_TRUE(r.has_alignment) << r.alignment.message;
  constexpr double kAlignmentTol_deg = 0.1;  // as above
  EXPECT_LT(RadToDeg(r.alignment.angle_rad), kAlignmentTol_deg);
}

TEST(MagAlignmentTest, FlatTurnLeavesTheVerticalUndeterminedAndFailsTheGate) {
  test::SynthDevice dev;
  dev.distortion.r_body_mag = KnownMisalignment();
  // Turns about the body z axis only (level device).
  std::vector<test::MotionSegment> motion = {{3.0, Eigen::Vector3d::Zero()},
                                             {30.0, Eigen::Vector3d(0, 0, 1.0)},
                                             {3.0, Eigen::Vector3d::Zero()}};
  const SensorLog log = test::SimulateLog(motion, Eigen::Matrix3d::Identity(), dev, 100.0, 5);
  std::vector<Vec3Sample> corrected;
  for (const auto& m : log.mag_uT) {
    MagCalibration c = dev.distortion;
    c.r_body_mag.setIdentity();  // the truth h, S: only the alignment is tested
    corrected.push_back({m.t_s, c.Correct(m.v)});
  }
  MagAlignmentOptions o;
  o.gyro_bias_radps = dev.gyro_bias_radps;
  const MagAlignmentSummary s = AlignMagToGyro(corrected, log.gyro_radps, o);
  ASSERT_TRUE(s.ok) << s.message;
  // Rotation about the turn axis changes the residual only through the
  // noise (J_r_delta_z = r x z): its sigma is an order above the others.
  const Eigen::Vector3d sd = s.std_rad;
  EXPECT_GT(sd.z(), 10.0 * std::max(sd.x(), sd.y())) << sd.transpose();
  EXPECT_GT(RadToDeg(sd.maxCoeff()), GateLimits{}.alignment_std_deg);
}

TEST(MagAlignmentTest, AStillDeviceHasNoPairs) {
  const test::SynthDevice dev;
  const SensorLog log = test::SimulateLog({{20.0, Eigen::Vector3d::Zero()}},
                                          Eigen::Matrix3d::Identity(), dev, 100.0, 6);
  std::vector<Vec3Sample> corrected;
  for (const auto& m : log.mag_uT) corrected.push_back({m.t_s, dev.distortion.Correct(m.v)});
  const MagAlignmentSummary s = AlignMagToGyro(corrected, log.gyro_radps);
  EXPECT_FALSE(s.ok);
  EXPECT_EQ(s.pairs, 0u);
  EXPECT_NE(s.message.find("turn the device"), std::string::npos) << s.message;
}

TEST(MagAlignmentTest, ProfileKeepsTheAlignment) {
  DeviceProfile p;
  p.has_mag = true;
  p.mag = test::TypicalDistortion();
  p.mag.r_body_mag = KnownMisalignment();
  p.mag.aligned = true;
  const DeviceProfile q = DeviceProfileFromJson(DeviceProfileToJson(p), "test");
  ASSERT_TRUE(q.mag.aligned);
  constexpr double kRoundTripTol = 1e-12;  // JSON keeps 17 digits
  EXPECT_LT((q.mag.r_body_mag - p.mag.r_body_mag).norm(), kRoundTripTol);
  // Not a rotation: refused with the field named.
  std::string text = DeviceProfileToJson(p);
  const std::size_t at = text.find("\"r_body_mag\"");
  ASSERT_NE(at, std::string::npos);
  const std::size_t digit = text.find_first_of("0123456789", at);
  text.replace(digit, 1, "7");
  try {
    DeviceProfileFromJson(text, "test");
    ADD_FAILURE() << "a non-rotation was accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("mag_alignment.r_body_mag"), std::string::npos)
        << e.what();
  }
}

// The simulator's calibration dance (maps/calibration-dance.yaml) with a
// magnetometer misalignment drawn by the simulator (misalignment_std_deg):
// the truth R_mag_body is the orthogonal factor of its matrix D = S (I + N).
TEST(MagAlignmentTest, SimulatorDanceWithDrawnMisalignment) {
  const GeomagneticModel model = GeomagneticModel::LoadDefault();
  sim::Scenario sc = sim::LoadScenario(test::SourcePath("maps/calibration-dance.yaml"));
  sc.device.mag.misalignment_std_rad = DegToRad(2.0);
  const sim::MagneticScene scene = sim::BuildScene(sc, model);
  const sim::RouteSimulation out = sim::SimulateScenarioRoute(sc, scene, sc.routes.front(), 7, 0.0);
  const Eigen::Matrix3d r_body_mag_true = OrthogonalFactor(out.device.mag_soft_iron).transpose();
  ASSERT_GT(RadToDeg(Eigen::AngleAxisd(r_body_mag_true).angle()), 0.5)
      << "the drawn misalignment is too small to test";
  const DeviceCalibrationResult r =
      CalibrateAligned(out.log, out.field.front().field_enu_uT.norm());
  ASSERT_TRUE(r.has_alignment) << r.alignment.message;
  // The gyro is misaligned too (the simulator's default, 0.2 deg per axis
  // pair: here its orthogonal factor turns 0.5 deg), and the gyro's axes
  // are what the magnetometer is aligned to: the truth is
  // R_gyro_mag = R_gyro_body R_body_mag.
  const Eigen::Matrix3d r_gyro_mag_true =
      OrthogonalFactor(out.device.gyro_matrix) * r_body_mag_true;
  const double error_deg = AngleBetweenDeg(r.alignment.r_body_mag, r_gyro_mag_true);
  // Noise 0.4 uT, 7800 pairs: the stated 1-sigma is 0.03 deg; the gyro's
  // scale errors (0.3 %) add a little.
  constexpr double kSimAlignmentTol_deg = 0.15;
  EXPECT_LT(error_deg, kSimAlignmentTol_deg);
  EXPECT_LT(error_deg, 4.0 * RadToDeg(r.alignment.std_rad.maxCoeff()) + 0.03);
  // Without the alignment the magnetometer would be off by the whole drawn
  // rotation.
  EXPECT_GT(AngleBetweenDeg(Eigen::Matrix3d::Identity(), r_gyro_mag_true), 5.0 * error_deg);
}

}  // namespace
}  // namespace magmap
