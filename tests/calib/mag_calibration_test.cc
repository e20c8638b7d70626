// Magnetometer calibration against synthetic truth: the algebraic start,
// the Ceres fit at several noise levels, the scale convention without a
// known field, and model selection by observability.
#include "magmap/calib/mag_calibration.h"

#include <cmath>
#include <string>

#include <gtest/gtest.h>

#include "calib/calib_synth.h"
#include "magmap/calib/ellipsoid_fit.h"
#include "magmap/navcore/errors.h"

namespace magmap {
namespace {

using test::DistortedField;
using test::RandomRotations;
using test::RelativeError;

TEST(EllipsoidFitTest, ExactOnNoiseFreeSamples) {
  const MagCalibration truth = test::TypicalDistortion();
  const Eigen::Vector3d f = test::LausanneFieldEnu_uT();
  const auto mag = DistortedField(RandomRotations(200, 1), f, truth, 0.0, 2);
  const EllipsoidFit fit = FitEllipsoidAlgebraic(mag, MagModel::kFull);
  ASSERT_TRUE(fit.ok) << fit.message;
  constexpr double kExactTol_uT = 1e-6;  // round-off only
  EXPECT_LT((fit.center_uT - truth.hard_iron_uT).norm(), kExactTol_uT);
  const Eigen::Matrix3d s = SoftIronFromShape(fit.shape_per_uT2, f.norm());
  EXPECT_LT(RelativeError(s, truth.soft_iron), 1e-8);
}

TEST(EllipsoidFitTest, ReportsSamplesThatAreNotAnEllipsoid) {
  // All samples on one circle: no ellipsoid through them is determined.
  std::vector<Eigen::Vector3d> mag;
  for (int i = 0; i < 100; ++i)
    mag.emplace_back(30.0 * std::cos(0.1 * i), 30.0 * std::sin(0.1 * i), 5.0);
  const EllipsoidFit fit = FitEllipsoidAlgebraic(mag, MagModel::kFull);
  EXPECT_FALSE(fit.ok);
  EXPECT_FALSE(fit.message.empty());
}

struct NoiseCase {
  double noise_uT;
  // Tolerances scale with the noise: N = 3000 samples make the statistical
  // error of h about noise * sqrt(3 / N) = 0.03 noise; the limits leave 5x.
  double hard_iron_tol_uT;
  double soft_iron_rel_tol;
};

class MagRecoveryTest : public ::testing::TestWithParam<NoiseCase> {};

TEST_P(MagRecoveryTest, RecoversKnownHardAndSoftIron) {
  const NoiseCase c = GetParam();
  const MagCalibration truth = test::TypicalDistortion();
  const Eigen::Vector3d f = test::LausanneFieldEnu_uT();
  const auto mag = DistortedField(RandomRotations(3000, 11), f, truth, c.noise_uT, 12);
  MagCalibrationOptions options;
  options.field_uT = f.norm();
  const MagCalibrationSummary s = CalibrateMagnetometer(mag, options);
  ASSERT_TRUE(s.ok) << s.message;
  EXPECT_EQ(s.calibration.model, MagModel::kFull);
  EXPECT_FALSE(s.model_reduced);
  EXPECT_LT((s.calibration.hard_iron_uT - truth.hard_iron_uT).norm(), c.hard_iron_tol_uT);
  EXPECT_LT(RelativeError(s.calibration.soft_iron, truth.soft_iron), c.soft_iron_rel_tol);
  // The residual of a correct fit is the noise projected on the field
  // direction: RMS ~ noise (within 20 %).
  if (c.noise_uT > 0.0) {
    EXPECT_NEAR(s.residual_rms_uT, c.noise_uT, 0.2 * c.noise_uT);
  }
  EXPECT_LT(s.calibrated_magnitude_spread_pct, s.raw_magnitude_spread_pct);
}

INSTANTIATE_TEST_SUITE_P(NoiseLevels, MagRecoveryTest,
                         ::testing::Values(NoiseCase{0.0, 1e-6, 1e-8},
                                           NoiseCase{0.1, 0.02, 0.0005},
                                           NoiseCase{0.5, 0.1, 0.0025},
                                           NoiseCase{2.0, 0.4, 0.01}),
                         [](const ::testing::TestParamInfo<NoiseCase>& param_info) {
                           return "Noise" + std::to_string(std::lround(param_info.param.noise_uT * 100)) +
                                  "cuT";
                         });

TEST(MagCalibrationTest, WithoutFieldNormalisesDetSAndEstimatesTheField) {
  const MagCalibration truth = test::TypicalDistortion();
  const Eigen::Vector3d f = test::LausanneFieldEnu_uT();
  const auto mag = DistortedField(RandomRotations(2000, 21), f, truth, 0.2, 22);
  const MagCalibrationSummary s = CalibrateMagnetometer(mag);  // field unknown
  ASSERT_TRUE(s.ok) << s.message;
  EXPECT_FALSE(s.field_given);
  constexpr double kDetTol = 1e-9;  // the normalisation is exact
  EXPECT_NEAR(s.calibration.soft_iron.determinant(), 1.0, kDetTol);
  const double scale = std::cbrt(truth.soft_iron.determinant());
  EXPECT_LT(RelativeError(s.calibration.soft_iron, truth.soft_iron / scale), 0.002);
  constexpr double kFieldTol_uT = 0.05;  // noise 0.2 uT over 2000 samples
  EXPECT_NEAR(s.field_uT, f.norm() * scale, kFieldTol_uT);
  EXPECT_LT((s.calibration.hard_iron_uT - truth.hard_iron_uT).norm(), 0.05);
}

TEST(MagCalibrationTest, RobustLossResistsOutliers) {
  const MagCalibration truth = test::TypicalDistortion();
  const Eigen::Vector3d f = test::LausanneFieldEnu_uT();
  auto mag = DistortedField(RandomRotations(2000, 31), f, truth, 0.3, 32);
  // 2 % of samples hit by spikes of 30 uT (a sensor glitch).
  for (std::size_t i = 0; i < mag.size(); i += 50) mag[i] += Eigen::Vector3d(30.0, -30.0, 30.0);
  MagCalibrationOptions options;
  options.field_uT = f.norm();
  const MagCalibrationSummary s = CalibrateMagnetometer(mag, options);
  ASSERT_TRUE(s.ok);
  EXPECT_LT((s.calibration.hard_iron_uT - truth.hard_iron_uT).norm(), 0.3);
}

TEST(MagCalibrationTest, ObservabilityOfAUniformSphereMatchesTheAnalyticValues) {
  // For directions uniform on the sphere E[u_j^2] = 1/3, E[u_j^4] = 1/5,
  // E[u_j^2 u_k^2] = 1/15, odd moments vanish, so the normalised J^T J has
  // smallest eigenvalue 2/15 for the full and the diagonal model and 1/3
  // for the offset model.
  const MagCalibration identity;
  const auto mag = DistortedField(RandomRotations(40000, 41), Eigen::Vector3d(0, 0, 50.0),
                                  identity, 0.0, 42);
  constexpr double kMonteCarloTol = 0.01;  // 40000 samples
  EXPECT_NEAR(MagObservability(mag, identity, MagModel::kFull), std::sqrt(2.0 / 15.0),
              kMonteCarloTol);
  EXPECT_NEAR(MagObservability(mag, identity, MagModel::kDiagonal), std::sqrt(2.0 / 15.0),
              kMonteCarloTol);
  EXPECT_NEAR(MagObservability(mag, identity, MagModel::kOffset), std::sqrt(1.0 / 3.0),
              kMonteCarloTol);
}

TEST(MagCalibrationTest, FlatTurnsSelectASmallerModelAndSaySo) {
  const MagCalibration truth = test::TypicalDistortion();
  const auto mag = DistortedField(test::FlatRotations(1000, 51), test::LausanneFieldEnu_uT(),
                                  truth, 0.3, 52);
  MagCalibrationOptions options;
  options.field_uT = test::LausanneFieldEnu_uT().norm();
  const MagCalibrationSummary s = CalibrateMagnetometer(mag, options);
  ASSERT_TRUE(s.ok) << s.message;
  EXPECT_TRUE(s.model_reduced);
  EXPECT_NE(s.calibration.model, MagModel::kFull);
  EXPECT_NE(s.model_reason.find("not supported"), std::string::npos) << s.model_reason;
  EXPECT_LT(s.observability[static_cast<int>(MagModel::kFull)], options.min_observability);
}

TEST(MagCalibrationTest, ExplicitModelIsFittedAsAsked) {
  const MagCalibration truth = test::TypicalDistortion();
  const auto mag = DistortedField(RandomRotations(1000, 61), test::LausanneFieldEnu_uT(), truth,
                                  0.3, 62);
  MagCalibrationOptions options;
  options.auto_model = false;
  options.model = MagModel::kDiagonal;
  const MagCalibrationSummary s = CalibrateMagnetometer(mag, options);
  ASSERT_TRUE(s.ok);
  EXPECT_EQ(s.calibration.model, MagModel::kDiagonal);
  EXPECT_EQ(s.calibration.soft_iron(0, 1), 0.0);
  EXPECT_FALSE(s.model_reduced);
}

// The spread split on a dance in time order (calib_synth.h: mag at 50 Hz,
// 1.5 rad/s): an exact calibration leaves only noise; a hard-iron error of
// |dh| adds a slow part of |dh| / sqrt(3) (|mag| ~ F + u . dh, u uniform).
TEST(MagCalibrationTest, SpreadSplitTellsNoiseFromACalibrationError) {
  const test::SynthDevice dev;
  const SensorLog log =
      test::SimulateLog(test::DanceMotion(120, 71), Eigen::Matrix3d::Identity(), dev, 100.0, 72);
  const double f = dev.field_enu_uT.norm();
  auto corrected = [&](const Eigen::Vector3d& dh) {
    MagCalibration c = dev.distortion;
    c.hard_iron_uT += dh;
    std::vector<Eigen::Vector3d> out;
    for (const auto& m : log.mag_uT) out.push_back(c.Correct(m.v));
    return out;
  };
  const MagnitudeSpreadSplit exact = SplitMagnitudeSpread(corrected(Eigen::Vector3d::Zero()));
  // 6000 samples: the autocovariance estimates are good to ~2 % of C(0).
  constexpr double kNoiseTol_pct = 0.1 * 100.0 * 0.3 / 47.7;  // 10 % of the noise figure
  EXPECT_NEAR(exact.noise_pct, 100.0 * dev.mag_noise_uT / f, kNoiseTol_pct);
  EXPECT_LT(exact.slow_pct, 0.3 * exact.noise_pct);
  const Eigen::Vector3d dh(1.5, -1.0, 1.2);  // |dh| = 2.2 uT
  const MagnitudeSpreadSplit wrong = SplitMagnitudeSpread(corrected(dh));
  // The dance is not a uniform sphere and the slow part decorrelates a
  // little over 15 samples (0.45 rad): 25 %.
  EXPECT_NEAR(wrong.slow_pct, 100.0 * dh.norm() / std::sqrt(3.0) / f,
              0.25 * 100.0 * dh.norm() / std::sqrt(3.0) / f);
  EXPECT_NEAR(wrong.noise_pct, exact.noise_pct, 0.2 * exact.noise_pct);
}

TEST(MagCalibrationTest, TooFewSamplesIsARuntimeError) {
  const std::vector<Eigen::Vector3d> mag(5, Eigen::Vector3d(1, 2, 3));
  EXPECT_THROW(CalibrateMagnetometer(mag), RuntimeError);
}

}  // namespace
}  // namespace magmap
