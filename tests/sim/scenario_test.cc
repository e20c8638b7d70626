// Scenario files: every shipped scenario (maps/*.yaml with routes) reads and
// simulates (shortened) with finite samples at the configured rates, and bad
// scenario files fail with the file, line and key.
#include <cmath>
#include <filesystem>
#include <string>

#include <gtest/gtest.h>

#include "magmap/navcore/errors.h"
#include "magmap/navcore/geomag.h"
#include "magmap/sim/scenario_yaml.h"
#include "magmap/sim/simulator.h"
#include "test_paths.h"

namespace magmap::sim {
namespace {

const char* const kShipped[] = {"demo-building",  "athletic-track", "residential-loop",
                                "dr-loop",        "campus",         "calibration-dance"};

TEST(ScenarioTest, ShippedScenariosSimulate) {
  const GeomagneticModel model = GeomagneticModel::LoadDefault();
  constexpr double kRunS = 15.0;  // a shortened run keeps CI fast
  for (const char* name : kShipped) {
    SCOPED_TRACE(name);
    const Scenario sc = LoadScenario(test::SourcePath(std::string("maps/") + name + ".yaml"));
    ASSERT_FALSE(sc.routes.empty());
    const MagneticScene scene = BuildScene(sc, model);
    for (const RouteSpec& r : sc.routes) {
      SCOPED_TRACE(r.name);
      const Trajectory tr = BuildTrajectory(sc, r, 1);
      EXPECT_GT(tr.duration_s(), 60.0);
      const RouteSimulation sim = SimulateScenarioRoute(sc, scene, r, 1, kRunS);
      EXPECT_NEAR(sim.duration_s, kRunS, 1e-9);
      const auto expect_count = [&](std::size_t n, double rate) {
        EXPECT_EQ(n, static_cast<std::size_t>(std::floor(kRunS * rate + 1e-9)) + 1);
      };
      expect_count(sim.log.acc_mps2.size(), sc.device.acc_rate_hz);
      expect_count(sim.log.gyro_radps.size(), sc.device.gyro_rate_hz);
      expect_count(sim.log.mag_uT.size(), sc.device.mag_rate_hz);
      expect_count(sim.log.pressure.size(), sc.device.pressure_rate_hz);
      for (const Vec3Sample& s : sim.log.acc_mps2) ASSERT_TRUE(s.v.allFinite());
      for (const Vec3Sample& s : sim.log.gyro_radps) ASSERT_TRUE(s.v.allFinite());
      for (const Vec3Sample& s : sim.log.mag_uT) {
        ASSERT_TRUE(s.v.allFinite());
        // A raw magnetometer near the earth field plus disturbance and iron.
        EXPECT_GT(s.v.norm(), 5.0);
        EXPECT_LT(s.v.norm(), 500.0);
      }
      for (const PressureSample& p : sim.log.pressure) ASSERT_TRUE(std::isfinite(p.pressure_hPa));
    }
  }
}

TEST(ScenarioTest, TruthGridIsFiniteAndShowsTheDisturbance) {
  const GeomagneticModel model = GeomagneticModel::LoadDefault();
  const Scenario sc = LoadScenario(test::SourcePath("maps/demo-building.yaml"));
  const MagneticScene scene = BuildScene(sc, model);
  const std::vector<FloorGrid> grids = TruthGrid(sc, scene);
  ASSERT_EQ(grids.size(), 1u);
  double max_dev = 0.0;
  for (const GridNode& n : grids[0].nodes) {
    ASSERT_TRUE(n.field_enu_uT.allFinite());
    max_dev = std::max(max_dev, std::abs(n.deviation_deg));
  }
  EXPECT_EQ(grids[0].nodes.size(), static_cast<std::size_t>(grids[0].nx) * grids[0].ny);
  // Steel columns and the elevator shaft bend the compass by tens of degrees.
  EXPECT_GT(max_dev, 10.0);
}

TEST(ScenarioTest, DemoSiteBlockKeepsTheKeysMagmapDemoReads) {
  const Scenario sc = LoadScenario(test::SourcePath("maps/demo-building.yaml"));
  EXPECT_EQ(sc.site.name, "demo-building");
  EXPECT_NEAR(sc.site.origin.lat_deg, 46.5191, 1e-9);
  EXPECT_NEAR(sc.site.origin.lon_deg, 6.5668, 1e-9);
  EXPECT_NEAR(sc.site.origin.height_m, 400.0, 1e-9);
  // `magmap demo` runs these three routes by name.
  ASSERT_EQ(sc.routes.size(), 3u);
  EXPECT_EQ(sc.routes[0].name, "calibration");
  EXPECT_EQ(sc.routes[1].name, "survey");
  EXPECT_EQ(sc.routes[2].name, "navigation");
  EXPECT_GT(sc.site.grid.spacing_m, 0.0);
}

std::string ErrorOf(const std::string& yaml) {
  try {
    ParseScenario(yaml, "bad.yaml");
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

constexpr const char* kSite =
    "site:\n"
    "  origin: {lat_deg: 46.5, lon_deg: 6.5}\n"
    "  date: 2026-06-01\n";

TEST(ScenarioTest, ErrorsNameTheFileLineAndKey) {
  struct Case {
    std::string yaml;
    std::string expect;
  };
  const std::vector<Case> cases = {
      {std::string(kSite) + "routes:\n  - name: a\n    points: [[0, 0], [10, 0]]\n    sped_mps: 1\n",
       "bad.yaml:7: field 'routes[0].sped_mps': unknown key"},
      {std::string(kSite) + "routes:\n  - name: a\n    points: [[0, 0], [10, zero]]\n",
       "bad.yaml:6: field 'routes[0].points[1][1]': expected a number"},
      {std::string(kSite) + "routes:\n  - name: a\n    points:\n      - [0, 0]\n"
                            "      - {p: [10, 0], floor: 3}\n",
       "bad.yaml:8: field 'routes[0].points[1].floor': unknown floor id"},
      {std::string(kSite) + "routes:\n  - name: a\n    speed_mps: -1\n    points: [[0, 0], [1, 0]]\n",
       "bad.yaml:6: field 'routes[0].speed_mps': must be positive"},
      {std::string(kSite) + "sources:\n  dipoles:\n    - {position_m: [0, 0], moment_Am2: [1, 2, 3]}\n"
                            "routes:\n  - points: [[0, 0], [1, 0]]\n",
       "bad.yaml:6: field 'sources.dipoles[0].position_m': expected a list of 3 numbers"},
      {std::string(kSite) + "device:\n  mount: pocket\nroutes:\n  - points: [[0, 0], [1, 0]]\n",
       "bad.yaml:5: field 'device.mount': expected waist or handheld"},
      {"site:\n  origin: {lat_deg: 46.5, lon_deg: 6.5}\n  date: 2026-13-01\nroutes: []\n",
       "bad.yaml:3: field 'site.date'"},
      {std::string(kSite), "field 'routes': missing"},
      // Bounds that keep a simulation finite (each had run for hours or out
      // of memory): speed, the extent of positions, a route's duration, the
      // truth rate; and an empty route name (it names the route's folder).
      {std::string(kSite) + "routes:\n  - name: a\n    speed_mps: 1e-9\n    points: [[0, 0], [1, 0]]\n",
       "bad.yaml:6: field 'routes[0].speed_mps': a walker goes at 0.1 to 3 m/s"},
      {std::string(kSite) + "routes:\n  - name: a\n    points: [[0, 0], [1e7, 1e7]]\n",
       "bad.yaml:6: field 'routes[0].points[1]': must be within +-100000"},
      {std::string(kSite) + "routes:\n  - name: a\n    points:\n      - [0, 0]\n"
                            "      - {p: [10, 0], pause_s: 1e12}\n",
       "field 'routes[0]': takes 1e+12 s; a route takes at most a day"},
      {std::string(kSite) + "output: {truth_rate_hz: 1e7}\nroutes:\n  - points: [[0, 0], [1, 0]]\n",
       "field 'output.truth_rate_hz': at most 1000 Hz"},
      {std::string(kSite) + "routes:\n  - name: ''\n    points: [[0, 0], [1, 0]]\n",
       "field 'routes[0].name': must not be empty"},
      {"site: [1, 2\n", "bad.yaml:"},
  };
  for (const Case& c : cases) {
    const std::string err = ErrorOf(c.yaml);
    EXPECT_NE(err.find(c.expect), std::string::npos) << "got: " << err << "\nfor:\n" << c.yaml;
  }
}

TEST(ScenarioTest, UnreadableFileIsAnInputError) {
  EXPECT_THROW(LoadScenario("/nonexistent/scenario.yaml"), InputError);
}

TEST(ScenarioTest, LanesExpandIntoABoustrophedonWithCheckpoints) {
  const Scenario sc = ParseScenario(
      std::string(kSite) +
          "routes:\n  - name: s\n    lanes: {from_m: [0, 0], to_m: [20, 10], spacing_m: 2.5}\n",
      "lanes.yaml");
  const RouteSpec& r = sc.routes[0];
  ASSERT_EQ(r.vertices.size(), 10u);  // 5 lanes x 2 ends
  for (std::size_t k = 0; k < r.vertices.size(); ++k) {
    EXPECT_TRUE(r.vertices[k].checkpoint);
    EXPECT_NEAR(r.vertices[k].p_m.y(), 2.5 * (k / 2), 1e-12);
  }
  EXPECT_NEAR(r.vertices[1].p_m.x(), 20.0, 1e-12);
  EXPECT_NEAR(r.vertices[2].p_m.x(), 20.0, 1e-12);
  EXPECT_NEAR(r.vertices[3].p_m.x(), 0.0, 1e-12);
}

}  // namespace
}  // namespace magmap::sim
