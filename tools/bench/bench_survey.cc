// Benchmarks of survey mode (mapper/map_solver.h), section "Survey map
// solve":
//   - the demo building (maps/demo-building.yaml, simulated in memory): the
//     survey route solved into a map, judged against the simulator's truth
//     along the separate navigation route and at the nodes within 1 m of the
//     survey path, the uncertainty calibration, the recovered gyro bias, and
//     the same with 5 % of the samples corrupted;
//   - speed: a 60 x 40 m floor at 0.5 m from a 20-minute 50 Hz survey, and
//     the scaling curve of world-frame solves against nodes and samples;
//   - real data: aalto_magnetic_data (fit sequences 1-2, predict 3, beside a
//     Gaussian-process baseline) and ilc2020_msft (map from one trace,
//     predict |F| along the other).
#include <sys/resource.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <random>

#include <Eigen/Cholesky>
#include <Eigen/Dense>

#include "bench_registry.h"
#include "magmap/mapper/map_solver.h"
#include "magmap/mapper/survey_track.h"
#include "magmap/navcore/data_paths.h"
#include "magmap/navcore/frames.h"
#include "magmap/navcore/geomag.h"
#include "magmap/navcore/log_io.h"
#include "magmap/sim/scenario_yaml.h"
#include "magmap/sim/simulator.h"

namespace magmap::bench {
namespace {

[[maybe_unused]] double PeakRssMb() {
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

const sim::RouteSpec& Route(const sim::Scenario& sc, const std::string& name) {
  for (const sim::RouteSpec& r : sc.routes)
    if (r.name == name) return r;
  return sc.routes.front();
}

// The truth trajectory as the log's reference stream (10 Hz), as `magmap
// survey import --reference truth_trajectory.csv` stores it.
void AttachTruthReference(sim::RouteSimulation* rs) {
  rs->log.reference.clear();
  double next = -1.0;
  for (const sim::TruthRow& t : rs->truth) {
    if (t.t_s < next) continue;
    next = t.t_s + 0.1;
    ReferencePoint r;
    r.t_s = t.t_s;
    r.has_local = true;
    r.east_m = t.pose.p_enu_m.x();
    r.north_m = t.pose.p_enu_m.y();
    r.up_m = t.pose.p_enu_m.z();
    rs->log.reference.push_back(r);
  }
}

// Replaces `fraction` of the magnetometer samples by corrupted ones: bursts
// of 2 s (an elevator passing, a phone call) with an offset of 20-60 uT.
void Corrupt(SensorLog* log, double fraction, unsigned seed) {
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
  }
}

struct DemoResult {
  double nav_median_deg = NAN, nav_p90_deg = NAN, nav_rms_deg = NAN;
  double node_median_deg = NAN, node_p90_deg = NAN, node_rms_deg = NAN;
  double field_median_uT = NAN, field_rms_uT = NAN;
  double calibrated_share = NAN, median_sigma_deg = NAN;
  double bias_error_deg_s = NAN, bias_rms_error_deg_s = NAN;
  double solve_s = NAN, rms_after_uT = NAN, outlier_share = NAN;
  std::size_t nodes_near = 0;
};

DemoResult RunDemo(double duration_s, double corrupt_fraction, const MapSolverOptions& opt) {
  const DemoWorld& w = Demo();
  sim::RouteSimulation survey = sim::SimulateScenarioRoute(
      w.scenario, *w.scene, Route(w.scenario, "survey"), 1, duration_s);
  AttachTruthReference(&survey);
  if (corrupt_fraction > 0.0) Corrupt(&survey.log, corrupt_fraction, 11);
  TrackOptions topt;
  topt.window_max_move_m = 0.25 * w.grid.spacing_m;
  SurveyTrack track = BuildSurveyTrack(survey.log, topt, nullptr);
  if (std::getenv("MAGMAP_TUNE_PROFILE")) {  // TEMP
    track.soft_iron = survey.device.mag_soft_iron;
    track.hard_iron_uT = survey.device.mag_hard_iron_uT;
    track.iron_known = true;
  }
  track.id = 1;
  track.name = "survey";
  if (std::getenv("MAGMAP_TUNE_TILT")) {  // TEMP: tilt error of the windows
    std::vector<double> te;
    double mean_e = 0, mean_n = 0;
    for (const TrackSample& ws : track.samples) {
      const std::size_t k = std::min(survey.truth.size() - 1, static_cast<std::size_t>(std::lround(ws.t_s * 100.0)));
      const Eigen::Vector3d up_true = survey.truth[k].pose.R_enu_body.transpose() * Eigen::Vector3d::UnitZ();
      const Eigen::Vector3d up_est = (ws.R_lvl_body.transpose() * Eigen::Vector3d::UnitZ()).normalized();
      te.push_back(RadToDeg(std::acos(std::min(1.0, up_true.dot(up_est)))));
      const Eigen::Vector3d d = survey.truth[k].pose.R_enu_body * up_est;  // est up in ENU
      mean_e += d.x(); mean_n += d.y();
    }
    std::fprintf(stderr, "TILT median %.3f p90 %.3f deg; mean tilt vector E %.4f N %.4f\n", Quantile(te, 0.5), Quantile(te, 0.9), mean_e / te.size(), mean_n / te.size());
  }
  const FloorGridSpec floor{0, 0.0, w.grid};
  const MapSolution sol = SolveSurveyMap({track}, {floor}, w.wmm_enu_uT, opt);
  const FloorMap& fm = sol.map.floors.front();
  DemoResult r;
  r.solve_s = sol.summary.total_time_s;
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
    std::vector<double> err;
    for (std::size_t k = 0; k < nav.truth.size(); k += 10) {
      const Eigen::Vector3d p = nav.truth[k].pose.p_enu_m;
      const FieldSample fs = fm.LookupField(p.head<2>());
      if (!fs.inside) continue;
      err.push_back(std::abs(WrapPi(DegToRad(deviation(fs.field_enu_uT) -
                                             deviation(w.scene->StaticFieldAt_uT(p))))) *
                    kDegPerRad);
    }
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
  std::vector<double> derr, ferr, sigmas;
  std::size_t ok = 0;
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
  }
  {  // TEMP diagnostics
    Eigen::Vector3d bias = Eigen::Vector3d::Zero();
    std::vector<double> b0, b1, b2;
    for (std::size_t k = 0; k < fm.grid.NodeCount(); ++k) {
      if (!(cov[k] <= 1.0)) continue;
      const Eigen::Vector2d p = fm.grid.NodePosition(k);
      const Eigen::Vector3d truth = w.scene->StaticFieldAt_uT(Eigen::Vector3d(p.x(), p.y(), h));
      bias += Eigen::Vector3d(fe[k], fn[k], fu[k]) - truth;
      const double e = std::abs(RadToDeg(WrapPi(DegToRad(deviation(Eigen::Vector3d(fe[k], fn[k], fu[k])) - deviation(truth)))));
      (cov[k] < 0.25 ? b0 : cov[k] < 0.6 ? b1 : b2).push_back(e);
    }
    bias /= static_cast<double>(derr.size());
    std::fprintf(stderr, "\nTUNE mean field error %.3f %.3f %.3f; dev median by coverage <0.25 %.2f (%zu) <0.6 %.2f (%zu) <1 %.2f (%zu); h %.2f %.2f %.2f S %.3f %.3f %.3f\n",
                 bias.x(), bias.y(), bias.z(), Quantile(b0, 0.5), b0.size(), Quantile(b1, 0.5), b1.size(),
                 Quantile(b2, 0.5), b2.size(), sol.summary.tracks[0].hard_iron_uT.x(), sol.summary.tracks[0].hard_iron_uT.y(),
                 sol.summary.tracks[0].hard_iron_uT.z(), sol.summary.tracks[0].soft_iron(0,0), sol.summary.tracks[0].soft_iron(1,1), sol.summary.tracks[0].soft_iron(2,2));
  }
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

MapSolverOptions TuneOpts() {  // TEMP tuning hook
  MapSolverOptions o;
  if (const char* e = std::getenv("MAGMAP_TUNE")) {
    std::sscanf(e, "%lf,%lf,%lf,%lf,%lf,%lf", &o.curvature_roughness_uT_per_m,
                &o.gradient_roughness_uT, &o.curl_sigma_uT, &o.wmm_prior_sigma_uT,
                &o.model_sigma_uT, &o.uncertainty.resolution_gain);
  }
  if (const char* e = std::getenv("MAGMAP_TUNE_IRON")) ParseIronEstimation(e, &o.iron);
  if (const char* e = std::getenv("MAGMAP_TUNE_RW")) o.gyro_bias_rw_radps_per_sqrt_s = std::atof(e);
  if (const char* e = std::getenv("MAGMAP_TUNE_SS")) o.soft_iron_sigma = std::atof(e);
  return o;
}

std::vector<Measurement> BenchDemo(const BenchContext& ctx) {
  const MapSolverOptions opt = TuneOpts();
  const double dur = ctx.quick ? 200.0 : 0.0;
  const DemoResult a = RunDemo(dur, 0.0, opt);
  std::vector<Measurement> m;
  if (!ctx.quick) {
    m.push_back(AtMost("navigation route: deviation error, median", a.nav_median_deg, "deg", 1.0));
    m.push_back(AtMost("navigation route: deviation error, 90th percentile", a.nav_p90_deg, "deg", 4.0));
    m.push_back(Info("navigation route: deviation error, RMS", a.nav_rms_deg, "deg"));
  }
  m.push_back(AtMost("nodes within 1 m of the path: deviation error, median", a.node_median_deg, "deg", 1.0));
  m.push_back(Info("nodes within 1 m: deviation error, 90th percentile", a.node_p90_deg, "deg"));
  m.push_back(Info("nodes within 1 m: deviation error, RMS", a.node_rms_deg, "deg"));
  m.push_back(AtMost("nodes within 1 m: field vector error, median", a.field_median_uT, "uT", 1.0));
  m.push_back(Info("nodes within 1 m: field vector error, RMS", a.field_rms_uT, "uT"));
  m.push_back(AtLeast("nodes within 1 m: |delta error| <= 2 sigma", 100.0 * a.calibrated_share, "%", 90.0));
  m.push_back(Info("nodes within 1 m: median sigma of delta", a.median_sigma_deg, "deg"));
  m.push_back(Info("nodes within 1 m", static_cast<double>(a.nodes_near), ""));
  m.push_back(AtMost("gyro bias (vertical), mean over the survey: error", a.bias_error_deg_s, "deg/s", 0.05));
  m.push_back(Info("gyro bias per knot interval: RMS error", a.bias_rms_error_deg_s, "deg/s"));
  m.push_back(Info("solve time (whole survey, layers included)", a.solve_s, "s"));
  m.push_back(Info("residual RMS after the solve", a.rms_after_uT, "uT"));
  if (!ctx.quick && !std::getenv("MAGMAP_TUNE_NOCORRUPT")) {
    const DemoResult b = RunDemo(dur, 0.05, opt);
    const auto rel = [](double x, double y) { return 100.0 * std::abs(x - y) / y; };
    m.push_back(AtMost("5 % corrupted: change of the navigation median error",
                       rel(b.nav_median_deg, a.nav_median_deg), "%", 10.0));
    m.push_back(AtMost("5 % corrupted: change of the node median error",
                       rel(b.node_median_deg, a.node_median_deg), "%", 10.0));
    m.push_back(AtMost("5 % corrupted: change of the node field median error",
                       rel(b.field_median_uT, a.field_median_uT), "%", 10.0));
    m.push_back(Info("5 % corrupted: robust-loss outlier share", 100.0 * b.outlier_share, "%"));
  }
  return m;
}

MAGMAP_BENCH_CASE({"Survey map solve", "demo building, survey route",
                   "maps/demo-building.yaml simulated in memory (lanes 2.5 m apart, 100 Hz, "
                   "truth trajectory as reference); map at 0.5 m judged against the "
                   "simulator's static truth field",
                   BenchDemo});

}  // namespace
}  // namespace magmap::bench
