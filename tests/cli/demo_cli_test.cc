// `magmap demo` through the built binary: the whole story (simulate,
// calibrate, survey, solve, navigate with and without the map, evaluate,
// render; about 15 s, so the whole demo), its files, and the accuracy table: the map must beat the run without it. The demo
// must also refuse to clear a folder that is not its own.
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

#include <unistd.h>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "cli/cli_harness.h"

namespace magmap::test {
namespace {

namespace fs = std::filesystem;

std::string TempDirFor(const std::string& name) {
  const std::string d = ::testing::TempDir() + name + "_" + std::to_string(getpid());
  fs::remove_all(d);
  return d;
}

TEST(DemoCliTest, QuickDemoRunsEndToEndAndTheMapBeatsTheRunWithoutIt) {
  const std::string out = TempDirFor("demo");
  const RunResult r = RunMagmap({"demo", "--out", out, "--json"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.err.find("[1/"), std::string::npos);  // progress on stderr
  const nlohmann::json j = nlohmann::json::parse(r.out);
  // The files a user looks at next.
  for (const char* f : {"site.db", "device.json", "nav_without_map.csv", "nav_with_map.csv",
                        "nav_map_match.csv",
                        "deviation.png", "deviation.pgw", "intensity.png", "demo.json"})
    EXPECT_TRUE(fs::is_regular_file(fs::path(out) / f)) << f;
  EXPECT_GT(fs::file_size(fs::path(out) / "deviation.png"), 10000u);

  // Calibration against the simulator's device truth.
  EXPECT_LT(j["calibration"]["hard_iron_error_uT"].get<double>(), 0.3);
  EXPECT_LT(j["calibration"]["soft_iron_error_pct"].get<double>(), 0.5);
  // The dance's full turns (tumbles and turns, several axes) give every gyro
  // axis its scale; 0.5 % = 1.8 deg per full turn.
  EXPECT_LT(j["calibration"]["gyro_scale_error_pct"].get<double>(), 0.5);

  // Navigation: the map serves the compass, and the full map-aided run
  // (compass + map matching, what `navigate --site` does) beats the run
  // without the map in position; the map-corrected compass beats the
  // plain one in heading.
  const nlohmann::json& nav = j["navigation"];
  EXPECT_GT(nav["distance_m"].get<double>(), 150.0);
  EXPECT_GT(nav["with_map"]["map_used_share"].get<double>(), 0.5);
  EXPECT_LT(nav["map_match"]["mean_m"].get<double>(), nav["without_map"]["mean_m"].get<double>());
  EXPECT_LT(nav["map_match"]["final_m"].get<double>(),
            nav["without_map"]["final_m"].get<double>());
  EXPECT_LT(nav["with_map"]["heading_rms_deg"].get<double>(),
            nav["without_map"]["heading_rms_deg"].get<double>());

  // The text table is the same run's (demo.json holds it).
  std::ifstream marker(fs::path(out) / "demo.json");
  const nlohmann::json saved = nlohmann::json::parse(marker);
  EXPECT_EQ(saved["navigation"]["map_match"]["mean_m"], nav["map_match"]["mean_m"]);
  fs::remove_all(out);
}

TEST(DemoCliTest, RefusesAFolderThatHoldsSomethingElse) {
  const std::string out = TempDirFor("demo_foreign");
  fs::create_directories(out);
  std::ofstream(fs::path(out) / "thesis.tex") << "do not delete";
  const RunResult r = RunMagmap({"demo", "--out", out});
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_EQ(CountLines(r.err), 1) << r.err;
  EXPECT_NE(r.err.find("not empty"), std::string::npos) << r.err;
  EXPECT_TRUE(fs::is_regular_file(fs::path(out) / "thesis.tex"));
  fs::remove_all(out);
}

}  // namespace
}  // namespace magmap::test
