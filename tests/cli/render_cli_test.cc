// `magmap render` through the built binary: a site made with `magmap site
// create`, a map written through the store's C++ API (a known deviation
// ramp and a uniform field), then the PNG, its world files and the track
// overlay checked from the outside, and the bad-input cases (exit codes,
// one-line messages, no PNG left behind).
#include <cmath>
#include <fstream>
#include <sstream>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

#include "cli/cli_harness.h"
#include "magmap/navcore/geodesy.h"
#include "magmap/store/site_database.h"
#include "store/store_test_util.h"
#include "test_paths.h"

namespace magmap::test {
namespace {

bool Exists(const std::string& path) { return std::ifstream(path).good(); }

std::vector<double> ReadWorldFile(const std::string& path) {
  std::ifstream in(path);
  std::vector<double> v;
  double x = 0.0;
  while (in >> x) v.push_back(x);
  return v;
}

class RenderCliTest : public ::testing::Test {
 protected:
  void SetUp() override {
    db_ = dir_.File("site.db");
    const RunResult r = RunMagmap({"site", "create", db_, "--name", "render test", "--lat",
                                   "46.5191", "--lon", "6.5668", "--height-m", "400", "--date",
                                   "2026-03-01", "--extent", "0,0,40,20", "--spacing-m", "0.5"});
    ASSERT_EQ(r.exit_code, 0) << r.err;
    store::SiteDatabase db = store::SiteDatabase::Open(db_);
    grid_ = db.GetFloor(0).grid;
    store::MapWrite w;
    FloorMap fm;
    fm.floor_index = 0;
    fm.grid = grid_;
    MapLayer& dev = fm.SetLayer(layer::kDeviation, "deg");
    for (std::size_t k = 0; k < dev.values.size(); ++k)
      dev.values[k] = 0.5 * (grid_.NodePosition(k).x() - 20.0);  // -10 .. +10 deg
    fm.SetLayer(layer::kFieldEast, "uT", 1.0);
    fm.SetLayer(layer::kFieldNorth, "uT", 21.0);
    fm.SetLayer(layer::kIntensity, "uT", 47.0);
    w.map.floors.push_back(fm);
    w.label = "ramp";
    ASSERT_EQ(db.WriteMap(w), 1);
  }

  ScratchDir dir_;
  std::string db_;
  GridSpec grid_;
};

TEST_F(RenderCliTest, RendersThePngWithItsWorldFiles) {
  const std::string out = dir_.File("dev.png");
  const RunResult r = RunMagmap({"render", db_, "--layer", "deviation", "--size", "1000x700",
                                 "--arrows", "--out", out, "--json"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const nlohmann::json j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["version"], 1);
  EXPECT_EQ(j["floor"], 0);
  EXPECT_EQ(j["colormap"], "diverging");
  EXPECT_EQ(j["lo"].get<double>(), -j["hi"].get<double>());
  const cv::Mat png = cv::imread(out, cv::IMREAD_COLOR);
  ASSERT_FALSE(png.empty());
  EXPECT_EQ(png.cols, 1000);
  EXPECT_EQ(png.rows, 700);
  EXPECT_FALSE(Exists(out + ".tmp"));

  // The world file: the cell extent [-0.25, 40.25] x [-0.25, 20.25] m over
  // the frame the command reports.
  const std::vector<double> w = ReadWorldFile(dir_.File("dev.pgw"));
  ASSERT_EQ(w.size(), 6u);
  const int map_x = j["map_px"][0], map_y = j["map_px"][1];
  const int map_w = j["map_px"][2], map_h = j["map_px"][3];
  const double px_e = grid_.nx * grid_.spacing_m / map_w;
  const double px_n = grid_.ny * grid_.spacing_m / map_h;
  EXPECT_EQ(w[0], px_e);
  EXPECT_EQ(w[1], 0.0);
  EXPECT_EQ(w[2], 0.0);
  EXPECT_EQ(w[3], -px_n);
  EXPECT_EQ(w[4], -0.25 + (0.5 - map_x) * px_e);
  EXPECT_EQ(w[5], 20.25 - (0.5 - map_y) * px_n);
  const std::vector<double> wd = ReadWorldFile(dir_.File("dev.wgs84.pgw"));
  ASSERT_EQ(wd.size(), 6u);
  EXPECT_NEAR(wd[5], 46.5191, 0.001);  // the upper-left is within ~100 m of the origin
  EXPECT_NEAR(wd[4], 6.5668, 0.002);

  // The zero of the ramp (east 20 m) is the diverging map's white.
  const int x_zero = static_cast<int>(std::lround(map_x + (20.0 + 0.25) / px_e - 0.5));
  const cv::Vec3b c = png.at<cv::Vec3b>(map_y + map_h / 2 + 7, x_zero);
  for (int ch = 0; ch < 3; ++ch) EXPECT_NEAR(c[ch], 247, 3) << "channel " << ch;
}

TEST_F(RenderCliTest, DrawsTracksFromCsv) {
  // A track in ENU metres and one in lat/lon (converted with the origin).
  const std::string enu_track = dir_.File("walk.csv");
  {
    std::ofstream f(enu_track);
    f << "t_s,east_m,north_m\n0,2,5\n10,38,5\n";
  }
  const std::string out = dir_.File("tracks.png");
  const RunResult r = RunMagmap({"render", db_, "--layer", "intensity", "--size", "1000x700",
                                 "--tracks", enu_track, "--out", out, "--json"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const nlohmann::json j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["tracks"], 1);
  const cv::Mat png = cv::imread(out, cv::IMREAD_COLOR);
  ASSERT_FALSE(png.empty());
  const int map_x = j["map_px"][0], map_y = j["map_px"][1];
  const double px_e = j["px_east_m"], px_n = j["px_north_m"];
  // The pixel of ENU (e, n) in an image of this layout (the same size and
  // map, so the same map_px and scale).
  const auto pixel_of = [&](const cv::Mat& img, double e, double n) {
    const int x = static_cast<int>(std::lround(map_x + (e + 0.25) / px_e - 0.5));
    const int y = static_cast<int>(std::lround(map_y + (20.25 - n) / px_n - 0.5));
    return img.at<cv::Vec3b>(y, x);
  };
  const auto pixel = [&](double e, double n) { return pixel_of(png, e, n); };
  // Renders one track CSV the same way and reads it back.
  const auto render_track = [&](const std::string& csv, const std::string& png_out) {
    EXPECT_EQ(RunMagmap({"render", db_, "--layer", "intensity", "--size", "1000x700", "--tracks",
                         csv, "--out", png_out})
                  .exit_code,
              0);
    return cv::imread(png_out, cv::IMREAD_COLOR);
  };
  // The first track's colour is black; off the track the layer's colour.
  EXPECT_EQ(pixel(20.0, 5.0), cv::Vec3b(0, 0, 0));
  EXPECT_EQ(pixel(30.0, 5.0), cv::Vec3b(0, 0, 0));
  EXPECT_NE(pixel(20.0, 12.0), cv::Vec3b(0, 0, 0));

  // A track with both: lat/lon place it (its east/north may be another
  // frame's, as `navigate` without --site writes them from its start).
  const std::string both = dir_.File("both.csv");
  {
    const LocalEnu enu(46.5191, 6.5668, 400.0);
    std::ofstream f(both);
    f.precision(12);
    f << "t_s,lat_deg,lon_deg,east_m,north_m\n";
    for (const double e : {2.0, 38.0}) {
      const GeodeticPoint g = enu.ToGeodetic(Eigen::Vector3d(e, 12.0, 0.0));
      f << e << "," << g.lat_deg << "," << g.lon_deg << "," << e - 2.0 << "," << 0.0 << "\n";
    }
  }
  const cv::Mat png2 = render_track(both, dir_.File("both.png"));
  ASSERT_FALSE(png2.empty());
  EXPECT_EQ(pixel_of(png2, 20.0, 12.0), cv::Vec3b(0, 0, 0));
  EXPECT_NE(pixel_of(png2, 20.0, 0.0), cv::Vec3b(0, 0, 0));

  // Lat/lon around (0, 0) deg (a walk navigated with no geographic
  // anchor): thousands of km from the site, so east/north place it.
  const std::string unanchored = dir_.File("unanchored.csv");
  {
    std::ofstream f(unanchored);
    f << "t_s,lat_deg,lon_deg,east_m,north_m\n0,0.0000001,0.00001,2,15\n10,0.0000001,0.0003,38,15\n";
  }
  const cv::Mat png3 = render_track(unanchored, dir_.File("unanchored.png"));
  ASSERT_FALSE(png3.empty());
  EXPECT_EQ(pixel_of(png3, 20.0, 15.0), cv::Vec3b(0, 0, 0));
}

// A map whose solve report holds vertical currents: the one on the rendered
// floor is marked (a ring with a cross: downward), the other floor's is not;
// --no-currents leaves them out.
TEST_F(RenderCliTest, MarksTheVerticalCurrentsOfTheSolveReport) {
  // A new map version: version 1's layers with these statistics.
  const auto write_version = [&](const std::string& statistics_json) {
    store::SiteDatabase db = store::SiteDatabase::Open(db_);
    store::MapWrite w;
    w.map = db.LoadMap(1);
    w.statistics_json = statistics_json;
    return db.WriteMap(w);
  };
  ASSERT_EQ(write_version(
                R"({"nodes": 3321, "windows": 100, "samples": 1000, "tracks": [], "currents": [)"
                R"({"floor": 0, "east_m": 10.0, "north_m": 10.0, "current_A": -4.2, "cells": 12},)"
                R"({"floor": 1, "east_m": 30.0, "north_m": 10.0, "current_A": 2.0, "cells": 12}]})"),
            2);
  const std::string out = dir_.File("currents.png"), plain_out = dir_.File("plain.png");
  RunResult r = RunMagmap({"render", db_, "--layer", "intensity", "--size", "1000x700", "--out", out, "--json"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const nlohmann::json j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["currents"], 1);
  r = RunMagmap({"render", db_, "--layer", "intensity", "--size", "1000x700", "--no-currents", "--out",
                 plain_out, "--json"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(nlohmann::json::parse(r.out)["currents"], 0);
  const cv::Mat png = cv::imread(out, cv::IMREAD_COLOR), plain = cv::imread(plain_out, cv::IMREAD_COLOR);
  ASSERT_FALSE(png.empty());
  ASSERT_FALSE(plain.empty());
  const int map_x = j["map_px"][0], map_y = j["map_px"][1];
  const double px_e = j["px_east_m"], px_n = j["px_north_m"];
  const auto at = [&](const cv::Mat& img, double e, double n) {
    const int x = static_cast<int>(std::lround(map_x + (e + 0.25) / px_e - 0.5));
    const int y = static_cast<int>(std::lround(map_y + (20.25 - n) / px_n - 0.5));
    return img.at<cv::Vec3b>(y, x);
  };
  const auto dark = [](const cv::Vec3b& c) { return c[0] < 80 && c[1] < 80 && c[2] < 80; };
  EXPECT_TRUE(dark(at(png, 10.0, 10.0))) << at(png, 10.0, 10.0);  // the cross's centre
  EXPECT_FALSE(dark(at(plain, 10.0, 10.0))) << at(plain, 10.0, 10.0);
  EXPECT_EQ(at(png, 30.0, 10.0), at(plain, 30.0, 10.0));  // floor 1's current

  // Statistics that look like a report but are not one (a negative count,
  // currents that are no list, a string for a number): no markers, and
  // `map show` prints them as stored; neither fails.
  for (const char* bad : {R"({"nodes": -3, "windows": 1, "tracks": [], "currents": []})",
                          R"({"nodes": 3, "windows": 1, "tracks": [], "currents": {"floor": 0}})",
                          R"({"nodes": 3, "windows": 1, "tracks": [], "currents": [{"east_m": "x"}]})",
                          R"({"nodes": 3, "windows": 1, "tracks": [1e300]})"}) {
    ASSERT_GT(write_version(bad), 2);
    r = RunMagmap({"render", db_, "--layer", "intensity", "--size", "600x400", "--out", dir_.File("bad.png"),
                   "--json"});
    ASSERT_EQ(r.exit_code, 0) << bad << "\n" << r.err;
    EXPECT_EQ(nlohmann::json::parse(r.out)["currents"], 0) << bad;
    r = RunMagmap({"map", "show", db_});
    ASSERT_EQ(r.exit_code, 0) << bad << "\n" << r.err;
    EXPECT_NE(r.out.find("statistics  {"), std::string::npos) << bad << "\n" << r.out;
  }
}

TEST_F(RenderCliTest, BadInputGivesOneLineAndNoPng) {
  const std::string out = dir_.File("bad.png");
  struct Case {
    std::vector<std::string> args;
    int exit_code;
    std::string message;
  };
  const std::vector<Case> cases = {
      {{"render", db_, "--layer", "magnitude", "--out", out}, 2, "unknown layer 'magnitude'"},
      {{"render", db_, "--layer", "deviation", "--version", "7", "--out", out}, 2, "no map version 7"},
      {{"render", db_, "--layer", "deviation", "--floor", "3", "--out", out}, 2, "has no floor 3"},
      {{"render", db_, "--layer", "coverage", "--out", out}, 2, "no layer 'coverage_m'"},
      {{"render", db_, "--layer", "deviation", "--size", "big", "--out", out}, 2, "WIDTHxHEIGHT"},
      {{"render", db_, "--layer", "deviation", "--size", "50x50", "--out", out}, 2, "image size"},
      {{"render", db_, "--layer", "deviation", "--range=3,1", "--out", out}, 2, "LO < HI"},
      // A range past float's had overflowed the colour index: a crash.
      {{"render", db_, "--layer", "deviation", "--range=-1e50,1e50", "--out", out}, 2, "within +-1e9"},
      {{"render", db_, "--layer", "deviation", "--out", dir_.File("bad.jpg")}, 2, "must end in .png"},
      {{"render", dir_.File("none.db"), "--layer", "deviation", "--out", out}, 2, "none.db"},
      {{"render", db_, "--layer", "deviation", "--tracks", dir_.File("none.csv"), "--out", out},
       2, "none.csv"},
      {{"render", db_, "--layer", "deviation", "--out", dir_.File("no/such/dir/x.png")}, 1,
       "cannot write"},
  };
  for (const Case& c : cases) {
    const RunResult r = RunMagmap(c.args);
    EXPECT_EQ(r.exit_code, c.exit_code) << c.args[3] << ": " << r.err;
    EXPECT_EQ(CountLines(r.err), 1) << r.err;
    EXPECT_NE(r.err.find(c.message), std::string::npos) << r.err;
  }
  EXPECT_FALSE(Exists(out));
  EXPECT_FALSE(Exists(out + ".tmp"));
  EXPECT_FALSE(Exists(dir_.File("bad.pgw")));
}

TEST_F(RenderCliTest, SiteWithoutMapIsRefused) {
  const std::string db2 = dir_.File("empty.db");
  ASSERT_EQ(RunMagmap({"site", "create", db2, "--name", "empty", "--lat", "46.5", "--lon", "6.5",
                       "--extent", "0,0,10,10", "--spacing-m", "1"})
                .exit_code,
            0);
  const RunResult r = RunMagmap({"render", db2, "--layer", "deviation", "--out", dir_.File("e.png")});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("no map yet"), std::string::npos) << r.err;
}

}  // namespace
}  // namespace magmap::test
