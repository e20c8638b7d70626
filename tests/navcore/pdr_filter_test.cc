// The PDR filter end to end on synthetic walks: gyro bias with GNSS, a
// drifting gyro bias in dead reckoning, pure dead reckoning, compass
// gating on an injected disturbance, the field fit (a residual hard iron,
// its drift, stops that must not teach it), the smoother against the
// filter, and a Monte-Carlo check of the covariance.
#include <cmath>
#include <functional>
#include <numeric>

#include <gtest/gtest.h>

#include "magmap/navcore/errors.h"
#include "magmap/navcore/geomag.h"
#include "magmap/navcore/navigator.h"
#include "navcore/synthetic_walk.h"
#include "test_paths.h"

namespace magmap {
namespace {

const GeomagneticModel& Model() {
  static const GeomagneticModel m =
      GeomagneticModel::LoadCof(test::SourcePath("maps/models/WMM2025.COF"));
  return m;
}

test::WalkConfig BaseConfig() {
  test::WalkConfig c;
  const auto e = Model().Evaluate(c.lat0_deg, c.lon0_deg, 0.0, DecimalYearFromUnix(1780000000.0));
  c.field_enu_uT = e.FieldEnu_uT();
  return c;
}

NavigatorOptions BaseOptions() {
  NavigatorOptions o;
  o.model = &Model();
  o.origin_lat_deg = 46.5191;
  o.origin_lon_deg = 6.5668;
  return o;
}

struct Errors {
  double rms_m = 0, max_m = 0, final_m = 0, heading_rms_deg = 0;
};

Errors Evaluate(const NavResult& r, const test::WalkTruth& truth, double rate_hz,
                double from_t = 0.0) {
  Errors e;
  double s2 = 0, h2 = 0;
  int n = 0, nh = 0;
  for (const auto& p : r.points) {
    if (p.t_s < from_t) continue;
    const std::size_t i = std::min(truth.t_s.size() - 1, static_cast<std::size_t>(std::lround(p.t_s * rate_hz)));
    const double err = std::hypot(p.east_m - truth.east_m[i], p.north_m - truth.north_m[i]);
    s2 += err * err;
    e.max_m = std::max(e.max_m, err);
    ++n;
    if (!std::isfinite(p.heading_rad)) continue;  // before the first azimuth
    const double dh = RadToDeg(WrapPi(p.heading_rad - truth.heading_rad[i]));
    h2 += dh * dh;
    ++nh;
    e.final_m = err;
  }
  e.rms_m = std::sqrt(s2 / std::max(1, n));
  e.heading_rms_deg = std::sqrt(h2 / std::max(1, nh));
  return e;
}

// A square loop of 4 x `side` steps.
std::vector<test::WalkSegment> Square(int side, int loops = 1) {
  std::vector<test::WalkSegment> s;
  for (int l = 0; l < loops; ++l)
    for (double az : {0.0, 90.0, 180.0, 270.0}) s.push_back({az, side});
  return s;
}

// The compass bias's walk over a turn (an uncalibrated magnetometer, whose
// deviation depends on the heading): variance on the bias alone, nothing
// else moves.
TEST(PdrFilterTest, CompassBiasNoiseGrowsTheBiasVarianceAlone) {
  PdrFilter f;
  PdrFilter::Matrix P0 = PdrFilter::Matrix::Identity() * 1e-4;
  P0(PdrEkf::kAzimuth, PdrEkf::kCompassBias) = P0(PdrEkf::kCompassBias, PdrEkf::kAzimuth) = 5e-5;
  f.Initialize(0.0, PdrFilter::Vector::Zero(), P0);
  f.AddCompassBiasNoise(0.04 * kPi / 2);  // 0.2 rad/sqrt(rad) over a right angle
  PdrFilter::Matrix want = P0;
  want(PdrEkf::kCompassBias, PdrEkf::kCompassBias) += 0.04 * kPi / 2;
  EXPECT_LT((f.P() - want).cwiseAbs().maxCoeff(), 1e-15);
  EXPECT_EQ(f.x(), PdrFilter::Vector::Zero());
  f.AddCompassBiasNoise(0.0);  // a straight stretch: nothing
  EXPECT_LT((f.P() - want).cwiseAbs().maxCoeff(), 1e-15);
}

TEST(PdrFilterTest, RecoversGyroBiasWithin400mOfGnssWalking) {
  // The classic design's figure: gyro bias known to < 0.1 deg/s within
  // 400 m of walking with GNSS.
  test::WalkConfig c = BaseConfig();
  c.gyro_bias_dps = 0.4;
  c.gnss_sigma_m = 2.0;
  test::WalkTruth truth;
  const SensorLog log = test::SimulateWalk(Square(139), c, &truth);  // ~400 m
  ASSERT_GT(truth.distance_m, 390.0);
  NavigatorOptions o = BaseOptions();
  o.use_compass = false;  // the bias must come from GNSS alone
  const NavResult r = Navigate(log, o);
  EXPECT_NEAR(r.summary.final_gyro_bias_deg_s, 0.4, 0.1);
  EXPECT_GT(r.summary.gnss_azimuth_fused, 5);
  // The step-length scale learns the walker: 0.72 m steps against 0.75 m of the model.
  EXPECT_NEAR(r.summary.final_step_scale, 0.72 / 0.75, 0.03);
  const Errors e = Evaluate(r, truth, c.rate_hz, 30.0);
  EXPECT_LT(e.rms_m, 2.5);
}

// A multipath episode: for 20 s the fixes jump 20 m north and stay there,
// reporting their usual accuracy. The jump test holds the recovery, so the
// filter dead-reckons through the episode; forcing a fix in after every 5
// rejections (gnss.jump_hold_s 0, the earlier rule) pulls it towards the
// false fixes. The same walk without the episode has no hold, and an
// episode of 60 s is forced in once the 30-s hold is over (a lasting
// offset is the receiver's, or the filter's, to be believed).
TEST(PdrFilterTest, AJumpOfTheFixesIsNotForcedIntoTheFilter) {
  test::WalkConfig c = BaseConfig();
  c.gnss_sigma_m = 2.0;
  test::WalkTruth truth;
  const SensorLog clean = test::SimulateWalk(Square(139), c, &truth);
  const double t0 = 150.0;
  const auto with_episode = [&](double duration_s) {
    SensorLog log = clean;
    for (GnssFix& f : log.gnss)
      if (f.t_s >= t0 && f.t_s < t0 + duration_s) f.lat_deg += 20.0 / 111195.0;
    return log;
  };
  const auto worst_in = [&](const NavResult& r, double from_t, double to_t) {
    double worst = 0.0;
    for (const auto& p : r.points) {
      if (p.t_s < from_t || p.t_s > to_t) continue;
      const std::size_t i = std::min(truth.t_s.size() - 1, static_cast<std::size_t>(std::lround(p.t_s * c.rate_hz)));
      worst = std::max(worst, std::hypot(p.east_m - truth.east_m[i], p.north_m - truth.north_m[i]));
    }
    return worst;
  };
  NavigatorOptions o = BaseOptions();
  const SensorLog episode = with_episode(20.0);
  const NavResult held = Navigate(episode, o);
  const NavResult none = Navigate(clean, o);
  const NavResult long_episode = Navigate(with_episode(60.0), o);
  NavigatorOptions earlier = o;
  earlier.gnss_jump_hold_s = 0.0;
  const NavResult forced = Navigate(episode, earlier);
  EXPECT_EQ(held.summary.gnss_jumps, 1);
  EXPECT_EQ(none.summary.gnss_jumps, 0);
  // The episode's 20 fixes rejected (rejections elsewhere in the walk
  // differ between the runs by one or two).
  EXPECT_GE(held.summary.gnss_rejected - none.summary.gnss_rejected, 16);
  const double e_held = worst_in(held, t0, t0 + 30.0), e_forced = worst_in(forced, t0, t0 + 30.0);
  EXPECT_LT(e_held, 3.0) << e_held;
  EXPECT_GT(e_forced, 2.0 * e_held) << e_forced << " vs " << e_held;
  // A second episode later, the other way (20 m south): a jump of its own,
  // not the end of the first (which the gate took back), so held as well.
  SensorLog two = episode;
  for (GnssFix& f : two.gnss)
    if (f.t_s >= 250.0 && f.t_s < 270.0) f.lat_deg -= 20.0 / 111195.0;
  const NavResult held_two = Navigate(two, o);
  EXPECT_EQ(held_two.summary.gnss_jumps, 2);
  EXPECT_LT(worst_in(held_two, 250.0, 280.0), 3.0);
  // The 60-s episode: held for its first 30 s, then forced in; its end,
  // a jump undoing the first, is followed, not held.
  EXPECT_LT(worst_in(long_episode, t0, t0 + 29.0), 3.0);
  EXPECT_GT(worst_in(long_episode, t0 + 30.0, t0 + 60.0), 6.0);
  // (A hold at the episode's end kept the error at 14 m until t0 + 100 s;
  // followed, the forced recovery brings it under 5 m by then.)
  EXPECT_LT(worst_in(long_episode, t0 + 90.0, t0 + 100.0), 6.0) << worst_in(long_episode, t0 + 60.0, t0 + 70.0);
}

TEST(PdrFilterTest, DeadReckoningAfterGnssCalibration) {
  test::WalkConfig c = BaseConfig();
  c.gyro_bias_dps = 0.2;
  c.gnss_sigma_m = 2.0;
  c.gnss_until_s = 300.0;  // ~300 m of calibration, then no GNSS
  test::WalkTruth truth;
  const SensorLog log = test::SimulateWalk(Square(139, 3), c, &truth);
  NavigatorOptions o = BaseOptions();
  const NavResult r = Navigate(log, o);
  const Errors e = Evaluate(r, truth, c.rate_hz);
  // ~1200 m in all, 900 m of it without GNSS: compass-aided DR in a clean
  // field stays within 1 % of the distance.
  EXPECT_LT(e.final_m, 0.01 * truth.distance_m) << e.final_m;
  EXPECT_LT(e.heading_rms_deg, 3.0);
  EXPECT_NEAR(r.summary.distance_m, truth.distance_m, 0.02 * truth.distance_m);
  EXPECT_GT(r.summary.time_dr_s, 600.0);
}

// A phone's gyro bias drifts as the phone warms: here 0.2 -> 0.5 deg/s over
// ~17 minutes of compass-aided dead reckoning (1.7 sigma of the filter's
// default bias random walk, 1e-4 rad/s/sqrt(s), over that time). The
// default follows it; a walk a fifth as large (2e-5, the former default)
// makes the estimate lag the drift by several times as much.
double MeanBiasLagDegS(const NavResult& r, const std::function<double(double)>& bias_dps,
                       double from_t) {
  double sum = 0.0;
  int n = 0;
  for (const auto& p : r.points) {
    if (p.t_s < from_t) continue;
    sum += std::abs(RadToDeg(p.gyro_bias_radps) - bias_dps(p.t_s));
    ++n;
  }
  return sum / std::max(1, n);
}

TEST(PdrFilterTest, GyroBiasFollowsADriftingBiasInDeadReckoning) {
  test::WalkConfig c = BaseConfig();
  test::WalkTruth truth;
  SensorLog log = test::SimulateWalk(Square(60, 6), c, &truth);
  const double t_end = log.gyro_radps.back().t_s;
  const auto bias_dps = [&](double t) { return 0.2 + 0.3 * t / t_end; };
  // The synthetic unit's z axis is up and the azimuth clockwise, so a
  // bias b of the azimuth rate is -b on gyro z.
  for (auto& g : log.gyro_radps) g.v.z() -= DegToRad(bias_dps(g.t_s));
  NavigatorOptions o = BaseOptions();
  o.start_lat_deg = 46.5191;
  o.start_lon_deg = 6.5668;
  o.start_azimuth_deg = 0.0;
  o.init_sigma_gyro_bias_radps = DegToRad(0.5);
  const double from_t = 0.25 * t_end;  // after the initial convergence
  const double lag_default = MeanBiasLagDegS(Navigate(log, o), bias_dps, from_t);
  o.noise.gyro_bias_rw_rad_s_sqrt_s = 2e-5;
  const double lag_slow = MeanBiasLagDegS(Navigate(log, o), bias_dps, from_t);
  constexpr double kMaxLag_dps = 0.03;  // well under the 0.1 deg/s of the classic design's figure
  EXPECT_LT(lag_default, kMaxLag_dps) << lag_default;
  EXPECT_GT(lag_slow, 2.0 * lag_default) << lag_slow << " vs " << lag_default;
}

TEST(PdrFilterTest, CompassGateRejectsAnInjectedDisturbance) {
  test::WalkConfig c = BaseConfig();
  c.disturb_deg = 35.0;  // a steel structure bends the horizontal field
  c.disturb_from_m = 60.0;
  c.disturb_to_m = 110.0;
  test::WalkTruth truth;
  const SensorLog log = test::SimulateWalk({{0.0, 220}}, c, &truth);
  NavigatorOptions gated = BaseOptions();
  gated.origin_lat_deg = gated.start_lat_deg = 46.5191;
  gated.origin_lon_deg = gated.start_lon_deg = 6.5668;
  gated.start_azimuth_deg = 0.0;
  const NavResult rg = Navigate(log, gated);
  // The same run with every gate open.
  NavigatorOptions open = gated;
  open.compass_gate.magnitude_tol_frac = 10.0;
  open.compass_gate.inclination_tol_rad = 10.0;
  open.compass_gate.spread_max_rad = 10.0;
  open.compass_gate.change_max_rad = 10.0;
  open.compass_gate_chi2 = 1e9;
  const NavResult ro = Navigate(log, open);
  double max_g = 0, max_o = 0;
  for (const auto* r : {&rg, &ro}) {
    double& m = r == &rg ? max_g : max_o;
    for (const auto& p : r->points) {
      const std::size_t i = static_cast<std::size_t>(std::lround(p.t_s * c.rate_hz));
      if (i >= truth.t_s.size()) continue;
      m = std::max(m, std::abs(RadToDeg(WrapPi(p.heading_rad - truth.heading_rad[i]))));
    }
  }
  EXPECT_LT(max_g, 5.0);   // the gyro carried the heading through the disturbance
  EXPECT_GT(max_o, 15.0);  // an ungated compass follows the bent field
  EXPECT_GT(rg.summary.compass_rejected, 10);
  // Outside the disturbance the compass is used again.
  EXPECT_GT(rg.summary.compass_fused, 50);
}

TEST(PdrFilterTest, ACalibratedMagnetometerKeepsTheCompassBiasFromLearningADisturbance) {
  // 60 m east with GNSS along a street whose field is bent by 5 degrees
  // (steady: no gate sees it), then 90 m more without GNSS where the field
  // is clean. With the loose prior of an uncalibrated magnetometer the
  // filter reads the bend against the GNSS azimuths as a compass bias and
  // carries it on, a heading error of that size once the compass is right
  // again; a calibrated one's 1-degree prior keeps the state near zero.
  test::WalkConfig c = BaseConfig();
  c.disturb_deg = 5.0;
  c.disturb_from_m = 0.0;
  c.disturb_to_m = 60.0;
  c.gnss_sigma_m = 1.5;
  c.gnss_until_s = 60.0 / (c.step_length_m * c.step_hz);  // GNSS ends with the bend
  test::WalkTruth truth;
  const SensorLog log = test::SimulateWalk({{90.0, 210}}, c, &truth);
  const double t_clean = (70.0 / c.step_length_m) / c.step_hz;  // 10 m past the bend
  const auto run = [&](bool calibrated, double* final_bias_deg) {
    NavigatorOptions o = BaseOptions();
    o.mag_calibration_known = calibrated;
    const NavResult r = Navigate(log, o);
    *final_bias_deg = RadToDeg(r.points.back().compass_bias_rad);
    return Evaluate(r, truth, c.rate_hz, t_clean).heading_rms_deg;
  };
  double bias_loose = 0.0, bias_tight = 0.0;
  const double loose = run(false, &bias_loose);
  const double tight = run(true, &bias_tight);
  // Loose: the 5-degree bend becomes the bias (-4.9) and the heading after
  // it is 4.9 degrees RMS off; calibrated: a third of it (1.6), 2.2 degrees.
  EXPECT_GT(std::abs(bias_loose), 4.0);  // the failure the calibrated prior exists for
  EXPECT_LT(std::abs(bias_tight), 2.0) << "loose: " << bias_loose;
  EXPECT_LT(tight, 0.5 * loose) << tight << " vs " << loose;
}

// The square walk of the field-fit tests, pure DR from a known start, with
// the fit and without it. ~1000 m of pure DR: without the fit the loop
// drifts by about |h| / 2H of the distance (~1.7 %); with it the closure is
// a few times smaller, and the heading too.
void ExpectFieldFitRemovesTheError(const SensorLog& log, const test::WalkTruth& truth,
                                   const test::WalkConfig& c) {
  NavigatorOptions o = BaseOptions();
  o.start_lat_deg = 46.5191;
  o.start_lon_deg = 6.5668;
  o.start_azimuth_deg = 0.0;
  const NavResult with_fit = Navigate(log, o);
  o.field_fit = false;
  const NavResult without = Navigate(log, o);
  const Errors ef = Evaluate(with_fit, truth, c.rate_hz);
  const Errors en = Evaluate(without, truth, c.rate_hz);
  EXPECT_GT(en.final_m, 0.008 * truth.distance_m) << en.final_m;  // the error is there
  EXPECT_LT(ef.final_m, 0.3 * en.final_m) << ef.final_m << " vs " << en.final_m;
  EXPECT_LT(ef.final_m, 0.005 * truth.distance_m) << ef.final_m;
  EXPECT_LT(ef.heading_rms_deg, en.heading_rms_deg);
}

// A residual hard iron (what the calibration left, or a drift since) is a
// horizontal field error fixed to the device: a heading-dependent compass
// error (|h| / H ~ 2 degrees here) that no constant compass bias absorbs
// and that, around a loop, drifts the position one way. The online field
// fit learns it from the field magnitude and removes it.
TEST(PdrFilterTest, FieldFitRemovesTheCompassErrorOfAResidualHardIron) {
  test::WalkConfig c = BaseConfig();
  c.gyro_bias_dps = 0.2;
  test::WalkTruth truth;
  SensorLog log = test::SimulateWalk(Square(60, 6), c, &truth);
  const Eigen::Vector3d hard_iron_body_uT(0.6, -0.45, 0.3);
  for (auto& m : log.mag_uT) m.v += hard_iron_body_uT;
  ExpectFieldFitRemovesTheError(log, truth, c);
}

// The same error drifting (a magnetometer offset changing with temperature
// during the walk): the fit tracks it as a random walk instead of
// averaging the start and the end.
TEST(PdrFilterTest, FieldFitFollowsADriftingHardIron) {
  test::WalkConfig c = BaseConfig();
  c.gyro_bias_dps = 0.2;
  test::WalkTruth truth;
  SensorLog log = test::SimulateWalk(Square(60, 6), c, &truth);
  const double t_end = log.mag_uT.back().t_s;
  // 0.5 uT in 17 minutes, ~3 times the drift the fit is set for.
  const Eigen::Vector3d start_uT(0.6, -0.45, 0.3), end_uT(0.3, -0.05, 0.3);
  for (auto& m : log.mag_uT) m.v += start_uT + (end_uT - start_uT) * (m.t_s / t_end);
  ExpectFieldFitRemovesTheError(log, truth, c);
}

// The field fit learns the device's error as it is while walking. A
// standing walker's horizontal field differs from a walking one's by more
// than the device (the attitude's gait-induced tilt bias is gone, the
// device sits differently: a pitch change of 0.7 degrees moves the
// levelled field by Z * 0.7 deg ~ 0.5 uT along the forward axis), and a
// pause holds one heading for many blocks. Here each corner of the
// square is a 20-s stop with 0.5 uT more along the device's forward axis
// (x): the walk's compass must not learn it. The bound is the same walk
// without that offset plus a margin for the stops' own compass windows.
TEST(PdrFilterTest, FieldFitSkippingStandingDoesNotLearnFromStandingWindows) {
  test::WalkConfig c = BaseConfig();
  c.gyro_bias_dps = 0.2;
  std::vector<test::WalkSegment> segs = Square(60, 4);
  for (auto& s : segs) s.pause_s = 20.0;
  test::WalkTruth truth;
  const SensorLog clean = test::SimulateWalk(segs, c, &truth);
  // Standing: more than a stride from any step of the truth.
  std::vector<bool> standing(clean.mag_uT.size(), false);
  std::size_t k = 0;
  for (std::size_t i = 0; i < clean.mag_uT.size(); ++i) {
    const double t = clean.mag_uT[i].t_s;
    while (k + 1 < truth.step_t_s.size() && truth.step_t_s[k + 1] <= t) ++k;
    const double prev = truth.step_t_s.empty() ? -1e9 : truth.step_t_s[k];
    const double next = k + 1 < truth.step_t_s.size() ? truth.step_t_s[k + 1] : 1e9;
    standing[i] = t - prev > 1.5 && next - t > 1.5;
  }
  SensorLog stops = clean;
  const Eigen::Vector3d standing_offset_body_uT(0.5, 0.0, 0.0);
  int n_standing = 0;
  for (std::size_t i = 0; i < stops.mag_uT.size(); ++i)
    if (standing[i]) {
      stops.mag_uT[i].v += standing_offset_body_uT;
      ++n_standing;
    }
  ASSERT_GT(n_standing, 10 * 20 * 100);  // 16 stops of ~17 s at 100 Hz
  NavigatorOptions o = BaseOptions();
  o.start_lat_deg = 46.5191;
  o.start_lon_deg = 6.5668;
  o.start_azimuth_deg = 0.0;
  o.field_fit_skip_standing = true;
  const Errors e_clean = Evaluate(Navigate(clean, o), truth, c.rate_hz);
  const Errors e_stops = Evaluate(Navigate(stops, o), truth, c.rate_hz);
  // The stops' own compass windows (1.3 degrees off while standing) move
  // the loop by ~0.9 m on seeds 1-3; with the stops teaching the fit it
  // moved by ~2.5 m.
  constexpr double kMarginFinal_m = 1.5;
  EXPECT_LT(e_stops.final_m, e_clean.final_m + kMarginFinal_m)
      << e_stops.final_m << " vs " << e_clean.final_m;
  // And the margin means something: with the rule off the stops do teach.
  o.field_fit_skip_standing = false;
  const Errors e_taught = Evaluate(Navigate(stops, o), truth, c.rate_hz);
  const Errors e_clean_off = Evaluate(Navigate(clean, o), truth, c.rate_hz);
  EXPECT_GT(e_taught.final_m, e_clean_off.final_m + kMarginFinal_m)
      << e_taught.final_m << " vs " << e_clean_off.final_m;
}

TEST(PdrFilterTest, SmootherIsNeverWorseThanTheFilter) {
  for (unsigned seed : {3u, 4u, 5u}) {
    test::WalkConfig c = BaseConfig();
    c.seed = seed;
    c.gyro_bias_dps = 0.3;
    c.gnss_sigma_m = 3.0;
    c.gnss_rate_hz = 0.2;  // sparse fixes: the smoother has something to do
    test::WalkTruth truth;
    const SensorLog log = test::SimulateWalk(Square(60, 2), c, &truth);
    NavigatorOptions o = BaseOptions();
    o.use_compass = false;
    const Errors ef = Evaluate(Navigate(log, o), truth, c.rate_hz, 20.0);
    o.smooth = true;
    const NavResult rs = Navigate(log, o);
    EXPECT_TRUE(rs.summary.smoothed);
    const Errors es = Evaluate(rs, truth, c.rate_hz, 20.0);
    EXPECT_LE(es.rms_m, ef.rms_m * 1.02 + 0.05) << "seed " << seed;
  }
}

TEST(PdrFilterTest, CovarianceIsConsistentOverMonteCarloRuns) {
  // Normalised estimation error squared of the final position and heading
  // over independent runs: mean NEES ~ dof when the covariance is right.
  // Accept [0.25, 4] x dof: neither overconfident nor useless.
  const int kRuns = 24;
  double nees_pos = 0, nees_head = 0;
  for (int run = 0; run < kRuns; ++run) {
    test::WalkConfig c = BaseConfig();
    c.seed = 100 + run;
    c.gyro_bias_dps = 0.2;
    c.gnss_sigma_m = 2.5;
    c.gnss_until_s = 120.0;
    test::WalkTruth truth;
    const SensorLog log = test::SimulateWalk(Square(60, 2), c, &truth);
    NavigatorOptions o = BaseOptions();
    // The synthetic walker's GNSS errors are white: the filter's model of
    // them must be too for its covariance to be consistent.
    o.gnss_correlated_var_frac = 0.0;
    const NavResult r = Navigate(log, o);
    const TrajectoryPoint& p = r.points.back();
    const std::size_t i = std::min(truth.t_s.size() - 1, static_cast<std::size_t>(std::lround(p.t_s * c.rate_hz)));
    const Eigen::Vector2d err(p.east_m - truth.east_m[i], p.north_m - truth.north_m[i]);
    Eigen::Matrix2d P;
    P << p.sigma_east_m * p.sigma_east_m, p.cov_en_m2, p.cov_en_m2, p.sigma_north_m * p.sigma_north_m;
    nees_pos += err.dot(P.inverse() * err);
    const double dh = WrapPi(p.heading_rad - truth.heading_rad[i]);
    nees_head += dh * dh / (p.sigma_heading_rad * p.sigma_heading_rad);
  }
  nees_pos /= kRuns;
  nees_head /= kRuns;
  EXPECT_GT(nees_pos, 0.25 * 2);
  EXPECT_LT(nees_pos, 4.0 * 2);
  EXPECT_GT(nees_head, 0.25);
  EXPECT_LT(nees_head, 4.0);
}

TEST(PdrFilterTest, RefusesALogWithoutAStart) {
  test::WalkConfig c = BaseConfig();
  const SensorLog log = test::SimulateWalk({{0.0, 20}}, c, nullptr);
  NavigatorOptions o = BaseOptions();
  EXPECT_THROW(Navigate(log, o), InputError);
}

}  // namespace
}  // namespace magmap

namespace magmap {
namespace {

// A walk with a phone barometer: 10 Hz, 0.03 hPa (0.25 m) of noise.
test::WalkConfig BarometerConfig() {
  test::WalkConfig c = BaseConfig();
  c.baro_rate_hz = 10.0;
  c.baro_noise_hPa = 0.03;
  return c;
}

// Indoors: no GNSS, the start given at the walk's origin.
NavigatorOptions IndoorOptions(const test::WalkConfig& c) {
  NavigatorOptions o = BaseOptions();
  o.use_gnss = false;
  o.start_lat_deg = c.lat0_deg;
  o.start_lon_deg = c.lon0_deg;
  return o;
}

double FinalErrorM(const NavResult& r, const test::WalkTruth& truth) {
  const TrajectoryPoint& p = r.points.back();
  return std::hypot(p.east_m - truth.east_m.back(), p.north_m - truth.north_m.back());
}

// Stairs: a flight of 18 steps climbing 0.17 m each over 0.30 m of tread,
// between two level stretches, with a phone barometer (10 Hz, 0.03 hPa of
// noise, 0.25 m). The level model takes the stair cadence for a walking
// pace (0.75 m per step at 1.8 Hz): 8 m too far north. With the stair
// steps' length from the barometer's rise (StepLengthModel::
// stairs_run_per_rise, 1.75 for 0.30 / 0.17 = 1.76) the flight is 5.4 m.
// Final error: 7.98 m without the stair lengths, 0.18 m with them.
TEST(PdrFilterTest, StairStepsTakeTheirLengthFromTheBarometersRise) {
  test::WalkConfig c = BarometerConfig();
  c.step_length_m = 0.75;  // the level model's length at 1.8 Hz: the stairs are the only error
  std::vector<test::WalkSegment> segs = {{0.0, 25}};
  test::WalkSegment flight{0.0, 18};
  flight.step_length_m = 0.30;
  flight.rise_per_step_m = 0.17;
  segs.push_back(flight);
  segs.push_back({0.0, 25, MotionDirection::kForward, 1.0, 0.0});
  segs.push_back({90.0, 25});
  test::WalkTruth truth;
  const SensorLog log = test::SimulateWalk(segs, c, &truth);
  NavigatorOptions o = IndoorOptions(c);
  o.start_azimuth_deg = 0.0;
  const NavResult with_stairs = Navigate(log, o);
  NavigatorOptions level = o;
  level.step_length.stairs_run_per_rise = 0.0;
  const NavResult without = Navigate(log, level);
  // The 5-s slope window sees the flight's first and last steps late:
  // about two of the 18 each way.
  EXPECT_NEAR(with_stairs.summary.steps_stairs, 18, 4);
  EXPECT_EQ(without.summary.steps_stairs, 0);
  EXPECT_GT(FinalErrorM(without, truth), 6.0);
  EXPECT_LT(FinalErrorM(with_stairs, truth), 1.5);
}

// Level walking with the same noisy barometer: no step is a stair step.
TEST(PdrFilterTest, LevelWalkingWithANoisyBarometerHasNoStairSteps) {
  test::WalkConfig c = BarometerConfig();
  c.gnss_sigma_m = 2.0;
  test::WalkTruth truth;
  const SensorLog log = test::SimulateWalk(Square(60, 2), c, &truth);  // 480 steps
  const NavResult r = Navigate(log, BaseOptions());
  EXPECT_LE(r.summary.steps_stairs, 2);
}

// Floors 3 m apart counted with the 4-m default floor height: two flights
// down with a level stretch between (IPIN 2023 T3 Trial51's building: 0,
// -3.2, -6.0 m; counting from the start stopped at -1 on the -2 floor).
// The count starts from the last level stretch, so each flight of 3 m is
// one floor; the same with a 1-Hz barometer; and a barometer drift of
// 0.5 m over a level walk changes no floor.
TEST(PdrFilterTest, FloorsAreCountedFromTheLastLevelStretch) {
  test::WalkConfig c = BarometerConfig();
  test::WalkSegment down{180.0, 18};
  down.step_length_m = 0.30;
  down.rise_per_step_m = -3.0 / 18;
  const std::vector<test::WalkSegment> segs = {{0.0, 20}, down, {90.0, 20}, {180.0, 1}, down, {270.0, 20}};
  test::WalkTruth truth;
  const SensorLog log = test::SimulateWalk(segs, c, &truth);
  NavigatorOptions o = IndoorOptions(c);
  ASSERT_DOUBLE_EQ(o.floor_height_m, 4.0);
  const NavResult r = Navigate(log, o);
  // The walk's three level stretches, by time: 20 steps each at 1.8 Hz.
  const double t_flight1 = truth.step_t_s[20], t_level2 = truth.step_t_s[38] + 2.0,
               t_flight2 = truth.step_t_s[58], t_level3 = truth.step_t_s[77] + 2.0;
  for (const TrajectoryPoint& p : r.points) {
    if (p.t_s < t_flight1) {
      EXPECT_EQ(p.floor, 0) << "t " << p.t_s;
    } else if (p.t_s > t_level2 && p.t_s < t_flight2) {
      EXPECT_EQ(p.floor, -1) << "t " << p.t_s;
    } else if (p.t_s > t_level3) {
      EXPECT_EQ(p.floor, -2) << "t " << p.t_s;
    }
  }
  EXPECT_EQ(r.summary.floor_changes, 2);

  // The same walk with a 1-Hz barometer (iOS, many Android phones): the
  // slope's window holds at least 5 samples, so the count is the same.
  test::WalkConfig slow = c;
  slow.baro_rate_hz = 1.0;
  test::WalkTruth slow_truth;
  const NavResult r1 = Navigate(test::SimulateWalk(segs, slow, &slow_truth), o);
  EXPECT_EQ(r1.points.back().floor, -2);
  EXPECT_EQ(r1.summary.floor_changes, 2);

  // A level walk whose barometer drifts by 0.5 m of height (0.06 hPa, a
  // weather front's pace) changes no floor.
  test::WalkTruth level_truth;
  SensorLog level = test::SimulateWalk(Square(40), c, &level_truth);
  const double t_end = level.pressure.back().t_s;
  for (PressureSample& q : level.pressure) q.pressure_hPa -= 0.06 * q.t_s / t_end;
  const NavResult drift = Navigate(level, o);
  EXPECT_EQ(drift.summary.floor_changes, 0);
  EXPECT_EQ(drift.points.back().floor, 0);
}

// A ramp climbing 8 m (two 4-m floors) at 0.07 m/s, a 1:18 ramp walked at
// 1.3 m/s: its steps keep their level length (a 0.04-m rise per step is no
// riser), and the floor changes twice although no stretch of it is faster
// than the level threshold (the anchor follows at drift rates only).
TEST(PdrFilterTest, ARampChangesTheFloorButIsNoStairs) {
  test::WalkConfig c = BarometerConfig();
  c.step_length_m = 0.75;  // the level model's length at 1.8 Hz
  test::WalkSegment ramp{0.0, 205};
  ramp.rise_per_step_m = 8.0 / 205;
  const std::vector<test::WalkSegment> segs = {{0.0, 20}, ramp, {0.0, 20}};
  test::WalkTruth truth;
  const SensorLog log = test::SimulateWalk(segs, c, &truth);
  NavigatorOptions o = IndoorOptions(c);
  o.start_azimuth_deg = 0.0;
  const NavResult r = Navigate(log, o);
  EXPECT_LE(r.summary.steps_stairs, 5);
  EXPECT_LT(FinalErrorM(r, truth), 2.0);
  EXPECT_EQ(r.points.back().floor, 2);
}

}  // namespace
}  // namespace magmap
