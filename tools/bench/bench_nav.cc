// Benchmarks of the navigation filter (issue #5): accuracy on the
// simulator's scenarios against the simulator's truth (positions, steps and
// their classes, the gyro bias), on the real logs in ../shared/data against
// their ground truth, and speed.
//
// The simulated device is taken as calibrated (the truth hard/soft iron and
// the turn-on gyro bias left for the filter to find): `magmap calibrate`
// recovers them to 0.1 uT (see the Calibration section), and this table
// judges the filter, not the calibration.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <deque>
#include <fstream>
#include <functional>
#include <sstream>

#include "bench_registry.h"
#include "magmap/navcore/accuracy.h"
#include "magmap/navcore/data_paths.h"
#include "magmap/navcore/frames.h"
#include "magmap/navcore/log_io.h"
#include "magmap/navcore/navigator.h"
#include "magmap/navcore/step_detector.h"
#include "magmap/sim/scenario_yaml.h"
#include "magmap/sim/simulator.h"
#include "bench_tracks.h"

namespace magmap::bench {
namespace {

constexpr char kSimSection[] = "Navigation (simulated scenarios)";
constexpr char kRealSection[] = "Navigation (real logs)";

// Detected steps against the simulator's heel strikes: each truth step is
// matched to the nearest unmatched detected step within kMatchWindow_s.
struct StepStats {
  int truth = 0, detected = 0, matched = 0;
  int forward = 0, forward_ok = 0, backward = 0, backward_ok = 0, side = 0, side_ok = 0;
  double CountErrorPct() const { return truth > 0 ? 100.0 * (detected - truth) / truth : 0.0; }
  static double Pct(int ok, int n) { return n > 0 ? 100.0 * ok / n : 100.0; }
};

constexpr double kMatchWindow_s = 0.25;  // well under a step interval (>= 0.45 s)

MotionDirection FromSim(sim::StepMode m) {
  switch (m) {
    case sim::StepMode::kForward: return MotionDirection::kForward;
    case sim::StepMode::kBackward: return MotionDirection::kBackward;
    case sim::StepMode::kLeft: return MotionDirection::kLeft;
    case sim::StepMode::kRight: return MotionDirection::kRight;
  }
  return MotionDirection::kForward;
}

StepStats CompareSteps(const std::vector<sim::StepEvent>& truth,
                       const std::vector<TrajectoryPoint>& points) {
  std::vector<const TrajectoryPoint*> est;
  for (const auto& p : points)
    if (p.step) est.push_back(&p);
  StepStats s;
  s.truth = static_cast<int>(truth.size());
  s.detected = static_cast<int>(est.size());
  std::vector<bool> used(est.size(), false);
  std::size_t j0 = 0;
  for (const auto& t : truth) {
    while (j0 < est.size() && est[j0]->t_s < t.t_s - kMatchWindow_s) ++j0;
    int best = -1;
    for (std::size_t j = j0; j < est.size() && est[j]->t_s <= t.t_s + kMatchWindow_s; ++j)
      if (!used[j] && (best < 0 || std::abs(est[j]->t_s - t.t_s) < std::abs(est[best]->t_s - t.t_s)))
        best = static_cast<int>(j);
    const MotionDirection want = FromSim(t.mode);
    int* n = want == MotionDirection::kForward    ? &s.forward
             : want == MotionDirection::kBackward ? &s.backward
                                                  : &s.side;
    int* ok = want == MotionDirection::kForward    ? &s.forward_ok
              : want == MotionDirection::kBackward ? &s.backward_ok
                                                   : &s.side_ok;
    ++*n;
    if (best < 0) continue;  // a missed step counts as misclassified
    used[best] = true;
    ++s.matched;
    if (est[best]->direction == want) ++*ok;
  }
  return s;
}

struct NavRun {
  AccuracyReport acc;
  NavSummary summary;
  StepStats steps;
  double nav_s = 0.0;
  std::size_t imu_samples = 0;
  double gnss_only_max_m = 0.0;  // the GNSS fixes alone against the truth
  std::vector<double> gnss_only_pcts;  // p50, p75, p95, max
  std::vector<double> nav_pcts;
  double bias_error_at_400m_deg_s = NAN;
  double gnss_bound_max_m = NAN;  // GnssCausalBound
  double gnss_bound_max_after_60s_m = NAN;
  double max_after_60s_m = NAN;   // the navigator's, from t = 60 s on
};

// What the fixes alone allow a causal filter: the Kalman filter that knows
// the walk exactly (perfect dead reckoning) and the simulated receiver's
// Gauss-Markov error exactly (per axis its sigma and tau, afresh after an
// outage), with the start offset its only unknown (y = z - p_truth = o + e
// per axis; o's estimate is the position error). Fixes off by more than
// the chi^2 gate (13.8, 2 dof) are left out; the multipath episodes are not
// in its model, and one that passes the gate counts as an ordinary fix.
// Its largest error over the fix epochs (between them and in outages it
// holds, the walk being known), overall and from t = 60 s on. It is the
// minimum-variance causal estimate, not a strict bound on a realisation's
// maximum, but a filter whose dead reckoning drifts and whose error model
// is only approximate does not come much under it.
struct CausalBound {
  double max_m = NAN, max_after_60s_m = NAN;
};
CausalBound GnssCausalBound(const sim::RouteSimulation& rs, const sim::GnssModel& g) {
  CausalBound b;
  if (rs.log.gnss.empty() || rs.truth.empty() || !(g.sigma_h_m > 0.0)) return b;
  const LocalEnu enu(rs.truth.front().geo);
  const double s2 = g.sigma_h_m * g.sigma_h_m;
  const double epoch_s = g.rate_hz > 0.0 ? 1.0 / g.rate_hz : 1.0;
  Eigen::Vector2d x[2];  // per axis: state (o, e)
  Eigen::Matrix2d P[2];
  for (int a = 0; a < 2; ++a) {
    x[a].setZero();
    P[a] << 1e8, 0.0, 0.0, s2;
  }
  double last_t = NAN, worst = 0.0, worst_late = NAN;
  constexpr double kR = 1e-4;  // the receiver's error is all Gauss-Markov: a token white part
  std::size_t kt = 0;
  for (const GnssFix& f : rs.log.gnss) {
    if (!std::isfinite(f.lat_deg)) continue;
    while (kt + 1 < rs.truth.size() && rs.truth[kt + 1].t_s <= f.t_s + 1e-9) ++kt;
    const Eigen::Vector3d y3 = enu.ToEnu(f.lat_deg, f.lon_deg) - enu.ToEnu(rs.truth[kt].geo);
    const double y[2] = {y3.x(), y3.y()};
    Eigen::Vector2d xp[2];
    Eigen::Matrix2d Pp[2];
    for (int a = 0; a < 2; ++a) {
      xp[a] = x[a];
      Pp[a] = P[a];
      if (std::isfinite(last_t)) {
        const double dt = f.t_s - last_t;
        if (dt > 1.5 * epoch_s) {  // after an outage: a new, uncorrelated solution
          xp[a](1) = 0.0;
          Pp[a](0, 1) = Pp[a](1, 0) = 0.0;
          Pp[a](1, 1) = s2;
        } else {
          const double phi = g.tau_s > 0.0 ? std::exp(-dt / g.tau_s) : 0.0;
          xp[a](1) *= phi;
          Pp[a](0, 1) *= phi;
          Pp[a](1, 0) *= phi;
          Pp[a](1, 1) = phi * phi * Pp[a](1, 1) + s2 * (1.0 - phi * phi);
        }
      }
    }
    const Eigen::RowVector2d H(1.0, 1.0);
    double chi2 = 0.0;
    for (int a = 0; a < 2; ++a) {
      const double r = y[a] - H * xp[a];
      chi2 += r * r / ((H * Pp[a] * H.transpose())(0, 0) + kR);
    }
    last_t = f.t_s;
    for (int a = 0; a < 2; ++a) {
      x[a] = xp[a];
      P[a] = Pp[a];
      if (chi2 > 13.8) continue;
      const double S = (H * Pp[a] * H.transpose())(0, 0) + kR;
      const Eigen::Vector2d K = Pp[a] * H.transpose() / S;
      x[a] += K * (y[a] - H * xp[a]);
      const Eigen::Matrix2d IKH = Eigen::Matrix2d::Identity() - K * H;
      P[a] = IKH * Pp[a] * IKH.transpose() + kR * K * K.transpose();  // Joseph form
    }
    const double err = std::hypot(x[0](0), x[1](0));
    worst = std::max(worst, err);
    if (f.t_s >= 60.0) worst_late = std::isnan(worst_late) ? err : std::max(worst_late, err);
  }
  b.max_m = worst;
  b.max_after_60s_m = worst_late;
  return b;
}


// The vertical gyro bias the filter's kGyroBias slot estimates at time t:
// the bias of the measured azimuth rate -(R_enu_body y).z, i.e.
// -(R_enu_body b_body + omega_ie_enu).z (the earth rate is in the readings).
double TruthAzimuthRateBias(const sim::RouteSimulation& rs, double t_s) {
  std::size_t kb = 0;
  while (kb + 1 < rs.biases.size() && rs.biases[kb + 1].t_s <= t_s) ++kb;
  std::size_t kt = 0;
  while (kt + 1 < rs.truth.size() && rs.truth[kt + 1].t_s <= t_s) ++kt;
  const Eigen::Vector3d w =
      rs.truth[kt].pose.R_enu_body * rs.biases[kb].gyro_bias_radps + rs.earth_rate_enu_radps;
  return -w.z();
}

// route: the route's name, or "" for the scenario's first route.
// `route_spec`, when given, is walked instead of the scenario's route of
// that name (in the scenario's scene, with its device).
NavRun RunScenario(const std::string& name, const std::string& route, std::uint64_t seed,
                   double duration_s, bool use_gnss, bool smooth = false,
                   const sim::RouteSpec* route_spec = nullptr,
                   const std::function<void(NavigatorOptions*)>& adjust = {}) {
  static const GeomagneticModel model = GeomagneticModel::LoadDefault();
  const sim::Scenario sc = sim::LoadScenario(FindDataFile(name + ".yaml"));
  const sim::MagneticScene scene = sim::BuildScene(sc, model);
  const sim::RouteSpec* spec = &sc.routes.front();
  for (const auto& r : sc.routes)
    if (r.name == route) spec = &r;
  if (route_spec != nullptr) spec = route_spec;
  const sim::RouteSimulation rs = sim::SimulateScenarioRoute(sc, scene, *spec, seed, duration_s);
  NavigatorOptions o;
  o.model = &model;
  o.mag_soft_iron = rs.device.mag_soft_iron;
  o.mag_hard_iron_uT = rs.device.mag_hard_iron_uT;
  o.mag_calibration_known = true;  // a calibrated device: the truth calibration
  o.use_gnss = use_gnss && !rs.log.gnss.empty();
  o.smooth = smooth;
  if (!o.use_gnss) {
    // No GNSS (indoors): start at the route's first checkpoint, facing as
    // the walker does (as POSI and --start-azimuth give it on a real log).
    o.start_lat_deg = rs.truth.front().geo.lat_deg;
    o.start_lon_deg = rs.truth.front().geo.lon_deg;
    o.start_azimuth_deg = RadToDeg(rs.truth.front().pose.facing_azimuth_rad);
  }
  if (adjust) adjust(&o);
  NavRun run;
  NavResult r;
  run.nav_s = TimeSeconds([&] { r = Navigate(rs.log, o); });
  run.imu_samples = rs.log.gyro_radps.size() + rs.log.acc_mps2.size() + rs.log.mag_uT.size();
  const Track est = OutputTrack(r.points);
  const Track truth = SimTruthTrack(rs);
  run.acc = EvaluateTrack(est, truth);
  run.summary = r.summary;
  run.steps = CompareSteps(rs.steps, r.points);
  const CausalBound bound = GnssCausalBound(rs, sc.device.gnss);
  run.gnss_bound_max_m = bound.max_m;
  run.gnss_bound_max_after_60s_m = bound.max_after_60s_m;
  {
    Track late = truth;
    late.points.erase(std::remove_if(late.points.begin(), late.points.end(),
                                     [](const TrackPoint& q) { return q.t_s < 60.0; }),
                      late.points.end());
    if (late.points.size() >= 2) run.max_after_60s_m = EvaluateTrack(est, late).max_m;
  }
  run.nav_pcts = {run.acc.p50_m, run.acc.p75_m, run.acc.p95_m, run.acc.max_m};
  if (!rs.log.gnss.empty()) {
    // GNSS alone: the fixes as a trajectory (between fixes and in outages
    // the last fix holds, as a receiver's output would).
    Track g;
    for (const auto& f : rs.log.gnss) {
      if (!std::isfinite(f.lat_deg)) continue;
      TrackPoint q;
      q.t_s = f.t_s;
      q.has_latlon = true;
      q.lat_deg = f.lat_deg;
      q.lon_deg = f.lon_deg;
      if (!g.points.empty()) {
        TrackPoint hold = g.points.back();
        hold.t_s = f.t_s - 1e-3;
        g.points.push_back(hold);
      }
      g.points.push_back(q);
    }
    if (g.points.size() > 2) {
      const AccuracyReport ga = EvaluateTrack(g, truth);
      run.gnss_only_max_m = ga.max_m;
      run.gnss_only_pcts = {ga.p50_m, ga.p75_m, ga.p95_m, ga.max_m};
    }
  }
  // Gyro bias error once 400 m have been walked.
  double walked = 0.0;
  for (const auto& s : rs.steps) {
    walked += s.length_m;
    if (walked < 400.0) continue;
    for (const auto& p : r.points)
      if (p.t_s >= s.t_s) {
        run.bias_error_at_400m_deg_s =
            RadToDeg(std::abs(p.gyro_bias_radps - TruthAzimuthRateBias(rs, p.t_s)));
        break;
      }
    break;
  }
  return run;
}

std::vector<Measurement> StepRows(const StepStats& s, bool with_classes) {
  std::vector<Measurement> m = {
      {"step count error", std::abs(s.CountErrorPct()), "%", "<= 1 %", [](double v) { return v <= 1.0; }},
      {"steps detected / truth", static_cast<double>(s.detected) / std::max(1, s.truth), "", "", {}}};
  if (with_classes) {
    m.push_back({"forward steps classified forward", StepStats::Pct(s.forward_ok, s.forward), "%", "", {}});
    m.push_back({"backward steps classified backward", StepStats::Pct(s.backward_ok, s.backward), "%",
                 ">= 90 %", [](double v) { return v >= 90.0; }});
    m.push_back({"side steps classified left/right", StepStats::Pct(s.side_ok, s.side), "%", ">= 90 %",
                 [](double v) { return v >= 90.0; }});
  }
  return m;
}

std::vector<Measurement> Concat(std::vector<Measurement> a, const std::vector<Measurement>& b) {
  a.insert(a.end(), b.begin(), b.end());
  return a;
}

std::vector<Measurement> BenchAthleticTrack(const BenchContext& ctx) {
  const NavRun r = RunScenario("athletic-track", "", 1, ctx.quick ? 60.0 : 0.0, true);
  return Concat({{"travelled distance error", std::abs(r.acc.distance_error_pct), "%",
                  "<= 1 % (classic: 1 %)", [](double v) { return v <= 1.0; }},
                 {"max horizontal error", r.acc.max_m, "m", "", {}},
                 {"heading RMS", r.acc.heading_rms_deg, "deg", "", {}}},
                StepRows(r.steps, false));
}

std::vector<Measurement> BenchResidential(const BenchContext& ctx) {
  const NavRun r = RunScenario("residential-loop", "", 1, ctx.quick ? 60.0 : 0.0, true);
  // "Better than GNSS alone at every percentile": the largest ratio of the
  // navigator's percentile (50, 75, 95, max) to the GNSS fixes' one.
  double worst_ratio = 0.0;
  for (std::size_t k = 0; k < r.gnss_only_pcts.size(); ++k)
    worst_ratio = std::max(worst_ratio, r.nav_pcts[k] / std::max(1e-9, r.gnss_only_pcts[k]));
  // The largest errors sit where the simulated GNSS error (3 m per axis,
  // 45 s correlation) is at 2-2.5 sigma for tens of seconds: a forward
  // filter has nothing to hold against it; the offline RTS smoother
  // (`navigate --smooth`) has the later fixes.
  // Seed 1's largest error is at t ~ 20 s, before any dead reckoning can
  // hold against the fixes (they start 5 m off and drift to 7 m): the
  // per-seed rows show it. The rows "what the fixes allow a causal
  // filter" (GnssCausalBound) give the largest error of the best causal
  // estimate from the same fixes with the walk known exactly: above 4 m on
  // all three seeds, so a forward filter cannot be expected to meet 4 m on
  // this receiver; from t = 60 s on the rows compare the two where the
  // start's first fixes no longer dominate.
  double worst_forward = r.acc.max_m, worst_smoothed = 0.0;
  std::vector<const NavRun*> seeds = {&r};
  std::deque<NavRun> other_seeds;  // stable addresses for `seeds`
  std::vector<double> forward_max = {r.acc.max_m}, smoothed_max;
  const double dur = ctx.quick ? 60.0 : 0.0;
  for (std::uint64_t seed = 1; seed <= 3; ++seed) {
    if (seed > 1) {
      other_seeds.push_back(RunScenario("residential-loop", "", seed, dur, true));
      seeds.push_back(&other_seeds.back());
      forward_max.push_back(other_seeds.back().acc.max_m);
      worst_forward = std::max(worst_forward, forward_max.back());
    }
    smoothed_max.push_back(RunScenario("residential-loop", "", seed, dur, true, true).acc.max_m);
    worst_smoothed = std::max(worst_smoothed, smoothed_max.back());
  }
  // Without a device profile: the magnetometer's hard and soft iron
  // unknown to the navigator (the waist unit's 5.4 uT of horizontal hard
  // iron turns its compass by up to 15 degrees, by an amount that depends
  // on the heading), with the compass bias walking with every turn
  // (NavigatorOptions::compass_bias_turn_uncalibrated) and without.
  const auto raw = [](NavigatorOptions* o) {
    o->mag_soft_iron = Eigen::Matrix3d::Identity();
    o->mag_hard_iron_uT = Eigen::Vector3d::Zero();
    o->mag_calibration_known = false;
  };
  const NavRun u = RunScenario("residential-loop", "", 1, dur, true, false, nullptr, raw);
  const NavRun u0 = RunScenario("residential-loop", "", 1, dur, true, false, nullptr, [&](NavigatorOptions* o) {
    raw(o);
    o->compass_bias_turn_uncalibrated_rad_sqrt_rad = 0.0;
  });
  std::vector<Measurement> per_seed;
  for (const auto& [label, run] : {std::pair<const char*, const NavRun*>{"without a device profile", &u},
                                   {"without a device profile, compass bias without the turn walk (the earlier model)", &u0}}) {
    per_seed.push_back({std::string(label) + ": max horizontal error", run->acc.max_m, "m", "", {}});
    per_seed.push_back({std::string(label) + ": mean horizontal error", run->acc.mean_m, "m", "", {}});
    per_seed.push_back({std::string(label) + ": heading RMS", run->acc.heading_rms_deg, "deg", "", {}});
  }
  for (std::size_t k = 1; k < forward_max.size(); ++k)
    per_seed.push_back({"max horizontal error, seed " + std::to_string(k + 1), forward_max[k], "m", "", {}});
  for (std::size_t k = 0; k < smoothed_max.size(); ++k)
    per_seed.push_back({"max horizontal error, RTS smoother, seed " + std::to_string(k + 1), smoothed_max[k],
                        "m", "", {}});
  // GnssCausalBound: the largest error of the minimum-variance causal
  // estimate from these fixes with the walk known exactly.
  const std::string bound = "what the fixes allow a causal filter (the walk known exactly, the receiver's "
                            "Gauss-Markov error known exactly, multipath gated): max error";
  for (std::size_t k = 0; k < seeds.size(); ++k)
    per_seed.push_back({bound + ", seed " + std::to_string(k + 1), seeds[k]->gnss_bound_max_m, "m", "", {}});
  for (std::size_t k = 0; k < seeds.size(); ++k) {
    const std::string s = ", seed " + std::to_string(k + 1);
    per_seed.push_back({"max horizontal error from t = 60 s on" + s, seeds[k]->max_after_60s_m, "m", "", {}});
    per_seed.push_back({bound + " from t = 60 s on" + s, seeds[k]->gnss_bound_max_after_60s_m, "m", "", {}});
  }
  return Concat(Concat({{"max horizontal error (GNSS + compass)", r.acc.max_m, "m", "<= 4 m (classic: 5.2 m)",
                  [](double v) { return v <= 4.0; }},
                 {"max horizontal error, worst of seeds 1-3", worst_forward, "m", "<= 4 m",
                  [](double v) { return v <= 4.0; }},
                 {"max horizontal error, RTS smoother (--smooth), worst of seeds 1-3", worst_smoothed,
                  "m", "<= 4 m", [](double v) { return v <= 4.0; }},
                 {"p95 horizontal error", r.acc.p95_m, "m", "", {}},
                 {"mean horizontal error", r.acc.mean_m, "m", "", {}},
                 {"max error of GNSS alone", r.gnss_only_max_m, "m", "", {}},
                 {"worst ratio to GNSS alone over p50/p75/p95/max", worst_ratio, "", "< 1",
                  [](double v) { return v < 1.0; }},
                 {"time without GNSS", r.summary.time_dr_s, "s", "", {}}},
                StepRows(r.steps, false)), per_seed);
}

std::vector<Measurement> BenchDrLoop(const BenchContext& ctx) {
  const NavRun r = RunScenario("dr-loop", "", 1, ctx.quick ? 60.0 : 0.0, true);
  std::vector<Measurement> m =
      Concat({{"travelled distance error", std::abs(r.acc.distance_error_pct), "%", "<= 1 % (classic: 1.3 %)",
               [](double v) { return v <= 1.0; }},
              {"final error (loop closure) / distance", r.acc.final_error_pct_of_distance, "%",
               "<= 0.15 % (classic: 0.2 %)", [](double v) { return v <= 0.15; }},
              {"final error", r.acc.final_m, "m", "", {}},
              {"final gyro bias estimate", r.summary.final_gyro_bias_deg_s, "deg/s", "", {}},
              {"final step scale", r.summary.final_step_scale, "", "", {}},
              {"time in dead reckoning", r.summary.time_dr_s, "s", "", {}}},
             StepRows(r.steps, false));
  // The loop closure over seeds 1-3 (new turn-on biases, drifts, walker and
  // noise each): the worst seed, so the figure does not rest on one walk.
  if (!ctx.quick) {
    double worst = r.acc.final_error_pct_of_distance;
    std::vector<double> per_seed;
    for (std::uint64_t seed = 2; seed <= 3; ++seed) {
      per_seed.push_back(RunScenario("dr-loop", "", seed, 0.0, true).acc.final_error_pct_of_distance);
      worst = std::max(worst, per_seed.back());
    }
    m.push_back({"final error (loop closure) / distance (worst of seeds 1-3)", worst, "%",
                 "<= 0.15 % (classic: 0.2 %)", [](double v) { return v <= 0.15; }});
    for (std::size_t k = 0; k < per_seed.size(); ++k)
      m.push_back({"final error (loop closure) / distance, seed " + std::to_string(k + 2), per_seed[k], "%",
                   "", {}});
    // Seeds 4-6 are held out: the defaults are chosen on seeds 1-3, and
    // these rows show whether the choice carries over (no target of their
    // own, so a lucky seed cannot meet it).
    for (std::uint64_t seed = 4; seed <= 6; ++seed)
      m.push_back({"final error (loop closure) / distance, held-out seed " + std::to_string(seed),
                   RunScenario("dr-loop", "", seed, 0.0, true).acc.final_error_pct_of_distance, "%", "", {}});
  }
  return m;
}

// The demo building's navigation route: indoors (no GNSS), forward legs,
// a backward stretch and a side-step stretch.
std::vector<Measurement> BenchDemoBuildingSteps(const BenchContext& ctx) {
  const NavRun r = RunScenario("demo-building", "navigation", 1, ctx.quick ? 60.0 : 0.0, false);
  std::vector<Measurement> m =
      Concat(StepRows(r.steps, true), {{"mean horizontal error (PDR, compass, no map)", r.acc.mean_m, "m", "", {}},
                                       {"final error", r.acc.final_m, "m", "", {}}});
  // The classes over seeds 1-3 (new walker, noise and device each): the
  // worst seed, so the figure does not rest on one lucky walk.
  if (!ctx.quick) {
    double back = StepStats::Pct(r.steps.backward_ok, r.steps.backward);
    double side = StepStats::Pct(r.steps.side_ok, r.steps.side);
    double fwd = StepStats::Pct(r.steps.forward_ok, r.steps.forward);
    for (std::uint64_t seed = 2; seed <= 3; ++seed) {
      const StepStats s = RunScenario("demo-building", "navigation", seed, 0.0, false).steps;
      back = std::min(back, StepStats::Pct(s.backward_ok, s.backward));
      side = std::min(side, StepStats::Pct(s.side_ok, s.side));
      fwd = std::min(fwd, StepStats::Pct(s.forward_ok, s.forward));
    }
    m.push_back({"forward steps classified forward (worst of seeds 1-3)", fwd, "%", "", {}});
    m.push_back({"backward steps classified backward (worst of seeds 1-3)", back, "%", ">= 90 %",
                 [](double v) { return v >= 90.0; }});
    m.push_back({"side steps classified left/right (worst of seeds 1-3)", side, "%", ">= 90 %",
                 [](double v) { return v >= 90.0; }});
  }
  return m;
}

// The motion classes on stretches long enough to count: the demo route's
// backward and side stretches are 2.5-3 m (7 and 5-8 steps: one step is
// 13-20 %). Here, in the demo building, from (3, 5.75): 10 m forward east,
// a pause, 8 m backward (west, facing east), a pause, 15 m forward east,
// 7.5 m to the left (north), 10 m forward east, 7.5 m to the right
// (south), 7 m forward; seeds 1-3, each class's worst. Each non-forward
// run (22-23 steps) stays under the classifier's relearn_after_steps (40:
// a longer run is taken for the device moved in the hand; with 71
// non-forward steps in a row, 10 m backward then 15 m of side steps, the
// side steps scored 33 % and the forward ones after them 57 %).
std::vector<Measurement> BenchStepClasses(const BenchContext& ctx) {
  sim::RouteSpec route;
  route.name = "step-classes";
  route.start_offset_s = 3600.0;
  const auto vertex = [](double e, double n, sim::StepMode mode, double speed, double pause) {
    sim::RouteVertex v;
    v.p_m = Eigen::Vector2d(e, n);
    v.mode = mode;  // of the segment to the next vertex
    v.speed_mps = speed;
    v.pause_s = pause;
    v.checkpoint = true;
    return v;
  };
  route.vertices = {vertex(3.0, 5.75, sim::StepMode::kForward, 1.3, 0.0),
                    vertex(13.0, 5.75, sim::StepMode::kBackward, 0.6, 3.0),
                    vertex(5.0, 5.75, sim::StepMode::kForward, 1.3, 2.0),
                    vertex(20.0, 5.75, sim::StepMode::kLeft, 0.5, 0.0),
                    vertex(20.0, 13.25, sim::StepMode::kForward, 1.3, 0.0),
                    vertex(30.0, 13.25, sim::StepMode::kRight, 0.5, 0.0),
                    vertex(30.0, 5.75, sim::StepMode::kForward, 1.3, 0.0),
                    vertex(37.0, 5.75, sim::StepMode::kForward, 1.3, 0.0)};
  StepStats seed1;
  double back = 100.0, side = 100.0, fwd = 100.0;
  const std::uint64_t seeds = ctx.quick ? 1 : 3;
  for (std::uint64_t seed = 1; seed <= seeds; ++seed) {
    const StepStats st = RunScenario("demo-building", "", seed, 0.0, false, false, &route).steps;
    back = std::min(back, StepStats::Pct(st.backward_ok, st.backward));
    side = std::min(side, StepStats::Pct(st.side_ok, st.side));
    fwd = std::min(fwd, StepStats::Pct(st.forward_ok, st.forward));
    if (seed == 1) seed1 = st;
  }
  return {{"steps detected / truth (seed 1)",
           static_cast<double>(seed1.detected) / std::max(1, seed1.truth), "", "", {}},
          {"backward steps (seed 1)", static_cast<double>(seed1.backward), "", "", {}},
          {"side steps (seed 1)", static_cast<double>(seed1.side), "", "", {}},
          {"forward steps classified forward (worst of seeds)", fwd, "%", "", {}},
          {"backward steps classified backward (worst of seeds)", back, "%", ">= 90 %",
           [](double v) { return v >= 90.0; }},
          {"side steps classified left/right (worst of seeds)", side, "%", ">= 90 %",
           [](double v) { return v >= 90.0; }}};
}

// Gyro bias after 400 m of walking with GNSS: the worst of three runs
// (seeds 1-3: new turn-on biases, walker and noise) on the dr-loop's
// GNSS-calibration rectangle.
std::vector<Measurement> BenchGyroBias400m(const BenchContext& ctx) {
  double worst = 0.0;
  for (std::uint64_t seed = 1; seed <= (ctx.quick ? 1u : 3u); ++seed) {
    const NavRun r = RunScenario("dr-loop", "", seed, ctx.quick ? 330.0 : 400.0, true);
    worst = std::max(worst, std::isfinite(r.bias_error_at_400m_deg_s) ? r.bias_error_at_400m_deg_s : 1e9);
  }
  return {{"|gyro bias error| after 400 m (worst of 3 seeds)", worst, "deg/s", "< 0.1 deg/s (classic)",
           [](double v) { return v < 0.1; }}};
}

std::vector<Measurement> BenchSpeed(const BenchContext& ctx) {
  // One hour of 100 Hz 9-axis data (dr-loop's walk), parsing excluded.
  const NavRun r = RunScenario("dr-loop", "", 1, ctx.quick ? 60.0 : 3600.0, true);
  const double per_hour = r.nav_s * 3600.0 / std::max(1.0, r.summary.duration_s);
  return {{"navigate 1 h of 100 Hz data", per_hour, "s", "< 1 s", [](double v) { return v < 1.0; }},
          {"IMU samples per second", r.imu_samples / r.nav_s, "1/s", ">= 1e6", [](double v) { return v >= 1e6; }}};
}

MAGMAP_BENCH_CASE({kSimSection, "athletic-track (400 m oval, GPS)",
                   "the simulator's athletic-track route, GNSS throughout, calibrated device", BenchAthleticTrack});
MAGMAP_BENCH_CASE({kSimSection, "residential-loop (1.8 km, outages)",
                   "GNSS with outages and street disturbance, compass on; GNSS alone = the fixes held "
                   "between epochs and through outages",
                   BenchResidential});
MAGMAP_BENCH_CASE({kSimSection, "dr-loop (3 km, DR after calibration)",
                   "GNSS for the first few hundred metres, then pure dead reckoning", BenchDrLoop});
MAGMAP_BENCH_CASE({kSimSection, "demo-building navigation (steps, classes)",
                   "indoor route with a backward and a side-step stretch, no GNSS, start from the first "
                   "checkpoint; a missed step counts as misclassified",
                   BenchDemoBuildingSteps});
MAGMAP_BENCH_CASE({kSimSection, "step classes, long stretches (demo building)",
                   "8 m backward, 7.5 m left, 7.5 m right, each between forward legs, indoors, no "
                   "GNSS, seeds 1-3; a missed step counts as misclassified",
                   BenchStepClasses});
MAGMAP_BENCH_CASE({kSimSection, "gyro bias within 400 m (GNSS)",
                   "dr-loop's first 400 s, error of the vertical gyro bias state against the simulator's "
                   "bias (earth rate included) once 400 m are walked",
                   BenchGyroBias400m});
MAGMAP_BENCH_CASE({kSimSection, "speed",
                   "Navigate() alone over the dr-loop log (simulation and parsing excluded)", BenchSpeed});

// ---- real logs ---------------------------------------------------------

bool Exists(const std::string& path) { return std::ifstream(path).good(); }

// Error at the log's reference points (POSI): navigate from the first one
// without GNSS-free help, the later ones are the truth only.
struct RealRun {
  AccuracyReport acc;
  NavSummary summary;
};

RealRun NavigateReal(const SensorLog& log, const NavigatorOptions& o) {
  const NavResult r = Navigate(log, o);
  RealRun run;
  run.acc = ScoreAtLaterReferences(r.points, log);
  run.summary = r.summary;
  return run;
}

double CompassRejectedPct(const NavSummary& s) {
  const int n = s.compass_fused + s.compass_rejected + s.compass_recovered;
  return n > 0 ? 100.0 * s.compass_rejected / n : 0.0;
}

std::vector<Measurement> IpinCase(const std::string& file) {
  const std::string path = SharedDataDir() + "/real/ipin2023_t3/logfiles/" + file;
  if (!Exists(path)) {
    std::fprintf(stderr, "\nskipped: %s not found (../shared/data is missing)\n", path.c_str());
    return {};
  }
  static const GeomagneticModel model = GeomagneticModel::LoadDefault();
  const SensorLog log = ReadLog(path);
  NavigatorOptions o;
  o.model = &model;
  if (!log.reference.empty() && log.reference.front().has_floor)
    o.start_floor = log.reference.front().floor;
  // The indoor GNSS of these logs is the phone's network/fused location
  // (tens of metres off); the start is the first POSI, as the competition
  // gives it.
  o.use_gnss = false;
  const RealRun r = NavigateReal(log, o);
  return {{"IPIN score (P75 at POSI, +15 m per floor)", r.acc.ipin_score_m, "m",
           "organisers' samples: 4.35-6.35 m (scoring trials)", {}},
          {"mean error at POSI", r.acc.checkpoint_mean_m, "m", "", {}},
          {"max error at POSI", r.acc.checkpoint_max_m, "m", "", {}},
          {"POSI on a wrong floor", static_cast<double>(r.acc.wrong_floors), "", "", {}},
          {"compass windows rejected", CompassRejectedPct(r.summary), "%", "", {}}};
}

std::vector<Measurement> BenchIpin01(const BenchContext&) {
  return IpinCase("IPIN2023_T3_TrainingTrial01_repetition01.txt");
}
std::vector<Measurement> BenchIpin21(const BenchContext&) {
  return IpinCase("IPIN2023_T3_TrainingTrial21_repetition01.txt");
}
std::vector<Measurement> BenchIpin51(const BenchContext&) {
  return IpinCase("IPIN2023_T3_TrainingTrial51_repetition02.txt");
}

// Oxford step counter: detected steps against the file's cumulative
// ground-truth count (column 6), next to the Oxford algorithm's (column 5).
std::vector<Measurement> OxfordCase(const std::string& file) {
  const std::string path = SharedDataDir() + "/real/oxford_stepcounter/validation/" + file;
  if (!Exists(path)) {
    std::fprintf(stderr, "\nskipped: %s not found (../shared/data is missing)\n", path.c_str());
    return {};
  }
  ReadOptions ro;
  ro.format = LogFormat::kColumns;
  ro.column_map_path = FindDataFile("columns/oxford_stepcounter.yaml");
  const SensorLog log = ReadLog(path, ro);
  std::vector<double> t, a;
  for (const auto& s : log.acc_mps2) {
    if (s.v.squaredNorm() == 0.0) continue;  // the all-zero first row of one file
    t.push_back(s.t_s);
    a.push_back(s.v.norm());
  }
  const std::size_t detected = StepDetector::DetectAll(t, a).size();
  double gt = 0.0, algo = 0.0;
  std::ifstream in(path);
  std::string line, last;
  while (std::getline(in, line))
    if (!line.empty()) last = line;
  std::stringstream ss(last);
  std::string cell;
  for (int c = 0; std::getline(ss, cell, ','); ++c) {
    if (c == 4) algo = std::stod(cell);
    if (c == 5) gt = std::stod(cell);
  }
  const double err = gt > 0 ? 100.0 * (static_cast<double>(detected) - gt) / gt : 0.0;
  const double algo_err = gt > 0 ? 100.0 * (algo - gt) / gt : 0.0;
  return {{"step count error", err, "%", "", {}},
          {"Oxford algorithm's error (README)", algo_err, "%", "", {}},
          {"ground-truth steps", gt, "", "", {}}};
}

std::vector<Measurement> BenchOxfordHand(const BenchContext&) {
  return OxfordCase("user1_hand_1506421989895.csv");
}
std::vector<Measurement> BenchOxfordPocket(const BenchContext&) {
  return OxfordCase("user2_frontpocket_1506422217391.csv");
}

MAGMAP_BENCH_CASE({kRealSection, "IPIN 2023 T3 Trial01 (floor 0, 101 m loop)",
                   "start at the first POSI, no GNSS (indoor network fixes), compass on, no map; the "
                   "later POSI are the truth; no published per-file figure exists (README)",
                   BenchIpin01});
MAGMAP_BENCH_CASE({kRealSection, "IPIN 2023 T3 Trial21 (basement, 51 m loop)",
                   "as Trial01, floor -2", BenchIpin21});
MAGMAP_BENCH_CASE({kRealSection, "IPIN 2023 T3 Trial51 (floors 0/-1/-2, 74 m)",
                   "as Trial01, with stairs: floors from the barometer", BenchIpin51});
MAGMAP_BENCH_CASE({kRealSection, "Oxford step counter, hand",
                   "StepDetector over |a| of the 100 Hz accelerometer, default options",
                   BenchOxfordHand});
MAGMAP_BENCH_CASE({kRealSection, "Oxford step counter, front pocket",
                   "StepDetector over |a| of the 100 Hz accelerometer, default options",
                   BenchOxfordPocket});

}  // namespace
}  // namespace magmap::bench
