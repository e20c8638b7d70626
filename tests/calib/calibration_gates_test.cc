// Quality gates: the equal-area partition, and each gate failing on data
// made to fail it, with an instruction rather than "fit failed".
#include "magmap/calib/calibration_gates.h"

#include <cmath>
#include <random>

#include <gtest/gtest.h>

#include "calib/calib_synth.h"
#include "magmap/calib/device_calibration.h"

namespace magmap {
namespace {

using test::DistortedField;
using test::RandomRotations;

const Gate* FindGate(const std::vector<Gate>& gates, const std::string& name) {
  for (const Gate& g : gates)
    if (g.name == name) return &g;
  return nullptr;
}

struct GateRun {
  MagCalibrationSummary mag;
  CoverageSummary coverage;
  std::vector<Gate> gates;
};

GateRun RunGates(const std::vector<Eigen::Vector3d>& mag, double field_uT,
                 AxisConvention axes = AxisConvention::kFlu) {
  GateRun r;
  MagCalibrationOptions options;
  options.field_uT = field_uT;
  r.mag = CalibrateMagnetometer(mag, options);
  std::vector<Eigen::Vector3d> corrected;
  for (const auto& m : mag) corrected.push_back(r.mag.calibration.Correct(m));
  r.coverage = SphereCoverage(corrected, axes);
  const double inclination_deg = 63.0;
  r.gates = EvaluateMagGates(r.mag, r.coverage, GateLimits{}, field_uT,
                             std::isfinite(field_uT) ? inclination_deg : NAN, axes);
  return r;
}

TEST(HealpixTest, RegionsHaveEqualArea) {
  std::mt19937 rng(7);
  std::normal_distribution<double> g(0.0, 1.0);
  constexpr int kNside = 2, kRegions = 48, kPerRegion = 2000;
  std::vector<int> counts(kRegions, 0);
  for (int i = 0; i < kRegions * kPerRegion; ++i) {
    const int idx = HealpixRingIndex(kNside, Eigen::Vector3d(g(rng), g(rng), g(rng)));
    ASSERT_GE(idx, 0);
    ASSERT_LT(idx, kRegions);
    ++counts[idx];
  }
  // Binomial spread sqrt(2000) = 45; 5 sigma.
  constexpr int kCountTol = 225;
  for (int c : counts) EXPECT_NEAR(c, kPerRegion, kCountTol);
}

TEST(HealpixTest, EveryCentreFallsInItsOwnRegion) {
  for (int nside : {1, 2, 4}) {
    for (int i = 0; i < 12 * nside * nside; ++i) {
      const Eigen::Vector3d c = HealpixRingCenter(nside, i);
      EXPECT_NEAR(c.norm(), 1.0, 1e-12);
      EXPECT_EQ(HealpixRingIndex(nside, c), i) << "nside " << nside;
    }
  }
}

TEST(CalibrationGatesTest, AGoodDancePassesEveryGate) {
  const Eigen::Vector3d f = test::LausanneFieldEnu_uT();
  const auto mag = DistortedField(RandomRotations(2000, 1), f, test::TypicalDistortion(), 0.3, 2);
  const GateRun r = RunGates(mag, f.norm());
  for (const Gate& g : r.gates) EXPECT_TRUE(g.passed) << FormatGate(g);
  EXPECT_TRUE(AllGatesPassed(r.gates));
  EXPECT_GT(r.coverage.coverage_pct, 95.0);
}

TEST(CalibrationGatesTest, FlatTurnsFailCoverageAndSayWhichSideToTurn) {
  const Eigen::Vector3d f = test::LausanneFieldEnu_uT();
  const auto mag =
      DistortedField(test::FlatRotations(2000, 3), f, test::TypicalDistortion(), 0.3, 4);
  const GateRun r = RunGates(mag, f.norm());
  const Gate* cov = FindGate(r.gates, "orientation_coverage");
  ASSERT_NE(cov, nullptr);
  EXPECT_FALSE(cov->passed);
  EXPECT_LE(cov->value, 30.0);  // one ring of regions: 12 of 48
  // The advice names sides of the device and where to point them.
  ASSERT_FALSE(r.coverage.missing_sides.empty());
  EXPECT_NE(cov->advice.find("turn the device so that its " + r.coverage.missing_sides[0].side +
                             " points down"),
            std::string::npos)
      << cov->advice;
  EXPECT_FALSE(AllGatesPassed(r.gates));
}

TEST(CalibrationGatesTest, AMagnetMovedHalfwayFailsTheResidualGate) {
  const Eigen::Vector3d f = test::LausanneFieldEnu_uT();
  const MagCalibration before = test::TypicalDistortion();
  MagCalibration after = before;
  after.hard_iron_uT += Eigen::Vector3d(6.0, -4.0, 3.0);  // a magnet clasp closed
  auto mag = DistortedField(RandomRotations(1000, 5), f, before, 0.3, 6);
  const auto second = DistortedField(RandomRotations(1000, 7), f, after, 0.3, 8);
  mag.insert(mag.end(), second.begin(), second.end());
  const GateRun r = RunGates(mag, f.norm());
  const Gate* rms = FindGate(r.gates, "residual_rms");
  ASSERT_NE(rms, nullptr);
  EXPECT_FALSE(rms->passed) << FormatGate(*rms);
  EXPECT_NE(rms->advice.find("magnet"), std::string::npos) << rms->advice;
  EXPECT_NE(rms->advice.find("repeat"), std::string::npos) << rms->advice;
}

TEST(CalibrationGatesTest, NanoteslaDataFailTheFieldGateAndSaySo) {
  const Eigen::Vector3d f = test::LausanneFieldEnu_uT();
  auto mag = DistortedField(RandomRotations(1000, 9), f, test::TypicalDistortion(), 0.3, 10);
  for (auto& m : mag) m *= 1000.0;  // the log was in nT
  for (double field : {f.norm(), std::nan("")}) {  // with and without a location
    const GateRun r = RunGates(mag, field);
    const Gate* g = FindGate(r.gates, std::isfinite(field) ? "field_strength"
                                                           : "field_strength_plausible");
    ASSERT_NE(g, nullptr);
    EXPECT_FALSE(g->passed) << FormatGate(*g);
    EXPECT_NE(g->advice.find("nanotesla"), std::string::npos) << g->advice;
  }
}

TEST(CalibrationGatesTest, ImplausibleSoftIronFailsTheConditionGate) {
  const Eigen::Vector3d f = test::LausanneFieldEnu_uT();
  MagCalibration strong = test::TypicalDistortion();
  strong.soft_iron = Eigen::Vector3d(1.7, 1.0, 0.9).asDiagonal();
  const auto mag = DistortedField(RandomRotations(1000, 11), f, strong, 0.3, 12);
  const GateRun r = RunGates(mag, f.norm());
  const Gate* g = FindGate(r.gates, "soft_iron_condition");
  ASSERT_NE(g, nullptr);
  EXPECT_FALSE(g->passed);
  EXPECT_NEAR(g->value, 1.7 / 0.9, 0.01);
}

TEST(CalibrationGatesTest, AHugeOffsetFailsTheHardIronGate) {
  const Eigen::Vector3d f = test::LausanneFieldEnu_uT();
  MagCalibration magnet = test::TypicalDistortion();
  magnet.hard_iron_uT = Eigen::Vector3d(300.0, -200.0, 1500.0);
  const auto mag = DistortedField(RandomRotations(1000, 13), f, magnet, 0.3, 14);
  const GateRun r = RunGates(mag, f.norm());
  const Gate* g = FindGate(r.gates, "hard_iron_magnitude");
  ASSERT_NE(g, nullptr);
  EXPECT_FALSE(g->passed);
  EXPECT_NE(g->advice.find("remove it"), std::string::npos);
}

TEST(CalibrationGatesTest, SideNamesFollowTheAxisConvention) {
  EXPECT_EQ(BodySideName(AxisConvention::kAndroid, 2, 1), "screen");
  EXPECT_EQ(BodySideName(AxisConvention::kAndroid, 1, 1), "top edge");
  EXPECT_EQ(BodySideName(AxisConvention::kFlu, 0, 1), "front");
  EXPECT_EQ(BodySideName(AxisConvention::kFrd, 2, 1), "bottom");
  EXPECT_EQ(BodySideName(AxisConvention::kUnknown, 1, -1), "-y axis");
}

}  // namespace
}  // namespace magmap
