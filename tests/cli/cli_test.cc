// The magmap command line through the built binary: help, version, exit
// codes, error lines, and the declination command against the model.
#include <cmath>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "cli/cli_harness.h"
#include "magmap/navcore/geomag.h"
#include "test_paths.h"

namespace magmap::test {
namespace {

TEST(CliTest, HelpListsTheSubcommandsAndExitCodes) {
  const RunResult r = RunMagmap({"--help"});
  EXPECT_EQ(r.exit_code, 0);
  for (const char* cmd : {"declination", "demo"}) EXPECT_NE(r.out.find(cmd), std::string::npos);
  EXPECT_NE(r.out.find("Exit codes"), std::string::npos);
  EXPECT_NE(r.out.find("2  bad usage"), std::string::npos);
}

TEST(CliTest, EverySubcommandHasHelp) {
  for (const char* cmd : {"declination", "demo"}) {
    const RunResult r = RunMagmap({cmd, "--help"});
    EXPECT_EQ(r.exit_code, 0) << cmd;
    EXPECT_NE(r.out.find("Usage"), std::string::npos) << cmd;
  }
}

TEST(CliTest, PrintsTheVersion) {
  const RunResult r = RunMagmap({"--version"});
  EXPECT_EQ(r.exit_code, 0);
  EXPECT_EQ(r.out.rfind("magmap 0.", 0), 0u) << r.out;
}

TEST(CliTest, BadUsageGivesExitCode2AndOneClearLine) {
  struct Case {
    std::vector<std::string> args;
    std::string expect;  // a piece of the error line
  };
  const std::vector<Case> cases = {
      {{}, "subcommand"},
      {{"no-such-command"}, "no-such-command"},
      {{"declination", "--lon", "6"}, "--lat"},
      {{"declination", "--lat", "abc", "--lon", "6"}, "--lat"},
      {{"declination", "--lat", "95", "--lon", "6"}, "--lat"},
      {{"declination", "--lat", "46", "--lon", "6", "--date", "2026-02-30"}, "--date"},
      {{"declination", "--lat", "46", "--lon", "6", "--height-m", "nan"}, "--height-m"},
      {{"declination", "--lat", "46", "--lon", "6", "--model", "/nonexistent.cof"},
       "/nonexistent.cof"},
  };
  for (const auto& c : cases) {
    const RunResult r = RunMagmap(c.args);
    std::string joined;
    for (const auto& a : c.args) joined += a + " ";
    const int expected_code = c.expect == "/nonexistent.cof" ? 1 : 2;
    EXPECT_EQ(r.exit_code, expected_code) << joined << "\n" << r.err;
    EXPECT_EQ(CountLines(r.err), 1) << joined << "\n" << r.err;
    EXPECT_NE(r.err.find("error"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find(c.expect), std::string::npos) << joined << "\n" << r.err;
    EXPECT_TRUE(r.out.empty()) << r.out;
  }
}

TEST(CliTest, BadModelFileNamesTheFileLineAndField) {
  const std::string path = ::testing::TempDir() + "broken.cof";
  std::FILE* f = std::fopen(path.c_str(), "w");
  std::fputs("2025.0 WMM-X 11/13/2024\n 1 0 -29351.8 0.0 abc 0.0\n", f);
  std::fclose(f);
  const RunResult r = RunMagmap({"declination", "--lat", "46", "--lon", "6", "--date",
                                 "2026-01-01", "--model", path});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find(path + ":2: field 'gdot'"), std::string::npos) << r.err;
}

TEST(CliTest, DeclinationJsonAgreesWithTheModel) {
  const RunResult r = RunMagmap({"declination", "--lat", "46.5191", "--lon", "6.5668",
                                 "--height-m", "400", "--date", "2026-06-01", "--json"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  const auto model = GeomagneticModel::LoadCof(SourcePath("maps/models/WMM2025.COF"));
  const auto e = model.Evaluate(46.5191, 6.5668, 400.0, DecimalYear({2026, 6, 1}));
  EXPECT_NEAR(j.at("declination_deg").get<double>(), e.declination_deg, 1e-9);
  EXPECT_NEAR(j.at("inclination_deg").get<double>(), e.inclination_deg, 1e-9);
  EXPECT_NEAR(j.at("intensity_nT").get<double>(), e.total_nT, 1e-6);
  EXPECT_NEAR(j.at("north_nT").get<double>(), e.north_nT, 1e-6);
  EXPECT_NEAR(j.at("east_nT").get<double>(), e.east_nT, 1e-6);
  EXPECT_NEAR(j.at("down_nT").get<double>(), e.down_nT, 1e-6);
  // Lausanne in 2026: declination a little over 3 degrees east, I ~ 63 deg.
  EXPECT_GT(e.declination_deg, 2.5);
  EXPECT_LT(e.declination_deg, 4.0);
  EXPECT_NEAR(e.inclination_deg, 63.0, 1.0);
  EXPECT_TRUE(r.err.empty()) << r.err;
}

TEST(CliTest, DeclinationMatchesAnOfficialTestPoint) {
  // WMM2025 test values: 2025.0, 0 km, lat -80, lon 240 ... use the text
  // output on the first official point (2025.0, 28 km, 89 N, 121 W).
  const RunResult r = RunMagmap({"declination", "--lat", "89", "--lon", "-121", "--height-m",
                                 "28000", "--date", "2025-01-01", "--json"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_NEAR(j.at("declination_deg").get<double>(), -99.77, 0.01);
  EXPECT_NEAR(j.at("inclination_deg").get<double>(), 88.47, 0.01);
  EXPECT_NEAR(j.at("north_nT").get<double>(), -255.388723, 1.0);
}

TEST(CliTest, WarnsOutsideTheModelValidity) {
  const RunResult r =
      RunMagmap({"declination", "--lat", "46", "--lon", "6", "--date", "2031-01-01"});
  EXPECT_EQ(r.exit_code, 0);
  EXPECT_NE(r.err.find("outside the validity"), std::string::npos) << r.err;
  EXPECT_NE(r.out.find("declination"), std::string::npos);
}

TEST(CliTest, TextOutputShowsAllElements) {
  const RunResult r =
      RunMagmap({"declination", "--lat", "46", "--lon", "6", "--date", "2026-01-01"});
  ASSERT_EQ(r.exit_code, 0);
  for (const char* s : {"declination D", "inclination I", "intensity   F", "north       X",
                        "east        Y", "down        Z"})
    EXPECT_NE(r.out.find(s), std::string::npos) << s;
}

TEST(CliTest, BenchRunnerQuickRunProducesTables) {
  // A build with MAGMAP_BUILD_BENCH off (CI's sanitizer build) has no runner.
  if (BenchBinary().empty()) GTEST_SKIP() << "magmap_bench is not built (MAGMAP_BUILD_BENCH=OFF)";
  const RunResult r = ::magmap::test::Run(BenchBinary(), {"--quick", "--repeats", "1", "--filter", "Geodesy"});
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("| case | metric | median"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("WMM2025"), std::string::npos);
}

}  // namespace
}  // namespace magmap::test
