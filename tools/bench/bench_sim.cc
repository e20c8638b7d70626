// Benchmarks of the scenario simulator: an hour of 100 Hz sensor data on the
// demo building (the target: under 5 s).
#include <algorithm>
#include <cmath>
#include <ctime>

#include "bench_registry.h"
#include "magmap/navcore/data_paths.h"
#include "magmap/navcore/geomag.h"
#include "magmap/sim/scenario_yaml.h"
#include "magmap/sim/simulator.h"

namespace magmap::bench {
namespace {

// The demo building's navigation route, made to last an hour by repeating
// the survey lanes (a 1-hour walk through the steel, rebar and currents).
std::vector<Measurement> BenchHour(const BenchContext& ctx) {
  static const GeomagneticModel model = GeomagneticModel::LoadDefault();
  sim::Scenario sc = sim::LoadScenario(FindDataFile("demo-building.yaml"));
  const sim::MagneticScene scene = sim::BuildScene(sc, model);
  sim::RouteSpec route = sc.routes.front();
  for (const sim::RouteSpec& r : sc.routes)
    if (r.name == "survey") route = r;
  const double hour_s = ctx.quick ? 60.0 : 3600.0;
  // Walk the lanes back and forth until the route lasts long enough.
  const double lap_s = sim::BuildTrajectory(sc, route, 1).duration_s();
  const int laps = static_cast<int>(std::ceil(hour_s / lap_s));
  const std::vector<sim::RouteVertex> lap = route.vertices;
  std::vector<sim::RouteVertex> back(lap.rbegin(), lap.rend());
  for (int k = 1; k < laps; ++k) {
    const std::vector<sim::RouteVertex>& next = k % 2 ? back : lap;
    route.vertices.insert(route.vertices.end(), next.begin() + 1, next.end());
  }
  sim::RouteSimulation out;
  const std::clock_t c0 = std::clock();
  const double s = TimeSeconds([&] {
    out = sim::SimulateScenarioRoute(sc, scene, route, 1, hour_s);
  });
  const double cpu_s = static_cast<double>(std::clock() - c0) / CLOCKS_PER_SEC;
  const double samples = static_cast<double>(out.log.acc_mps2.size());
  return {{"time for 1 h of 100 Hz acc+gyro+mag+baro+GNSS", s * 3600.0 / hour_s, "s", "< 5 s",
           [](double v) { return v < 5.0; }},
          {"CPU time for 1 h (this process; the machine may be shared)", cpu_s * 3600.0 / hour_s,
           "s", "", {}},
          {"9-axis samples per second", samples / s, "1/s", "", {}},
          {"dipoles in the scene", static_cast<double>(scene.dipole_count()), "", "", {}}};
}

MAGMAP_BENCH_CASE({"Simulator", "1 hour at 100 Hz, demo building",
                   "survey lanes walked for an hour: trajectory, field of all sources, "
                   "acc/gyro/mag at 100 Hz, baro 25 Hz, GNSS 1 Hz, truth (in memory)",
                   BenchHour});

}  // namespace
}  // namespace magmap::bench
