// `magmap simulate` through the built binary: every shipped scenario runs
// (shortened), its logs read back through navcore's readers with no problems
// and with the scenario's rates and durations, the same seed gives the same
// bytes, and bad input gives exit code 2 naming the file and line.
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "cli/cli_harness.h"
#include "magmap/navcore/log_io.h"
#include "test_paths.h"

namespace magmap::test {
namespace {

namespace fs = std::filesystem;

std::string TempDir(const std::string& name) {
  const fs::path d = fs::path(::testing::TempDir()) / ("magmap_sim_" + name);
  fs::remove_all(d);
  return d.string();
}

std::string Problems(const SensorLog& log) {
  std::string s;
  for (const LogProblem& p : log.problems)
    s += p.file + ":" + std::to_string(p.line) + " " + p.field + " " + p.kind + " " + p.message +
         "\n";
  return s;
}

bool HasLogInfo() {
  const RunResult r = RunMagmap({"log", "info", "--help"});
  return r.exit_code == 0;
}

constexpr double kDuration_s = 20.0;

TEST(SimCliTest, EveryShippedScenarioSimulatesAndReadsBack) {
  const bool log_info = HasLogInfo();
  for (const char* name : {"demo-building", "athletic-track", "residential-loop", "dr-loop",
                           "campus", "calibration-dance"}) {
    SCOPED_TRACE(name);
    const std::string out = TempDir(name);
    const RunResult r = RunMagmap({"simulate", SourcePath(std::string("maps/") + name + ".yaml"),
                                   "--out", out, "--seed", "2", "--duration-s",
                                   std::to_string(kDuration_s), "--no-grid", "--json"});
    ASSERT_EQ(r.exit_code, 0) << r.err;
    EXPECT_NE(r.err.find("route"), std::string::npos);  // progress on stderr
    const auto j = nlohmann::json::parse(r.out);
    ASSERT_FALSE(j["routes"].empty());
    for (const auto& route : j["routes"]) {
      const fs::path dir = route["dir"].get<std::string>();
      SCOPED_TRACE(dir.string());
      for (const auto& f : route["files"]) EXPECT_TRUE(fs::exists(dir / f.get<std::string>()));
      // The project's CSV round-trips with no problems.
      const SensorLog csv = ReadLog((dir / "log.csv").string());
      EXPECT_TRUE(csv.problems.empty()) << Problems(csv);
      EXPECT_EQ(csv.acc_mps2.size(), route["sensors"]["acc"]["count"].get<std::size_t>());
      EXPECT_EQ(csv.mag_uT.size(), route["sensors"]["mag"]["count"].get<std::size_t>());
      EXPECT_EQ(csv.gnss.size(), route["sensors"]["gnss"]["count"].get<std::size_t>());
      EXPECT_EQ(csv.reference.size(), route["checkpoints"].get<std::size_t>());
      EXPECT_NEAR(csv.Duration_s(), kDuration_s, 0.011);
      // The IPIN layout too (POSI lines are the checkpoints).
      const SensorLog ipin = ReadLog((dir / "log_ipin.txt").string());
      EXPECT_TRUE(ipin.problems.empty()) << Problems(ipin);
      EXPECT_EQ(ipin.acc_mps2.size(), csv.acc_mps2.size());
      EXPECT_EQ(ipin.reference.size(), csv.reference.size());
      if (!log_info) continue;
      const RunResult info = RunMagmap({"log", "info", (dir / "log.csv").string(), "--json"});
      ASSERT_EQ(info.exit_code, 0) << info.err;
      const auto ji = nlohmann::json::parse(info.out);
      for (const char* s : {"acc", "gyro", "mag", "pressure"}) {
        const double expect = route["sensors"][s]["rate_hz"].get<double>();
        EXPECT_NEAR(ji["sensors"][s]["rate_hz"].get<double>(), expect, 1e-6 * expect) << s;
        EXPECT_EQ(ji["sensors"][s]["count"].get<std::size_t>(),
                  route["sensors"][s]["count"].get<std::size_t>())
            << s;
      }
    }
  }
}

TEST(SimCliTest, RatesMatchTheScenario) {
  const std::string out = TempDir("rates");
  const RunResult r = RunMagmap({"simulate", "demo-building", "--out", out, "--duration-s", "10",
                                 "--route", "navigation", "--no-grid", "--json"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  ASSERT_EQ(j["routes"].size(), 1u);
  const auto& s = j["routes"][0]["sensors"];
  EXPECT_NEAR(s["acc"]["rate_hz"].get<double>(), 100.0, 1e-9);  // demo-building: 100 Hz
  EXPECT_NEAR(s["mag"]["rate_hz"].get<double>(), 100.0, 1e-9);
  EXPECT_NEAR(s["pressure"]["rate_hz"].get<double>(), 25.0, 1e-9);
  EXPECT_NEAR(s["acc"]["duration_s"].get<double>(), 10.0, 1e-9);
  EXPECT_EQ(s["gnss"]["count"].get<int>(), 0);  // indoors the whole time
}

TEST(SimCliTest, SameSeedGivesTheSameBytes) {
  const std::string a = TempDir("seed_a"), b = TempDir("seed_b"), c = TempDir("seed_c");
  for (const auto& [dir, seed] : {std::pair{a, "7"}, std::pair{b, "7"}, std::pair{c, "8"}}) {
    const RunResult r = RunMagmap({"simulate", SourcePath("maps/athletic-track.yaml"), "--out",
                                   dir, "--seed", seed, "--duration-s", "30"});
    ASSERT_EQ(r.exit_code, 0) << r.err;
  }
  int files = 0;
  for (const auto& e : fs::recursive_directory_iterator(a)) {
    if (!e.is_regular_file() || e.path().filename() == "summary.json") continue;
    const fs::path rel = fs::relative(e.path(), a);
    EXPECT_EQ(Slurp(e.path()), Slurp(fs::path(b) / rel)) << rel;
    ++files;
  }
  EXPECT_GE(files, 9);  // 8 route files and the grid
  EXPECT_NE(Slurp(fs::path(a) / "track" / "log.csv"), Slurp(fs::path(c) / "track" / "log.csv"));
  // The site does not depend on the run seed.
  EXPECT_EQ(Slurp(fs::path(a) / "field" / "floor_0.csv"), Slurp(fs::path(c) / "field" / "floor_0.csv"));
}

TEST(SimCliTest, BadScenarioGivesExitCode2WithFileAndLine) {
  const std::string path = ::testing::TempDir() + "bad_scenario.yaml";
  std::ofstream(path) << "site:\n  origin: {lat_deg: 46.5, lon_deg: 6.5}\n  date: 2026-06-01\n"
                         "routes:\n  - name: a\n    points: [[0, 0], [10, 0]]\n    speeed: 2\n";
  const RunResult r = RunMagmap({"simulate", path, "--out", TempDir("bad")});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find(path + ":7: field 'routes[0].speeed'"), std::string::npos) << r.err;
  EXPECT_EQ(CountLines(r.err), 1) << r.err;
  const RunResult missing = RunMagmap({"simulate", "/nonexistent.yaml", "--out", TempDir("bad2")});
  EXPECT_EQ(missing.exit_code, 2);
  const RunResult help = RunMagmap({"simulate", "--help"});
  EXPECT_EQ(help.exit_code, 0);
  EXPECT_NE(help.out.find("--seed"), std::string::npos);
}

}  // namespace
}  // namespace magmap::test
