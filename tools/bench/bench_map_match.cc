// Benchmarks of map matching (navcore/map_matcher.h), section "Map
// matching": on the simulated demo building, the survey route solved into a
// map (mapper API, device profile known: what `magmap survey import` + `map
// solve` do with a calibrated phone), then the separate navigation route
// walked with no GNSS after the start (the start position given, as a fix
// at the door would), navigated three ways:
//   DR         the navigator, compass against the geomagnetic model only;
//   DR + map heading   the map's deviation as the compass reference
//              (MapFieldReference as NavigatorOptions::field_reference);
//   + particle filter  the map's |F| and F_U as a position measurement over
//              the map-aided DR (MatchToMap; smoothed and causal; seeds 1-5),
//              and over the plain DR;
//   truth map  the same matcher with the simulator's static field as the map
//              (what a perfect map would give: the matcher's own limit).
// Errors against the simulator's truth trajectory (10 Hz), and the matcher's
// run time against the walk's duration.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <memory>

#include "bench_registry.h"
#include "magmap/mapper/map_solver.h"
#include "magmap/mapper/survey_track.h"
#include "magmap/navcore/accuracy.h"
#include "magmap/navcore/data_paths.h"
#include "magmap/navcore/frames.h"
#include "magmap/navcore/geomag.h"
#include "magmap/navcore/map_field_reference.h"
#include "magmap/navcore/map_matcher.h"
#include "magmap/navcore/navigator.h"
#include "magmap/sim/scenario_yaml.h"
#include "magmap/sim/simulator.h"
#include "bench_tracks.h"

namespace magmap::bench {
namespace {

const GeomagneticModel& Model() {
  static const GeomagneticModel m = GeomagneticModel::LoadDefault();
  return m;
}

const sim::RouteSpec& Route(const sim::Scenario& sc, const std::string& name) {
  for (const sim::RouteSpec& r : sc.routes)
    if (r.name == name) return r;
  return sc.routes.front();
}

// The demo building, its solved map and the navigation route's simulation.
struct MatchWorld {
  sim::Scenario scenario;
  std::unique_ptr<sim::MagneticScene> scene;
  SiteMap map;
  SiteMap truth_map;  // the simulator's static field at the walker's phone height
  sim::RouteSimulation nav;
  double solve_s = 0.0;
};

MatchWorld BuildWorld(bool quick) {
  MatchWorld w;
  w.scenario = sim::LoadScenario(FindDataFile("demo-building.yaml"));
  w.scene = std::make_unique<sim::MagneticScene>(sim::BuildScene(w.scenario, Model()));
  const sim::GridSpec g = sim::ResolveGrid(w.scenario);
  const GridSpec grid = GridSpec::FromExtent(g.min_m.x(), g.min_m.y(), g.max_m.x(), g.max_m.y(), g.spacing_m);
  sim::RouteSimulation survey =
      sim::SimulateScenarioRoute(w.scenario, *w.scene, Route(w.scenario, "survey"), 1, quick ? 200.0 : 0.0);
  // The truth trajectory as the survey's reference (10 Hz), as `magmap
  // survey import --reference truth_trajectory.csv` stores it.
  survey.log.reference.clear();
  double next = -1.0;
  for (const sim::TruthRow& t : survey.truth) {
    if (t.t_s < next) continue;
    next = t.t_s + 0.1;
    ReferencePoint r;
    r.t_s = t.t_s;
    r.has_local = true;
    r.east_m = t.pose.p_enu_m.x();
    r.north_m = t.pose.p_enu_m.y();
    r.up_m = t.pose.p_enu_m.z();
    survey.log.reference.push_back(r);
  }
  SurveyTrack track = BuildSurveyTrack(survey.log, TrackOptions{}, nullptr);
  track.soft_iron = survey.device.mag_soft_iron;
  track.hard_iron_uT = survey.device.mag_hard_iron_uT;
  track.iron_known = true;
  track.id = 1;
  track.name = "survey";
  MapSolution sol;
  w.solve_s = TimeSeconds([&] {
    sol = SolveSurveyMap({track}, {{0, 0.0, grid}}, w.scene->earth().f0_enu_uT, MapSolverOptions{});
  });
  w.map = std::move(sol.map);
  w.map.origin = w.scenario.site.origin;
  w.nav = sim::SimulateScenarioRoute(w.scenario, *w.scene, Route(w.scenario, "navigation"), 2,
                                     quick ? 60.0 : 0.0);
  // The truth map: the static field at the phone's mean height on the route.
  double h = 0.0;
  for (const sim::TruthRow& t : w.nav.truth) h += t.pose.p_enu_m.z();
  h /= static_cast<double>(w.nav.truth.size());
  w.truth_map.origin = w.map.origin;
  FloorMap tf;
  tf.grid = grid;
  tf.SetLayer(layer::kFieldEast, "uT");
  tf.SetLayer(layer::kFieldNorth, "uT");
  tf.SetLayer(layer::kFieldUp, "uT");
  for (const char* name : {layer::kSigmaFieldEast, layer::kSigmaFieldNorth, layer::kSigmaFieldUp})
    tf.SetLayer(name, "uT", 0.3);
  for (std::size_t k = 0; k < grid.NodeCount(); ++k) {
    const Eigen::Vector2d p = grid.NodePosition(k);
    const Eigen::Vector3d f = w.scene->StaticFieldAt_uT(Eigen::Vector3d(p.x(), p.y(), h));
    tf.FindLayer(layer::kFieldEast)->values[k] = f.x();
    tf.FindLayer(layer::kFieldNorth)->values[k] = f.y();
    tf.FindLayer(layer::kFieldUp)->values[k] = f.z();
  }
  w.truth_map.floors.push_back(std::move(tf));
  return w;
}

// Built once per size, on first use (the map solve dominates a run).
const MatchWorld& World(bool quick) {
  if (quick) {
    static const MatchWorld small = BuildWorld(true);
    return small;
  }
  static const MatchWorld full = BuildWorld(false);
  return full;
}

NavigatorOptions NavOptions(const MatchWorld& w) {
  NavigatorOptions o;
  o.model = &Model();
  o.mag_soft_iron = w.nav.device.mag_soft_iron;
  o.mag_hard_iron_uT = w.nav.device.mag_hard_iron_uT;
  o.use_gnss = false;  // indoors: only the start position
  o.start_lat_deg = w.nav.truth.front().geo.lat_deg;
  o.start_lon_deg = w.nav.truth.front().geo.lon_deg;
  o.origin_lat_deg = w.map.origin.lat_deg;
  o.origin_lon_deg = w.map.origin.lon_deg;
  o.origin_height_m = w.map.origin.height_m;
  return o;
}

AccuracyReport Judge(const std::vector<TrajectoryPoint>& pts, const sim::RouteSimulation& rs) {
  const Track est = TrackFromTrajectory(pts);
  return EvaluateTrack(est, SimTruthTrack(rs));
}

Measurement Info(const std::string& metric, double v, const std::string& unit) {
  return {metric, v, unit, "", {}};
}
Measurement AtMost(const std::string& metric, double v, const std::string& unit, double limit,
                   const std::string& target) {
  return {metric, v, unit, target, [limit](double x) { return x <= limit; }};
}

std::vector<Measurement> BenchDemoRoute(const BenchContext& ctx) {
  const MatchWorld& w = World(ctx.quick);
  const NavigatorOptions plain = NavOptions(w);
  const NavResult dr = Navigate(w.nav.log, plain);
  MapFieldReferenceOptions mo;
  mo.wmm_declination_rad = std::atan2(w.scene->earth().f0_enu_uT.x(), w.scene->earth().f0_enu_uT.y());
  const MapFieldReference ref(w.map, mo);
  NavigatorOptions aided = plain;
  aided.field_reference = &ref;
  const NavResult dr_map = Navigate(w.nav.log, aided);
  MapMatchResult pf, pf_causal, pf_plain;
  const MapMatcherOptions defaults;
  const double pf_s = TimeSeconds([&] { pf = MatchToMap(w.nav.log, dr_map, w.map, aided, defaults); });
  MapMatcherOptions causal;
  causal.smoothing_lag_m = 0.0;
  pf_causal = MatchToMap(w.nav.log, dr_map, w.map, aided, causal);
  pf_plain = MatchToMap(w.nav.log, dr, w.map, plain);
  const MapMatchResult pf_truth = MatchToMap(w.nav.log, dr_map, w.truth_map, aided, defaults);
  MapMatcherOptions no_jumps;
  no_jumps.nonforward_keep_probability = 1.0;
  no_jumps.nonforward_length_sigma = 0.0;
  const AccuracyReport g = Judge(MatchToMap(w.nav.log, dr_map, w.map, aided, no_jumps).points, w.nav);
  const AccuracyReport f = Judge(pf_truth.points, w.nav);

  const AccuracyReport a = Judge(dr.points, w.nav), b = Judge(dr_map.points, w.nav),
                       c = Judge(pf.points, w.nav), d = Judge(pf_causal.points, w.nav),
                       e = Judge(pf_plain.points, w.nav);
  const double walk_s = dr.summary.duration_s;
  // The seed's influence: the same run with seeds 2-5.
  double worst_seed_mean_m = c.mean_m;
  for (std::uint64_t seed = 2; seed <= 5; ++seed) {
    MapMatcherOptions o = defaults;
    o.seed = seed;
    worst_seed_mean_m =
        std::max(worst_seed_mean_m, Judge(MatchToMap(w.nav.log, dr_map, w.map, aided, o).points, w.nav).mean_m);
  }
  std::vector<Measurement> m;
  m.push_back(Info("DR alone: mean horizontal error", a.mean_m, "m"));
  m.push_back(Info("DR alone: max horizontal error", a.max_m, "m"));
  m.push_back(Info("DR alone: heading RMS", a.heading_rms_deg, "deg"));
  m.push_back(Info("DR + map heading: mean horizontal error", b.mean_m, "m"));
  m.push_back(Info("DR + map heading: max horizontal error", b.max_m, "m"));
  m.push_back(Info("DR + map heading: heading RMS", b.heading_rms_deg, "deg"));
  m.push_back(AtMost("DR + map heading + particle filter: mean horizontal error", c.mean_m, "m",
                     0.01 * a.truth_distance_m, "<= 1 % of distance"));
  m.push_back(Info("DR + map heading + particle filter: max horizontal error", c.max_m, "m"));
  m.push_back(Info("DR + map heading + particle filter: p95 horizontal error", c.p95_m, "m"));
  m.push_back(Info("DR + map heading + particle filter: heading RMS", c.heading_rms_deg, "deg"));
  m.push_back(Info("same, causal filter (no smoothing lag): mean error", d.mean_m, "m"));
  m.push_back(Info("same, causal filter: max error", d.max_m, "m"));
  m.push_back(Info("particle filter over the DR alone (no map heading): mean error", e.mean_m, "m"));
  m.push_back(Info("particle filter over the DR alone: max error", e.max_m, "m"));
  m.push_back(Info("particle filter with the truth field as map: mean error", f.mean_m, "m"));
  m.push_back(Info("particle filter with the truth field as map: max error", f.max_m, "m"));
  m.push_back(Info("particle filter without the non-forward step hypotheses: mean error", g.mean_m, "m"));
  m.push_back(Info("particle filter without the non-forward step hypotheses: max error", g.max_m, "m"));
  m.push_back(Info("particle filter, seeds 1-5: worst mean error", worst_seed_mean_m, "m"));
  m.push_back(Info("position measurement on top of map heading: mean error cut", b.mean_m / c.mean_m, "x"));
  m.push_back({"map (heading + particle filter) against no map: mean error cut", a.mean_m / c.mean_m,
               "x", ">= 3 x", [](double x) { return x >= 3.0; }});
  m.push_back(Info("distance travelled (truth)", a.truth_distance_m, "m"));
  m.push_back(Info("updates weighed against the map", 100.0 * pf.summary.updates_fused /
                                                          std::max(1, pf.summary.updates), "%"));
  m.push_back(Info("particles", pf.summary.particles, ""));
  m.push_back(Info("matcher run time", pf_s, "s"));
  m.push_back(AtMost("matcher run time / walk duration", pf_s / walk_s, "", 0.05, "<= 0.05 (20x real time)"));
  m.push_back(Info("map solve time (setup, not matched)", w.solve_s, "s"));
  return m;
}

MAGMAP_BENCH_CASE({"Map matching", "demo building, navigation route, no GNSS after the start",
                   "maps/demo-building.yaml: survey route (truth reference, device profile) solved "
                   "into a 0.5 m map; the navigation route (pause, backward and side steps) "
                   "navigated from a known start with GNSS off: DR, DR + map heading "
                   "(MapFieldReference), and MatchToMap over it (defaults: 5000 particles, 0.5 m "
                   "updates, 10 m smoothing lag, seed 1)",
                   BenchDemoRoute});

}  // namespace
}  // namespace magmap::bench
