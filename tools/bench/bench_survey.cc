// Benchmarks of survey mode (mapper/map_solver.h), section "Survey map
// solve":
//   - the demo building (maps/demo-building.yaml, simulated in memory): the
//     survey route solved into a map, judged against the simulator's truth
//     along the separate navigation route and at the nodes within 1 m of the
//     survey path, the uncertainty calibration (of the deviation and, per
//     component, of the field, also along the route), the recovered gyro bias, and
//     the same with 5 % of the samples corrupted;
//   - speed: a 60 x 40 m floor at 0.5 m from a 20-minute 50 Hz survey;
//   - real data: aalto_magnetic_data (fit sequences 1-2, predict 3, beside a
//     Gaussian-process baseline) and ilc2020_msft (map from one trace,
//     predict |F| along the other), with the times of both.
// Section "Survey map scaling": time and peak RSS against nodes and
// samples, joint (Ceres) and tiled solves. Section "Survey map 1M nodes":
// the 1M-node, 10M-sample case run for real (minutes; `--repeats 1`).
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <numeric>
#include <cstdlib>
#include <random>

#include <Eigen/Cholesky>
#include <Eigen/Dense>

#include "bench_registry.h"
#include "bench_tracks.h"
#include "magmap/mapper/map_solver.h"
#include "magmap/mapper/reference_trajectory.h"
#include "magmap/mapper/survey_track.h"
#include "magmap/navcore/data_paths.h"
#include "magmap/navcore/frames.h"
#include "magmap/navcore/geomag.h"
#include "magmap/navcore/log_io.h"
#include "magmap/sim/scenario_yaml.h"
#include "magmap/sim/simulator.h"

namespace magmap::bench {
namespace {

double PeakRssMb() {
  struct rusage ru {};
  getrusage(RUSAGE_SELF, &ru);
  return static_cast<double>(ru.ru_maxrss) / 1024.0;  // kB on Linux
}

double Quantile(std::vector<double> v, double q) {
  if (v.empty()) return NAN;
  std::sort(v.begin(), v.end());
  const double x = q * static_cast<double>(v.size() - 1);
  const std::size_t i = static_cast<std::size_t>(x);
  const double f = x - static_cast<double>(i);
  return i + 1 < v.size() ? v[i] * (1.0 - f) + v[i + 1] * f : v[i];
}

double Rms(const std::vector<double>& v) {
  double s = 0.0;
  for (double x : v) s += x * x;
  return v.empty() ? NAN : std::sqrt(s / static_cast<double>(v.size()));
}

Measurement AtMost(const std::string& metric, double v, const std::string& unit, double limit) {
  char t[64];
  std::snprintf(t, sizeof t, "<= %g %s", limit, unit.c_str());
  return {metric, v, unit, t, [limit](double x) { return x <= limit; }};
}
Measurement AtLeast(const std::string& metric, double v, const std::string& unit, double limit) {
  char t[64];
  std::snprintf(t, sizeof t, ">= %g %s", limit, unit.c_str());
  return {metric, v, unit, t, [limit](double x) { return x >= limit; }};
}
Measurement Info(const std::string& metric, double v, const std::string& unit) {
  return {metric, v, unit, "", {}};
}
Measurement Between(const std::string& metric, double v, const std::string& unit, double lo,
                    double hi) {
  char t[64];
  std::snprintf(t, sizeof t, "%g to %g %s", lo, hi, unit.c_str());
  return {metric, v, unit, t, [lo, hi](double x) { return x >= lo && x <= hi; }};
}

// ---- The demo building ------------------------------------------------------

struct DemoWorld {
  sim::Scenario scenario;
  std::unique_ptr<sim::MagneticScene> scene;
  GridSpec grid;
  Eigen::Vector3d wmm_enu_uT;
};

const DemoWorld& Demo() {
  static const DemoWorld w = [] {
    DemoWorld d;
    static const GeomagneticModel model = GeomagneticModel::LoadDefault();
    d.scenario = sim::LoadScenario(FindDataFile("demo-building.yaml"));
    d.scene = std::make_unique<sim::MagneticScene>(sim::BuildScene(d.scenario, model));
    const sim::GridSpec g = sim::ResolveGrid(d.scenario);
    d.grid = GridSpec::FromExtent(g.min_m.x(), g.min_m.y(), g.max_m.x(), g.max_m.y(), g.spacing_m);
    d.wmm_enu_uT = d.scene->earth().f0_enu_uT;
    return d;
  }();
  return w;
}

// Replaces `fraction` of the magnetometer samples by corrupted ones: bursts
// of 2 s (an elevator passing, a phone call) with an offset of 20-60 uT.
// With `remove`, the same samples are taken out instead (the oracle that
// knows which samples were corrupted: what is left is the data loss).
void Corrupt(SensorLog* log, double fraction, unsigned seed, bool remove = false) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  std::normal_distribution<double> g(0.0, 1.0);
  const double dur = log->mag_uT.back().t_s;
  const int bursts = static_cast<int>(std::round(fraction * dur / 2.0));
  for (int b = 0; b < bursts; ++b) {
    const double t0 = u01(rng) * (dur - 2.0);
    const Eigen::Vector3d off =
        (20.0 + 40.0 * u01(rng)) * Eigen::Vector3d(g(rng), g(rng), g(rng)).normalized();
    for (Vec3Sample& m : log->mag_uT)
      if (m.t_s >= t0 && m.t_s < t0 + 2.0) m.v += off;
    if (remove)
      log->mag_uT.erase(std::remove_if(log->mag_uT.begin(), log->mag_uT.end(),
                                       [t0](const Vec3Sample& m) {
                                         return m.t_s >= t0 && m.t_s < t0 + 2.0;
                                       }),
                        log->mag_uT.end());
  }
}

struct DemoResult {
  double nav_median_deg = NAN, nav_p90_deg = NAN, nav_rms_deg = NAN;
  double node_median_deg = NAN, node_p90_deg = NAN, node_rms_deg = NAN;
  double field_median_uT = NAN, field_rms_uT = NAN;
  double calibrated_share = NAN, median_sigma_deg = NAN;
  // The field sigma layers against the truth: the share of points with
  // |F_a error| <= 2 sigma_F_a per component (E, N, U; a calibrated
  // Gaussian sigma gives 95 %, the target band 90-99 % says neither
  // overconfident nor useless), the median sigma (the layers hold one value
  // for the three components) and the median field vector error.
  double node_field_2sigma[3] = {NAN, NAN, NAN}, nav_field_2sigma[3] = {NAN, NAN, NAN};
  double node_field_sigma_median_uT = NAN, nav_field_sigma_median_uT = NAN;
  double nav_field_median_uT = NAN;
  double bias_error_deg_s = NAN, bias_rms_error_deg_s = NAN;
  double solve_s = NAN, rms_after_uT = NAN, outlier_share = NAN;
  double roughness_uT_per_m = NAN;
  std::size_t roughness_candidates = 0;
  std::size_t nodes_near = 0;
};

DemoResult RunDemo(double duration_s, double corrupt_fraction, bool with_profile,
                   const MapSolverOptions& opt, bool remove_corrupted = false,
                   unsigned corrupt_seed = 11) {
  const DemoWorld& w = Demo();
  sim::RouteSimulation survey = sim::SimulateScenarioRoute(
      w.scenario, *w.scene, Route(w.scenario, "survey"), 1, duration_s);
  AttachTruthReference(&survey);
  if (corrupt_fraction > 0.0)
    Corrupt(&survey.log, corrupt_fraction, corrupt_seed, remove_corrupted);
  TrackOptions topt;
  topt.window_max_move_m = 0.25 * w.grid.spacing_m;
  SurveyTrack track = BuildSurveyTrack(survey.log, topt, nullptr);
  if (with_profile) {
    // The device as `magmap calibrate` would have found it (here: the truth).
    track.soft_iron = survey.device.mag_soft_iron;
    track.hard_iron_uT = survey.device.mag_hard_iron_uT;
    track.iron_known = true;
  }
  track.id = 1;
  track.name = "survey";
  const FloorGridSpec floor{0, 0.0, w.grid};
  MapSolverOptions o = opt;
  o.vertical_currents = PlanCurrents(w.scenario, 0, 0.0);
  const MapSolution sol = SolveSurveyMap({track}, {floor}, w.wmm_enu_uT, o);
  const FloorMap& fm = sol.map.floors.front();
  DemoResult r;
  r.solve_s = sol.summary.total_time_s;
  r.roughness_uT_per_m = sol.summary.curvature_roughness_uT_per_m;
  r.roughness_candidates = sol.summary.roughness_candidates_uT_per_m.size();
  r.rms_after_uT = sol.summary.rms_after_uT;
  r.outlier_share = sol.summary.outlier_share;
  const double decl0 = std::atan2(w.wmm_enu_uT.x(), w.wmm_enu_uT.y());
  const auto deviation = [&](const Eigen::Vector3d& f) {
    return RadToDeg(WrapPi(std::atan2(f.x(), f.y()) - decl0));
  };

  // Along the navigation route (truth positions, static truth field there).
  if (duration_s <= 0.0) {
    const sim::RouteSimulation nav = sim::SimulateScenarioRoute(
        w.scenario, *w.scene, Route(w.scenario, "navigation"), 2, 0.0);
    std::vector<double> err, ferr, fsig;
    std::size_t within[3] = {0, 0, 0};
    for (std::size_t k = 0; k < nav.truth.size(); k += 10) {
      const Eigen::Vector3d p = nav.truth[k].pose.p_enu_m;
      const FieldSample fs = fm.LookupField(p.head<2>());
      if (!fs.inside) continue;
      const Eigen::Vector3d truth = w.scene->StaticFieldAt_uT(p);
      err.push_back(std::abs(WrapPi(DegToRad(deviation(fs.field_enu_uT) - deviation(truth)))) *
                    kDegPerRad);
      ferr.push_back((fs.field_enu_uT - truth).norm());
      int a = 0;
      for (const char* name :
           {layer::kSigmaFieldEast, layer::kSigmaFieldNorth, layer::kSigmaFieldUp}) {
        const double sg = fm.Lookup(name, p.head<2>()).value;
        if (a == 0) fsig.push_back(sg);
        within[a] += std::abs(fs.field_enu_uT[a] - truth[a]) <= 2.0 * sg ? 1 : 0;
        ++a;
      }
    }
    for (int a = 0; a < 3; ++a)
      r.nav_field_2sigma[a] = ferr.empty() ? NAN : static_cast<double>(within[a]) / ferr.size();
    r.nav_field_sigma_median_uT = Quantile(fsig, 0.5);
    r.nav_field_median_uT = Quantile(ferr, 0.5);
    r.nav_median_deg = Quantile(err, 0.5);
    r.nav_p90_deg = Quantile(err, 0.9);
    r.nav_rms_deg = Rms(err);
  }

  // Nodes within 1 m of the survey path, truth at the survey's mean height.
  double h = 0.0;
  for (const sim::TruthRow& t : survey.truth) h += t.pose.p_enu_m.z();
  h /= static_cast<double>(survey.truth.size());
  const std::vector<double>& cov = fm.FindLayer(layer::kCoverage)->values;
  const std::vector<double>& sig = fm.FindLayer(layer::kSigmaDeviation)->values;
  const std::vector<double>& fe = fm.FindLayer(layer::kFieldEast)->values;
  const std::vector<double>& fn = fm.FindLayer(layer::kFieldNorth)->values;
  const std::vector<double>& fu = fm.FindLayer(layer::kFieldUp)->values;
  const std::vector<double>* fsig[3] = {&fm.FindLayer(layer::kSigmaFieldEast)->values,
                                        &fm.FindLayer(layer::kSigmaFieldNorth)->values,
                                        &fm.FindLayer(layer::kSigmaFieldUp)->values};
  std::vector<double> derr, ferr, sigmas, fsigmas;
  std::size_t ok = 0, fok[3] = {0, 0, 0};
  for (std::size_t k = 0; k < fm.grid.NodeCount(); ++k) {
    if (!(cov[k] <= 1.0)) continue;
    const Eigen::Vector2d p = fm.grid.NodePosition(k);
    const Eigen::Vector3d truth = w.scene->StaticFieldAt_uT(Eigen::Vector3d(p.x(), p.y(), h));
    const Eigen::Vector3d est(fe[k], fn[k], fu[k]);
    const double e = std::abs(RadToDeg(WrapPi(DegToRad(deviation(est) - deviation(truth)))));
    derr.push_back(e);
    ferr.push_back((est - truth).norm());
    sigmas.push_back(sig[k]);
    ok += e <= 2.0 * sig[k] ? 1 : 0;
    fsigmas.push_back((*fsig[0])[k]);
    for (int a = 0; a < 3; ++a)
      fok[a] += std::abs(est[a] - truth[a]) <= 2.0 * (*fsig[a])[k] ? 1 : 0;
  }
  for (int a = 0; a < 3; ++a)
    r.node_field_2sigma[a] = derr.empty() ? NAN : static_cast<double>(fok[a]) / derr.size();
  r.node_field_sigma_median_uT = Quantile(fsigmas, 0.5);
  r.nodes_near = derr.size();
  r.node_median_deg = Quantile(derr, 0.5);
  r.node_p90_deg = Quantile(derr, 0.9);
  r.node_rms_deg = Rms(derr);
  r.field_median_uT = Quantile(ferr, 0.5);
  r.field_rms_uT = Rms(ferr);
  r.calibrated_share = derr.empty() ? NAN : static_cast<double>(ok) / derr.size();
  r.median_sigma_deg = Quantile(sigmas, 0.5);

  // Gyro bias about the vertical (plus the earth rate the gyro also senses)
  // against -d theta / dt of the solve, per knot interval.
  const TrackSolution& ts = sol.summary.tracks.front();
  std::vector<double> truth_bias(ts.gyro_bias_deg_s.size(), 0.0), n(ts.gyro_bias_deg_s.size(), 0.0);
  std::size_t ib = 0;
  for (const sim::TruthRow& t : survey.truth) {
    while (ib + 1 < survey.biases.size() && survey.biases[ib + 1].t_s <= t.t_s) ++ib;
    const double up = (t.pose.R_enu_body * survey.biases[ib].gyro_bias_radps).z() +
                      survey.earth_rate_enu_radps.z();
    for (std::size_t k = 0; k + 1 < ts.knot_t_s.size(); ++k)
      if (t.t_s >= ts.knot_t_s[k] && t.t_s < ts.knot_t_s[k + 1]) {
        truth_bias[k] += RadToDeg(up);
        n[k] += 1.0;
      }
  }
  double sum_t = 0.0, sum_n = 0.0;
  std::vector<double> e;
  for (std::size_t k = 0; k < truth_bias.size(); ++k) {
    if (n[k] == 0.0) continue;
    sum_t += truth_bias[k];
    sum_n += n[k];
    e.push_back(ts.gyro_bias_deg_s[k] - truth_bias[k] / n[k]);
  }
  r.bias_error_deg_s = std::abs(ts.mean_gyro_bias_deg_s - sum_t / sum_n);
  r.bias_rms_error_deg_s = Rms(e);
  return r;
}

std::vector<Measurement> DemoMeasurements(const BenchContext& ctx, bool with_profile) {
  const MapSolverOptions opt;
  const double dur = ctx.quick ? 200.0 : 0.0;
  const DemoResult a = RunDemo(dur, 0.0, with_profile, opt);
  std::vector<Measurement> m;
  // Share of points with |F_a error| <= 2 sigma_F per component a: the
  // field sigma is calibrated when these lie in 90-99 %.
  const auto two_sigma_rows = [&m](const std::string& where, const double* shares) {
    int c = 0;
    for (const char* axis : {"E", "N", "U"})
      m.push_back(Between(where + ": |F_" + axis + " error| <= 2 sigma", 100.0 * shares[c++], "%",
                          90.0, 99.0));
  };
  if (!ctx.quick) {
    m.push_back(AtMost("navigation route: deviation error, median", a.nav_median_deg, "deg", 1.0));
    m.push_back(AtMost("navigation route: deviation error, 90th percentile", a.nav_p90_deg,
                       "deg", 4.0));
    m.push_back(Info("navigation route: deviation error, RMS", a.nav_rms_deg, "deg"));
    m.push_back(Info("navigation route: field vector error, median", a.nav_field_median_uT, "uT"));
    m.push_back(Info("navigation route: median sigma_F (per component)",
                     a.nav_field_sigma_median_uT, "uT"));
    two_sigma_rows("navigation route", a.nav_field_2sigma);
  }
  m.push_back(AtMost("nodes within 1 m of the path: deviation error, median", a.node_median_deg,
                     "deg", 1.0));
  m.push_back(Info("nodes within 1 m: deviation error, 90th percentile", a.node_p90_deg, "deg"));
  m.push_back(Info("nodes within 1 m: deviation error, RMS", a.node_rms_deg, "deg"));
  m.push_back(AtMost("nodes within 1 m: field vector error, median", a.field_median_uT, "uT", 1.0));
  m.push_back(Info("nodes within 1 m: field vector error, RMS", a.field_rms_uT, "uT"));
  m.push_back(AtLeast("nodes within 1 m: |delta error| <= 2 sigma", 100.0 * a.calibrated_share,
                      "%", 90.0));
  m.push_back(Info("nodes within 1 m: median sigma of delta", a.median_sigma_deg, "deg"));
  m.push_back(Info("nodes within 1 m: median sigma_F (per component)",
                   a.node_field_sigma_median_uT, "uT"));
  two_sigma_rows("nodes within 1 m", a.node_field_2sigma);
  m.push_back(Info("nodes within 1 m", static_cast<double>(a.nodes_near), ""));
  m.push_back(AtMost("gyro bias (vertical), mean over the survey: error", a.bias_error_deg_s,
                     "deg/s", 0.05));
  m.push_back(Info("gyro bias per knot interval: RMS error", a.bias_rms_error_deg_s, "deg/s"));
  m.push_back(Info("solve time (layers included; shared machine)", a.solve_s, "s"));
  m.push_back(Info("residual RMS after the solve", a.rms_after_uT, "uT"));
  if (!ctx.quick && !with_profile) {
    const DemoResult b = RunDemo(dur, 0.05, with_profile, opt);
    const auto rel = [](double x, double y) { return 100.0 * std::abs(x - y) / y; };
    m.push_back(AtMost("5 % corrupted: change of the navigation median error",
                       rel(b.nav_median_deg, a.nav_median_deg), "%", 10.0));
    m.push_back(AtMost("5 % corrupted: change of the node median error",
                       rel(b.node_median_deg, a.node_median_deg), "%", 10.0));
    m.push_back(AtMost("5 % corrupted: change of the node field median error",
                       rel(b.field_median_uT, a.field_median_uT), "%", 10.0));
    m.push_back(Info("5 % corrupted: robust-loss outlier share", 100.0 * b.outlier_share, "%"));
    // The same 5 % taken out instead: the part of the change that is the
    // data loss, not the corruption (the best that dropping the bursts can
    // do; the episode offsets, MapSolverOptions::episode_offsets, keep
    // their windows and do better).
    const DemoResult c = RunDemo(dur, 0.05, with_profile, opt, true);
    m.push_back(Info("5 % removed instead (oracle): change of the navigation median error",
                     rel(c.nav_median_deg, a.nav_median_deg), "%"));
    m.push_back(Info("5 % corrupted against 5 % removed: difference of the navigation median",
                     rel(b.nav_median_deg, c.nav_median_deg), "%"));
    m.push_back(Info("5 % corrupted against 5 % removed: difference of the node field median",
                     rel(b.field_median_uT, c.field_median_uT), "%"));
    // Other burst patterns (seeds 12, 13): the worst of the three.
    double worst_nav = rel(b.nav_median_deg, c.nav_median_deg);
    double worst_change = rel(b.nav_median_deg, a.nav_median_deg);
    for (unsigned seed : {12u, 13u}) {
      const DemoResult bs = RunDemo(dur, 0.05, with_profile, opt, false, seed);
      const DemoResult cs = RunDemo(dur, 0.05, with_profile, opt, true, seed);
      worst_nav = std::max(worst_nav, rel(bs.nav_median_deg, cs.nav_median_deg));
      worst_change = std::max(worst_change, rel(bs.nav_median_deg, a.nav_median_deg));
    }
    m.push_back(Info("5 % corrupted, burst seeds 11-13: worst change of the navigation median",
                     worst_change, "%"));
    m.push_back(Info("5 % corrupted against removed, burst seeds 11-13: worst difference of the "
                     "navigation median",
                     worst_nav, "%"));
  }
  return m;
}

MAGMAP_BENCH_CASE({"Survey map solve", "demo building, iron estimated",
                   "maps/demo-building.yaml simulated in memory (lanes 2.5 m apart, 100 Hz, "
                   "truth trajectory as reference, no device profile: hard iron estimated, "
                   "soft iron taken as identity while the device has 3 %); map at 0.5 m "
                   "judged against the simulator's static truth field at the survey height",
                   [](const BenchContext& c) { return DemoMeasurements(c, false); }});
MAGMAP_BENCH_CASE({"Survey map solve", "demo building, device profile",
                   "as above with the device's hard and soft iron known (a calibrated device)",
                   [](const BenchContext& c) { return DemoMeasurements(c, true); }});

// The curvature roughness chosen by hold-out (MapSolverOptions::
// select_roughness, off by default) on the demo survey, beside the fixed
// default: section "Survey roughness by hold-out" (about a minute).
std::vector<Measurement> BenchRoughnessSelection(const BenchContext& ctx, bool with_profile) {
  MapSolverOptions opt;
  opt.select_roughness = true;
  const DemoResult a = RunDemo(ctx.quick ? 200.0 : 0.0, 0.0, with_profile, opt);
  std::vector<Measurement> m = {
      Info("chosen curvature roughness (default 3)", a.roughness_uT_per_m, "uT/m"),
      Info("candidates tried", static_cast<double>(a.roughness_candidates), "")};
  if (!ctx.quick) {
    m.push_back(AtMost("navigation route: deviation error, median", a.nav_median_deg, "deg", 1.0));
    m.push_back(AtMost("navigation route: deviation error, 90th percentile", a.nav_p90_deg,
                       "deg", 4.0));
    m.push_back(Info("navigation route: field vector error, median", a.nav_field_median_uT, "uT"));
  }
  m.push_back(AtMost("nodes within 1 m of the path: deviation error, median", a.node_median_deg,
                     "deg", 1.0));
  m.push_back(AtMost("nodes within 1 m: field vector error, median", a.field_median_uT, "uT", 1.0));
  m.push_back(AtLeast("nodes within 1 m: |delta error| <= 2 sigma", 100.0 * a.calibrated_share,
                      "%", 90.0));
  m.push_back(Info("solve time (selection and layers included)", a.solve_s, "s"));
  return m;
}

MAGMAP_BENCH_CASE({"Survey roughness by hold-out", "demo building, iron estimated",
                   "as the survey case, select_roughness on: two folds of alternate 30-s blocks, "
                   "candidates a factor of 2 apart around 3 uT/m (at most 4x away), score the "
                   "Cauchy loss of the left-out windows",
                   [](const BenchContext& c) { return BenchRoughnessSelection(c, false); }});
MAGMAP_BENCH_CASE({"Survey roughness by hold-out", "demo building, device profile",
                   "as above with the device's hard and soft iron known",
                   [](const BenchContext& c) { return BenchRoughnessSelection(c, true); }});

// ---- Speed: 60 x 40 m at 0.5 m from a 20-minute 50 Hz survey -----------------

std::vector<Measurement> BenchSpeed(const BenchContext& ctx) {
  const DemoWorld& w = Demo();
  sim::Scenario sc = w.scenario;
  sc.device.acc_rate_hz = sc.device.gyro_rate_hz = sc.device.mag_rate_hz = 50.0;
  sim::RouteSpec route = Route(sc, "survey");
  // 22 lanes 1.67 m apart over 54 m at 1 m/s: 20 minutes.
  route.vertices.clear();
  const int lanes = ctx.quick ? 3 : 22;
  for (int k = 0; k < lanes; ++k) {
    const double y = 2.0 + k * 35.0 / 21.0;
    for (int e = 0; e < 2; ++e) {
      sim::RouteVertex v;
      v.p_m = Eigen::Vector2d((k % 2 == 0) == (e == 0) ? 2.0 : 56.0, y);
      v.speed_mps = 1.0;
      v.checkpoint = true;
      route.vertices.push_back(v);
    }
  }
  sim::RouteSimulation rs = sim::SimulateScenarioRoute(sc, *w.scene, route, 3, 0.0);
  AttachTruthReference(&rs);
  const GridSpec grid = GridSpec::FromExtent(0.0, 0.0, 60.0, 40.0, 0.5);
  SurveyTrack track;
  const std::clock_t c0 = std::clock();
  MapSolution sol;
  const double s = TimeSeconds([&] {
    TrackOptions topt;
    track = BuildSurveyTrack(rs.log, topt, nullptr);
    sol = SolveSurveyMap({track}, {{0, 0.0, grid}}, w.wmm_enu_uT, MapSolverOptions{});
  });
  const double cpu = static_cast<double>(std::clock() - c0) / CLOCKS_PER_SEC;
  return {AtMost("wall time: track preparation + solve + layers", s, "s", 10.0),
          Info("CPU time (both threads; the machine is shared)", cpu, "s"),
          Info("survey duration", rs.duration_s / 60.0, "min"),
          Info("magnetometer samples", static_cast<double>(rs.log.mag_uT.size()), ""),
          Info("nodes", static_cast<double>(grid.NodeCount()), ""),
          Info("solver iterations", sol.summary.iterations, ""),
          Info("peak RSS of the process so far", PeakRssMb(), "MB")};
}

MAGMAP_BENCH_CASE({"Survey map solve", "speed: 60 x 40 m at 0.5 m, 20 min at 50 Hz",
                   "demo building scene, 22 lanes 1.67 m apart walked at 1 m/s, 50 Hz IMU and "
                   "magnetometer; BuildSurveyTrack + SolveSurveyMap (sparse normal Cholesky)",
                   BenchSpeed});

// ---- Scaling: world-frame samples on square grids ----------------------------

// A smooth synthetic field on lanes 1 m apart (two node rows), samples
// averaged 8 to a window, solved on an n x n grid at 0.5 m. Each point runs
// in a child process (fork) so that its peak RSS (getrusage ru_maxrss) is
// its own, not the largest of the points before it.
struct ScalePoint {
  double nodes = 0, samples = 0, seconds = 0, cpu = 0, rss_mb = 0;
  int tiles = 0;
  bool ok = false;
};

ScalePoint SolveScaleHere(int n, double samples_per_node, LinearSolver solver) {
  const GridSpec grid = GridSpec::FromExtent(0.0, 0.0, 0.5 * (n - 1), 0.5 * (n - 1), 0.5);
  SurveyTrack t;
  t.frame = MagFrame::kWorld;
  t.mag_noise_uT = 0.5;
  const double extent = 0.5 * (n - 1);
  const double per_window = 8.0;
  const double total_samples = samples_per_node * static_cast<double>(grid.NodeCount());
  const double lane_len = extent, lanes = std::floor(extent) + 1.0;
  const double step = lanes * lane_len / (total_samples / per_window);  // metres per window
  std::mt19937 rng(1);
  std::normal_distribution<double> g(0.0, 0.5 / std::sqrt(per_window));
  t.samples.reserve(static_cast<std::size_t>(total_samples / per_window * 1.01) + 16);
  for (int k = 0; k < static_cast<int>(lanes); ++k)
    for (double x = 0.0; x <= lane_len; x += step) {
      TrackSample s;
      s.p_en_m = Eigen::Vector2d(x, k);
      s.t_s = static_cast<double>(t.samples.size()) * 0.16;
      s.count = static_cast<int>(per_window);
      s.sigma_pos_m = 0.05;
      s.mag_uT = Eigen::Vector3d(2.0 + 5.0 * std::sin(0.7 * x) * std::cos(0.5 * k),
                                 22.0 + 4.0 * std::cos(0.4 * x + 0.3 * k),
                                 -42.0 + 6.0 * std::sin(0.3 * x) * std::sin(0.6 * k)) +
                 Eigen::Vector3d(g(rng), g(rng), g(rng));
      t.samples.push_back(s);
    }
  t.t_begin_s = 0.0;
  t.t_end_s = t.samples.back().t_s;
  ScalePoint p;
  p.nodes = static_cast<double>(grid.NodeCount());
  p.samples = static_cast<double>(t.samples.size()) * per_window;
  MapSolverOptions opt;
  opt.linear_solver = solver;
  const std::clock_t c0 = std::clock();
  MapSolution sol;
  p.seconds = TimeSeconds([&] {
    sol = SolveSurveyMap({t}, {{0, 0.0, grid}}, Eigen::Vector3d(2.0, 22.0, -42.0), opt);
  });
  p.cpu = static_cast<double>(std::clock() - c0) / CLOCKS_PER_SEC;
  p.rss_mb = PeakRssMb();
  p.tiles = sol.summary.linear_solver.rfind("tiled", 0) == 0 ? 1 : 0;
  p.ok = sol.summary.success;
  return p;
}

// Threads of this process (/proc/self/status), 0 when unknown.
int ThreadCount() {
  std::FILE* f = std::fopen("/proc/self/status", "r");
  if (f == nullptr) return 0;
  char line[256];
  int n = 0;
  while (std::fgets(line, sizeof line, f) != nullptr)
    if (std::sscanf(line, "Threads: %d", &n) == 1) break;
  std::fclose(f);
  return n;
}

ScalePoint SolveScale(int n, double samples_per_node, LinearSolver solver) {
  // A child forked from a process that has run threads (an earlier case's
  // solve: Ceres' pool, CHOLMOD's OpenMP) can hang on a lock one of them
  // held; then solve here (the peak RSS is then the process's so far). Run
  // the scaling sections on their own (--filter) for per-point figures.
  if (ThreadCount() != 1) return SolveScaleHere(n, samples_per_node, solver);
  int fd[2];
  if (pipe(fd) != 0) return SolveScaleHere(n, samples_per_node, solver);
  const pid_t pid = fork();
  if (pid < 0) {
    close(fd[0]);
    close(fd[1]);
    return SolveScaleHere(n, samples_per_node, solver);
  }
  if (pid == 0) {
    close(fd[0]);
    ScalePoint p;
    try {
      p = SolveScaleHere(n, samples_per_node, solver);
    } catch (const std::exception&) {
      p.ok = false;
    }
    const ssize_t w = write(fd[1], &p, sizeof p);
    _exit(w == static_cast<ssize_t>(sizeof p) ? 0 : 1);
  }
  close(fd[1]);
  ScalePoint p;
  const ssize_t r = read(fd[0], &p, sizeof p);
  close(fd[0]);
  int status = 0;
  waitpid(pid, &status, 0);
  if (r != static_cast<ssize_t>(sizeof p)) p.ok = false;
  return p;
}

void AddPoint(const ScalePoint& p, const char* solver, std::vector<Measurement>* m) {
  char name[128];
  std::snprintf(name, sizeof name, "%s, %.0fk nodes, %.2gM samples: wall time", solver,
                p.nodes / 1e3, p.samples / 1e6);
  m->push_back(Info(name, p.ok ? p.seconds : NAN, "s"));
  std::snprintf(name, sizeof name, "%s, %.0fk nodes, %.2gM samples: CPU time", solver,
                p.nodes / 1e3, p.samples / 1e6);
  m->push_back(Info(name, p.ok ? p.cpu : NAN, "s"));
  std::snprintf(name, sizeof name, "%s, %.0fk nodes, %.2gM samples: peak RSS", solver,
                p.nodes / 1e3, p.samples / 1e6);
  m->push_back(Info(name, p.ok ? p.rss_mb : NAN, "MB"));
}

// The scaling curve: time and peak RSS against nodes (10 samples per node)
// and against samples (at 40k nodes), for the joint Ceres solve (sparse
// normal Cholesky, the automatic choice up to tile_above_nodes) and the
// tiled solve (the automatic choice above).
std::vector<Measurement> BenchScaling(const BenchContext& ctx) {
  std::vector<Measurement> m;
  const std::vector<int> ceres_sizes = ctx.quick ? std::vector<int>{50} : std::vector<int>{100, 200};
  const std::vector<int> tiled_sizes =
      ctx.quick ? std::vector<int>{100} : std::vector<int>{100, 200, 400, 600};
  for (int n : ceres_sizes)
    AddPoint(SolveScale(n, 10.0, LinearSolver::kSparseCholesky), "joint (Ceres)", &m);
  std::vector<ScalePoint> tiled;
  for (int n : tiled_sizes) {
    tiled.push_back(SolveScale(n, 10.0, LinearSolver::kTiled));
    AddPoint(tiled.back(), "tiled", &m);
  }
  for (double spn : ctx.quick ? std::vector<double>{40.0} : std::vector<double>{40.0, 160.0})
    AddPoint(SolveScale(ctx.quick ? 100 : 200, spn, LinearSolver::kTiled), "tiled", &m);
  // Power law through the two largest tiled sizes (time ~ nodes^k).
  const ScalePoint& a = tiled[tiled.size() >= 2 ? tiled.size() - 2 : 0];
  const ScalePoint& b = tiled.back();
  if (tiled.size() >= 2 && a.ok && b.ok)
    m.push_back(Info("tiled: time exponent (time ~ nodes^k, two largest sizes)",
                     std::log(b.seconds / a.seconds) / std::log(b.nodes / a.nodes), ""));
  return m;
}

MAGMAP_BENCH_CASE({"Survey map scaling", "world-frame samples, square grids",
                   "grids at 0.5 m, lanes 1 m apart, samples averaged 8 per window; each point "
                   "in its own process (peak RSS by getrusage ru_maxrss of that process); "
                   "joint: one Ceres problem, sparse normal Cholesky; tiled: 160 x 160-node "
                   "tiles with 16-node margins, supernodal Cholesky per tile, Cauchy loss by "
                   "reweighting",
                   BenchScaling});

// The large case, run for real: 1M nodes (1000 x 1000 at 0.5 m, a
// 500 x 500 m campus floor) from 10M samples. Minutes of work: run it with
// `--filter "Survey map 1M" --repeats 1`; --quick solves 10k nodes instead
// (tiled all the same: a smoke run of seconds).
std::vector<Measurement> BenchMillion(const BenchContext& ctx) {
  const int n = ctx.quick ? 100 : 1000;
  const ScalePoint p = SolveScale(n, 10.0, ctx.quick ? LinearSolver::kTiled : LinearSolver::kAuto);
  const std::string what = ctx.quick ? "10k nodes, 100k samples" : "1M nodes, 10M samples";
  return {AtMost(what + ": wall time (automatic choice: tiled)", p.ok ? p.seconds : NAN, "s",
                 600.0),
          Info(what + ": CPU time", p.ok ? p.cpu : NAN, "s"),
          AtMost(what + ": peak RSS", p.ok ? p.rss_mb / 1024.0 : NAN, "GB", 8.0),
          Info("nodes", p.nodes, ""), Info("samples", p.samples, "")};
}

MAGMAP_BENCH_CASE({"Survey map 1M nodes", "1M nodes, 10M samples",
                   "world-frame samples on a 1000 x 1000 grid at 0.5 m (lanes 1 m apart, "
                   "averaged 8 per window: 1.25M windows), solver chosen automatically (tiled "
                   "above 250k nodes), in a child process; peak RSS of that process",
                   BenchMillion});

// ---- Real data: aalto_magnetic_data ------------------------------------------

SensorLog ReadAalto(const std::string& sensor, int seq) {
  ReadOptions ro;
  ro.format = LogFormat::kColumns;
  ro.column_map_path = FindDataFile("columns/aalto_magnetic_data.yaml");
  return ReadLog(SharedDataDir() + "/real/aalto_magnetic_data/data/" + sensor + "/" +
                     std::to_string(seq) + "-mag.csv",
                 ro);
}

// Gaussian-process regression with a squared-exponential kernel
//   k(p, q) = sf^2 exp(-|p - q|^2 / (2 l^2)),   y = f + N(0, sn^2),
// one GP per field component around its mean, the hyperparameters (l, sf,
// sn) shared and chosen on a grid by the summed log marginal likelihood
//   log p(y) = -y^T K^-1 y / 2 - log|K| / 2 - n log(2 pi) / 2
// (Rasmussen and Williams 2006, Eq. 5.8) on a subsample.
struct Gp {
  double l = 0.3, sf = 5.0, sn = 1.0;
  std::vector<Eigen::Vector2d> x;
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  Eigen::MatrixXd alpha;  // n x 3
  double K(const Eigen::Vector2d& a, const Eigen::Vector2d& b) const {
    return sf * sf * std::exp(-(a - b).squaredNorm() / (2.0 * l * l));
  }
  static double LogLik(const std::vector<Eigen::Vector2d>& x, const Eigen::MatrixXd& y, double l,
                       double sf, double sn) {
    Gp g{l, sf, sn, {}, {}, {}};
    const Eigen::Index n = static_cast<Eigen::Index>(x.size());
    Eigen::MatrixXd K(n, n);
    for (Eigen::Index i = 0; i < n; ++i)
      for (Eigen::Index j = 0; j <= i; ++j)
        K(i, j) = K(j, i) = g.K(x[static_cast<std::size_t>(i)], x[static_cast<std::size_t>(j)]) +
                            (i == j ? sn * sn : 0.0);
    const Eigen::LLT<Eigen::MatrixXd> llt(K);
    if (llt.info() != Eigen::Success) return -1e300;
    const double logdet = 2.0 * llt.matrixLLT().diagonal().array().log().sum();
    const Eigen::MatrixXd a = llt.solve(y);
    return -0.5 * (y.cwiseProduct(a)).sum() - 1.5 * logdet;
  }
  void Fit(const std::vector<Eigen::Vector2d>& xs, const std::vector<Eigen::Vector3d>& ys) {
    x = xs;
    mean.setZero();
    for (const Eigen::Vector3d& y : ys) mean += y;
    mean /= static_cast<double>(ys.size());
    const Eigen::Index n = static_cast<Eigen::Index>(x.size());
    Eigen::MatrixXd K(n, n), Y(n, 3);
    for (Eigen::Index i = 0; i < n; ++i) {
      Y.row(i) = (ys[static_cast<std::size_t>(i)] - mean).transpose();
      for (Eigen::Index j = 0; j <= i; ++j)
        K(i, j) = K(j, i) = this->K(x[static_cast<std::size_t>(i)], x[static_cast<std::size_t>(j)]) +
                            (i == j ? sn * sn : 0.0);
    }
    alpha = K.llt().solve(Y);
  }
  Eigen::Vector3d Predict(const Eigen::Vector2d& p) const {
    Eigen::Vector3d f = mean;
    for (std::size_t i = 0; i < x.size(); ++i)
      f += K(p, x[i]) * alpha.row(static_cast<Eigen::Index>(i)).transpose();
    return f;
  }
};

constexpr std::size_t kSelectStride = 4;

std::vector<Measurement> BenchAalto(const BenchContext& ctx) {
  const std::string sensor = "nexus";
  std::vector<SurveyTrack> fit;
  std::vector<Eigen::Vector2d> xs;
  std::vector<Eigen::Vector3d> ys;
  for (int seq : {1, 2}) {
    const SensorLog log = ReadAalto(sensor, seq);
    fit.push_back(BuildSurveyTrack(log, TrackOptions{}, nullptr));
    fit.back().id = seq;
    for (const ReferencePoint& r : log.reference) xs.push_back({r.east_m, r.north_m});
    for (const Vec3Sample& m : log.mag_uT) ys.push_back(m.v);
  }
  const SensorLog test = ReadAalto(sensor, 3);
  const GridSpec grid = GridSpec::FromExtent(-1.7, -4.0, 5.2, 1.7, 0.1);
  // Windows of at most a quarter of the 0.1-m spacing.
  TrackOptions topt;
  topt.window_max_move_m = 0.025;
  for (SurveyTrack& t : fit) {
    const SensorLog log = ReadAalto(sensor, static_cast<int>(t.id));
    t = BuildSurveyTrack(log, topt, nullptr);
    t.id = &t == &fit[0] ? 1 : 2;
  }
  // The mean of the data stands in for the WMM (the Vicon frame is not ENU).
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const Eigen::Vector3d& y : ys) mean += y;
  mean /= static_cast<double>(ys.size());
  // The roughness of this field (a robot 10 cm above a steel-reinforced
  // floor: 4 to 94 uT) is far above a building's at walking height: choose
  // the curvature roughness by hold-out (fit sequence 1, predict 2), as the
  // GP chooses its hyperparameters by marginal likelihood.
  MapSolverOptions opt;
  opt.wmm_prior_sigma_uT = 50.0;
  MapSolution sol;
  double best_rho = 3.0;
  double t_map_final = 0.0;
  const std::clock_t c_map0 = std::clock();
  const double t_map = TimeSeconds([&] {
    double best = 1e300;
    // The hold-out fits only rank the candidates: they use every
    // kSelectStride-th window and one plain least-squares solve, no robust
    // reweighting (the GP's hyperparameters likewise come from a
    // subsample). The chosen roughness and the final map are the same as
    // with full hold-out fits (30 uT/m, 7.72 uT; hold-out sums of squares
    // 46290 / 32854 / 30935 / 37759 uT^2 for 3 / 10 / 30 / 100 uT/m), at
    // about a third of the time.
    SurveyTrack select_fit = fit[0];
    select_fit.samples.clear();
    for (std::size_t i = 0; i < fit[0].samples.size(); i += kSelectStride)
      select_fit.samples.push_back(fit[0].samples[i]);
    for (double rho : {3.0, 10.0, 30.0, 100.0}) {
      MapSolverOptions o = opt;
      o.curvature_roughness_uT_per_m = rho;
      o.start_iterations = 1;
      o.max_iterations = 1;
      const MapSolution s1 = SolveSurveyMap({select_fit}, {{0, 0.0, grid}}, mean, o);
      double sq = 0.0;
      for (std::size_t i = 0; i < fit[1].samples.size(); i += kSelectStride) {
        const TrackSample& ws = fit[1].samples[i];
        sq += (s1.map.floors.front().LookupField(ws.p_en_m).field_enu_uT - ws.mag_uT).squaredNorm();
      }
      if (sq < best) {
        best = sq;
        best_rho = rho;
      }
    }
    opt.curvature_roughness_uT_per_m = best_rho;
    t_map_final = TimeSeconds([&] { sol = SolveSurveyMap(fit, {{0, 0.0, grid}}, mean, opt); });
  });
  const double cpu_map = static_cast<double>(std::clock() - c_map0) / CLOCKS_PER_SEC;
  const FloorMap& f = sol.map.floors.front();
  std::vector<double> e_map, e_mag_map, e_gp, e_mag_gp, e_mean;
  // GP: hyperparameters on a subsample, fit on a larger one.
  std::mt19937 rng(5);
  const auto subsample = [&](std::size_t n, std::vector<Eigen::Vector2d>* sx,
                             std::vector<Eigen::Vector3d>* sy) {
    std::vector<std::size_t> idx(xs.size());
    std::iota(idx.begin(), idx.end(), 0);
    std::shuffle(idx.begin(), idx.end(), rng);
    for (std::size_t i = 0; i < std::min(n, idx.size()); ++i) {
      sx->push_back(xs[idx[i]]);
      sy->push_back(ys[idx[i]]);
    }
  };
  Gp gp;
  const std::size_t n_hyp = ctx.quick ? 300 : 800, n_fit = ctx.quick ? 600 : 3000;
  double t_gp_fit = 0.0;
  const std::clock_t c_gp0 = std::clock();
  const double t_gp = TimeSeconds([&] {
    std::vector<Eigen::Vector2d> hx;
    std::vector<Eigen::Vector3d> hy;
    subsample(n_hyp, &hx, &hy);
    Eigen::Vector3d m = Eigen::Vector3d::Zero();
    for (const Eigen::Vector3d& y : hy) m += y;
    m /= static_cast<double>(hy.size());
    Eigen::MatrixXd Y(static_cast<Eigen::Index>(hy.size()), 3);
    for (std::size_t i = 0; i < hy.size(); ++i)
      Y.row(static_cast<Eigen::Index>(i)) = (hy[i] - m).transpose();
    double best = -1e300;
    for (double l : {0.1, 0.15, 0.2, 0.3, 0.45, 0.7})
      for (double sf : {3.0, 6.0, 12.0})
        for (double sn : {0.5, 1.0, 2.0, 4.0}) {
          const double ll = Gp::LogLik(hx, Y, l, sf, sn);
          if (ll > best) {
            best = ll;
            gp.l = l;
            gp.sf = sf;
            gp.sn = sn;
          }
        }
    std::vector<Eigen::Vector2d> fx;
    std::vector<Eigen::Vector3d> fy;
    subsample(n_fit, &fx, &fy);
    t_gp_fit = TimeSeconds([&] { gp.Fit(fx, fy); });
  });
  const double cpu_gp = static_cast<double>(std::clock() - c_gp0) / CLOCKS_PER_SEC;
  double t_gp_predict = 0.0;
  for (std::size_t k = 0; k < test.mag_uT.size(); k += 10) {
    const Eigen::Vector2d p(test.reference[k].east_m, test.reference[k].north_m);
    const Eigen::Vector3d y = test.mag_uT[k].v;
    const FieldSample fs = f.LookupField(p);
    e_map.push_back((fs.field_enu_uT - y).norm());
    e_mag_map.push_back(fs.field_enu_uT.norm() - y.norm());
    Eigen::Vector3d g;
    t_gp_predict += TimeSeconds([&] { g = gp.Predict(p); });
    e_gp.push_back((g - y).norm());
    e_mag_gp.push_back(g.norm() - y.norm());
    e_mean.push_back((mean - y).norm());
  }
  return {Info("magmap map: RMS field vector error on sequence 3", Rms(e_map), "uT"),
          Info("magmap map: RMS |B| error", Rms(e_mag_map), "uT"),
          Info("magmap map: fit time (roughness by hold-out + final fit, all samples)", t_map, "s"),
          Info("magmap map: final fit alone (all samples, roughness chosen)", t_map_final, "s"),
          Info("magmap map: CPU time of the whole fit", cpu_map, "s"),
          Info("magmap map: chosen curvature roughness", best_rho, "uT/m"),
          Info("GP baseline: RMS field vector error", Rms(e_gp), "uT"),
          Info("GP baseline: RMS |B| error", Rms(e_mag_gp), "uT"),
          Info("GP baseline: hyperparameters + fit time (subsamples)", t_gp, "s"),
          Info("GP baseline: prediction time", t_gp_predict, "s"),
          Info("GP baseline: CPU time of hyperparameters + fit", cpu_gp, "s"),
          // The GP's Cholesky grows as n^3: on all the samples magmap fits
          // it would take (n_all / n_fit)^3 times its fit on the subsample.
          Info("GP baseline: fit alone (subsample)", t_gp_fit, "s"),
          Info("GP baseline: fit on all samples, extrapolated (n^3)",
               t_gp_fit * std::pow(static_cast<double>(xs.size()) / static_cast<double>(n_fit), 3.0),
               "s"),
          Info("time ratio magmap / GP (whole fits, wall)", t_map / (t_gp + t_gp_predict), ""),
          Info("GP baseline: length scale", gp.l, "m"),
          Info("mean-field predictor: RMS field vector error", Rms(e_mean), "uT")};
}

MAGMAP_BENCH_CASE({"Survey map solve", "real: aalto_magnetic_data (nexus)",
                   "world-frame samples with Vicon positions: fit sequences 1-2 (18k samples) "
                   "on a 0.1-m grid, predict sequence 3; baseline: squared-exponential GP, "
                   "hyperparameters by marginal likelihood on 800 samples, fit on 3000; "
                   "times of both (wall and CPU; the GP on all samples extrapolated as n^3)",
                   BenchAalto});

// ---- Real data: ilc2020_msft ---------------------------------------------------

// The log up to t_end_s (every stream).
SensorLog Truncate(const SensorLog& log, double t_end_s) {
  SensorLog out = log;
  const auto cut = [t_end_s](auto& v) {
    v.erase(std::remove_if(v.begin(), v.end(), [t_end_s](const auto& x) { return x.t_s > t_end_s; }),
            v.end());
  };
  cut(out.acc_mps2);
  cut(out.gyro_radps);
  cut(out.mag_uT);
  cut(out.mag_raw_uT);
  cut(out.mag_bias_uT);
  cut(out.pressure);
  cut(out.gnss);
  cut(out.reference);
  cut(out.orientation);
  return out;
}

std::vector<Measurement> BenchIlc(const BenchContext&) {
  const std::string dir = SharedDataDir() + "/real/ilc2020_msft/data/site1/F1/path_data_files/";
  const SensorLog a = ReadLog(dir + "5dd9ef829191710006b5707a.txt");
  const SensorLog b = ReadLog(dir + "5dd9ef979191710006b57086.txt");
  // The two traces do not overlap: their closest approach.
  double closest = 1e9;
  for (const ReferencePoint& p : a.reference)
    for (const ReferencePoint& q : b.reference)
      closest = std::min(closest, std::hypot(p.east_m - q.east_m, p.north_m - q.north_m));
  // Trace b walks part of its path twice: map from its first half (to the
  // 9th waypoint), predict |F| along the second half where the first passed
  // within 1 m.
  const double split = b.reference[8].t_s;
  const SensorLog first = Truncate(b, split);
  SurveyTrack tb = BuildSurveyTrack(first, TrackOptions{}, nullptr);
  tb.iron_known = first.mag_calibrated;  // Android's calibrated field
  tb.id = 1;
  double e0 = 1e9, n0 = 1e9, e1 = -1e9, n1 = -1e9, mean_norm = 0.0;
  for (const TrackSample& s : tb.samples) {
    e0 = std::min(e0, s.p_en_m.x());
    n0 = std::min(n0, s.p_en_m.y());
    e1 = std::max(e1, s.p_en_m.x());
    n1 = std::max(n1, s.p_en_m.y());
  }
  for (const Vec3Sample& m : first.mag_uT) mean_norm += m.v.norm();
  mean_norm /= static_cast<double>(first.mag_uT.size());
  const GridSpec grid = GridSpec::FromExtent(e0 - 3, n0 - 3, e1 + 3, n1 + 3, 0.5);
  // A field of that magnitude at a mid-latitude inclination for the prior:
  // the floor-map frame of the trace is not georeferenced.
  const Eigen::Vector3d prior = Eigen::Vector3d(0.0, 0.6, -0.8) * mean_norm;
  MapSolution sol;
  const double t =
      TimeSeconds([&] { sol = SolveSurveyMap({tb}, {{0, 0.0, grid}}, prior, MapSolverOptions{}); });
  const FloorMap& f = sol.map.floors.front();
  const ReferenceTrajectory rb = BuildReferenceTrajectory(b, ReferenceKind::kAuto, nullptr);
  const std::vector<double>& cov = f.FindLayer(layer::kCoverage)->values;
  std::vector<double> err, abs_err, err_const;
  for (std::size_t k = 0; k < b.mag_uT.size(); k += 5) {
    if (b.mag_uT[k].t_s <= split) continue;
    const PositionEstimate p = rb.At(b.mag_uT[k].t_s);
    if (!p.valid || !f.grid.Contains(p.p_en_m)) continue;
    int i = 0, j = 0;
    f.grid.NearestNode(p.p_en_m, &i, &j);
    if (!(cov[f.grid.Index(i, j)] <= 1.0)) continue;
    err.push_back(f.Lookup(layer::kIntensity, p.p_en_m).value - b.mag_uT[k].v.norm());
    abs_err.push_back(std::abs(err.back()));
    err_const.push_back(mean_norm - b.mag_uT[k].v.norm());
  }
  return {Info("traces 5dd9ef82 and 5dd9ef97: closest approach of their waypoints", closest, "m"),
          Info("trace 5dd9ef97, second half where the first passed within 1 m: RMS |F| error",
               Rms(err), "uT"),
          Info("|F| error, median of absolute", Quantile(abs_err, 0.5), "uT"),
          Info("constant-|F| predictor (first half's mean): RMS error", Rms(err_const), "uT"),
          Info("samples compared (every 5th)", static_cast<double>(err.size()), ""),
          Info("solve time", t, "s")};
}

MAGMAP_BENCH_CASE({"Survey map solve", "real: ilc2020_msft",
                   "the two traces do not overlap (closest approach reported), so: map from "
                   "the first half of trace 5dd9ef97 (waypoints as checkpoints, DR between "
                   "them, Android-calibrated magnetometer), |F| predicted along its second "
                   "half where it walks the same corridor again",
                   BenchIlc});

}  // namespace
}  // namespace magmap::bench
