// `magmap survey import`, `magmap map solve` and the export of the solved
// map, end to end through the built binary on a real SQLite file, with a
// short simulated survey of the demo building; and a failed solve that must
// leave the previous map as it was.
#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "cli/cli_harness.h"
#include "store/store_test_util.h"
#include "test_paths.h"

namespace magmap::test {
namespace {

std::string ReadFile(const std::string& path) {
  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// One simulation for the whole suite (two and a half minutes of the
// survey route: the first three lanes).
class SurveyCliTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new ScratchDir();
    const RunResult r = RunMagmap({"simulate", SourcePath("maps/demo-building.yaml"), "--out",
                                   dir_->File("sim"), "--duration-s", "150"});
    ASSERT_EQ(r.exit_code, 0) << r.err;
  }
  static void TearDownTestSuite() {
    delete dir_;
    dir_ = nullptr;
  }
  std::string Survey(const std::string& f) const { return dir_->File("sim/survey/" + f); }
  std::string CreateSite(const std::string& name) const {
    const std::string db = dir_->File(name);
    const RunResult r =
        RunMagmap({"site", "create", db, "--name", "demo", "--lat", "46.51910", "--lon",
                   "6.56680", "--height-m", "400", "--date", "2026-06-01", "--extent",
                   "-1,-1,57,9", "--spacing-m", "0.5", "--floors", "2", "--floor-height-m", "4"});
    EXPECT_EQ(r.exit_code, 0) << r.err;
    return db;
  }
  static ScratchDir* dir_;
};
ScratchDir* SurveyCliTest::dir_ = nullptr;

TEST_F(SurveyCliTest, ImportSolveAndExport) {
  const std::string db = CreateSite("a.db");
  RunResult r = RunMagmap({"survey", "import", db, Survey("log.csv"), "--reference",
                           Survey("truth_trajectory.csv"), "--floor", "0", "--json"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const nlohmann::json imp = nlohmann::json::parse(r.out);
  EXPECT_EQ(imp["survey_id"], 1);
  EXPECT_EQ(imp["frame"], "body");
  EXPECT_EQ(imp["reference"], "trajectory");
  EXPECT_GT(imp["windows"].get<int>(), 500);
  EXPECT_GT(imp["heading_observations"].get<int>(), 20);

  r = RunMagmap({"map", "solve", db, "--floor", "0", "--label", "first", "--json"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.err.find("iteration"), std::string::npos) << "progress on stderr: " << r.err;
  const nlohmann::json rep = nlohmann::json::parse(r.out);
  EXPECT_EQ(rep["version"], 1);
  EXPECT_TRUE(rep["success"].get<bool>());
  EXPECT_LT(rep["rms_after_uT"].get<double>(), rep["rms_before_uT"].get<double>());
  ASSERT_EQ(rep["tracks"].size(), 1u);
  const nlohmann::json& t = rep["tracks"][0];
  // The simulated device's hard iron is (12, -25, 40) uT.
  EXPECT_NEAR(t["hard_iron_uT"][0].get<double>(), 12.0, 1.5);
  EXPECT_NEAR(t["hard_iron_uT"][1].get<double>(), -25.0, 1.5);
  EXPECT_TRUE(t.contains("heading_offset_deg"));
  EXPECT_TRUE(t.contains("mean_gyro_bias_deg_s"));

  // The report is the map's statistics.
  r = RunMagmap({"map", "show", db, "--json"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const nlohmann::json show = nlohmann::json::parse(r.out);
  EXPECT_EQ(show["label"], "first");
  EXPECT_EQ(show["statistics"]["tracks"].size(), 1u);
  EXPECT_EQ(show["surveys"], nlohmann::json::array({1}));
  std::vector<std::string> layers;
  for (const nlohmann::json& l : show["floors"][0]["layers"]) layers.push_back(l["name"]);
  for (const char* want : {"F_E_uT", "F_N_uT", "F_U_uT", "deviation_deg", "sigma_deviation_deg",
                           "intensity_uT", "anomaly_uT", "inclination_deg", "coverage_m"})
    EXPECT_NE(std::find(layers.begin(), layers.end(), want), layers.end()) << want;

  const std::string csv = dir_->File("a.csv");
  r = RunMagmap({"map", "export", db, "--out", csv});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  std::istringstream in(ReadFile(csv));
  std::string line;
  std::getline(in, line);
  EXPECT_EQ(line.rfind("floor,east_m,north_m,lat_deg,lon_deg,F_E_uT,F_N_uT,F_U_uT,deviation_deg,"
                       "sigma_deviation_deg,coverage_m",
                       0),
            0u);
  int rows = 0, near_path = 0;
  while (std::getline(in, line)) {
    ++rows;
    std::vector<std::string> f;
    std::stringstream ls(line);
    std::string c;
    while (std::getline(ls, c, ',')) f.push_back(c);
    ASSERT_GE(f.size(), 11u);
    if (!f[10].empty() && std::stod(f[10]) < 0.5) {
      ++near_path;
      // Within half a metre of the survey the map has values and a sigma.
      EXPECT_FALSE(f[5].empty());
      EXPECT_GT(std::stod(f[9]), 0.0);
      EXPECT_LT(std::stod(f[9]), 30.0) << line;
    }
  }
  EXPECT_EQ(rows, 117 * 21);  // floor 0 only: the solve was for floor 0
  EXPECT_GT(near_path, 300);
}

TEST_F(SurveyCliTest, FailedSolveLeavesThePreviousMapIntact) {
  const std::string db = CreateSite("b.db");
  RunResult r = RunMagmap({"survey", "import", db, Survey("log.csv"), "--reference",
                           Survey("truth_trajectory.csv"), "--floor", "0"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  r = RunMagmap({"map", "solve", db, "--floor", "0", "--quiet"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const std::string before = dir_->File("before.csv"), after = dir_->File("after.csv");
  ASSERT_EQ(RunMagmap({"map", "export", db, "--out", before}).exit_code, 0);

  // The survey walked floor 0: a solve of floor 1 alone has no data and
  // fails; a solve with an invalid config fails before any work.
  r = RunMagmap({"map", "solve", db, "--floor", "1", "--quiet"});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("no survey"), std::string::npos) << r.err;
  const std::string cfg = dir_->File("bad.yaml");
  const auto solve_with = [&](const char* config) {
    std::ofstream(cfg) << config;
    return RunMagmap({"map", "solve", db, "--config", cfg});
  };
  r = solve_with("loss: cauchy\nknot_interval: 20\n");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("knot_interval"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find(":2:"), std::string::npos) << "names the line: " << r.err;
  // A zero prior sigma and crossed heading sigma factors: each named with
  // its line and key.
  r = solve_with("loss: cauchy\nwmm_prior_sigma_uT: 0\n");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find(":2: field 'wmm_prior_sigma_uT': must be > 0"), std::string::npos) << r.err;
  EXPECT_EQ(CountLines(r.err), 1) << r.err;
  r = solve_with("heading_sigma_factor_min: 2\nheading_sigma_factor_max: 1\n");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find(":2: field 'heading_sigma_factor_max'"), std::string::npos) << r.err;
  // A minimum factor above the default maximum: the key the file set.
  r = solve_with("loss: cauchy\nheading_sigma_factor_min: 5\n");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find(":2: field 'heading_sigma_factor_min': must be <= heading_sigma_factor_max (4)"),
            std::string::npos)
      << r.err;
  // A negative sigma: the rule it breaks (> 0), not only the sign.
  r = solve_with("loss_scale: -1\n");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find(":1: field 'loss_scale': must be > 0"), std::string::npos) << r.err;
  // The solver's rule for the tiles, at the line of the option.
  r = solve_with("tile_core_nodes: 4\n");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find(":1: field 'tile_core_nodes': must be >= 8"), std::string::npos) << r.err;
  EXPECT_EQ(CountLines(r.err), 1) << r.err;
  // A track-building option is known and range-checked at its line too.
  r = solve_with("checkpoint_drift_frac: -0.1\n");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find(":1: field 'checkpoint_drift_frac': must be >= 0"), std::string::npos) << r.err;
  // Declared vertical currents: an entry without north_m, an unknown key, a
  // bad or repeated value, a current outside its floor's grid (floor 1 is
  // not solved here and still judged), a floor the site lacks: each at its
  // line, before any survey is loaded.
  r = solve_with("loss: cauchy\nvertical_currents:\n  - {floor: 0, east_m: 10, north_m: 4}\n"
                 "  - {floor: 0, east_m: 12}\n");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find(":4: field 'vertical_currents[1]': each current needs east_m and north_m"),
            std::string::npos)
      << r.err;
  EXPECT_EQ(CountLines(r.err), 1) << r.err;
  r = solve_with("vertical_currents:\n  - {floor: 0, east_m: 10, north_m: 4, amps: 3}\n");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find(":2: field 'vertical_currents[0]': unknown key 'amps'"), std::string::npos)
      << r.err;
  r = solve_with("vertical_currents: 3\n");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find(":1: field 'vertical_currents': expected a list"), std::string::npos) << r.err;
  r = solve_with("vertical_currents:\n  - {floor: 0, east_m: 80, north_m: 4}\n");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find(":2: field 'vertical_currents[0]': (80, 4) lies outside the grid of floor 0"),
            std::string::npos)
      << r.err;
  EXPECT_EQ(CountLines(r.err), 1) << r.err;
  std::ofstream(cfg)
      << "vertical_currents:\n  - {floor: 0, east_m: 10, north_m: 4}\n  - {floor: 1, east_m: 10, north_m: -4}\n";
  r = RunMagmap({"map", "solve", db, "--floor", "0", "--config", cfg});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find(":3: field 'vertical_currents[1]': (10, -4) lies outside the grid of floor 1"),
            std::string::npos)
      << r.err;
  r = solve_with("vertical_currents:\n  - {floor: 0, east_m: 10, nort_m: 4}\n");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find(":2: field 'vertical_currents[0]': unknown key 'nort_m'"), std::string::npos)
      << r.err;
  r = solve_with("vertical_currents:\n  - {east_m: 10, east_m: 11, north_m: 4}\n");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find(":2: field 'vertical_currents[0].east_m': given twice"), std::string::npos)
      << r.err;
  r = solve_with("vertical_currents:\n  - {floor: 0.5, east_m: 10, north_m: 4}\n");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find(":2: field 'vertical_currents[0].floor': expected a floor index"),
            std::string::npos)
      << r.err;
  r = solve_with("vertical_currents:\n  - {east_m: 10, north_m: x}\n");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find(":2: field 'vertical_currents[0].north_m': expected metres"),
            std::string::npos)
      << r.err;
  r = solve_with("vertical_currents:\n  - {floor: 7, east_m: 10, north_m: 4}\n");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find(":2: field 'vertical_currents[0]': floor 7: the site has no such floor"),
            std::string::npos)
      << r.err;
  // Declared columns: the same rules, and a top below the foot.
  r = solve_with("magnetic_columns:\n  - {east_m: 10, north_m: 4, bottom_m: -1.6, top_m: 2.2}\n"
                 "  - {east_m: 12, north_m: 4, bottom_m: 1, top_m: 0.5}\n");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find(":3: field 'magnetic_columns[1].top_m': must be above bottom_m"),
            std::string::npos)
      << r.err;
  EXPECT_EQ(CountLines(r.err), 1) << r.err;
  r = solve_with("magnetic_columns:\n  - {east_m: 10}\n");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find(":2: field 'magnetic_columns[0]': each column needs east_m and north_m"),
            std::string::npos)
      << r.err;
  r = solve_with("magnetic_columns:\n  - {east_m: 10, north_m: 4, height_m: 3}\n");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find(":2: field 'magnetic_columns[0]': unknown key 'height_m'"), std::string::npos)
      << r.err;
  r = solve_with("magnetic_columns:\n  - {east_m: 10, north_m: 4}\n  - {east_m: 10, north_m: 90}\n");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find(":3: field 'magnetic_columns[1]': (10, 90) lies outside the grid of floor 0"),
            std::string::npos)
      << r.err;
  r = solve_with("column_core_m: 0.001\n");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find(":1: field 'column_core_m': must be within 0.01-10 m"), std::string::npos)
      << r.err;
  r = solve_with("column_reach_m: 0\n");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find(":1: field 'column_reach_m': must be > 0"), std::string::npos) << r.err;
  // Nonsense heights, and a floor the joint solve cannot take: at their line.
  r = solve_with("magnetic_columns:\n  - {east_m: 10, north_m: 4, bottom_m: -1e12}\n");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("field 'magnetic_columns': bottom_m and top_m must be within 100 m"),
            std::string::npos)
      << r.err;
  r = solve_with("tile_above_nodes: 100\nmagnetic_columns:\n  - {east_m: 10, north_m: 4}\n");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find(":3: field 'magnetic_columns[0]': declared columns need the joint solve"),
            std::string::npos)
      << r.err;
  r = solve_with("linear_solver: tiled\nmagnetic_columns:\n  - {east_m: 10, north_m: 4}\n");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find(":2: field 'magnetic_columns': the tiled solve"), std::string::npos)
      << r.err;
  // The hold-out fits have no column unknowns: refused with columns.
  r = solve_with("select_roughness: true\nmagnetic_columns:\n  - {east_m: 10, north_m: 4}\n");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("field 'magnetic_columns': the roughness by hold-out"), std::string::npos)
      << r.err;

  r = RunMagmap({"map", "list", db, "--json"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(nlohmann::json::parse(r.out).size(), 1u);
  ASSERT_EQ(RunMagmap({"map", "export", db, "--out", after}).exit_code, 0);
  EXPECT_EQ(ReadFile(before), ReadFile(after));
  EXPECT_EQ(RunMagmap({"site", "check", db}).exit_code, 0);
}

// `select_roughness: true` in the config: the report names the roughness
// the hold-out chose and every candidate with its score; a factor bound
// below 1 is refused at its line.
TEST_F(SurveyCliTest, SolveChoosesTheRoughnessByHoldOutOnRequest) {
  const std::string db = CreateSite("roughness.db");
  RunResult r = RunMagmap({"survey", "import", db, Survey("log.csv"), "--reference",
                           Survey("truth_trajectory.csv"), "--floor", "0"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const std::string cfg = dir_->File("select.yaml");
  std::ofstream(cfg) << "select_roughness: true\ncurvature_roughness_uT_per_m: 3\n";
  r = RunMagmap({"map", "solve", db, "--floor", "0", "--config", cfg, "--json"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const nlohmann::json rep = nlohmann::json::parse(r.out);
  const std::vector<double> cand = rep["roughness_candidates_uT_per_m"];
  const std::vector<double> score = rep["roughness_holdout_scores"];
  EXPECT_GE(cand.size(), 3u);
  EXPECT_EQ(cand.size(), score.size());
  const double rho = rep["curvature_roughness_uT_per_m"].get<double>();
  EXPECT_GE(rho, 3.0 / 4.0);  // roughness_factor_max 4
  EXPECT_LE(rho, 3.0 * 4.0);
  EXPECT_TRUE(rep["roughness_note"].get<std::string>().empty()) << rep["roughness_note"];
  // Without a robust stage there is no solution to select at: said, not
  // silently skipped.
  std::ofstream(cfg) << "select_roughness: true\nloss: none\n";
  r = RunMagmap({"map", "solve", db, "--floor", "0", "--config", cfg, "--json"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const nlohmann::json plain = nlohmann::json::parse(r.out);
  EXPECT_TRUE(plain["roughness_candidates_uT_per_m"].empty());
  EXPECT_NE(plain["roughness_note"].get<std::string>().find("no robust stage"), std::string::npos)
      << plain["roughness_note"];
  // A declared vertical current: reported with the current the map holds
  // there (the demo building's riser is outside this grid, none is here)
  // and kept in the map's settings.
  std::ofstream(cfg) << "vertical_currents:\n  - {floor: 0, east_m: 20, north_m: 4}\n";
  r = RunMagmap({"map", "solve", db, "--floor", "0", "--config", cfg, "--json"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const nlohmann::json cur = nlohmann::json::parse(r.out)["currents"];
  ASSERT_EQ(cur.size(), 1u) << cur;
  EXPECT_EQ(cur[0]["floor"], 0);
  EXPECT_EQ(cur[0]["east_m"], 20.0);
  EXPECT_GE(cur[0]["cells"].get<int>(), 12);
  EXPECT_LT(std::abs(cur[0]["current_A"].get<double>()), 2.0);
  r = RunMagmap({"map", "show", db, "--json"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(nlohmann::json::parse(r.out)["solver_settings"]["vertical_currents"][0]["north_m"], 4.0)
      << r.out;
  // The text of `map show` reads the stored report back into the lines
  // `map solve` prints: the current with the amperes of the JSON report.
  r = RunMagmap({"map", "show", db});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const double amps = cur[0]["current_A"].get<double>();
  char line[128];
  std::snprintf(line, sizeof line, "vertical current at (20.00, 4.00) m on floor 0: the map holds %.1f A %s",
                std::abs(amps), amps >= 0.0 ? "up" : "down");
  EXPECT_NE(r.out.find(line), std::string::npos) << line << "\n" << r.out;
  EXPECT_NE(r.out.find("  survey 1 '"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("  survey coverage of floor 0: half the surveyed area within "), std::string::npos)
      << r.out;
  r = RunMagmap({"map", "show", db, "--json"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  {
    const nlohmann::json cov = nlohmann::json::parse(r.out)["statistics"]["coverage"];
    ASSERT_EQ(cov.size(), 1u) << r.out;
    EXPECT_EQ(cov[0]["floor"], 0);
    EXPECT_GT(cov[0]["nodes"].get<int>(), 0) << cov;
    EXPECT_GT(cov[0]["p90_m"].get<double>(), cov[0]["p50_m"].get<double>()) << cov;
    EXPECT_LT(cov[0]["p90_m"].get<double>(), 3.0) << cov;
  }
  r = RunMagmap({"map", "show", db});
  EXPECT_EQ(r.out.find("statistics  {"), std::string::npos) << "not the raw JSON: " << r.out;
  // A declared column: its fitted moment in the report, the count in the
  // text of `map show`, the column in the map's settings.
  std::ofstream(cfg) << "magnetic_columns:\n  - {east_m: 20, north_m: 4, bottom_m: -1.5, top_m: 2}\n";
  r = RunMagmap({"map", "solve", db, "--floor", "0", "--config", cfg, "--json"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const nlohmann::json col = nlohmann::json::parse(r.out)["columns"];
  ASSERT_EQ(col.size(), 1u) << col;
  EXPECT_EQ(col[0]["east_m"], 20.0);
  EXPECT_EQ(col[0]["bottom_m"], -1.5);
  ASSERT_EQ(col[0]["moment_Am2"].size(), 3u) << col;
  for (const nlohmann::json& x : col[0]["moment_Am2"]) EXPECT_TRUE(x.is_number()) << col;
  r = RunMagmap({"map", "show", db});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("magnetic columns: 1 fitted, |moment| median"), std::string::npos) << r.out;
  r = RunMagmap({"map", "show", db, "--json"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(nlohmann::json::parse(r.out)["solver_settings"]["magnetic_columns"][0]["top_m"], 2.0)
      << r.out;
  std::ofstream(cfg) << "select_roughness: true\nroughness_factor_max: 0.5\n";
  r = RunMagmap({"map", "solve", db, "--config", cfg});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find(":2: field 'roughness_factor_max'"), std::string::npos) << r.err;
}

TEST_F(SurveyCliTest, ImportRefusesBadInputWithOneLine) {
  const std::string db = CreateSite("c.db");
  RunResult r = RunMagmap({"survey", "import", db, dir_->File("missing.csv")});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_EQ(CountLines(r.err), 1) << r.err;
  const std::string ref = dir_->File("ref.csv");
  std::ofstream(ref) << "t_s,x,y\n0,1,2\n1,2,3\n";
  r = RunMagmap({"survey", "import", db, Survey("log.csv"), "--reference", ref});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("east_m"), std::string::npos) << r.err;
  EXPECT_EQ(CountLines(r.err), 1) << r.err;
  // A mounting offset that is no number had been stored as null, and every
  // later solve of the site failed on it.
  r = RunMagmap({"survey", "import", db, Survey("log.csv"), "--mounting-offset-deg", "nan"});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("--mounting-offset-deg"), std::string::npos) << r.err;
  EXPECT_EQ(CountLines(r.err), 1) << r.err;
  // Nothing was stored by the refused imports.
  r = RunMagmap({"site", "show", db, "--json"});
  ASSERT_EQ(r.exit_code, 0);
  EXPECT_EQ(nlohmann::json::parse(r.out)["surveys"], 0);
  r = RunMagmap({"map", "solve", db});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("no survey"), std::string::npos) << r.err;
}

}  // namespace
}  // namespace magmap::test
