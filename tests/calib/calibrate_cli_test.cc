// `magmap calibrate` end to end through the built binary: the JSON output
// on a simulated dance, the failure messages (exit 1, the gate named, an
// instruction), the profile file, and the real captures in ../shared/data.
#include <cmath>
#include <cstdio>

#include <Eigen/Geometry>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "calib/calib_synth.h"
#include "cli/cli_harness.h"
#include "magmap/calib/device_profile.h"
#include "magmap/navcore/frames.h"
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

// --align-gyro on a dance whose magnetometer is rotated 3 deg against the
// gyro: the rotation in the JSON (profile and diagnostics) and its gate.
TEST(CalibrateCliTest, AlignGyroReportsTheRotation) {
  SynthDevice dev = SiteDevice();
  dev.distortion.r_body_mag =
      Eigen::AngleAxisd(DegToRad(3.0), Eigen::Vector3d(0.2, 1.0, -0.4).normalized())
          .toRotationMatrix();
  const SensorLog log = SimulateLog(DanceMotion(60, 11), Eigen::Matrix3d::Identity(), dev, 100.0, 12);
  auto args = SiteArgs(WriteLog(log, "misaligned.csv"));
  args.insert(args.end(), {"--align-gyro", "--json"});
  const RunResult r = RunMagmap(args);
  ASSERT_EQ(r.exit_code, 0) << r.err << r.out;
  const nlohmann::json j = nlohmann::json::parse(r.out);
  ASSERT_TRUE(j.at("mag_alignment").is_object()) << j.dump(2);
  Eigen::Matrix3d got;
  for (int i = 0; i < 3; ++i)
    for (int k = 0; k < 3; ++k) got(i, k) = j["mag_alignment"]["r_body_mag"][i][k];
  constexpr double kAlignmentTol_deg = 0.1;  // mag_alignment_test.cc: ~0.02 deg statistical
  EXPECT_LT(RadToDeg(Eigen::AngleAxisd(got.transpose() * dev.distortion.r_body_mag).angle()),
            kAlignmentTol_deg);
  EXPECT_NEAR(j["mag_alignment"]["angle_deg"].get<double>(), 3.0, kAlignmentTol_deg);
  EXPECT_TRUE(j.at("alignment").at("ok").get<bool>());
  EXPECT_LT(j["alignment"]["residual_rms_uT"].get<double>(),
            j["alignment"]["residual_rms_unaligned_uT"].get<double>());
  bool gate = false;
  for (const auto& g : j["gates"]) {
    if (g["name"] == "alignment_consistency") {
      EXPECT_TRUE(g["passed"].get<bool>()) << g.dump();
    }
    if (g["name"] == "alignment_uncertainty") {
      gate = true;
      EXPECT_TRUE(g["passed"].get<bool>()) << g.dump();
      EXPECT_EQ(g["unit"], "deg");
    }
  }
  EXPECT_TRUE(gate) << j["gates"].dump();
  // Without the flag there is no alignment in the profile.
  const RunResult plain = RunMagmap(SiteArgs(WriteLog(log, "misaligned.csv")));
  EXPECT_EQ(plain.exit_code, 0) << plain.err;
  EXPECT_EQ(plain.out.find("Alignment to the gyro"), std::string::npos) << plain.out;
}

// Turns about the vertical only cannot determine the rotation about it: the
// 2-D mode with --align-gyro is refused as usage.
TEST(CalibrateCliTest, AlignGyroWithTwoDIsAUsageError) {
  const SynthDevice dev = SiteDevice();
  const std::vector<MotionSegment> motion = {{3.0, Eigen::Vector3d::Zero()},
                                             {25.0, Eigen::Vector3d(0, 0, 0.6)},
                                             {3.0, Eigen::Vector3d::Zero()}};
  const SensorLog log = SimulateLog(motion, Eigen::Matrix3d::Identity(), dev, 100.0, 13);
  auto args = SiteArgs(WriteLog(log, "flat_align.csv"));
  args.insert(args.end(), {"--2d", "--align-gyro"});
  const RunResult r = RunMagmap(args);
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_NE(r.err.find("--align-gyro"), std::string::npos) << r.err;
}

// --site DB: the profile goes into the site database as a device (added,
// then updated on a second run), readable through `magmap device list`; the
// site's origin gives the WMM field check; a failed calibration stores
// nothing; a missing database is a usage error before any work.
TEST(CalibrateCliTest, SiteDatabaseReceivesTheProfile) {
  const std::string db = ::testing::TempDir() + "/calib_site.mmdb";
  std::remove(db.c_str());
  const RunResult created =
      RunMagmap({"site", "create", db, "--name", "lab", "--lat", "46.52", "--lon", "6.57",
                 "--date", kDate, "--extent", "0,0,20,10", "--spacing-m", "1"});
  ASSERT_EQ(created.exit_code, 0) << created.err;

  const SynthDevice dev = SiteDevice();
  const SensorLog log = SimulateLog(DanceMotion(40, 14), Eigen::Matrix3d::Identity(), dev, 100.0, 15);
  const std::string path = WriteLog(log, "site_dance.csv");
  // No --lat/--lon: the site's origin.
  const std::vector<std::string> args = {"calibrate", path,      "--date", kDate, "--site",
                                         db,          "--device-name", "phone A", "--json"};
  const RunResult r = RunMagmap(args);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.err.find("added device 'phone A'"), std::string::npos) << r.err;
  const nlohmann::json report = nlohmann::json::parse(r.out);
  EXPECT_EQ(report.at("field_source"), "wmm");
  EXPECT_NEAR(report.at("expected_field_uT").get<double>(), dev.field_enu_uT.norm(), 0.01);

  auto devices = [&] {
    const RunResult l = RunMagmap({"device", "list", db, "--json"});
    EXPECT_EQ(l.exit_code, 0) << l.err;
    return nlohmann::json::parse(l.out);
  };
  nlohmann::json list = devices();
  ASSERT_EQ(list.size(), 1u) << list.dump(2);
  EXPECT_EQ(list[0].at("name"), "phone A");
  const nlohmann::json& prof = list[0].at("profile");
  ASSERT_TRUE(prof.is_object()) << list.dump(2);
  EXPECT_EQ(prof.at("format"), "magmap-device-profile");
  const DeviceProfile p = DeviceProfileFromJson(prof.dump(), "site");
  constexpr double kHardIronTol_uT = 0.3;  // the target
  EXPECT_LT((p.mag.hard_iron_uT - dev.distortion.hard_iron_uT).norm(), kHardIronTol_uT);

  // A second calibration of the same device replaces its profile.
  const RunResult again = RunMagmap(args);
  ASSERT_EQ(again.exit_code, 0) << again.err;
  EXPECT_NE(again.err.find("updated the profile of device 'phone A'"), std::string::npos)
      << again.err;
  EXPECT_EQ(devices().size(), 1u);

  // A failed calibration (flat turns) stores nothing.
  const std::vector<MotionSegment> flat = {{3.0, Eigen::Vector3d::Zero()},
                                           {25.0, Eigen::Vector3d(0, 0, 0.6)},
                                           {3.0, Eigen::Vector3d::Zero()}};
  const std::string flat_path =
      WriteLog(SimulateLog(flat, Eigen::Matrix3d::Identity(), dev, 100.0, 16), "site_flat.csv");
  const RunResult failed = RunMagmap(
      {"calibrate", flat_path, "--date", kDate, "--site", db, "--device-name", "phone B"});
  EXPECT_EQ(failed.exit_code, 1) << failed.err;
  EXPECT_EQ(devices().size(), 1u);

  const RunResult missing = RunMagmap({"calibrate", path, "--site", db + ".missing"});
  EXPECT_EQ(missing.exit_code, 2) << missing.err;
  EXPECT_EQ(missing.err.find("calibrating"), std::string::npos) << "worked before failing";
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
  // The target, field-magnitude spread after calibration < 1 % per
  // sample, is out of reach on this phone: its noise along the field alone
  // is ~1.5 % (0.7 uT). What the calibration controls is the slow
  // (orientation-dependent) part of the spread: it must be small, and the
  // calibrated spread must be the noise.
  constexpr double kSlowSpreadTol_pct = 0.5;  // a 0.4-uT hard-iron error gives ~0.5 %
  EXPECT_LT(j["magnitude_spread_split_pct"]["slow"].get<double>(), kSlowSpreadTol_pct);
  EXPECT_NEAR(j["magnitude_spread_split_pct"]["noise"].get<double>(),
              j["magnitude_spread_pct"]["after"].get<double>(), 0.1);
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
