// `magmap calibrate` end to end through the built binary: the JSON output
// on a simulated dance, the failure messages (exit 1, the gate named, an
// instruction), the profile file, and the real captures in ../shared/data.
#include <cmath>
#include <cstdio>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "calib/calib_synth.h"
#include "cli/cli_harness.h"
#include "magmap/calib/device_profile.h"
#include "magmap/navcore/geomag.h"
#include "magmap/navcore/log_io.h"
#include "test_paths.h"

namespace magmap::test {
namespace {

constexpr double kLat = 46.52, kLon = 6.57;
constexpr const char* kDate = "2026-03-01";

// The WMM field where the CLI will look (ENU, uT).
Eigen::Vector3d SiteField() {
  return GeomagneticModel::LoadDefault().Evaluate(kLat, kLon, 0.0, 2026.16).FieldEnu_uT();
}

// Writes a simulated log and returns its path.
std::string WriteLog(const SensorLog& log, const std::string& name) {
  const std::string path = ::testing::TempDir() + "/" + name;
  WriteMagmapCsv(log, path);
  return path;
}

SynthDevice SiteDevice() {
  SynthDevice dev;
  dev.field_enu_uT = SiteField();
  return dev;
}

std::vector<std::string> SiteArgs(const std::string& log) {
  return {"calibrate", log, "--lat", "46.52", "--lon", "6.57", "--date", kDate};
}

TEST(CalibrateCliTest, JsonOfAGoodDance) {
  const SynthDevice dev = SiteDevice();
  const SensorLog log = SimulateLog(DanceMotion(60, 1), Eigen::Matrix3d::Identity(), dev, 100.0, 2);
  auto args = SiteArgs(WriteLog(log, "dance.csv"));
  args.push_back("--json");
  const RunResult r = RunMagmap(args);
  ASSERT_EQ(r.exit_code, 0) << r.err << r.out;
  const nlohmann::json j = nlohmann::json::parse(r.out);
  ASSERT_EQ(j.at("hard_iron_uT").size(), 3u);
  const Eigen::Vector3d h(j["hard_iron_uT"][0], j["hard_iron_uT"][1], j["hard_iron_uT"][2]);
  constexpr double kHardIronTol_uT = 0.3;  // the target
  EXPECT_LT((h - dev.distortion.hard_iron_uT).norm(), kHardIronTol_uT);
  ASSERT_EQ(j.at("soft_iron").size(), 3u);
  Eigen::Matrix3d s;
  for (int i = 0; i < 3; ++i) {
    ASSERT_EQ(j["soft_iron"][i].size(), 3u);
    for (int k = 0; k < 3; ++k) s(i, k) = j["soft_iron"][i][k];
  }
  EXPECT_LT(RelativeError(s, dev.distortion.soft_iron), 0.005);
  EXPECT_NEAR(j.at("residual_rms_uT").get<double>(), dev.mag_noise_uT, 0.1);
  EXPECT_GT(j.at("coverage_pct").get<double>(), 60.0);
  ASSERT_TRUE(j.at("gates").is_array());
  ASSERT_GE(j["gates"].size(), 5u);
  for (const auto& g : j["gates"]) {
    EXPECT_TRUE(g.contains("name") && g.contains("value") && g.contains("limit"));
    EXPECT_TRUE(g.at("passed").get<bool>()) << g.dump();
  }
  EXPECT_TRUE(j.at("passed").get<bool>());
  EXPECT_EQ(j.at("field_source"), "wmm");
}

TEST(CalibrateCliTest, WritesAProfileTheLoaderReads) {
  const SynthDevice dev = SiteDevice();
  const SensorLog log = SimulateLog(DanceMotion(40, 3), Eigen::Matrix3d::Identity(), dev, 100.0, 4);
  const std::string out = ::testing::TempDir() + "/profile.json";
  std::remove(out.c_str());
  auto args = SiteArgs(WriteLog(log, "dance2.csv"));
  args.insert(args.end(), {"--out", out});
  const RunResult r = RunMagmap(args);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("Result: calibration passed"), std::string::npos) << r.out;
  const DeviceProfile p = LoadDeviceProfile(out);
  EXPECT_TRUE(p.has_mag);
  EXPECT_TRUE(p.has_gyro);
  EXPECT_LT((p.mag.hard_iron_uT - dev.distortion.hard_iron_uT).norm(), 0.3);
  EXPECT_LT((p.gyro.bias_radps - dev.gyro_bias_radps).norm(), 1e-3);
  EXPECT_EQ(p.date, kDate);
}

TEST(CalibrateCliTest, FlatTurnsFailCoverageWithAnInstruction) {
  const SynthDevice dev = SiteDevice();
  const std::vector<MotionSegment> motion = {{3.0, Eigen::Vector3d::Zero()},
                                             {25.0, Eigen::Vector3d(0, 0, 0.6)},
                                             {3.0, Eigen::Vector3d::Zero()}};
  const SensorLog log = SimulateLog(motion, Eigen::Matrix3d::Identity(), dev, 100.0, 5);
  const std::string out = ::testing::TempDir() + "/flat_profile.json";
  std::remove(out.c_str());
  auto args = SiteArgs(WriteLog(log, "flat.csv"));
  args.insert(args.end(), {"--out", out});
  const RunResult r = RunMagmap(args);
  EXPECT_EQ(r.exit_code, 1) << r.err;
  EXPECT_EQ(CountLines(r.err.substr(r.err.find("magmap: error"))), 1) << r.err;
  EXPECT_NE(r.err.find("orientation_coverage"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("turn the device so that its"), std::string::npos) << r.err;
  EXPECT_NE(r.out.find("FAIL orientation_coverage"), std::string::npos) << r.out;
  EXPECT_EQ(std::fopen(out.c_str(), "r"), nullptr) << "a failed calibration wrote a profile";
}

TEST(CalibrateCliTest, NanoteslaLogFailsTheFieldGate) {
  const SynthDevice dev = SiteDevice();
  SensorLog log = SimulateLog(DanceMotion(30, 6), Eigen::Matrix3d::Identity(), dev, 100.0, 7);
  for (auto& m : log.mag_uT) m.v *= 1000.0;
  auto args = SiteArgs(WriteLog(log, "nanotesla.csv"));
  args.push_back("--json");
  const RunResult r = RunMagmap(args);
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("field_strength"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("nanotesla"), std::string::npos) << r.err;
  const nlohmann::json j = nlohmann::json::parse(r.out);  // the report still comes out
  EXPECT_FALSE(j.at("passed").get<bool>());
}

TEST(CalibrateCliTest, TwoDimensionalSwing) {
  const SynthDevice dev = SiteDevice();
  const std::vector<MotionSegment> motion = {{3.0, Eigen::Vector3d::Zero()},
                                             {25.0, Eigen::Vector3d(0, 0, 0.6)},
                                             {3.0, Eigen::Vector3d::Zero()}};
  const SensorLog log = SimulateLog(motion, Eigen::Matrix3d::Identity(), dev, 100.0, 8);
  auto args = SiteArgs(WriteLog(log, "swing.csv"));
  args.insert(args.end(), {"--2d", "--json"});
  const RunResult r = RunMagmap(args);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const nlohmann::json j = nlohmann::json::parse(r.out);
  EXPECT_TRUE(j.at("compass_swing").is_object());
  EXPECT_LT(j.at("swing_residual_rms_deg").get<double>(), 2.0);
}

TEST(CalibrateCliTest, BadUsageIsExit2) {
  EXPECT_EQ(RunMagmap({"calibrate", "/nonexistent.csv"}).exit_code, 2);
  const SensorLog log = SimulateLog(DanceMotion(5, 9), Eigen::Matrix3d::Identity(), SiteDevice(),
                                    100.0, 10);
  const std::string path = WriteLog(log, "small.csv");
  EXPECT_EQ(RunMagmap({"calibrate", path, "--model", "cubic"}).exit_code, 2);
  EXPECT_EQ(RunMagmap({"calibrate", path, "--lat", "46"}).exit_code, 2);
  EXPECT_EQ(RunMagmap({"calibrate", "--help"}).exit_code, 0);
}

// Real captures (../shared/data/real; see each README.md).
const std::string kTyrexCalib =
    "real/tyrex_attitude/datasets/android/calib_mag_Nexus5_d3/magnetometer.txt";

TEST(CalibrateCliTest, RealNexus5CaptureMatchesAndroidsBias) {
  const RunResult r = RunMagmap({"calibrate", SharedDataPath(kTyrexCalib), "--format", "columns",
                                 "--columns", SourcePath("maps/columns/tyrex_attitude.yaml"),
                                 "--lat", "45.187778", "--lon", "5.726945", "--height-m", "200",
                                 "--json"});
  ASSERT_FALSE(r.out.empty()) << r.err;
  const nlohmann::json j = nlohmann::json::parse(r.out);
  const Eigen::Vector3d h(j["hard_iron_uT"][0], j["hard_iron_uT"][1], j["hard_iron_uT"][2]);
  // README: Android's final bias (58.98, -56.18, 409.82) uT; a good estimate
  // lands within ~0.5 uT of it on each axis.
  constexpr double kAndroidBiasTol_uT = 1.0;
  EXPECT_LT((h - Eigen::Vector3d(58.98, -56.18, 409.82)).norm(), kAndroidBiasTol_uT) << h;
  // The target, field-magnitude spread after calibration < 1 %, on
  // means of 10 samples: per sample the phone's noise (0.7 uT) alone is 1.5 %.
  EXPECT_LT(j["magnitude_spread_block_pct"]["after"].get<double>(), 1.0);
  EXPECT_LT(j["magnitude_spread_pct"]["after"].get<double>(), 2.0);
  EXPECT_GT(j["magnitude_spread_pct"]["before"].get<double>(), 5.0);
}

TEST(CalibrateCliTest, RealPlanarCaptureFailsCoverage) {
  const RunResult r = RunMagmap({"calibrate",
                                 SharedDataPath("real/nliaudat_magcal/mag_out_sample.txt"),
                                 "--format", "columns", "--columns",
                                 SourcePath("maps/columns/nliaudat_magcal.yaml")});
  EXPECT_EQ(r.exit_code, 1) << r.err;
  EXPECT_NE(r.err.find("orientation_coverage"), std::string::npos) << r.err;
}

}  // namespace
}  // namespace magmap::test
