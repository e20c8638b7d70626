// Benchmarks of map matching (navcore/map_matcher.h), section "Map
// matching": on a simulated site, a survey route solved into a map (mapper
// API, device profile known, the truth trajectory as the survey's
// reference: what `magmap survey import --reference` + `map solve` do with a
// calibrated phone), then a separate navigation route navigated four ways:
//   DR         the navigator, compass against the geomagnetic model only;
//   DR + map heading   the map's deviation as the compass reference
//              (MapFieldReference as NavigatorOptions::field_reference);
//   + particle filter  the map's |F| and F_U as a position measurement over
//              the map-aided DR (MatchToMap; smoothed and causal; seeds 1-5),
//              and over the plain DR;
//   truth map  the same matcher with the simulator's static field as the map
//              (what a perfect map would give: the matcher's own limit).
// Cases: the demo building's navigation route with no GNSS after the start
// (the start position given, as a fix at the door would), and the campus
// tour (GNSS outdoors, lost inside the buildings, as the simulator has it)
// with the map of building B's first floor, judged on the whole tour and
// inside the mapped floor. Besides the errors against the simulator's truth
// (10 Hz), the map itself is judged along the route: its error against the
// truth field and the sigma it claims (the calibration the likelihoods and
// the compass variance rely on).
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <map>
#include <memory>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include <fmt/core.h>

#include "bench_registry.h"
#include "bench_tracks.h"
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

namespace magmap::bench {
namespace {

const GeomagneticModel& Model() {
  static const GeomagneticModel m = GeomagneticModel::LoadDefault();
  return m;
}

// What a case maps and navigates.
struct WorldSpec {
  const char* scenario_file;
  const char* survey_route;
  const char* nav_route;
  int floor;                   // the surveyed floor
  double floor_height_m;       // its height above the ground floor
  // The map's extent (ENU, m); NaN: the scenario's grid.
  double min_e_m = NAN, min_n_m = NAN, max_e_m = NAN, max_n_m = NAN;
  double spacing_m = 0.5;
  bool nav_gnss = false;       // false: no GNSS after the start
  double quick_survey_s = 200.0, quick_nav_s = 60.0;  // --quick durations
  // A one-floor map serves every floor (MapFieldReferenceOptions and
  // MapMatcherOptions::single_floor_for_all): right for a one-floor
  // building, wrong for one floor of a taller one.
  bool single_floor_for_all = true;
  // The scenario's steel columns told to the map solve
  // (MapSolverOptions::magnetic_columns, from the plans: PlanColumns).
  bool declare_columns = false;
  // > 0: the survey route's lanes laid again this far apart, the first
  // survey_first_lane_m north of the scenario's first lane (how dense a
  // survey the target needs; the walker cannot pass through steel, so the
  // offset keeps every lane off the column rows).
  double survey_lane_spacing_m = 0.0;
  double survey_first_lane_m = 0.0;
};

// The survey route's east-west lanes (its vertices alternate between the
// lane ends, as a `lanes: {along: east}` route's do; the first vertex's
// speed, mode and floor for all) laid again `spacing_m` apart from `first_m` north of its first
// lane, up to its last: boustrophedon, the first lane's speed and
// checkpoints at every lane end, as the scenario's lanes.
sim::RouteSpec RelaidLanes(const sim::RouteSpec& lanes, double spacing_m, double first_m) {
  if (lanes.vertices.size() < 2 || !(spacing_m > 0.0))
    throw std::invalid_argument("RelaidLanes: a lane route and a positive spacing");
  double x0 = std::numeric_limits<double>::infinity(), x1 = -x0, y0 = x0, y1 = -x0;
  for (const sim::RouteVertex& v : lanes.vertices) {
    x0 = std::min(x0, v.p_m.x());
    x1 = std::max(x1, v.p_m.x());
    y0 = std::min(y0, v.p_m.y());
    y1 = std::max(y1, v.p_m.y());
  }
  sim::RouteSpec r = lanes;
  r.vertices.clear();
  const sim::RouteVertex proto = lanes.vertices.front();
  const int n = static_cast<int>(std::floor((y1 - y0 - first_m) / spacing_m + 1e-9)) + 1;
  if (n <= 0) throw std::invalid_argument("RelaidLanes: the first lane lies beyond the last");
  for (int k = 0; k < n; ++k)
    for (double x : k % 2 == 0 ? std::array<double, 2>{x0, x1} : std::array<double, 2>{x1, x0}) {
      sim::RouteVertex v = proto;
      v.p_m = Eigen::Vector2d(x, y0 + first_m + k * spacing_m);
      v.checkpoint = true;
      r.vertices.push_back(v);
    }
  return r;
}

// The site, its solved map and the navigation route's simulation.
struct MatchWorld {
  WorldSpec spec;
  sim::Scenario scenario;
  std::unique_ptr<sim::MagneticScene> scene;
  SiteMap map;
  SiteMap truth_map;  // the simulator's static field at the walker's phone height
  MapSolveSummary solve;
  TrackStats survey_stats;
  std::size_t survey_samples = 0;
  double survey_duration_s = 0.0;
  sim::RouteSimulation nav;
  double solve_s = 0.0;
};

// Whether a truth sample of the navigation walk is on the mapped floor
// inside the map's grid.
bool OnMappedFloor(const MatchWorld& w, const sim::TruthRow& t) {
  const GridSpec& g = w.map.floors.front().grid;
  return t.pose.floor == w.spec.floor && ComputeBilinearWeights(g, t.pose.p_enu_m.head<2>()).inside;
}

MatchWorld BuildWorld(const WorldSpec& spec, bool quick) {
  MatchWorld w;
  w.spec = spec;
  w.scenario = sim::LoadScenario(FindDataFile(spec.scenario_file));
  w.scene = std::make_unique<sim::MagneticScene>(sim::BuildScene(w.scenario, Model()));
  GridSpec grid;
  if (std::isnan(spec.min_e_m)) {
    const sim::GridSpec g = sim::ResolveGrid(w.scenario);
    grid = GridSpec::FromExtent(g.min_m.x(), g.min_m.y(), g.max_m.x(), g.max_m.y(), g.spacing_m);
  } else {
    grid = GridSpec::FromExtent(spec.min_e_m, spec.min_n_m, spec.max_e_m, spec.max_n_m, spec.spacing_m);
  }
  const sim::RouteSpec survey_route =
      spec.survey_lane_spacing_m > 0.0
          ? RelaidLanes(Route(w.scenario, spec.survey_route), spec.survey_lane_spacing_m, spec.survey_first_lane_m)
          : Route(w.scenario, spec.survey_route);
  sim::RouteSimulation survey = sim::SimulateScenarioRoute(w.scenario, *w.scene, survey_route, 1,
                                                           quick ? spec.quick_survey_s : 0.0);
  AttachTruthReference(&survey);
  w.survey_duration_s = survey.duration_s;
  TrackOptions to;
  to.floors = {spec.floor};
  SurveyTrack track = BuildSurveyTrack(survey.log, to, nullptr);
  track.soft_iron = survey.device.mag_soft_iron;
  track.hard_iron_uT = survey.device.mag_hard_iron_uT;
  track.iron_known = true;
  track.id = 1;
  track.name = spec.survey_route;
  w.survey_stats = track.stats;
  w.survey_samples = track.samples.size();
  MapSolution sol;
  w.solve_s = TimeSeconds([&] {
    MapSolverOptions opt;
    opt.vertical_currents = PlanCurrents(w.scenario, spec.floor, spec.floor_height_m);
    if (spec.declare_columns)
      opt.magnetic_columns = PlanColumns(w.scenario, spec.floor, spec.floor_height_m);
    sol = SolveSurveyMap({track}, {{spec.floor, spec.floor_height_m, grid}}, w.scene->earth().f0_enu_uT,
                         opt);
  });
  w.map = std::move(sol.map);
  w.solve = std::move(sol.summary);
  w.map.origin = w.scenario.site.origin;
  w.nav = sim::SimulateScenarioRoute(w.scenario, *w.scene, Route(w.scenario, spec.nav_route), 2,
                                     quick ? spec.quick_nav_s : 0.0);
  // The truth map: the static field at the phone's mean height over the
  // mapped floor on the route.
  double h = 0.0;
  int n = 0;
  for (const sim::TruthRow& t : w.nav.truth)
    if (t.pose.floor == spec.floor) {
      h += t.pose.p_enu_m.z();
      ++n;
    }
  h = n > 0 ? h / n : spec.floor_height_m + 1.3;
  w.truth_map.origin = w.map.origin;
  FloorMap tf;
  tf.floor_index = spec.floor;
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

const WorldSpec kDemoSpec{"demo-building.yaml", "survey", "navigation", 0, 0.0};
const WorldSpec kDemoColumnsSpec = [] {
  WorldSpec s = kDemoSpec;
  s.declare_columns = true;
  return s;
}();
// Lanes 1.25 m apart from y = 2.625 (the scenario's run every 2.5 m from
// y = 2): every column row (y = 3.25 + 7.5 k) and rack row 0.625 m from
// two lanes, the navigation route's lines midway between two.
const WorldSpec kDemoDenseSpec = [] {
  WorldSpec s = kDemoSpec;
  s.survey_lane_spacing_m = 1.25;
  s.survey_first_lane_m = 0.625;
  return s;
}();
// Building B's first floor: the survey lanes (72..98, 13.25..38.25) and
// about 3 m more. Until session 8 the lanes stopped at y = 35.75 and the
// tour's north corridor (y = 38) lay 2.25 m beyond the last lane: the
// mapped floor's matched error was 1.04 m, 0.45 m with the corridor's lane.
// B's columns stand in rows every 7.5 m from y = 14.5; the lanes run
// every 2.5 m from y = 13.25, so each passes 1.25 m from the column rows, as
// in demo-building (lanes through the columns, as the scenario first had
// them, see up to 148 uT and left the solve's residual at 3.2 uT).
const WorldSpec kCampusSpec{"campus.yaml", "survey-b", "tour", 1, 3.6,
                            69.0, 9.0, 101.0, 41.0, 0.5, true, 300.0, 0.0, false};

// Built once per case and size, on first use (the map solve dominates).
const MatchWorld& World(const WorldSpec& spec, bool quick) {
  static std::map<std::pair<const WorldSpec*, bool>, std::unique_ptr<MatchWorld>> built;
  std::unique_ptr<MatchWorld>& w = built[{&spec, quick}];
  if (w == nullptr) w = std::make_unique<MatchWorld>(BuildWorld(spec, quick));
  return *w;
}

// The navigator for walk `nav` of world `w` (its device's truth calibration,
// its start).
NavigatorOptions NavOptions(const MatchWorld& w, const sim::RouteSimulation& nav) {
  NavigatorOptions o;
  o.model = &Model();
  o.mag_soft_iron = nav.device.mag_soft_iron;
  o.mag_hard_iron_uT = nav.device.mag_hard_iron_uT;
  o.mag_calibration_known = true;  // the device profile's part: the truth calibration
  o.use_gnss = w.spec.nav_gnss;
  o.start_lat_deg = nav.truth.front().geo.lat_deg;
  o.start_lon_deg = nav.truth.front().geo.lon_deg;
  o.origin_lat_deg = w.map.origin.lat_deg;
  o.origin_lon_deg = w.map.origin.lon_deg;
  o.origin_height_m = w.map.origin.height_m;
  o.start_floor = nav.truth.front().pose.floor;
  if (w.scenario.site.floors.size() > 1)
    o.floor_height_m = w.scenario.site.floors[1].height_m - w.scenario.site.floors[0].height_m;
  return o;
}

NavigatorOptions NavOptions(const MatchWorld& w) { return NavOptions(w, w.nav); }

// The compass's map reference of world `w` (the scene's own declination
// outside the map).
MapFieldReferenceOptions ReferenceOptions(const MatchWorld& w) {
  MapFieldReferenceOptions mo;
  mo.wmm_declination_rad = std::atan2(w.scene->earth().f0_enu_uT.x(), w.scene->earth().f0_enu_uT.y());
  mo.single_floor_for_all = w.spec.single_floor_for_all;
  return mo;
}

AccuracyReport Judge(const std::vector<TrajectoryPoint>& pts, const Track& truth) {
  return EvaluateTrack(OutputTrack(pts), truth);
}

// The truth restricted to the mapped floor (every 10th sample, as
// SimTruthTrack).
Track MappedFloorTruth(const MatchWorld& w) {
  Track full = SimTruthTrack(w.nav), part;
  std::size_t j = 0;
  for (const TrackPoint& q : full.points) {
    while (j + 1 < w.nav.truth.size() && w.nav.truth[j].t_s < q.t_s) ++j;
    if (OnMappedFloor(w, w.nav.truth[j])) part.points.push_back(q);
  }
  return part;
}

// The map along the navigation route against the truth field: RMS of the
// error and of the sigma the map claims, for |F|, F_U and the deviation.
struct MapCalibration {
  int n = 0;
  double err_mag_uT = 0, sig_mag_uT = 0, err_up_uT = 0, sig_up_uT = 0;
  double err_dev_deg = 0, sig_dev_deg = 0;
};

MapCalibration CalibrateMap(const MatchWorld& w) {
  MapCalibration c;
  const FloorMap& fm = w.map.floors.front();
  for (std::size_t i = 0; i < w.nav.truth.size(); i += 10) {
    const sim::TruthRow& t = w.nav.truth[i];
    if (!OnMappedFloor(w, t)) continue;
    const Eigen::Vector2d p = t.pose.p_enu_m.head<2>();
    const FieldSample f = fm.LookupField(p);
    const BilinearWeights bw = ComputeBilinearWeights(fm.grid, p);
    const auto layer_at = [&](const char* name) {
      const MapLayer* l = fm.FindLayer(name);
      return l == nullptr ? NAN : ApplyBilinear(bw, l->values).value;
    };
    const double se = layer_at(layer::kSigmaFieldEast), sn = layer_at(layer::kSigmaFieldNorth),
                 su = layer_at(layer::kSigmaFieldUp), sd = layer_at(layer::kSigmaDeviation);
    if (!f.field_enu_uT.allFinite() || !std::isfinite(se + sn + su + sd)) continue;
    const Eigen::Vector3d F = w.scene->StaticFieldAt_uT(t.pose.p_enu_m);
    const Eigen::Vector3d u = f.field_enu_uT.normalized();
    const double var_mag = u.x() * u.x() * se * se + u.y() * u.y() * sn * sn + u.z() * u.z() * su * su;
    const double e_mag = f.field_enu_uT.norm() - F.norm(), e_up = f.field_enu_uT.z() - F.z();
    const double e_dev = RadToDeg(
        WrapPi(std::atan2(f.field_enu_uT.x(), f.field_enu_uT.y()) - std::atan2(F.x(), F.y())));
    c.err_mag_uT += e_mag * e_mag;
    c.sig_mag_uT += var_mag;
    c.err_up_uT += e_up * e_up;
    c.sig_up_uT += su * su;
    c.err_dev_deg += e_dev * e_dev;
    c.sig_dev_deg += sd * sd;
    ++c.n;
  }
  if (c.n == 0) return c;
  for (double* v : {&c.err_mag_uT, &c.sig_mag_uT, &c.err_up_uT, &c.sig_up_uT, &c.err_dev_deg, &c.sig_dev_deg})
    *v = std::sqrt(*v / c.n);
  return c;
}

Measurement Info(const std::string& metric, double v, const std::string& unit) {
  return {metric, v, unit, "", {}};
}

// The runs of one case: the navigator with and without the map, the matcher
// over each, and the matcher's variants.
struct CaseRuns {
  NavResult dr, dr_map;
  MapMatchResult pf, pf_causal, pf_plain, pf_truth, pf_no_jumps, pf_independent;
  // The navigator with the attitude's still blocks (attitude.h; off by default).
  NavResult dr_still;
  MapMatchResult pf_still;
  double pf_s = 0.0;
  double worst_seed_mean_m = 0.0;
  // Against `scope_truth` (the mapped floor; the whole walk when none):
  // the worst and the average over the seeds of the mean error.
  double scope_worst_seed_mean_m = 0.0, scope_avg_seed_mean_m = 0.0;
  int compass_windows = 0, compass_map_windows = 0;
};

CaseRuns RunCase(const MatchWorld& w, const Track& truth, const Track* scope_truth = nullptr) {
  CaseRuns r;
  const NavigatorOptions plain = NavOptions(w);
  r.dr = Navigate(w.nav.log, plain);
  const MapFieldReference ref(w.map, ReferenceOptions(w));
  NavigatorOptions aided = plain;
  aided.field_reference = &ref;
  r.dr_map = Navigate(w.nav.log, aided);
  for (const TrajectoryPoint& p : r.dr_map.points) {
    if (p.compass == CompassDecision::kNone) continue;
    ++r.compass_windows;
    r.compass_map_windows += p.map_used;
  }
  MapMatcherOptions defaults;
  defaults.single_floor_for_all = w.spec.single_floor_for_all;
  r.pf_s = TimeSeconds([&] { r.pf = MatchToMap(w.nav.log, r.dr_map, w.map, aided, defaults); });
  MapMatcherOptions causal = defaults;
  causal.smoothing_lag_m = 0.0;
  r.pf_causal = MatchToMap(w.nav.log, r.dr_map, w.map, aided, causal);
  r.pf_plain = MatchToMap(w.nav.log, r.dr, w.map, plain, defaults);
  r.pf_truth = MatchToMap(w.nav.log, r.dr_map, w.truth_map, aided, defaults);
  MapMatcherOptions no_jumps = defaults;
  no_jumps.nonforward_keep_probability = 1.0;
  no_jumps.nonforward_length_sigma = 0.0;
  r.pf_no_jumps = MatchToMap(w.nav.log, r.dr_map, w.map, aided, no_jumps);
  // The earlier model: the map's error drawn afresh at every update, one
  // pass with the causally adapted variance scale, a 10 m smoothing lag.
  MapMatcherOptions independent = defaults;
  independent.map_error_correlation_m = 0.0;
  independent.rerun_with_map_variance_scale = false;
  independent.smoothing_lag_m = 10.0;
  r.pf_independent = MatchToMap(w.nav.log, r.dr_map, w.map, aided, independent);
  NavigatorOptions still = plain, still_aided = aided;
  still.attitude.still_window_s = still_aided.attitude.still_window_s = 1.0;
  r.dr_still = Navigate(w.nav.log, still);
  r.pf_still = MatchToMap(w.nav.log, Navigate(w.nav.log, still_aided), w.map, still_aided, defaults);
  // The seed's influence: the same run with seeds 2-5.
  r.worst_seed_mean_m = Judge(r.pf.points, truth).mean_m;
  const Track& scope = scope_truth != nullptr ? *scope_truth : truth;
  r.scope_worst_seed_mean_m = r.scope_avg_seed_mean_m = Judge(r.pf.points, scope).mean_m;
  for (std::uint64_t seed = 2; seed <= 5; ++seed) {
    MapMatcherOptions o = defaults;
    o.seed = seed;
    const MapMatchResult run = MatchToMap(w.nav.log, r.dr_map, w.map, aided, o);
    r.worst_seed_mean_m = std::max(r.worst_seed_mean_m, Judge(run.points, truth).mean_m);
    const double scope_mean_m = Judge(run.points, scope).mean_m;
    r.scope_worst_seed_mean_m = std::max(r.scope_worst_seed_mean_m, scope_mean_m);
    r.scope_avg_seed_mean_m += scope_mean_m;
  }
  return r;
}

// Which of the targets a set of error rows is judged by.
struct Targets {
  bool distance = false;  // mean error <= 1 % of the distance travelled
  bool heading = false;   // heading RMS <= 2 deg
  bool cut = false;       // the map cuts the mean error >= 3x
};

// The error rows of every run against `truth`, prefixed by `scope` ("" or
// "mapped floor: "); the targets judge the main run (map heading + particle
// filter) and its cut against the DR alone.
void ErrorRows(const CaseRuns& r, const Track& truth, const std::string& scope, const Targets& targets,
               std::vector<Measurement>* m) {
  struct Run {
    const char* label;
    const std::vector<TrajectoryPoint>* points;
    bool detail;  // p95 and heading RMS too
  };
  const Run runs[] = {
      {"DR alone", &r.dr.points, true},
      {"DR + map heading", &r.dr_map.points, true},
      {"DR + map heading + particle filter", &r.pf.points, true},
      {"same, causal filter (no smoothing lag; the written output still spreads each step, one step ahead)", &r.pf_causal.points, false},
      {"particle filter over the DR alone (no map heading)", &r.pf_plain.points, false},
      {"particle filter with the truth field as map", &r.pf_truth.points, false},
      {"particle filter without the non-forward step hypotheses", &r.pf_no_jumps.points, false},
      {"particle filter, map errors independent between updates, one pass, 10 m lag (the earlier model)",
       &r.pf_independent.points, false},
      {"DR alone, with the attitude's still blocks (attitude.still_window_s 1 s, off by default)",
       &r.dr_still.points, true},
      {"DR + map heading + particle filter, with the attitude's still blocks", &r.pf_still.points, true},
  };
  constexpr std::size_t kMain = 2;  // the targets judge this run
  std::vector<AccuracyReport> acc;
  for (const Run& run : runs) acc.push_back(Judge(*run.points, truth));
  const double distance_m = acc[0].truth_distance_m;
  for (std::size_t i = 0; i < acc.size(); ++i) {
    const AccuracyReport& a = acc[i];
    const std::string p = scope + runs[i].label + ": ";
    const bool main = i == kMain;
    if (main && targets.distance) {
      m->push_back({p + "mean horizontal error", a.mean_m, "m", "<= 1 % of distance",
                    [distance_m](double x) { return x <= 0.01 * distance_m; }});
    } else {
      m->push_back(Info(p + "mean horizontal error", a.mean_m, "m"));
    }
    m->push_back(Info(p + "max horizontal error", a.max_m, "m"));
    if (!runs[i].detail) continue;
    m->push_back(Info(p + "p95 horizontal error", a.p95_m, "m"));
    if (main && targets.heading) {
      m->push_back({p + "heading RMS", a.heading_rms_deg, "deg", "<= 2 deg", [](double x) { return x <= 2.0; }});
    } else {
      m->push_back(Info(p + "heading RMS", a.heading_rms_deg, "deg"));
    }
  }
  const AccuracyReport &dr = acc[0], &dr_map = acc[1], &pf = acc[kMain];
  m->push_back(Info(scope + "position measurement on top of map heading: mean error cut", dr_map.mean_m / pf.mean_m, "x"));
  const std::string cut = scope + "map (heading + particle filter) against no map: mean error cut";
  if (targets.cut) {
    m->push_back({cut, dr.mean_m / pf.mean_m, "x", ">= 3 x", [](double x) { return x >= 3.0; }});
  } else {
    m->push_back(Info(cut, dr.mean_m / pf.mean_m, "x"));
  }
  m->push_back(Info(scope + "same with the truth field as map: mean error cut", dr.mean_m / acc[5].mean_m, "x"));
  m->push_back(Info(scope + "same with the earlier model (independent map errors, one pass, 10 m lag): mean error cut",
                    dr.mean_m / acc[7].mean_m, "x"));
  m->push_back(Info(scope + "distance travelled (truth)", dr.truth_distance_m, "m"));
}

void MapRows(const MatchWorld& w, const CaseRuns& r, std::vector<Measurement>* m) {
  const MapCalibration c = CalibrateMap(w);
  const struct {
    const char* what;
    double err, sig;
    const char* unit;
  } cal[] = {{"the magnitude", c.err_mag_uT, c.sig_mag_uT, "uT"},
             {"F_U", c.err_up_uT, c.sig_up_uT, "uT"},
             {"the deviation", c.err_dev_deg, c.sig_dev_deg, "deg"}};
  for (const auto& k : cal) {
    m->push_back(Info(std::string("map along the route: RMS error of ") + k.what, k.err, k.unit));
    m->push_back(Info(std::string("map along the route: RMS sigma of ") + k.what + " (claimed)", k.sig, k.unit));
  }
  m->push_back(Info("map solve: residual RMS before", w.solve.rms_before_uT, "uT"));
  m->push_back(Info("map solve: residual RMS after", w.solve.rms_after_uT, "uT"));
  m->push_back(Info("survey samples on the mapped floor", static_cast<double>(w.survey_samples), ""));
  m->push_back(Info("survey samples dropped (not on the floor)", static_cast<double>(w.survey_stats.not_on_floor), ""));
  m->push_back(Info("compass windows served by the map",
                    100.0 * r.compass_map_windows / std::max(1, r.compass_windows), "%"));
  m->push_back(Info("updates weighed against the map",
                    100.0 * r.pf.summary.updates_fused / std::max(1, r.pf.summary.updates), "%"));
  m->push_back(Info("map-matching consistency: median normalised innovation squared (0.69: consistent)",
                    r.pf.summary.median_nis, ""));
  m->push_back(Info("map variance scale the matcher estimated (1: the map's sigma as stated)",
                    r.pf.summary.map_variance_scale, ""));
  m->push_back(Info("particles", r.pf.summary.particles, ""));
  m->push_back(Info("matcher run time", r.pf_s, "s"));
  m->push_back({"matcher run time / walk duration", r.pf_s / r.dr.summary.duration_s, "", "<= 0.05 (20x real time)",
                [](double x) { return x <= 0.05; }});
  m->push_back(Info("map solve time (setup, not matched)", w.solve_s, "s"));
}

// One more walk of the route: the mean errors of the DR alone and of the
// map (heading + particle filter, matcher seed 1), and of the matcher with
// the truth field as map.
struct WalkErrors {
  double dr_m = 0.0, pf_m = 0.0, pf_truth_m = 0.0;
};

WalkErrors RunWalk(const MatchWorld& w, const sim::RouteSimulation& nav) {
  const Track truth = SimTruthTrack(nav);
  const NavigatorOptions plain = NavOptions(w, nav);
  const MapFieldReference ref(w.map, ReferenceOptions(w));
  NavigatorOptions aided = plain;
  aided.field_reference = &ref;
  const NavResult dr = Navigate(nav.log, plain), dr_map = Navigate(nav.log, aided);
  MapMatcherOptions o;
  o.single_floor_for_all = w.spec.single_floor_for_all;
  WalkErrors e;
  e.dr_m = Judge(dr.points, truth).mean_m;
  e.pf_m = Judge(MatchToMap(nav.log, dr_map, w.map, aided, o).points, truth).mean_m;
  e.pf_truth_m = Judge(MatchToMap(nav.log, dr_map, w.truth_map, aided, o).points, truth).mean_m;
  return e;
}

// The cut's numerator is one walk's DR, and a DR of 0.3 % of the distance
// moves a lot from walk to walk (0.36 to 2.1 m over these walks: the gyro's
// bias walks, and where the compass is rejected nothing corrects it): the
// same route walked again with walk seeds 1 and 3-16 (the walker's gait and
// the sensors' draws and noise; seed 2 is the walk above), on the same map.
// Until session 14 seeds 3-7 only: the six walks' DR averaged 0.748 m
// against 0.881 m over the sixteen.
constexpr std::uint64_t kLastWalkSeed = 16;

void OtherWalkRows(const MatchWorld& w, const CaseRuns& r, const Track& truth, bool quick,
                   std::vector<Measurement>* m) {
  std::vector<WalkErrors> walks;
  WalkErrors first;
  first.dr_m = Judge(r.dr.points, truth).mean_m;
  first.pf_m = Judge(r.pf.points, truth).mean_m;
  first.pf_truth_m = Judge(r.pf_truth.points, truth).mean_m;
  walks.push_back(first);
  const sim::RouteSpec& route = Route(w.scenario, w.spec.nav_route);
  for (std::uint64_t seed = 1; seed <= kLastWalkSeed; ++seed)
    if (seed != 2)
      walks.push_back(RunWalk(w, sim::SimulateScenarioRoute(w.scenario, *w.scene, route, seed,
                                                           quick ? w.spec.quick_nav_s : 0.0)));
  double dr = 0.0, pf = 0.0, pf_truth = 0.0;
  double min_cut = std::numeric_limits<double>::infinity(), max_cut = 0.0;
  int walks_cut_3x = 0;
  for (const WalkErrors& e : walks) {
    walks_cut_3x += e.dr_m >= 3.0 * e.pf_m;
    dr += e.dr_m;
    pf += e.pf_m;
    pf_truth += e.pf_truth_m;
    min_cut = std::min(min_cut, e.dr_m / e.pf_m);
    max_cut = std::max(max_cut, e.dr_m / e.pf_m);
  }
  const double n = static_cast<double>(walks.size());
  const std::string p = fmt::format("walks 1-{} (walk seeds; 2 is the walk above): ", kLastWalkSeed);
  m->push_back(Info(p + "DR alone, average mean error", dr / n, "m"));
  m->push_back(Info(p + "DR + map heading + particle filter, average mean error", pf / n, "m"));
  m->push_back(Info(p + "mean error cut (average DR / average with the map)", dr / pf, "x"));
  m->push_back(Info(p + "smallest cut of one walk", min_cut, "x"));
  m->push_back(Info(p + "largest cut of one walk", max_cut, "x"));
  m->push_back(Info(p + "walks cut at least 3x", walks_cut_3x, ""));
  m->push_back(Info(p + "mean error cut with the truth field as map (average DR / average with it)", dr / pf_truth, "x"));
}

std::vector<Measurement> BenchDemoRoute(const BenchContext& ctx) {
  const MatchWorld& w = World(kDemoSpec, ctx.quick);
  const Track truth = SimTruthTrack(w.nav);
  const CaseRuns r = RunCase(w, truth);
  std::vector<Measurement> m;
  ErrorRows(r, truth, "", {true, true, true}, &m);
  m.push_back(Info("particle filter, seeds 1-5: worst mean error", r.worst_seed_mean_m, "m"));
  m.push_back(Info("particle filter, seeds 1-5: average mean error", r.scope_avg_seed_mean_m / 5.0, "m"));
  OtherWalkRows(w, r, truth, ctx.quick, &m);
  MapRows(w, r, &m);
  return m;
}

std::vector<Measurement> BenchCampusTour(const BenchContext& ctx) {
  const MatchWorld& w = World(kCampusSpec, ctx.quick);
  const Track truth = SimTruthTrack(w.nav);
  const Track part = MappedFloorTruth(w);
  const CaseRuns r = RunCase(w, truth, part.points.size() >= 2 ? &part : nullptr);
  std::vector<Measurement> m;
  // The distance and heading targets over the tour, the map's cut where
  // the map is (elsewhere both runs are the same DR).
  ErrorRows(r, truth, "whole tour: ", {true, true, false}, &m);
  if (part.points.size() >= 2) ErrorRows(r, part, "mapped floor: ", {false, true, true}, &m);
  m.push_back(Info("particle filter, seeds 1-5: worst mean error (whole tour)", r.worst_seed_mean_m, "m"));
  m.push_back(Info("particle filter, seeds 1-5: worst mean error (mapped floor)", r.scope_worst_seed_mean_m, "m"));
  m.push_back(Info("particle filter, seeds 1-5: average mean error (mapped floor)", r.scope_avg_seed_mean_m / 5.0, "m"));
  MapRows(w, r, &m);
  return m;
}

MAGMAP_BENCH_CASE({"Map matching", "demo building, navigation route, no GNSS after the start",
                   "maps/demo-building.yaml: survey route (truth reference, device profile) solved "
                   "into a 0.5 m map; the navigation route (pause, backward and side steps) "
                   "navigated from a known start with GNSS off: DR, DR + map heading "
                   "(MapFieldReference), and MatchToMap over it (defaults: 5000 particles, 0.5 m "
                   "updates, 30 m smoothing lag, seed 1)",
                   BenchDemoRoute});
// A variant of the demo building case (another survey or solve of it):
// the same route's errors against `targets`, the other walks and the map.
std::vector<Measurement> DemoVariantRows(const MatchWorld& w, bool quick, const Targets& targets) {
  const Track truth = SimTruthTrack(w.nav);
  const CaseRuns r = RunCase(w, truth);
  std::vector<Measurement> m;
  ErrorRows(r, truth, "", targets, &m);
  OtherWalkRows(w, r, truth, quick, &m);
  MapRows(w, r, &m);
  return m;
}

// The same building surveyed twice as densely: how far the survey's lane
// spacing limits the map between the lanes, where the route walks.
std::vector<Measurement> BenchDemoDense(const BenchContext& ctx) {
  const MatchWorld& w = World(kDemoDenseSpec, ctx.quick);
  std::vector<Measurement> m = DemoVariantRows(w, ctx.quick, {false, false, true});
  m.push_back(Info("survey walk duration", w.survey_duration_s / 60.0, "min"));
  m.push_back(Info("survey walk duration, lanes 2.5 m apart (the demo building case)",
                   World(kDemoSpec, ctx.quick).survey_duration_s / 60.0, "min"));
  return m;
}

MAGMAP_BENCH_CASE({"Map matching", "demo building, survey lanes 1.25 m apart",
                   "as the demo building case, the survey's lanes laid 1.25 m apart instead of "
                   "2.5 m (from y = 2.625, off the column rows; twice the walking): the same "
                   "navigation walks on that map",
                   BenchDemoDense});

// The map's |F| error (RMS, uT, against the truth field) at the nodes
// within [r0, r1) m of the scenario's columns, where the survey reached
// (coverage <= 1.3 m: between the lanes beside a column, or beyond them).
double ColumnBandError_uT(const MatchWorld& w, double r0, double r1) {
  const FloorMap& fm = w.map.floors.front();
  const FloorMap& tm = w.truth_map.floors.front();
  const std::vector<ColumnLocation> cols = PlanColumns(w.scenario, w.spec.floor, w.spec.floor_height_m);
  const std::vector<double>& cov = fm.FindLayer(layer::kCoverage)->values;
  // |F| at node k of a floor map, from its three field layers.
  struct Magnitude {
    const std::vector<double> &e, &n, &u;
    explicit Magnitude(const FloorMap& f)
        : e(f.FindLayer(layer::kFieldEast)->values), n(f.FindLayer(layer::kFieldNorth)->values),
          u(f.FindLayer(layer::kFieldUp)->values) {}
    double operator()(std::size_t k) const { return std::sqrt(e[k] * e[k] + n[k] * n[k] + u[k] * u[k]); }
  };
  const Magnitude solved(fm), truth(tm);
  double s2 = 0.0;
  int n = 0;
  for (std::size_t k = 0; k < fm.grid.NodeCount(); ++k) {
    if (!(cov[k] <= 1.3)) continue;
    const Eigen::Vector2d p = fm.grid.NodePosition(k);
    double d = std::numeric_limits<double>::infinity();
    for (const ColumnLocation& c : cols) d = std::min(d, std::hypot(p.x() - c.east_m, p.y() - c.north_m));
    if (d < r0 || d >= r1) continue;
    s2 += std::pow(solved(k) - truth(k), 2);
    ++n;
  }
  return n > 0 ? std::sqrt(s2 / n) : NAN;
}

// The same survey solved with the building's columns declared (the plans'
// structural grid): the map near the columns, and what it gives the
// navigation route (which passes 2.5 m from the column rows).
std::vector<Measurement> BenchDemoColumns(const BenchContext& ctx) {
  const MatchWorld& w = World(kDemoColumnsSpec, ctx.quick);
  const MatchWorld& plain = World(kDemoSpec, ctx.quick);
  std::vector<Measurement> m = DemoVariantRows(w, ctx.quick, {false, false, false});
  m.push_back(Info("columns declared", static_cast<double>(w.solve.columns.size()), ""));
  for (const auto& [r0, r1] : {std::pair{0.75, 1.5}, std::pair{1.5, 2.25}, std::pair{2.25, 3.0}}) {
    const std::string band = fmt::format("map {:.2f}-{:.2f} m from a column: RMS error of |F|", r0, r1);
    m.push_back(Info(band + ", columns declared", ColumnBandError_uT(w, r0, r1), "uT"));
    m.push_back(Info(band + ", undeclared (the demo building case)", ColumnBandError_uT(plain, r0, r1), "uT"));
  }
  return m;
}

MAGMAP_BENCH_CASE({"Map matching", "demo building, the plan's columns declared to the map solve",
                   "as the demo building case, with the 30 frame columns and 4 shaft posts of "
                   "maps/demo-building.yaml declared (MapSolverOptions::magnetic_columns: "
                   "position, foot and top from the scenario, as the plans give them); the map "
                   "near the columns against the truth field, with and without",
                   BenchDemoColumns});
MAGMAP_BENCH_CASE({"Map matching", "campus tour, map of building B floor 1",
                   "maps/campus.yaml: the survey-b lanes (2.5 m apart, off the column rows, "
                   "y = 13.25..38.25 up to the north corridor; truth reference with its floor, "
                   "device profile) solved into a 0.5 m map "
                   "of B's first floor (69..101 x 9..41 m, floor 1 only); the tour (three "
                   "buildings, two floors each) navigated with GNSS outdoors (lost inside the "
                   "outlines): errors over the tour and on the mapped floor",
                   BenchCampusTour});

}  // namespace
}  // namespace magmap::bench

