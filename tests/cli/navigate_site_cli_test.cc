// `magmap navigate --site DB`: the built binary reads a real site database
// whose map holds a known rotation field (the deviation swings +-25 degrees
// along a corridor), navigates a synthetic walk through it with and without
// the map, and `magmap evaluate` judges both headings; bad --site /
// --map-version input gives exit code 2 with one line.
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <string>

#include <unistd.h>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "cli/cli_harness.h"
#include "magmap/navcore/geomag.h"
#include "magmap/navcore/log_io.h"
#include "magmap/store/site_database.h"
#include "navcore/synthetic_walk.h"
#include "test_paths.h"

namespace magmap::test {
namespace {

constexpr double kLat = 46.5191, kLon = 6.5668;

double DeltaDeg(double e) { return 25.0 * std::sin(2.0 * kPi * e / 80.0); }

Eigen::Vector3d FieldAt(const Eigen::Vector3d& wmm, double e) {
  // Rotating the field clockwise by delta raises the local declination by delta.
  return Eigen::AngleAxisd(-DegToRad(DeltaDeg(e)), Eigen::Vector3d::UnitZ()) * wmm;
}

class NavigateSiteCliTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new std::string(::testing::TempDir() + "navsite_" + std::to_string(getpid()));
    std::system(("rm -rf " + *dir_ + " && mkdir -p " + *dir_).c_str());
    const auto model = GeomagneticModel::LoadCof(SourcePath("maps/models/WMM2025.COF"));
    // The log's date (synthetic_walk: unix 1780000000, 2026-05-28).
    const Eigen::Vector3d wmm =
        model.Evaluate(kLat, kLon, 0.0, DecimalYearFromUnix(1780000000.0)).FieldEnu_uT();

    // The site: one floor over the corridor, the map's field layers set to
    // the rotated field (the deviation layer is derived from them).
    store::SiteInfo site;
    site.name = "corridor";
    site.origin = {kLat, kLon, 0.0};
    site.date = {2026, 5, 28};
    store::FloorSpec floor;
    floor.index = 0;
    floor.extent = {-10.0, -10.0, 130.0, 10.0};
    floor.spacing_m = 0.5;
    {
      store::SiteDatabase db = store::SiteDatabase::Create(*dir_ + "/site.db", site, {floor});
      store::SiteDatabase::Create(*dir_ + "/empty.db", site, {floor});
      store::MapWrite w;
      FloorMap f;
      f.floor_index = 0;
      f.grid = db.GetFloor(0).grid;
      f.SetLayer(layer::kFieldEast, "uT");
      f.SetLayer(layer::kFieldNorth, "uT");
      f.SetLayer(layer::kFieldUp, "uT");
      f.SetLayer(layer::kCoverage, "m", 0.2);
      auto& fe = *f.FindLayer(layer::kFieldEast);
      auto& fn = *f.FindLayer(layer::kFieldNorth);
      auto& fu = *f.FindLayer(layer::kFieldUp);
      for (std::size_t k = 0; k < f.grid.NodeCount(); ++k) {
        const Eigen::Vector3d F = FieldAt(wmm, f.grid.NodePosition(k).x());
        fe.values[k] = F.x();
        fn.values[k] = F.y();
        fu.values[k] = F.z();
      }
      w.map.floors.push_back(f);
      w.label = "known rotation field";
      db.WriteMap(w);
    }

    // East and back west along the corridor, gyro bias uncalibrated.
    WalkConfig c;
    c.field_at = [wmm](double e, double) { return FieldAt(wmm, e); };
    c.gyro_bias_dps = 0.4;
    WalkTruth truth;
    const SensorLog log = SimulateWalk({{90.0, 160}, {270.0, 160}}, c, &truth);
    WriteMagmapCsv(log, *dir_ + "/walk.csv");
    std::ofstream t(*dir_ + "/truth.csv");
    t << "t_s,east_m,north_m,heading_deg\n";
    for (std::size_t i = 0; i < truth.t_s.size(); i += 10)
      t << truth.t_s[i] << "," << truth.east_m[i] << "," << truth.north_m[i] << ","
        << truth.heading_rad[i] * 180.0 / kPi << "\n";
    // The walker's step model (0.72 m at 1.8 Hz), as `magmap calibrate` would give it.
    std::ofstream(*dir_ + "/device.json")
        << R"({"step_model": {"kind": "linear", "a_m": 0.27, "b_m_per_hz": 0.25}})";
  }
  static std::vector<std::string> NavArgs(const std::string& out) {
    return {"navigate", *dir_ + "/walk.csv", "--device", *dir_ + "/device.json", "--start-lat",
            std::to_string(kLat), "--start-lon", std::to_string(kLon), "--start-azimuth", "90",
            "--out", out, "--json"};
  }
  static double HeadingRms(const std::string& traj) {
    const RunResult r = RunMagmap({"evaluate", traj, *dir_ + "/truth.csv", "--json"});
    EXPECT_EQ(r.exit_code, 0) << r.err;
    return nlohmann::json::parse(r.out)["heading_rms_deg"].get<double>();
  }
  static std::string* dir_;
};
std::string* NavigateSiteCliTest::dir_ = nullptr;

TEST_F(NavigateSiteCliTest, TheSiteMapCorrectsTheHeading) {
  const RunResult plain = RunMagmap(NavArgs(*dir_ + "/plain.csv"));
  ASSERT_EQ(plain.exit_code, 0) << plain.err;
  EXPECT_TRUE(nlohmann::json::parse(plain.out)["site"].is_null());

  std::vector<std::string> args = NavArgs(*dir_ + "/aided.csv");
  args.insert(args.end(), {"--site", *dir_ + "/site.db"});
  const RunResult aided = RunMagmap(args);
  ASSERT_EQ(aided.exit_code, 0) << aided.err;
  const nlohmann::json j = nlohmann::json::parse(aided.out);
  EXPECT_EQ(j["site"]["name"], "corridor");
  EXPECT_EQ(j["site"]["map_version"], 1);
  // The walk stays on the map: the map serves most epochs.
  EXPECT_GT(j["site"]["map_used_share"].get<double>(), 0.6);
  EXPECT_NE(aided.err.find("map version 1"), std::string::npos) << aided.err;
  // Map matching runs by default with --site; the corridor's magnitude is
  // uniform, so it has nothing to correct (the flat-map case).
  EXPECT_GT(j["map_match"]["updates"].get<int>(), 100);
  EXPECT_LT(j["map_match"]["mean_correction_m"].get<double>(), 1.0);
  // The map's variance scale the matcher estimated is reported.
  EXPECT_TRUE(j["map_match"]["map_variance_scale"].is_number()) << j["map_match"].dump();
  std::vector<std::string> heading_only = NavArgs(*dir_ + "/heading_only.csv");
  heading_only.insert(heading_only.end(), {"--site", *dir_ + "/site.db", "--no-map-match"});
  const RunResult ho = RunMagmap(heading_only);
  ASSERT_EQ(ho.exit_code, 0) << ho.err;
  EXPECT_TRUE(nlohmann::json::parse(ho.out)["map_match"].is_null());
  EXPECT_LT(HeadingRms(*dir_ + "/heading_only.csv"), 2.0);

  const double h_plain = HeadingRms(*dir_ + "/plain.csv");
  const double h_aided = HeadingRms(*dir_ + "/aided.csv");
  EXPECT_LT(h_aided, 2.0);  // the issue's heading target with the map
  EXPECT_GT(h_plain, 3.0 * h_aided);

  // The trajectory marks where the map was used.
  std::ifstream in(*dir_ + "/aided.csv");
  std::string header;
  std::getline(in, header);
  EXPECT_NE(header.find("map_used"), std::string::npos);
}

TEST_F(NavigateSiteCliTest, ExplicitMapVersionAndBadSiteInput) {
  std::vector<std::string> args = NavArgs(*dir_ + "/v1.csv");
  args.insert(args.end(), {"--site", *dir_ + "/site.db", "--map-version", "1"});
  EXPECT_EQ(RunMagmap(args).exit_code, 0);

  const auto fails = [&](const std::vector<std::string>& extra, const std::string& needle) {
    std::vector<std::string> a = NavArgs(*dir_ + "/bad.csv");
    a.insert(a.end(), extra.begin(), extra.end());
    const RunResult r = RunMagmap(a);
    EXPECT_EQ(r.exit_code, 2) << r.err;
    EXPECT_EQ(CountLines(r.err), 1) << r.err;
    EXPECT_NE(r.err.find(needle), std::string::npos) << r.err;
    std::ifstream out(*dir_ + "/bad.csv");
    EXPECT_FALSE(out.good()) << "no trajectory may be written on bad input";
  };
  fails({"--site", *dir_ + "/site.db", "--map-version", "7"}, "7");
  fails({"--site", *dir_ + "/empty.db"}, "no map");
  fails({"--site", *dir_ + "/missing.db"}, "missing.db");
  fails({"--site", *dir_ + "/walk.csv"}, "walk.csv");
}

}  // namespace
}  // namespace magmap::test
