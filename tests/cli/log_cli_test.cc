// `magmap log info` and `magmap log convert` through the built binary: the
// JSON summary on real files, the problem summary, --strict's exit code 2
// with one error line, and conversions that read back identically.
#include <gtest/gtest.h>

#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>

#include "cli/cli_harness.h"
#include "magmap/navcore/log_io.h"
#include "test_paths.h"

namespace magmap::test {
namespace {

std::string Ipin01() {
  return SharedDataPath("real/ipin2023_t3/logfiles/IPIN2023_T3_TrainingTrial01_repetition01.txt");
}
std::string Ipin51() {
  return SharedDataPath("real/ipin2023_t3/logfiles/IPIN2023_T3_TrainingTrial51_repetition02.txt");
}
std::string Ilc() {
  return SharedDataPath(
      "real/ilc2020_msft/data/site1/F1/path_data_files/5dd9ef829191710006b5707a.txt");
}

std::string Scratch(const std::string& name, const std::string& text = "") {
  const std::string path = ::testing::TempDir() + "magmap_log_cli_" + name;
  if (!text.empty()) std::ofstream(path, std::ios::binary) << text;
  return path;
}

TEST(LogCliTest, HelpIsThere) {
  for (const char* sub : {"info", "convert"}) {
    const RunResult r = RunMagmap({"log", sub, "--help"});
    EXPECT_EQ(r.exit_code, 0) << sub;
    EXPECT_NE(r.out.find("--strict"), std::string::npos) << r.out;
  }
}

TEST(LogCliTest, InfoJsonOnARealIpinLog) {
  const RunResult r = RunMagmap({"log", "info", Ipin51(), "--json"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const nlohmann::json j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["format"], "ipin");
  const SensorLog log = ReadLog(Ipin51());  // the library's view of the same file
  const nlohmann::json& s = j["sensors"];
  for (const char* name : {"acc", "gyro", "mag", "pressure", "gnss", "reference"}) {
    ASSERT_TRUE(s.contains(name)) << name;
    EXPECT_TRUE(s[name].contains("count")) << name;
    EXPECT_TRUE(s[name].contains("rate_hz")) << name;
  }
  EXPECT_EQ(s["acc"]["count"], log.acc_mps2.size());
  EXPECT_EQ(s["pressure"]["count"], log.pressure.size());
  EXPECT_EQ(s["reference"]["count"], 16u);  // 16 POSI lines in this file (README)
  EXPECT_NEAR(s["acc"]["rate_hz"].get<double>(), 50.0, 0.5);
  EXPECT_NEAR(s["pressure"]["rate_hz"].get<double>(), 10.0, 0.2);
  const double median = s["mag"]["field_uT"]["median"];
  EXPECT_GT(median, 20.0);  // the earth field indoors
  EXPECT_LT(median, 70.0);
  EXPECT_EQ(s["reference"]["floors"], nlohmann::json::array({-2, -1, 0}));
  EXPECT_GT(j["skipped_tags"]["WIFI"].get<int>(), 0);
  EXPECT_GT(s["gnss"]["coverage"].get<double>(), 0.5);
}

TEST(LogCliTest, InfoTextOnAnIlcTrace) {
  const RunResult r = RunMagmap({"log", "info", Ilc()});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  for (const char* piece : {"ilc2020", "OPPO PBCM10", "mag_raw", "reference: 17 points",
                            "field magnitude", "TYPE_WIFI"})
    EXPECT_NE(r.out.find(piece), std::string::npos) << piece << "\n" << r.out;
}

TEST(LogCliTest, ProblemsAreSummarisedAndStrictFailsWithExitCode2) {
  const std::string path = Scratch("bad.csv",
                                   "# magmap-log v1\n"
                                   "acc,0,0,0,9.8\n"
                                   "acc,0.01,0,nan,9.8\n"
                                   "acc,0.02,0,0,9.8\n");
  const RunResult lax = RunMagmap({"log", "info", path});
  EXPECT_EQ(lax.exit_code, 0) << lax.err;
  EXPECT_NE(lax.err.find(path + ":3: field 'acc.y'"), std::string::npos) << lax.err;
  EXPECT_NE(lax.out.find("acc"), std::string::npos);

  const RunResult strict = RunMagmap({"log", "info", path, "--strict"});
  EXPECT_EQ(strict.exit_code, 2);
  EXPECT_EQ(CountLines(strict.err), 1) << strict.err;
  EXPECT_NE(strict.err.find(path + ":3: field 'acc.y'"), std::string::npos) << strict.err;

  const RunResult conv = RunMagmap({"log", "convert", path, Scratch("bad_out.csv"), "--strict"});
  EXPECT_EQ(conv.exit_code, 2);
}

TEST(LogCliTest, BadUsageIsExitCode2) {
  EXPECT_EQ(RunMagmap({"log", "info", "/nonexistent/file.txt"}).exit_code, 2);
  EXPECT_EQ(RunMagmap({"log", "info", Ipin01(), "--format", "xlsx"}).exit_code, 2);
  EXPECT_EQ(RunMagmap({"log", "info", Ipin01(), "--format", "columns"}).exit_code, 2);
  EXPECT_EQ(RunMagmap({"log", "convert", Ipin01(), Scratch("x.gpx"), "--to", "gpx"}).exit_code, 2);
  const RunResult undetectable = RunMagmap({"log", "info", Scratch("plain.csv", "time,ax\n0,1\n")});
  EXPECT_EQ(undetectable.exit_code, 2);
  EXPECT_NE(undetectable.err.find("--format"), std::string::npos) << undetectable.err;
}

TEST(LogCliTest, ConvertToCsvAndIpinKeepsTheSamples) {
  const std::string csv = Scratch("conv.csv");
  const RunResult a = RunMagmap({"log", "convert", Ilc(), csv});
  ASSERT_EQ(a.exit_code, 0) << a.err;
  EXPECT_NE(a.err.find("wrote"), std::string::npos);
  const SensorLog original = ReadLog(Ilc());
  const SensorLog converted = ReadLog(csv);
  EXPECT_EQ(converted.format, "csv");
  ASSERT_EQ(converted.mag_raw_uT.size(), original.mag_raw_uT.size());
  EXPECT_EQ(converted.mag_raw_uT.back().v, original.mag_raw_uT.back().v);
  EXPECT_EQ(converted.reference.back().east_m, original.reference.back().east_m);

  const std::string ipin = Scratch("conv.txt");
  const RunResult b = RunMagmap({"log", "convert", csv, ipin, "--to", "ipin"});
  ASSERT_EQ(b.exit_code, 0) << b.err;
  // IPIN has no raw magnetometer or local-only reference points: said so.
  EXPECT_NE(b.err.find("mag_raw"), std::string::npos) << b.err;
  EXPECT_NE(b.err.find("reference without lat/lon"), std::string::npos) << b.err;
  const SensorLog back = ReadLog(ipin);
  EXPECT_EQ(back.acc_mps2.size(), original.acc_mps2.size());
  EXPECT_EQ(back.acc_mps2.back().t_s, original.acc_mps2.back().t_s);
  EXPECT_EQ(back.acc_mps2.back().v, original.acc_mps2.back().v);
  EXPECT_TRUE(back.mag_raw_uT.empty());
}

}  // namespace
}  // namespace magmap::test
