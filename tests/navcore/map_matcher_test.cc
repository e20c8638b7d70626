// Map matching (map_matcher.h): on a synthetic map whose field is a known
// sum of Gaussian anomalies, a synthetic walk's sensor log and a dead
// reckoning built from the truth with a drifting heading and a wrong step
// scale (independent of the navigator, so the test judges the matcher): the
// matcher bounds the error and beats the DR; on a flat map (no information)
// it stays with the DR; it is deterministic for a seed, recovers from a poor
// start, shrugs off magnetometer disturbances, holds the cloud where the DR
// is anchored by GNSS, calibrates an overstated map sigma (by option and
// from the walk's innovations), keeps the DR's step classes where nothing
// weighs the cloud, and refuses bad inputs.
#include <cmath>
#include <cstdio>
#include <limits>
#include <random>

#include <gtest/gtest.h>

#include "magmap/navcore/errors.h"
#include "magmap/navcore/map_matcher.h"
#include "navcore/synthetic_walk.h"

namespace magmap {
namespace {

const Eigen::Vector3d kEarth_uT(1.2, 22.1, -42.6);  // the walker's default (Lausanne-like)

// A field of 40 Gaussian anomalies over [-10, 50] x [-10, 30] m, 3-8 uT per
// component, 1.5-3.5 m wide: the scale of steel furniture and columns.
struct Anomalies {
  std::vector<Eigen::Vector2d> c_m;
  std::vector<Eigen::Vector3d> a_uT;
  std::vector<double> s_m;
  Anomalies() {
    std::mt19937 rng(7);
    std::uniform_real_distribution<double> ue(-8.0, 48.0), un(-8.0, 28.0), ua(3.0, 8.0),
        us(1.5, 3.5), sign(-1.0, 1.0);
    for (int k = 0; k < 40; ++k) {
      c_m.emplace_back(ue(rng), un(rng));
      Eigen::Vector3d a;
      for (int r = 0; r < 3; ++r) a[r] = ua(rng) * (sign(rng) < 0 ? -1.0 : 1.0);
      a_uT.push_back(a);
      s_m.push_back(us(rng));
    }
  }
  Eigen::Vector3d At(double e, double n) const {
    Eigen::Vector3d f = kEarth_uT;
    for (std::size_t k = 0; k < c_m.size(); ++k) {
      const double d2 = (Eigen::Vector2d(e, n) - c_m[k]).squaredNorm();
      f += a_uT[k] * std::exp(-0.5 * d2 / (s_m[k] * s_m[k]));
    }
    return f;
  }
};

const Anomalies& Field() {
  static const Anomalies a;
  return a;
}

// The map: the field at 0.5 m nodes with 0.3 uT of noise per component (its
// sigma layers say so), all covered, up to max_e_m east.
SiteMap MakeMap(bool flat, double max_e_m = 50.0) {
  SiteMap map;
  map.origin = {46.5191, 6.5668, 0.0};
  FloorMap f;
  f.floor_index = 0;
  f.grid = GridSpec::FromExtent(-10.0, -10.0, max_e_m, 30.0, 0.5);
  f.SetLayer(layer::kFieldEast, "uT");
  f.SetLayer(layer::kFieldNorth, "uT");
  f.SetLayer(layer::kFieldUp, "uT");
  f.SetLayer(layer::kSigmaFieldEast, "uT", 0.3);
  f.SetLayer(layer::kSigmaFieldNorth, "uT", 0.3);
  f.SetLayer(layer::kSigmaFieldUp, "uT", 0.3);
  f.SetLayer(layer::kCoverage, "m", 0.5);
  auto& fe = f.FindLayer(layer::kFieldEast)->values;
  auto& fn = f.FindLayer(layer::kFieldNorth)->values;
  auto& fu = f.FindLayer(layer::kFieldUp)->values;
  std::mt19937 rng(5);
  std::normal_distribution<double> noise(0.0, 0.3);
  for (std::size_t k = 0; k < f.grid.NodeCount(); ++k) {
    const Eigen::Vector2d p = f.grid.NodePosition(k);
    const Eigen::Vector3d F = (flat ? kEarth_uT : Field().At(p.x(), p.y())) +
                              Eigen::Vector3d(noise(rng), noise(rng), noise(rng));
    fe[k] = F.x();
    fn[k] = F.y();
    fu[k] = F.z();
  }
  map.floors.push_back(f);
  return map;
}

// The varied map (MakeMap(false), good to its 0.3 uT) with sigma layers
// claiming `sigma_uT` for every component.
SiteMap MapClaimingSigma(double sigma_uT) {
  SiteMap map = MakeMap(false);
  for (const char* name : {layer::kSigmaFieldEast, layer::kSigmaFieldNorth, layer::kSigmaFieldUp})
    map.floors[0].FindLayer(name)->values.assign(map.floors[0].grid.NodeCount(), sigma_uT);
  return map;
}

// A 36 x 18 m rectangle walked twice (216 m, ~3 minutes).
std::vector<test::WalkSegment> Loop() {
  std::vector<test::WalkSegment> s;
  for (int lap = 0; lap < 2; ++lap) {
    s.push_back({90.0, 50});
    s.push_back({0.0, 25});
    s.push_back({270.0, 50});
    s.push_back({180.0, 25});
  }
  return s;
}

struct World {
  SensorLog log;
  test::WalkTruth truth;
  NavResult dr;
};

// Dead reckoning from the truth: every 0.1 s the true displacement, turned
// by a heading error growing at `drift_dps` and scaled by (1 + scale_err),
// starting `start_offset_m` off the truth.
NavResult DriftingDr(const test::WalkTruth& truth, double drift_dps, double scale_err,
                     const Eigen::Vector2d& start_offset_m) {
  NavResult r;
  r.summary.origin_lat_deg = 46.5191;
  r.summary.origin_lon_deg = 6.5668;
  Eigen::Vector2d p = Eigen::Vector2d(truth.east_m[0], truth.north_m[0]) + start_offset_m;
  std::size_t next_step = 0, prev = 0;
  for (std::size_t i = 0; i < truth.t_s.size(); i += 10) {
    const double t = truth.t_s[i];
    const double err = DegToRad(drift_dps * t);
    const Eigen::Vector2d d(truth.east_m[i] - truth.east_m[prev], truth.north_m[i] - truth.north_m[prev]);
    // Turned clockwise by err (the azimuth sense).
    p += (1.0 + scale_err) * Eigen::Vector2d(d.x() * std::cos(err) + d.y() * std::sin(err),
                                             -d.x() * std::sin(err) + d.y() * std::cos(err));
    prev = i;
    TrajectoryPoint pt;
    pt.t_s = t;
    pt.east_m = p.x();
    pt.north_m = p.y();
    pt.heading_rad = WrapPi(truth.heading_rad[i] + err);
    pt.sigma_east_m = pt.sigma_north_m = 0.5;
    while (next_step < truth.step_t_s.size() && truth.step_t_s[next_step] <= t) {
      pt.step = true;
      pt.step_length_m = 0.72 * (1.0 + scale_err);
      ++next_step;
    }
    r.points.push_back(pt);
  }
  return r;
}

World MakeWorld(bool flat_field, double drift_dps, double scale_err,
                const Eigen::Vector2d& start_offset_m = Eigen::Vector2d::Zero()) {
  World w;
  test::WalkConfig c;
  c.field_at = [flat_field](double e, double n) { return flat_field ? kEarth_uT : Field().At(e, n); };
  w.log = test::SimulateWalk(Loop(), c, &w.truth);
  w.dr = DriftingDr(w.truth, drift_dps, scale_err, start_offset_m);
  return w;
}

struct Errors {
  double mean_m = 0.0, max_m = 0.0, final_m = 0.0, mean_second_half_m = 0.0;
  double share_within_3sigma = 0.0;  // epochs with NEES <= 11.8 (2 dof, 99.7 %)
};

Errors Evaluate(const std::vector<TrajectoryPoint>& pts, const test::WalkTruth& truth) {
  Errors e;
  int n = 0, n2 = 0, inside = 0;
  for (std::size_t k = 0; k < pts.size(); ++k) {
    const TrajectoryPoint& p = pts[k];
    const std::size_t i = std::min(truth.t_s.size() - 1, static_cast<std::size_t>(std::lround(p.t_s * 100.0)));
    const Eigen::Vector2d d(p.east_m - truth.east_m[i], p.north_m - truth.north_m[i]);
    const double err = d.norm();
    e.mean_m += err;
    e.max_m = std::max(e.max_m, err);
    ++n;
    if (k >= pts.size() / 2) {
      e.mean_second_half_m += err;
      ++n2;
    }
    Eigen::Matrix2d P;
    P << p.sigma_east_m * p.sigma_east_m, p.cov_en_m2, p.cov_en_m2, p.sigma_north_m * p.sigma_north_m;
    P += Eigen::Matrix2d::Identity() * 1e-6;
    inside += d.dot(P.inverse() * d) <= 11.8;
  }
  e.mean_m /= n;
  e.mean_second_half_m /= n2;
  e.final_m = std::hypot(pts.back().east_m - truth.east_m.back(), pts.back().north_m - truth.north_m.back());
  e.share_within_3sigma = static_cast<double>(inside) / n;
  return e;
}

NavigatorOptions NavOptions() { return NavigatorOptions{}; }  // identity calibration, like the walker

// 0.2 deg/s of heading drift (34 degrees after 3 minutes) and 8 % too long
// steps: the DR ends ~14 m off, 6 m on average.
constexpr double kDriftDps = 0.2;
constexpr double kScaleErr = 0.08;

TEST(MapMatcherTest, BoundsTheDriftOfTheDeadReckoning) {
  const World w = MakeWorld(false, kDriftDps, kScaleErr);
  const SiteMap map = MakeMap(false);
  const MapMatchResult r = MatchToMap(w.log, w.dr, map, NavOptions());
  const Errors dr = Evaluate(w.dr.points, w.truth), mm = Evaluate(r.points, w.truth);
  ASSERT_EQ(r.points.size(), w.dr.points.size());
  // Bounded: the anomalies of 3-8 uT change by ~2 uT/m, the map is good to
  // 0.3 uT and the window mean to ~0.1 uT: decimetres (0.1 m seen).
  constexpr double kMeanTol_m = 0.4;
  constexpr double kMaxTol_m = 1.5;
  constexpr double kFinalTol_m = 0.8;
  constexpr double kGainOverDr = 10.0;  // the DR drifts to 6 m on average
  EXPECT_LT(mm.mean_m, kMeanTol_m) << "DR mean " << dr.mean_m;
  EXPECT_LT(mm.max_m, kMaxTol_m);
  EXPECT_LT(mm.final_m, kFinalTol_m) << "DR final " << dr.final_m;
  EXPECT_GT(dr.mean_m, kGainOverDr * mm.mean_m);
  // The covariance is neither overconfident nor useless: the error stays
  // within 3 sigma nearly always, and sigma is metre-level, not tens.
  constexpr double kMinShareWithin3Sigma = 0.9;
  EXPECT_GT(mm.share_within_3sigma, kMinShareWithin3Sigma);
  double mean_sigma = 0.0;
  for (const auto& p : r.points) mean_sigma += std::hypot(p.sigma_east_m, p.sigma_north_m);
  mean_sigma /= static_cast<double>(r.points.size());
  EXPECT_LT(mean_sigma, 1.0);
  // The heading offset undoes the drift: -0.08 deg/s x the walk's duration.
  const double t_end = w.truth.t_s.back();
  EXPECT_NEAR(r.summary.final_heading_offset_deg, -kDriftDps * t_end, 5.0);
  EXPECT_NEAR(r.summary.final_step_scale, 1.0 / (1.0 + kScaleErr), 0.03);
  EXPECT_TRUE(r.summary.success);
  EXPECT_GT(r.summary.updates_fused, 400);  // ~230 m of DR travel / 0.5 m
  EXPECT_EQ(r.updates.size(), static_cast<std::size_t>(r.summary.updates));
}

TEST(MapMatcherTest, CausalFilterAlsoBoundsTheDrift) {
  const World w = MakeWorld(false, kDriftDps, kScaleErr);
  MapMatcherOptions o;
  o.smoothing_lag_m = 0.0;
  const MapMatchResult r = MatchToMap(w.log, w.dr, MakeMap(false), NavOptions(), o);
  const Errors mm = Evaluate(r.points, w.truth);
  constexpr double kMeanTol_m = 0.8;  // no look-ahead: worse than the smoother (0.3 m seen)
  EXPECT_LT(mm.mean_m, kMeanTol_m);
}

TEST(MapMatcherTest, FlatMapLeavesTheDeadReckoningAlone) {
  // No information in the map: the cloud only diffuses, its mean stays on
  // the DR (the heading spread shortens the mean path by ~(1 - sigma^2/2)).
  const World w = MakeWorld(true, kDriftDps, kScaleErr);
  const MapMatchResult r = MatchToMap(w.log, w.dr, MakeMap(true), NavOptions());
  const Errors dr = Evaluate(w.dr.points, w.truth), mm = Evaluate(r.points, w.truth);
  constexpr double kWorseTol_m = 1.0;
  EXPECT_LT(mm.mean_m, dr.mean_m + kWorseTol_m);
  EXPECT_LT(mm.final_m, dr.final_m + 2.0 * kWorseTol_m);
  constexpr double kMaxMeanShift_m = 1.5;  // how far the output may wander from the DR
  EXPECT_LT(r.summary.mean_correction_m, kMaxMeanShift_m);
}

TEST(MapMatcherTest, SameSeedSameResultOtherSeedSimilar) {
  const World w = MakeWorld(false, kDriftDps, kScaleErr);
  const SiteMap map = MakeMap(false);
  MapMatcherOptions o;
  o.particles = 500;
  const MapMatchResult a = MatchToMap(w.log, w.dr, map, NavOptions(), o);
  const MapMatchResult b = MatchToMap(w.log, w.dr, map, NavOptions(), o);
  ASSERT_EQ(a.points.size(), b.points.size());
  for (std::size_t k = 0; k < a.points.size(); ++k) {
    ASSERT_EQ(a.points[k].east_m, b.points[k].east_m) << k;
    ASSERT_EQ(a.points[k].north_m, b.points[k].north_m) << k;
  }
  o.seed = 2;
  const MapMatchResult c = MatchToMap(w.log, w.dr, map, NavOptions(), o);
  double max_diff = 0.0;
  for (std::size_t k = 0; k < a.points.size(); ++k)
    max_diff = std::max(max_diff, std::hypot(a.points[k].east_m - c.points[k].east_m,
                                             a.points[k].north_m - c.points[k].north_m));
  EXPECT_GT(max_diff, 0.0);  // the seed is used
  EXPECT_LT(Evaluate(c.points, w.truth).mean_m, 1.5);
}

TEST(MapMatcherTest, RecoversFromAPoorStart) {
  // The DR starts 3 m off; the matcher is told the start is uncertain.
  const World w = MakeWorld(false, kDriftDps, kScaleErr, Eigen::Vector2d(2.4, -1.8));
  MapMatcherOptions o;
  o.init_sigma_pos_m = 3.0;
  o.particles = 3000;
  const MapMatchResult r = MatchToMap(w.log, w.dr, MakeMap(false), NavOptions(), o);
  const Errors mm = Evaluate(r.points, w.truth);
  constexpr double kSecondHalfTol_m = 0.4;  // as from a good start (0.1 m seen)
  EXPECT_LT(mm.mean_second_half_m, kSecondHalfTol_m);
  EXPECT_LT(mm.final_m, 0.8);
}

TEST(MapMatcherTest, MagnetometerDisturbancesDoNotCollapseTheCloud) {
  World w = MakeWorld(false, kDriftDps, kScaleErr);
  // Bursts of 2 s every 20 s with 25 uT offsets: 10 % of the walk disturbed.
  std::mt19937 rng(3);
  std::normal_distribution<double> g(0.0, 1.0);
  for (double t0 = 10.0; t0 < w.log.mag_uT.back().t_s; t0 += 20.0) {
    const Eigen::Vector3d off = 25.0 * Eigen::Vector3d(g(rng), g(rng), g(rng)).normalized();
    for (Vec3Sample& m : w.log.mag_uT)
      if (m.t_s >= t0 && m.t_s < t0 + 2.0) m.v += off;
  }
  const MapMatchResult r = MatchToMap(w.log, w.dr, MakeMap(false), NavOptions());
  const Errors mm = Evaluate(r.points, w.truth);
  constexpr double kMeanTol_m = 0.6;  // 0.15 m seen
  EXPECT_LT(mm.mean_m, kMeanTol_m);
  EXPECT_LT(mm.max_m, 2.0);
}

TEST(MapMatcherTest, DeviceOffsetIsLearnt) {
  // The device reads 5 % more than the map holds (a scale error): offsets
  // of the magnitude and of the vertical, which the bias filters take.
  World w = MakeWorld(false, kDriftDps, kScaleErr);
  for (Vec3Sample& m : w.log.mag_uT) m.v *= 1.05;
  const MapMatchResult r = MatchToMap(w.log, w.dr, MakeMap(false), NavOptions());
  const Errors mm = Evaluate(r.points, w.truth);
  EXPECT_LT(mm.mean_m, 0.6);  // 0.15 m seen
  // 5 % of |F| ~ 48 uT and of F_U ~ -43 uT.
  EXPECT_NEAR(r.summary.magnitude_bias_uT, 0.05 * 48.0, 0.8);
  EXPECT_NEAR(r.summary.up_bias_uT, -0.05 * 43.0, 0.8);
}

TEST(MapMatcherTest, OutsideTheMapTheDrIsKept) {
  // The map's grid lies 200 m east of the walk: every particle is off it,
  // no update is fused, and the output is the DR (plus the cloud's spread).
  const World w = MakeWorld(false, kDriftDps, kScaleErr);
  SiteMap map = MakeMap(false);
  map.floors[0].grid.origin_east_m += 200.0;
  const MapMatchResult r = MatchToMap(w.log, w.dr, map, NavOptions());
  EXPECT_FALSE(r.summary.success);
  EXPECT_EQ(r.summary.updates_fused, 0);
  EXPECT_LT(r.summary.mean_correction_m, 1.5);
}

// A DR that moves only at the truth's steps (as the navigator's does), each
// step's point where the truth is; the steps where `nonforward(e, n)` holds
// at the truth are classed backward, and with `reverse` their displacement
// is turned around (the walker went forward, the DR took the steps as
// backward: a wrong class), else kept (as a right class would).
template <class Pred>
NavResult StepwiseDr(const test::WalkTruth& truth, Pred nonforward, bool reverse) {
  NavResult r;
  r.summary.origin_lat_deg = 46.5191;
  r.summary.origin_lon_deg = 6.5668;
  TrajectoryPoint first;
  first.east_m = truth.east_m[0];
  first.north_m = truth.north_m[0];
  first.heading_rad = truth.heading_rad[0];
  first.sigma_east_m = first.sigma_north_m = 0.5;
  r.points.push_back(first);
  std::size_t prev = 0;
  for (double ts : truth.step_t_s) {
    const std::size_t i = std::min(truth.t_s.size() - 1, static_cast<std::size_t>(std::lround(ts * 100.0)));
    if (i <= prev) continue;
    const Eigen::Vector2d d(truth.east_m[i] - truth.east_m[prev], truth.north_m[i] - truth.north_m[prev]);
    const bool nf = nonforward(truth.east_m[i], truth.north_m[i]);
    TrajectoryPoint pt = r.points.back();
    pt.t_s = truth.t_s[i];
    pt.east_m += nf && reverse ? -d.x() : d.x();
    pt.north_m += nf && reverse ? -d.y() : d.y();
    pt.heading_rad = truth.heading_rad[i];
    pt.step = true;
    pt.step_length_m = 0.72;
    pt.direction = nf ? MotionDirection::kBackward : MotionDirection::kForward;
    r.points.push_back(pt);
    prev = i;
  }
  return r;
}

// Mean distance between two trajectories of the same epochs over the
// epochs where `where(dr point)` holds.
template <class Pred>
double MeanGap(const std::vector<TrajectoryPoint>& a, const std::vector<TrajectoryPoint>& b, Pred where) {
  double sum = 0.0;
  int n = 0;
  for (std::size_t k = 0; k < a.size() && k < b.size(); ++k) {
    if (!where(b[k])) continue;
    sum += std::hypot(a[k].east_m - b[k].east_m, a[k].north_m - b[k].north_m);
    ++n;
  }
  return n > 0 ? sum / n : NAN;
}

TEST(MapMatcherTest, UntestedNonForwardStepsKeepTheDrsClass) {
  // The map covers the loop's west end only (east <= 10 m); the DR is the
  // truth, and every step east of 30 m (the east leg's last 6 m, the north
  // leg at e = 36 and the west leg's first 6 m, 20 m and more beyond the
  // map's edge: no update weighs the cloud there) is classed backward.
  // Drawn there, the non-forward hypotheses (keep 0.8) would pull the
  // cloud's mean inside the DR's steps with nothing to test them;
  // untested, every particle takes the DR's steps and the output stays on
  // the DR until the map is reached again.
  const World w = MakeWorld(false, 0.0, 0.0);
  const NavResult dr = StepwiseDr(w.truth, [](double e, double) { return e >= 30.0; }, false);
  int backward = 0;
  for (const TrajectoryPoint& p : dr.points) backward += p.direction == MotionDirection::kBackward;
  ASSERT_GT(backward, 70);  // ~42 steps a lap
  const SiteMap map = MakeMap(false, 10.0);
  // The off-map stretch: 5 m or more east of the map's edge.
  const auto off_map = [](const TrajectoryPoint& p) { return p.east_m >= 15.0; };
  const MapMatchResult now = MatchToMap(w.log, dr, map, NavOptions());
  MapMatcherOptions everywhere;
  everywhere.nonforward_max_unweighed_m = std::numeric_limits<double>::infinity();
  const MapMatchResult before = MatchToMap(w.log, dr, map, NavOptions(), everywhere);
  ASSERT_TRUE(now.summary.success);
  ASSERT_EQ(now.points.size(), dr.points.size());
  const double e_now = MeanGap(now.points, dr.points, off_map);
  const double e_before = MeanGap(before.points, dr.points, off_map);
  std::printf("off the map: %.2f m from the DR, %.2f m with the hypotheses everywhere\n", e_now, e_before);
  // The DR is the truth: the output off the map is the DR up to the
  // cloud's diffusion and what the map taught it before (0.46 m seen).
  EXPECT_LT(e_now, 0.6) << "hypotheses everywhere: " << e_before;
  // Drawn everywhere, the backward stretches' mean falls short of the DR's
  // and stays behind until the map is reached again (1.30 m seen).
  EXPECT_GT(e_before, 2.0 * e_now);
}

TEST(MapMatcherTest, OnTheMapAWrongStepClassIsUndone) {
  // The other side of the rule above: on the map the hypotheses are drawn.
  // The walker goes forward all the way; the DR takes 7 m of each lap's
  // first leg (east 15-22 m, on the map) as backward steps: 14 m behind the
  // walker after the first lap's, 28 m after the second's. The particles
  // that turned those steps around follow the truth, and the map keeps
  // them; drawn nowhere (0), the cloud follows the DR, cannot cross the
  // 14 m, and the matcher falls back to the DR (19.2 m seen, 0.07 m drawn).
  const World w = MakeWorld(false, 0.0, 0.0);
  const NavResult dr = StepwiseDr(
      w.truth, [](double e, double n) { return n < 1.0 && e >= 15.0 && e < 22.0; }, true);
  const MapMatchResult drawn = MatchToMap(w.log, dr, MakeMap(false), NavOptions());
  MapMatcherOptions o;
  o.nonforward_max_unweighed_m = 0.0;
  const MapMatchResult never = MatchToMap(w.log, dr, MakeMap(false), NavOptions(), o);
  const Errors e_drawn = Evaluate(drawn.points, w.truth), e_never = Evaluate(never.points, w.truth);
  const Errors e_dr = Evaluate(dr.points, w.truth);
  EXPECT_GT(e_dr.mean_m, 8.0);
  std::printf("wrong class on the map: DR %.2f m, drawn %.2f m, never drawn %.2f m\n", e_dr.mean_m, e_drawn.mean_m, e_never.mean_m);
  EXPECT_LT(e_drawn.mean_m, 1.0) << "never drawn: " << e_never.mean_m;
  EXPECT_GT(e_never.mean_m, 3.0 * e_drawn.mean_m);
}

TEST(MapMatcherTest, GnssAnchoredDrHoldsTheCloud) {
  // A flat map (no information) and random walks far larger than the
  // defaults: on its own the cloud spreads over metres and its mean wanders
  // off the DR; where the DR is anchored by GNSS (gnss_mode, 0.5 m) its
  // position weighs the particles and the output stays on it.
  const World w = MakeWorld(true, 0.0, 0.0);
  NavResult anchored = w.dr;
  for (TrajectoryPoint& p : anchored.points) p.gnss_mode = true;
  MapMatcherOptions o;
  o.heading_rw_rad_per_sqrt_m = 0.05;   // 0.7 rad after the 216 m walk
  o.step_scale_rw_per_sqrt_m = 0.02;
  const auto mean_sigma = [](const MapMatchResult& r) {
    double s = 0.0;
    for (const auto& p : r.points) s += std::hypot(p.sigma_east_m, p.sigma_north_m);
    return s / static_cast<double>(r.points.size());
  };
  const MapMatchResult held = MatchToMap(w.log, anchored, MakeMap(true), NavOptions(), o);
  o.use_dr_fixes = false;
  const MapMatchResult free = MatchToMap(w.log, anchored, MakeMap(true), NavOptions(), o);
  constexpr double kHeldSigma_m = 1.0;   // the anchor's 0.5 m per axis (0.7 m seen)
  constexpr double kFreeSigma_m = 3.0;   // tens of metres by the end
  EXPECT_LT(mean_sigma(held), kHeldSigma_m);
  EXPECT_GT(mean_sigma(free), kFreeSigma_m);
  constexpr double kHeldMeanTol_m = 0.5;  // the DR is the truth here
  EXPECT_LT(Evaluate(held.points, w.truth).mean_m, kHeldMeanTol_m);
  EXPECT_GT(held.summary.updates_anchored, 400);
  EXPECT_EQ(free.summary.updates_anchored, 0);
}

TEST(MapMatcherTest, MapSigmaScaleCalibratesAnOverstatedMap) {
  // The map is good to 0.3 uT but its sigma layers claim 3 uT: the
  // likelihood is flatter than it should be. map_sigma_scale = 0.1 restores
  // the calibration, and the match is as good as with honest layers.
  const World w = MakeWorld(false, kDriftDps, kScaleErr);
  const SiteMap map = MapClaimingSigma(3.0);
  MapMatcherOptions o;
  o.map_sigma_scale = 0.1;
  const Errors scaled = Evaluate(MatchToMap(w.log, w.dr, map, NavOptions(), o).points, w.truth);
  const Errors honest = Evaluate(MatchToMap(w.log, w.dr, MakeMap(false), NavOptions()).points, w.truth);
  constexpr double kSameTol_m = 0.05;  // same likelihood, same seed: the same run up to rounding
  EXPECT_NEAR(scaled.mean_m, honest.mean_m, kSameTol_m);
  o.map_sigma_scale = 0.0;
  EXPECT_FALSE(o.Validate().empty());
}

TEST(MapMatcherTest, AdaptiveMapSigmaTightensAnOverstatedMap) {
  // The map is good to 0.3 uT but its sigma layers claim 3 uT, as the
  // solver's posterior can (campus bench: 2.87 claimed, 0.95 real). The
  // innovations say so: the estimated variance scale goes to its floor
  // (the maximum likelihood scale is ~0.01, below min_map_variance_scale),
  // and the match is better than with the stated sigma.
  const World w = MakeWorld(false, kDriftDps, kScaleErr);
  const SiteMap map = MapClaimingSigma(3.0);
  MapMatcherOptions o;
  // The causal filter: the weighting itself, which the smoother's 30 m of
  // look-ahead would largely mend in both runs (0.075 / 0.082 m).
  o.smoothing_lag_m = 0.0;
  const MapMatchResult adapted = MatchToMap(w.log, w.dr, map, NavOptions(), o);
  constexpr double kScaleTol = 1e-9;  // the grid's end point
  EXPECT_NEAR(adapted.summary.map_variance_scale, o.min_map_variance_scale, kScaleTol);
  o.adapt_map_sigma = false;
  const MapMatchResult stated = MatchToMap(w.log, w.dr, map, NavOptions(), o);
  EXPECT_EQ(stated.summary.map_variance_scale, 1.0);
  const Errors e_adapted = Evaluate(adapted.points, w.truth), e_stated = Evaluate(stated.points, w.truth);
  constexpr double kMinGain = 1.2;  // mean error, stated sigma over adapted
  EXPECT_GT(e_stated.mean_m, kMinGain * e_adapted.mean_m)
      << "adapted " << e_adapted.mean_m << " m, stated " << e_stated.mean_m << " m";
  // The fall-back judges the map at its stated sigma: the same statistic
  // with and without the adaptation up to the cloud's different history.
  EXPECT_FALSE(adapted.summary.fell_back);
}

TEST(MapMatcherTest, AdaptiveMapSigmaNeverLoosensTheMap) {
  // The map's noise is 3 uT but its layers claim 0.3 uT: the scale is
  // capped at 1 (only the stated sigma's overstatement is corrected; an
  // understated map is the fall-back's business, judged at scale 1).
  const World w = MakeWorld(false, kDriftDps, kScaleErr);
  SiteMap map = MakeMap(false);
  std::mt19937 rng(7);
  std::normal_distribution<double> noise(0.0, 3.0);
  for (const char* name : {layer::kFieldEast, layer::kFieldNorth, layer::kFieldUp})
    for (double& v : map.floors[0].FindLayer(name)->values) v += noise(rng);
  const MapMatchResult r = MatchToMap(w.log, w.dr, map, NavOptions());
  EXPECT_EQ(r.summary.map_variance_scale, 1.0);
  EXPECT_GT(r.summary.median_nis, 1.0);  // the understated map shows as inconsistent
}

TEST(MapMatcherTest, PositionNoiseFollowsTheNavigatorStepNoise) {
  // Without information from the map (equal weights, no resampling) and with
  // the heading offsets, step scales and start spread held at zero, the
  // cloud's spread is the position noise alone: its variance must be the
  // navigator's step noise summed over the DR's steps (PropagateStep:
  // (f L)^2 along each step, (L sigma_a)^2 across), a Monte Carlo check of
  // the motion model; a DR with 3x the step noise gets a 3x wider cloud.
  const World w = MakeWorld(true, 0.0, 0.0);
  MapMatcherOptions o;
  o.init_sigma_pos_m = 0.0;
  o.init_sigma_heading_rad = 0.0;
  o.init_sigma_step_scale = 0.0;
  o.heading_rw_rad_per_sqrt_m = 0.0;  // the test's DR states no heading sigma: the random walk
  o.step_scale_rw_per_sqrt_m = 0.0;
  o.smoothing_lag_m = 0.0;
  // The map's node noise would still reorder the particles a little: a
  // measurement sigma of 1 mT makes the weights equal to 1e-7.
  o.meas_sigma_magnitude_uT = o.meas_sigma_up_uT = 1000.0;
  NavigatorOptions nav = NavOptions();
  nav.noise.step_length_sigma_frac = 0.15;
  nav.noise.step_azimuth_sigma_rad = 0.05;
  const MapMatchResult r = MatchToMap(w.log, w.dr, MakeMap(true), nav, o);
  ASSERT_FALSE(r.updates.empty());
  // The expected trace up to the last update: sum over the steps before it.
  const double t_last = r.updates.back().t_s;
  double trace_m2 = 0.0;
  std::size_t last = 0;
  for (std::size_t k = 1; k < w.dr.points.size() && w.dr.points[k].t_s <= t_last; ++k) {
    if (!w.dr.points[k].step) continue;
    const double L = std::hypot(w.dr.points[k].east_m - w.dr.points[last].east_m,
                                w.dr.points[k].north_m - w.dr.points[last].north_m);
    last = k;
    trace_m2 += L * L * (0.15 * 0.15 + 0.05 * 0.05);
  }
  EXPECT_EQ(r.summary.resamples, 0);
  // 5000 particles: the sample variance is good to ~2 % (sqrt(2 / N) per
  // axis); 5 % on the sigma.
  constexpr double kSigmaRelTol = 0.05;
  const double expected_m = std::sqrt(trace_m2);
  EXPECT_NEAR(r.updates.back().sigma_pos_m, expected_m, kSigmaRelTol * expected_m);
  nav.noise.step_length_sigma_frac = 0.05;
  nav.noise.step_azimuth_sigma_rad = 0.05 / 3.0;
  const MapMatchResult quiet = MatchToMap(w.log, w.dr, MakeMap(true), nav, o);
  EXPECT_NEAR(quiet.updates.back().sigma_pos_m, expected_m / 3.0, kSigmaRelTol * expected_m / 3.0);
  // Off: the fixed random walk, whatever the navigator's noise.
  o.pos_noise_from_dr_steps = false;
  const MapMatchResult fixed = MatchToMap(w.log, w.dr, MakeMap(true), nav, o);
  double travel_m = 0.0;
  for (std::size_t k = 1; k < w.dr.points.size() && w.dr.points[k].t_s <= t_last; ++k)
    travel_m += std::hypot(w.dr.points[k].east_m - w.dr.points[k - 1].east_m,
                           w.dr.points[k].north_m - w.dr.points[k - 1].north_m);
  const double fixed_m = o.pos_noise_m_per_sqrt_m * std::sqrt(2.0 * travel_m);
  EXPECT_NEAR(fixed.updates.back().sigma_pos_m, fixed_m, kSigmaRelTol * fixed_m);
}

TEST(MapMatcherTest, HeadingOffsetsFollowTheDrHeadingSigma) {
  // A good DR (no heading drift) that states a heading sigma of 0.02 rad,
  // over a flat map (no information): the offsets' prior is the DR's sigma
  // at every epoch, so the output's heading sigma stays at it over the
  // 216 m walk; the random walk (a DR without a heading sigma, the old
  // model) lets it grow to ~q sqrt(216 m) = 0.15 rad.
  const World w = MakeWorld(true, 0.0, 0.0);
  NavResult dr = w.dr;
  constexpr double kDrSigma_rad = 0.02;
  for (TrajectoryPoint& p : dr.points) p.sigma_heading_rad = kDrSigma_rad;
  const MapMatchResult follow = MatchToMap(w.log, dr, MakeMap(true), NavOptions());
  MapMatcherOptions o;
  o.follow_dr_heading_sigma = false;
  const MapMatchResult walk = MatchToMap(w.log, dr, MakeMap(true), NavOptions(), o);
  double max_follow = 0.0, max_walk = 0.0, max_offset = 0.0;
  // From the first update on (the start has init_sigma_heading_rad).
  for (std::size_t k = 10; k < dr.points.size(); ++k) {
    max_follow = std::max(max_follow, follow.points[k].sigma_heading_rad);
    max_walk = std::max(max_walk, walk.points[k].sigma_heading_rad);
    max_offset = std::max(max_offset, std::abs(WrapPi(follow.points[k].heading_rad - dr.points[k].heading_rad)));
  }
  // The spread: the DR's sigma up to the Monte-Carlo error of 5000 draws
  // (1 %) and the weights' unevenness after resampling.
  constexpr double kSpreadTol_rad = 1.2 * kDrSigma_rad;
  EXPECT_LT(max_follow, kSpreadTol_rad);
  EXPECT_GT(max_walk, 4.0 * kDrSigma_rad);
  // The mean offset stays near 0 (the DR is the truth here): a few tenths
  // of the DR's sigma.
  constexpr double kMeanOffsetTol_rad = 0.01;
  EXPECT_LT(max_offset, kMeanOffsetTol_rad);
  // The position error (the DR is the truth) comes from the position noise
  // and the map's node noise reordering the particles, the same in both
  // runs: following the DR's heading sigma must not cost more than the
  // run-to-run scatter of that (0.27 m seen; a few centimetres between
  // seeds).
  constexpr double kSameErrorTol_m = 0.05;
  EXPECT_LT(Evaluate(follow.points, w.truth).mean_m, Evaluate(walk.points, w.truth).mean_m + kSameErrorTol_m);
}

TEST(MapMatcherTest, AMapThatDoesNotExplainTheWalkFallsBackToTheDr) {
  // The map's anomalies have the wrong sign (no shift of the cloud can
  // explain the measurements): the median normalised innovation is far
  // above 1 and the matcher returns the DR unchanged. The true map passes.
  const World w = MakeWorld(false, kDriftDps, kScaleErr);
  SiteMap wrong = MakeMap(false);
  FloorMap& f = wrong.floors[0];
  const char* names[3] = {layer::kFieldEast, layer::kFieldNorth, layer::kFieldUp};
  for (int c = 0; c < 3; ++c)
    for (double& v : f.FindLayer(names[c])->values) v = 2.0 * kEarth_uT[c] - v;
  const MapMatchResult r = MatchToMap(w.log, w.dr, wrong, NavOptions());
  EXPECT_TRUE(r.summary.fell_back) << r.summary.message;
  EXPECT_FALSE(r.summary.success);
  EXPECT_GT(r.summary.median_nis, MapMatcherOptions{}.max_median_nis);
  // The summary describes the output, the DR: no corrections.
  EXPECT_EQ(r.summary.final_step_scale, 1.0);
  EXPECT_EQ(r.summary.final_heading_offset_deg, 0.0);
  ASSERT_EQ(r.points.size(), w.dr.points.size());
  for (std::size_t k = 0; k < r.points.size(); ++k) {
    ASSERT_EQ(r.points[k].east_m, w.dr.points[k].east_m) << k;
    ASSERT_EQ(r.points[k].north_m, w.dr.points[k].north_m) << k;
  }
  const MapMatchResult good = MatchToMap(w.log, w.dr, MakeMap(false), NavOptions());
  EXPECT_FALSE(good.summary.fell_back) << good.summary.message;
  constexpr double kConsistentNis = 2.0;  // 0.69 for a consistent filter; the map's sigma is honest here
  EXPECT_LT(good.summary.median_nis, kConsistentNis);
}

// The varied map (MakeMap(false)) plus a smooth error field: 30 broad
// Gaussian bumps (4-8 m wide) of up to +-2 uT per component, ~1 uT RMS,
// correlated over metres as a solved map's error is where the survey was
// thin; its sigma layers claim `sigma_uT`.
SiteMap MapWithSmoothError(double sigma_uT) {
  SiteMap map = MapClaimingSigma(sigma_uT);
  FloorMap& f = map.floors[0];
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> ue(-8.0, 48.0), un(-8.0, 28.0), ua(-2.0, 2.0), us(4.0, 8.0);
  const char* names[3] = {layer::kFieldEast, layer::kFieldNorth, layer::kFieldUp};
  for (int b = 0; b < 30; ++b) {
    const Eigen::Vector2d c(ue(rng), un(rng));
    const Eigen::Vector3d a(ua(rng), ua(rng), ua(rng));
    const double w = us(rng);
    for (std::size_t k = 0; k < f.grid.NodeCount(); ++k) {
      const double g = std::exp(-0.5 * (f.grid.NodePosition(k) - c).squaredNorm() / (w * w));
      for (int r = 0; r < 3; ++r) f.FindLayer(names[r])->values[k] += a[r] * g;
    }
  }
  return map;
}

TEST(MapMatcherTest, ASmoothMapErrorIsSharedAlongTheTravel) {
  // The map is off by a smooth ~1 uT field and claims 3 uT, as a solved
  // map does where the survey was thin (campus bench's B floor: 4.5 uT
  // claimed, 0.6 uT real, errors correlated over metres). With the error
  // drawn afresh at every update (D = 0) each update charges the map's
  // uncertainty again and the cloud follows the error's pattern; shared
  // along the travel (the default D) the pattern is learnt by the per-
  // particle error state and the field's own variation places the cloud.
  const World w = MakeWorld(false, kDriftDps, kScaleErr);
  const SiteMap map = MapWithSmoothError(3.0);
  MapMatcherOptions o;
  ASSERT_GT(o.map_error_correlation_m, 0.0);
  const MapMatchResult shared = MatchToMap(w.log, w.dr, map, NavOptions(), o);
  o.map_error_correlation_m = 0.0;
  const MapMatchResult fresh = MatchToMap(w.log, w.dr, map, NavOptions(), o);
  const Errors e_shared = Evaluate(shared.points, w.truth), e_fresh = Evaluate(fresh.points, w.truth);
  RecordProperty("mean_shared_mm", static_cast<int>(1000.0 * e_shared.mean_m));
  RecordProperty("mean_fresh_mm", static_cast<int>(1000.0 * e_fresh.mean_m));
  constexpr double kSharedTol_m = 0.8;  // the smooth error's pull, learnt (0.22 m seen)
  constexpr double kMinGain = 2.0;      // mean error, fresh over shared (1.62 m seen: 7x)
  EXPECT_LT(e_shared.mean_m, kSharedTol_m) << "shared " << e_shared.mean_m << " m, fresh " << e_fresh.mean_m << " m";
  EXPECT_GT(e_fresh.mean_m, kMinGain * e_shared.mean_m)
      << "shared " << e_shared.mean_m << " m, fresh " << e_fresh.mean_m << " m";
  EXPECT_FALSE(shared.summary.fell_back);
}

TEST(MapMatcherTest, TheSecondPassWeighsTheStartWithTheEstimatedScale) {
  // A start 3 m off, known to be uncertain, on a map that claims 10 uT for
  // its 0.3 uT: one pass weighs its first adapt_map_sigma_min_updates
  // measurements (10 m) with the stated sigma (c = 1), just where the cloud
  // must converge; the second pass weighs them with the first pass's
  // estimate (the floor, 0.2: 4.5 uT).
  const World w = MakeWorld(false, kDriftDps, kScaleErr, Eigen::Vector2d(2.4, -1.8));
  const SiteMap map = MapClaimingSigma(10.0);
  MapMatcherOptions o;
  o.init_sigma_pos_m = 3.0;
  // The causal filter: the early epochs as weighed, without the smoother's
  // look-ahead (which mends them in both runs: 0.16 / 0.21 m).
  o.smoothing_lag_m = 0.0;
  ASSERT_TRUE(o.rerun_with_map_variance_scale);
  const MapMatchResult two = MatchToMap(w.log, w.dr, map, NavOptions(), o);
  o.rerun_with_map_variance_scale = false;
  const MapMatchResult one = MatchToMap(w.log, w.dr, map, NavOptions(), o);
  // The mean error over the first 10 s (about 25 updates).
  const auto early_mean_m = [&](const MapMatchResult& r) {
    double sum = 0.0;
    int n = 0;
    for (const TrajectoryPoint& p : r.points) {
      if (p.t_s > 10.0) break;
      const std::size_t i = static_cast<std::size_t>(std::lround(p.t_s * 100.0));
      if (i >= w.truth.east_m.size()) break;
      sum += std::hypot(p.east_m - w.truth.east_m[i], p.north_m - w.truth.north_m[i]);
      ++n;
    }
    return n > 0 ? sum / n : NAN;
  };
  const double e_two = early_mean_m(two), e_one = early_mean_m(one);
  RecordProperty("early_mean_two_passes_mm", static_cast<int>(1000.0 * e_two));
  RecordProperty("early_mean_one_pass_mm", static_cast<int>(1000.0 * e_one));
  constexpr double kMinEarlyGain = 1.3;  // first 10 s, one pass over two (2.22 / 1.28 m seen)
  EXPECT_GT(e_one, kMinEarlyGain * e_two) << "two passes " << e_two << " m, one " << e_one << " m";
  // Both report the first pass's estimate (the floor here: 0.3 of 10 uT).
  EXPECT_EQ(two.summary.map_variance_scale, one.summary.map_variance_scale);
  EXPECT_LT(two.summary.map_variance_scale, 1.0);
}

TEST(MapMatcherTest, NewOptionsAreValidated) {
  MapMatcherOptions o;
  EXPECT_TRUE(o.Validate().empty()) << o.Validate();
  o.heading_offset_correlation_m = 0.0;
  EXPECT_FALSE(o.Validate().empty());
  o = MapMatcherOptions{};
  o.min_heading_offset_sigma_rad = 0.2;  // above the max
  EXPECT_FALSE(o.Validate().empty());
  o = MapMatcherOptions{};
  o.min_map_variance_scale = 0.0;
  EXPECT_FALSE(o.Validate().empty());
  o.min_map_variance_scale = 1.5;  // the scale only tightens the map
  EXPECT_FALSE(o.Validate().empty());
  o = MapMatcherOptions{};
  o.adapt_map_sigma_min_updates = 0;
  EXPECT_FALSE(o.Validate().empty());
  o = MapMatcherOptions{};
  o.stairs_min_rise_m = 0.0;
  EXPECT_FALSE(o.Validate().empty());
  o = MapMatcherOptions{};
  o.max_median_nis = 0.0;
  EXPECT_FALSE(o.Validate().empty());
  o = MapMatcherOptions{};
  o.map_error_correlation_m = -1.0;
  EXPECT_FALSE(o.Validate().empty());
  o.map_error_correlation_m = 0.0;  // independent map errors: the earlier model
  EXPECT_TRUE(o.Validate().empty());
  o.map_error_correlation_m = std::numeric_limits<double>::infinity();
  EXPECT_FALSE(o.Validate().empty());
  o = MapMatcherOptions{};
  o.max_update_nis = std::numeric_limits<double>::infinity();  // off
  EXPECT_TRUE(o.Validate().empty());
  o = MapMatcherOptions{};
  o.nonforward_max_unweighed_m = -1.0;
  EXPECT_FALSE(o.Validate().empty());
  o.nonforward_max_unweighed_m = NAN;
  EXPECT_FALSE(o.Validate().empty());
  o.nonforward_max_unweighed_m = std::numeric_limits<double>::infinity();  // everywhere
  EXPECT_TRUE(o.Validate().empty());
}

TEST(MapMatcherTest, BadInputsAreInputErrors) {
  const World w = MakeWorld(false, kDriftDps, kScaleErr);
  const SiteMap map = MakeMap(false);
  const NavigatorOptions nav = NavOptions();
  // No magnetometer.
  SensorLog no_mag = w.log;
  no_mag.mag_uT.clear();
  EXPECT_THROW(MatchToMap(no_mag, w.dr, map, nav), InputError);
  // An empty log.
  EXPECT_THROW(MatchToMap(SensorLog{}, w.dr, map, nav), InputError);
  // No epochs, or epochs without a step.
  EXPECT_THROW(MatchToMap(w.log, NavResult{}, map, nav), InputError);
  NavResult standing = w.dr;
  for (auto& p : standing.points) p.step = false;
  try {
    MatchToMap(w.log, standing, map, nav);
    ADD_FAILURE() << "no steps accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("no steps"), std::string::npos) << e.what();
  }
  // A map without field layers.
  SiteMap empty_map = map;
  empty_map.floors[0].layers.clear();
  EXPECT_THROW(MatchToMap(w.log, w.dr, empty_map, nav), InputError);
  EXPECT_THROW(MatchToMap(w.log, w.dr, SiteMap{}, nav), InputError);
  // Invalid options.
  MapMatcherOptions o;
  o.particles = 0;
  EXPECT_THROW(MatchToMap(w.log, w.dr, map, nav, o), InputError);
  o = MapMatcherOptions{};
  o.outlier_probability = 1.0;
  EXPECT_THROW(MatchToMap(w.log, w.dr, map, nav, o), InputError);
  o = MapMatcherOptions{};
  o.update_distance_m = 0.0;
  EXPECT_FALSE(o.Validate().empty());
  o = MapMatcherOptions{};
  o.min_fix_sigma_m = 0.0;
  EXPECT_THROW(MatchToMap(w.log, w.dr, map, nav, o), InputError);
  // Non-finite samples or epochs (a NaN time would stall the merge of the
  // streams, a NaN value poison every window after it): named, not matched.
  const auto refused = [&](const SensorLog& log, const NavResult& dr, const char* field) {
    try {
      MatchToMap(log, dr, map, nav);
      ADD_FAILURE() << field << ": accepted";
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find(field), std::string::npos) << e.what();
    }
  };
  SensorLog bad = w.log;
  bad.acc_mps2[100].t_s = NAN;
  refused(bad, w.dr, "acc");
  bad = w.log;
  bad.gyro_radps[70].v.z() = std::numeric_limits<double>::infinity();
  refused(bad, w.dr, "gyro");
  bad = w.log;
  bad.mag_uT[50].t_s = NAN;
  refused(bad, w.dr, "mag");
  NavResult bad_dr = w.dr;
  bad_dr.points[10].north_m = NAN;
  refused(w.log, bad_dr, "trajectory");
  bad_dr = w.dr;
  bad_dr.points[10].gnss_mode = true;
  bad_dr.points[10].sigma_east_m = NAN;
  refused(w.log, bad_dr, "trajectory");
}

}  // namespace
}  // namespace magmap
