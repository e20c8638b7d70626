// The site-database commands through the built binary: site create / show /
// check, device list / add, map list / show / export / delete, with their
// errors (exit codes and one-line messages). Maps are written through the
// C++ API (the solver, issue #8, is not part of this suite).
#include <cmath>
#include <sstream>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "cli/cli_harness.h"
#include "magmap/navcore/frames.h"
#include "magmap/navcore/geodesy.h"
#include "magmap/navcore/geomag.h"
#include "store/store_test_util.h"
#include "test_paths.h"

namespace magmap::test {
namespace {

std::vector<std::string> CreateArgs(const std::string& db) {
  return {"site", "create",    db,       "--name",    "GC building", "--lat",
          "46.5191", "--lon",  "6.5668", "--height-m", "400",        "--date",
          "2026-03-01", "--extent", "-10,-5,10,5", "--spacing-m", "0.5", "--floors", "2",
          "--floor-height-m", "3.5"};
}

std::vector<std::string> SplitCsv(const std::string& line) {
  std::vector<std::string> out;
  std::stringstream ss(line);
  std::string item;
  while (std::getline(ss, item, ',')) out.push_back(item);
  if (!line.empty() && line.back() == ',') out.push_back("");
  return out;
}

TEST(StoreCliTest, CreateThenShowTheSite) {
  ScratchDir dir;
  const std::string db = dir.File("site.db");
  RunResult r = RunMagmap(CreateArgs(db));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("41 x 21 nodes"), std::string::npos) << r.out;

  r = RunMagmap({"site", "show", db, "--json"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const nlohmann::json j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["name"], "GC building");
  EXPECT_EQ(j["lat_deg"], 46.5191);
  EXPECT_EQ(j["height_m"], 400.0);
  EXPECT_EQ(j["date"], "2026-03-01");
  EXPECT_EQ(j["schema_version"], store::kSchemaVersion);
  ASSERT_EQ(j["floors"].size(), 2u);
  EXPECT_EQ(j["floors"][1]["height_m"], 3.5);
  EXPECT_EQ(j["floors"][0]["nx"], 41);
  EXPECT_EQ(j["floors"][0]["ny"], 21);
  EXPECT_EQ(j["maps"], 0);
  EXPECT_TRUE(j["latest_map_version"].is_null());

  r = RunMagmap({"site", "show", db});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("GC building"), std::string::npos);
  EXPECT_NE(r.out.find("41 x 21 nodes"), std::string::npos) << r.out;

  r = RunMagmap({"site", "check", db});
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("ok"), std::string::npos);
}

TEST(StoreCliTest, CreateRefusesToOverwriteAndBadOptions) {
  ScratchDir dir;
  const std::string db = dir.File("site.db");
  ASSERT_EQ(RunMagmap(CreateArgs(db)).exit_code, 0);
  const std::string before = ReadFileBytes(db);
  RunResult r = RunMagmap(CreateArgs(db));
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_EQ(CountLines(r.err), 1) << r.err;
  EXPECT_NE(r.err.find("refusing to overwrite"), std::string::npos) << r.err;
  EXPECT_EQ(ReadFileBytes(db), before);

  struct Case {
    std::string option, value, expect;
  };
  for (const Case& c : std::vector<Case>{{"--extent", "1,2,3", "--extent"},
                                         {"--extent", "0,0,x,5", "--extent"},
                                         {"--extent", "5,0,0,5", "extent"},
                                         {"--spacing-m", "0", "--spacing-m"},
                                         {"--lat", "95", "--lat"},
                                         {"--date", "2026-02-30", "--date"},
                                         {"--floors", "0", "--floors"}}) {
    std::vector<std::string> args = CreateArgs(dir.File("new.db"));
    for (std::size_t k = 0; k + 1 < args.size(); ++k)
      if (args[k] == c.option) args[k + 1] = c.value;
    r = RunMagmap(args);
    EXPECT_EQ(r.exit_code, 2) << c.option << " " << c.value << "\n" << r.err;
    EXPECT_EQ(CountLines(r.err), 1) << r.err;
    EXPECT_NE(r.err.find(c.expect), std::string::npos) << r.err;
    EXPECT_FALSE(FileExists(dir.File("new.db"))) << c.option;
  }
}

TEST(StoreCliTest, BadFilesGiveOneLineAndTheRightExitCode) {
  ScratchDir dir;
  WriteFileBytes(dir.File("text.db"), "not a database at all, just text\n");
  RunResult r = RunMagmap({"site", "show", dir.File("text.db")});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_EQ(CountLines(r.err), 1) << r.err;
  EXPECT_NE(r.err.find("not a SQLite database"), std::string::npos) << r.err;
  r = RunMagmap({"map", "list", dir.File("missing.db")});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("no such site database"), std::string::npos) << r.err;
  EXPECT_FALSE(FileExists(dir.File("missing.db")));
}

TEST(StoreCliTest, DevicesAddAndList) {
  ScratchDir dir;
  const std::string db = dir.File("site.db");
  ASSERT_EQ(RunMagmap(CreateArgs(db)).exit_code, 0);
  RunResult r = RunMagmap({"device", "list", db});
  EXPECT_EQ(r.exit_code, 0);
  EXPECT_NE(r.out.find("no devices"), std::string::npos);
  WriteFileBytes(dir.File("profile.json"), R"({"hard_iron_uT":[1.5,-2.0,0.25]})");
  r = RunMagmap({"device", "add", db, "--name", "phone A", "--model", "Pixel 7", "--profile",
                 dir.File("profile.json")});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  WriteFileBytes(dir.File("bad.json"), "{hard_iron");
  r = RunMagmap({"device", "add", db, "--name", "phone B", "--profile", dir.File("bad.json")});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("bad.json"), std::string::npos) << r.err;
  // A magmap profile is checked as survey import checks it: a soft iron no
  // magnetometer has (a gain of 1e-300) had been stored.
  WriteFileBytes(dir.File("tiny.json"),
                 R"({"format": "magmap-device-profile", "version": 1, "mag_model": "full",
                     "hard_iron_uT": [0, 0, 0], "soft_iron": [[1e-300, 0, 0], [0, 1, 0], [0, 0, 1]]})");
  r = RunMagmap({"device", "add", db, "--name", "phone C", "--profile", dir.File("tiny.json")});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("soft_iron"), std::string::npos) << r.err;

  r = RunMagmap({"device", "list", db, "--json"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const nlohmann::json j = nlohmann::json::parse(r.out);
  ASSERT_EQ(j.size(), 1u);
  EXPECT_EQ(j[0]["name"], "phone A");
  EXPECT_EQ(j[0]["model"], "Pixel 7");
  EXPECT_EQ(j[0]["profile"]["hard_iron_uT"][1], -2.0);
  r = RunMagmap({"device", "list", db});
  EXPECT_NE(r.out.find("Pixel 7"), std::string::npos) << r.out;
}

// A site with two map versions written through the API; version 2 has a
// known uniform field so the export's deviation can be checked.
class StoreCliMapTest : public ::testing::Test {
 protected:
  void SetUp() override {
    db_ = dir_.File("site.db");
    ASSERT_EQ(RunMagmap(CreateArgs(db_)).exit_code, 0);
    store::SiteDatabase db = store::SiteDatabase::Open(db_);
    survey_ = db.ImportSurvey(SyntheticLog(200));
    grid_ = db.GetFloor(0).grid;
    store::MapWrite w;
    w.map = SeedMap(1, grid_, 3);
    w.label = "first";
    ASSERT_EQ(db.WriteMap(w), 1);

    // Version 2: the WMM field rotated by +5 degrees (clockwise from
    // above) in the horizontal: a deviation of exactly +5 deg everywhere.
    const GeomagneticModel model = GeomagneticModel::LoadDefault();
    const store::SiteInfo site = db.GetSite();
    const Eigen::Vector3d f =
        model.Evaluate(site.origin.lat_deg, site.origin.lon_deg, site.origin.height_m,
                       DecimalYear(site.date))
            .FieldEnu_uT();
    const double rot = DegToRad(kDeviation_deg);
    const double e = f.x() * std::cos(rot) + f.y() * std::sin(rot);
    const double n = -f.x() * std::sin(rot) + f.y() * std::cos(rot);
    store::MapWrite v2;
    v2.label = "second";
    v2.statistics_json = R"({"rms_uT":0.4})";
    v2.solver_settings_json = R"({"smoothness":1.5})";
    v2.survey_ids = {survey_};
    for (int floor : {0, 1}) {
      FloorMap fm;
      fm.floor_index = floor;
      fm.height_m = 3.5 * floor;
      fm.grid = grid_;
      fm.SetLayer(layer::kFieldEast, "uT", e);
      fm.SetLayer(layer::kFieldNorth, "uT", n);
      fm.SetLayer(layer::kFieldUp, "uT", f.z());
      fm.SetLayer(layer::kSigmaDeviation, "deg", 0.75);
      MapLayer& cov = fm.SetLayer(layer::kCoverage, "m");
      for (std::size_t k = 0; k < cov.values.size(); ++k)
        cov.values[k] = grid_.NodePosition(k).norm();
      fm.SetLayer(layer::kIntensity, "uT", f.norm());
      fm.FindLayer(layer::kFieldUp)->values[5] = NAN;  // a node without data
      v2.map.floors.push_back(fm);
    }
    ASSERT_EQ(db.WriteMap(v2), 2);
  }
  static constexpr double kDeviation_deg = 5.0;
  ScratchDir dir_;
  std::string db_;
  std::int64_t survey_ = 0;
  GridSpec grid_;
};

TEST_F(StoreCliMapTest, ListAndShow) {
  RunResult r = RunMagmap({"map", "list", db_, "--json"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  nlohmann::json j = nlohmann::json::parse(r.out);
  ASSERT_EQ(j.size(), 2u);
  EXPECT_EQ(j[0]["version"], 1);
  EXPECT_EQ(j[1]["label"], "second");
  EXPECT_EQ(j[1]["floors"], 2);
  EXPECT_EQ(j[1]["layers"], 12);
  EXPECT_EQ(j[1]["surveys"][0], survey_);
  r = RunMagmap({"map", "list", db_});
  EXPECT_NE(r.out.find("second"), std::string::npos) << r.out;

  r = RunMagmap({"map", "show", db_, "--json"});  // the latest
  ASSERT_EQ(r.exit_code, 0) << r.err;
  j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["version"], 2);
  EXPECT_EQ(j["statistics"]["rms_uT"], 0.4);
  EXPECT_EQ(j["solver_settings"]["smoothness"], 1.5);
  ASSERT_EQ(j["floors"].size(), 2u);
  const nlohmann::json& cov = j["floors"][0]["layers"][4];
  EXPECT_EQ(cov["name"], layer::kCoverage);
  EXPECT_EQ(cov["nx"], grid_.nx);
  EXPECT_EQ(cov["ny"], grid_.ny);
  EXPECT_EQ(cov["min"], 0.0);  // node (20, 10) is the origin
  EXPECT_EQ(j["floors"][0]["layers"][2]["nan_nodes"], 1);

  r = RunMagmap({"map", "show", db_, "--version", "1"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("map version 1 'first'"), std::string::npos) << r.out;
  // Statistics that are not a map solve's report are shown as stored.
  EXPECT_NE(r.out.find("statistics  {"), std::string::npos) << r.out;
  r = RunMagmap({"map", "show", db_, "--version", "9"});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("no map version 9"), std::string::npos) << r.err;
}

TEST_F(StoreCliMapTest, ExportHasTheHeaderGeodesyDeviationAndCoverage) {
  const std::string csv = dir_.File("map.csv");
  RunResult r = RunMagmap({"map", "export", db_, "--floor", "1", "--out", csv});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const std::string text = ReadFileBytes(csv);
  std::stringstream ss(text);
  std::string line;
  std::getline(ss, line);
  EXPECT_EQ(line,
            "floor,east_m,north_m,lat_deg,lon_deg,F_E_uT,F_N_uT,F_U_uT,deviation_deg,"
            "sigma_deviation_deg,coverage_m,intensity_uT");
  const LocalEnu enu(46.5191, 6.5668, 400.0);
  // Deviation: rounding of atan2 on uT values and of the field's shortest
  // text; 1e-9 deg is far below any meaningful difference.
  constexpr double kDeviationTol_deg = 1e-9;
  // lat/lon are written with 9 decimals: half a unit of the last one.
  constexpr double kLatLonTol_deg = 0.5e-9;
  std::size_t rows = 0;
  while (std::getline(ss, line)) {
    const std::vector<std::string> c = SplitCsv(line);
    ASSERT_EQ(c.size(), 12u) << line;
    EXPECT_EQ(c[0], "1");
    const double e = std::stod(c[1]), n = std::stod(c[2]);
    const GeodeticPoint g = enu.ToGeodetic(Eigen::Vector3d(e, n, 3.5));
    EXPECT_NEAR(std::stod(c[3]), g.lat_deg, kLatLonTol_deg);
    EXPECT_NEAR(std::stod(c[4]), g.lon_deg, kLatLonTol_deg);
    EXPECT_NEAR(std::stod(c[8]), kDeviation_deg, kDeviationTol_deg) << line;
    EXPECT_EQ(std::stod(c[9]), 0.75);
    EXPECT_DOUBLE_EQ(std::stod(c[10]), std::hypot(e, n));
    if (rows == 5) {
      EXPECT_EQ(c[7], "") << "a NaN node must be an empty cell";
    }
    ++rows;
  }
  EXPECT_EQ(rows, grid_.NodeCount());
  EXPECT_FALSE(FileExists(csv + ".partial"));

  // All floors of version 1 (no deviation/coverage layers there: empty).
  r = RunMagmap({"map", "export", db_, "--version", "1", "--out", csv});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(CountLines(ReadFileBytes(csv)), static_cast<int>(grid_.NodeCount()) + 1);
  r = RunMagmap({"map", "export", db_, "--version", "1", "--floor", "1", "--out", csv});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("no floor 1"), std::string::npos) << r.err;
}

TEST_F(StoreCliMapTest, DeleteRemovesOneVersionAndNumbersStay) {
  RunResult r = RunMagmap({"map", "delete", db_, "--version", "1"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  r = RunMagmap({"map", "delete", db_, "--version", "1"});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_EQ(CountLines(r.err), 1);
  EXPECT_NE(r.err.find("no map version 1"), std::string::npos) << r.err;
  r = RunMagmap({"map", "list", db_, "--json"});
  const nlohmann::json j = nlohmann::json::parse(r.out);
  ASSERT_EQ(j.size(), 1u);
  EXPECT_EQ(j[0]["version"], 2);
  r = RunMagmap({"map", "delete", db_});
  EXPECT_EQ(r.exit_code, 2) << "--version is required";
  EXPECT_EQ(RunMagmap({"site", "check", db_}).exit_code, 0);
}

TEST(StoreCliHelpTest, EveryStoreCommandHasHelp) {
  for (const std::vector<std::string>& cmd :
       std::vector<std::vector<std::string>>{{"site", "create"}, {"site", "show"},
                                             {"site", "check"},  {"device", "list"},
                                             {"device", "add"},  {"map", "list"},
                                             {"map", "show"},    {"map", "export"},
                                             {"map", "delete"}}) {
    std::vector<std::string> args = cmd;
    args.push_back("--help");
    const RunResult r = RunMagmap(args);
    EXPECT_EQ(r.exit_code, 0) << cmd[0] << " " << cmd[1];
    EXPECT_NE(r.out.find("Usage"), std::string::npos) << cmd[0] << " " << cmd[1];
  }
}

}  // namespace
}  // namespace magmap::test
