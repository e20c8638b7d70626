// Benchmarks of the navigation filter (issue #5) on the simulator's
// scenarios: accuracy against the simulator's truth, and speed.
//
// The device is taken as calibrated (the truth hard/soft iron and the
// turn-on gyro bias left for the filter to find): `magmap calibrate`
// recovers them to 0.1 uT (see the Calibration section), and this table
// judges the filter, not the calibration.
#include <cmath>

#include "bench_registry.h"
#include "magmap/navcore/accuracy.h"
#include "magmap/navcore/data_paths.h"
#include "magmap/navcore/navigator.h"
#include "magmap/sim/scenario_yaml.h"
#include "magmap/sim/simulator.h"

namespace magmap::bench {
namespace {

struct NavRun {
  AccuracyReport acc;
  NavSummary summary;
  double nav_s = 0.0;
  std::size_t imu_samples = 0;
  double final_gap_m = 0.0;  // |last estimate - first estimate| for closed loops
};

NavRun RunScenario(const std::string& name, double duration_s, bool use_gnss) {
  static const GeomagneticModel model = GeomagneticModel::LoadDefault();
  const sim::Scenario sc = sim::LoadScenario(FindDataFile(name + ".yaml"));
  const sim::MagneticScene scene = sim::BuildScene(sc, model);
  const sim::RouteSimulation rs = sim::SimulateScenarioRoute(sc, scene, sc.routes.front(), 1, duration_s);
  NavigatorOptions o;
  o.model = &model;
  o.mag_soft_iron = rs.device.mag_soft_iron;
  o.mag_hard_iron_uT = rs.device.mag_hard_iron_uT;
  o.use_gnss = use_gnss;
  if (!use_gnss) {
    o.start_lat_deg = rs.truth.front().geo.lat_deg;
    o.start_lon_deg = rs.truth.front().geo.lon_deg;
  }
  NavRun run;
  NavResult r;
  run.nav_s = TimeSeconds([&] { r = Navigate(rs.log, o); });
  run.imu_samples = rs.log.gyro_radps.size() + rs.log.acc_mps2.size() + rs.log.mag_uT.size();
  Track est, truth;
  for (const auto& p : r.points) {
    TrackPoint q;
    q.t_s = p.t_s;
    q.has_latlon = true;
    q.lat_deg = p.lat_deg;
    q.lon_deg = p.lon_deg;
    q.heading_rad = p.heading_rad;
    q.step_length_m = p.step_length_m;
    est.points.push_back(q);
  }
  for (std::size_t i = 0; i < rs.truth.size(); i += 10) {
    TrackPoint q;
    q.t_s = rs.truth[i].t_s;
    q.has_latlon = true;
    q.lat_deg = rs.truth[i].geo.lat_deg;
    q.lon_deg = rs.truth[i].geo.lon_deg;
    q.heading_rad = rs.truth[i].pose.facing_azimuth_rad;
    truth.points.push_back(q);
  }
  run.acc = EvaluateTrack(est, truth);
  run.summary = r.summary;
  return run;
}

std::vector<Measurement> BenchAthleticTrack(const BenchContext& ctx) {
  const NavRun r = RunScenario("athletic-track", ctx.quick ? 60.0 : 0.0, true);
  return {{"travelled distance error", std::abs(r.acc.distance_error_pct), "%", "<= 1 % (classic: 1 %)",
           [](double v) { return v <= 1.0; }},
          {"max horizontal error", r.acc.max_m, "m", "", {}},
          {"heading RMS", r.acc.heading_rms_deg, "deg", "", {}}};
}

std::vector<Measurement> BenchResidential(const BenchContext& ctx) {
  const NavRun r = RunScenario("residential-loop", ctx.quick ? 60.0 : 0.0, true);
  return {{"max horizontal error (GNSS + compass)", r.acc.max_m, "m", "<= 4 m (classic: 5.2 m)",
           [](double v) { return v <= 4.0; }},
          {"p95 horizontal error", r.acc.p95_m, "m", "", {}},
          {"mean horizontal error", r.acc.mean_m, "m", "", {}},
          {"time without GNSS", r.summary.time_dr_s, "s", "", {}}};
}

std::vector<Measurement> BenchDrLoop(const BenchContext& ctx) {
  const NavRun r = RunScenario("dr-loop", ctx.quick ? 60.0 : 0.0, true);
  return {{"travelled distance error", std::abs(r.acc.distance_error_pct), "%", "<= 1 % (classic: 1.3 %)",
           [](double v) { return v <= 1.0; }},
          {"final error (loop closure) / distance", r.acc.final_error_pct_of_distance, "%",
           "<= 0.15 % (classic: 0.2 %)", [](double v) { return v <= 0.15; }},
          {"final error", r.acc.final_m, "m", "", {}},
          {"final gyro bias estimate", r.summary.final_gyro_bias_deg_s, "deg/s", "", {}},
          {"time in dead reckoning", r.summary.time_dr_s, "s", "", {}}};
}

std::vector<Measurement> BenchSpeed(const BenchContext& ctx) {
  // One hour of 100 Hz 9-axis data (dr-loop's walk), parsing excluded.
  const NavRun r = RunScenario("dr-loop", ctx.quick ? 60.0 : 3600.0, true);
  const double per_hour = r.nav_s * 3600.0 / std::max(1.0, r.summary.duration_s);
  return {{"navigate 1 h of 100 Hz data", per_hour, "s", "< 1 s", [](double v) { return v < 1.0; }},
          {"IMU samples per second", r.imu_samples / r.nav_s, "1/s", ">= 1e6", [](double v) { return v >= 1e6; }}};
}

MAGMAP_BENCH_CASE({"Navigation (simulated scenarios)", "athletic-track (400 m oval, GPS)",
                   "the simulator's athletic-track route, GNSS throughout, calibrated device", BenchAthleticTrack});
MAGMAP_BENCH_CASE({"Navigation (simulated scenarios)", "residential-loop (1.8 km, outages)",
                   "GNSS with outages and street disturbance, compass on", BenchResidential});
MAGMAP_BENCH_CASE({"Navigation (simulated scenarios)", "dr-loop (3 km, DR after calibration)",
                   "GNSS for the first few hundred metres, then pure dead reckoning", BenchDrLoop});
MAGMAP_BENCH_CASE({"Navigation (simulated scenarios)", "speed",
                   "Navigate() alone over the dr-loop log (simulation and parsing excluded)", BenchSpeed});

}  // namespace
}  // namespace magmap::bench
