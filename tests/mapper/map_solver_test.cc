// The survey map solve against known truth: a synthetic survey
// (survey_synth.h) with a known field, hard iron and gyro bias; the robust
// loss against bursts of corrupted samples; world-frame samples; and the
// uncertainty calibration on the simulator's demo building.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <vector>

#include <gtest/gtest.h>

#include "magmap/mapper/map_layers.h"
#include "magmap/mapper/map_solver.h"
#include "magmap/mapper/reference_trajectory.h"
#include "magmap/mapper/survey_track.h"
#include "magmap/navcore/data_paths.h"
#include "magmap/navcore/errors.h"
#include "magmap/navcore/frames.h"
#include "magmap/navcore/geomag.h"
#include "magmap/sim/scenario_yaml.h"
#include "magmap/sim/simulator.h"
#include "mapper/survey_synth.h"
#include "test_paths.h"

namespace magmap {
namespace {

using test::MakeSynthSurvey;
using test::SynthField;
using test::SynthOptions;

double Median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? NAN : v[v.size() / 2];
}

GridSpec SynthGrid() { return GridSpec::FromExtent(-2.0, -2.0, 22.0, 10.0, 0.5); }

struct SynthErrors {
  double deviation_median_deg = NAN;  // nodes within 0.3 m of the path
  double horizontal_median_uT = NAN;
  MapSolution solution;
};

SynthErrors SolveSynth(const SynthOptions& so, const MapSolverOptions& opt) {
  const test::SynthSurvey s = MakeSynthSurvey(so);
  SurveyTrack track = BuildSurveyTrack(s.log, TrackOptions{}, nullptr);
  track.id = 1;
  SynthErrors e;
  e.solution = SolveSurveyMap({track}, {{0, 0.0, SynthGrid()}}, so.earth_enu_uT, opt);
  const FloorMap& f = e.solution.map.floors.front();
  const std::vector<double>& cov = f.FindLayer(layer::kCoverage)->values;
  const std::vector<double>& fe = f.FindLayer(layer::kFieldEast)->values;
  const std::vector<double>& fn = f.FindLayer(layer::kFieldNorth)->values;
  const std::vector<double>& dev = f.FindLayer(layer::kDeviation)->values;
  const double decl0 = std::atan2(so.earth_enu_uT.x(), so.earth_enu_uT.y());
  std::vector<double> de, he;
  for (std::size_t k = 0; k < f.grid.NodeCount(); ++k) {
    if (!(cov[k] <= 0.3)) continue;
    const Eigen::Vector2d p = f.grid.NodePosition(k);
    const Eigen::Vector3d t = SynthField(so, Eigen::Vector3d(p.x(), p.y(), 0.0));
    de.push_back(std::abs(dev[k] - RadToDeg(WrapPi(std::atan2(t.x(), t.y()) - decl0))));
    he.push_back(std::hypot(fe[k] - t.x(), fn[k] - t.y()));
  }
  e.deviation_median_deg = Median(de);
  e.horizontal_median_uT = Median(he);
  return e;
}

// Survey noise 0.3 uT per sample, ~12 samples per window: the map's error on
// the path is a small fraction of a degree; the tolerances leave room for
// the bilinear grid (0.5 m) on dipoles 1.2 m below.
constexpr double kDeviationTol_deg = 0.5;
constexpr double kHorizontalTol_uT = 0.25;
constexpr double kGyroBiasTol_deg_s = 0.05;  // the target
constexpr double kHardIronHorizontalTol_uT = 0.5;
// The vertical hard iron of a level device is the same as a uniform F_U
// offset; only the weak WMM prior (the mean disturbance over the grid)
// separates them.
constexpr double kHardIronVerticalTol_uT = 3.0;

TEST(MapSolverTest, RecoversKnownFieldHeadingAndGyroBias) {
  const SynthOptions so;
  const SynthErrors e = SolveSynth(so, MapSolverOptions{});
  const MapSolveSummary& s = e.solution.summary;
  ASSERT_TRUE(s.success) << s.message;
  EXPECT_LT(e.deviation_median_deg, kDeviationTol_deg);
  EXPECT_LT(e.horizontal_median_uT, kHorizontalTol_uT);
  ASSERT_EQ(s.tracks.size(), 1u);
  const TrackSolution& t = s.tracks.front();
  std::printf("deviation %.3f deg, horizontal %.3f uT, bias %.4f deg/s, h %.2f %.2f %.2f\n",
              e.deviation_median_deg, e.horizontal_median_uT, t.mean_gyro_bias_deg_s,
              t.hard_iron_uT.x(), t.hard_iron_uT.y(), t.hard_iron_uT.z());
  EXPECT_NEAR(t.mean_gyro_bias_deg_s, RadToDeg(so.gyro_bias_z_radps), kGyroBiasTol_deg_s);
  for (double b : t.gyro_bias_deg_s)
    EXPECT_NEAR(b, RadToDeg(so.gyro_bias_z_radps), 2.0 * kGyroBiasTol_deg_s);
  EXPECT_NEAR(t.hard_iron_uT.x(), so.hard_iron_uT.x(), kHardIronHorizontalTol_uT);
  EXPECT_NEAR(t.hard_iron_uT.y(), so.hard_iron_uT.y(), kHardIronHorizontalTol_uT);
  EXPECT_NEAR(t.hard_iron_uT.z(), so.hard_iron_uT.z(), kHardIronVerticalTol_uT);
  EXPECT_TRUE(t.iron_estimated);
  EXPECT_LT(s.rms_after_uT, s.rms_before_uT);
  // The residual after the solve is the noise of the windows (0.3 uT per
  // sample averaged), not more.
  EXPECT_LT(s.rms_after_uT, so.mag_noise_uT);
}

TEST(MapSolverTest, RobustLossResistsBurstsOfCorruptedSamples) {
  SynthOptions clean;
  SynthOptions bad = clean;
  bad.outlier_fraction = 0.05;  // 5 % of the time, in 1-s bursts of 30 uT
  const SynthErrors ref = SolveSynth(clean, MapSolverOptions{});
  const SynthErrors robust = SolveSynth(bad, MapSolverOptions{});
  MapSolverOptions l2;
  l2.loss = RobustLoss::kNone;
  const SynthErrors plain = SolveSynth(bad, l2);
  std::printf("deviation median clean %.3f robust %.3f plain %.3f deg; horizontal %.3f %.3f %.3f uT\n",
              ref.deviation_median_deg, robust.deviation_median_deg, plain.deviation_median_deg,
              ref.horizontal_median_uT, robust.horizontal_median_uT, plain.horizontal_median_uT);
  // Within 10 % of the clean solve (plus a small absolute floor for a
  // median that is already tiny).
  EXPECT_LT(robust.deviation_median_deg, 1.1 * ref.deviation_median_deg + 0.05);
  EXPECT_LT(robust.horizontal_median_uT, 1.1 * ref.horizontal_median_uT + 0.02);
  // Without the robust loss the bursts leak into the map.
  EXPECT_GT(plain.horizontal_median_uT, 2.0 * robust.horizontal_median_uT);
  // The corrupted windows are the ones the loss calls outliers.
  EXPECT_NEAR(robust.solution.summary.outlier_share, 0.05, 0.02);
}

TEST(MapSolverTest, MapsWorldFrameSamplesWithoutAttitude) {
  const SynthOptions so;
  test::SynthSurvey s = MakeSynthSurvey(so);
  // The field in the world frame at the true positions (as in the Aalto
  // data set), no gyro.
  for (std::size_t k = 0; k < s.log.mag_uT.size(); ++k)
    s.log.mag_uT[k].v = SynthField(so, Eigen::Vector3d(s.path[k].x(), s.path[k].y(), 0.0));
  s.log.gyro_radps.clear();
  const SurveyTrack track = BuildSurveyTrack(s.log, TrackOptions{}, nullptr);
  ASSERT_EQ(track.frame, MagFrame::kWorld);
  EXPECT_TRUE(track.headings.empty());
  const MapSolution sol = SolveSurveyMap({track}, {{0, 0.0, SynthGrid()}}, so.earth_enu_uT);
  const FloorMap& f = sol.map.floors.front();
  std::vector<double> err;
  for (std::size_t k = 0; k < s.path.size(); k += 25) {
    const FieldSample fs = f.LookupField(s.path[k]);
    err.push_back((fs.field_enu_uT -
                   SynthField(so, Eigen::Vector3d(s.path[k].x(), s.path[k].y(), 0.0)))
                      .norm());
  }
  // Noise-free samples: what is left is the bilinear grid's own error.
  EXPECT_LT(Median(err), 0.2);
}

TEST(MapSolverTest, RejectsGridsAndSurveysThatCannotBeSolved) {
  const test::SynthSurvey s = MakeSynthSurvey(SynthOptions{});
  const SurveyTrack track = BuildSurveyTrack(s.log, TrackOptions{}, nullptr);
  // Every sample outside the grid.
  EXPECT_THROW(SolveSurveyMap({track}, {{0, 0.0, GridSpec::FromExtent(100, 100, 110, 110, 0.5)}},
                              Eigen::Vector3d(1, 22, -42)),
               InputError);
  // A grid of one column.
  GridSpec one = SynthGrid();
  one.nx = 1;
  EXPECT_THROW(SolveSurveyMap({track}, {{0, 0.0, one}}, Eigen::Vector3d(1, 22, -42)), InputError);
}

TEST(ReferenceTrajectoryTest, CheckpointsWithoutStepsAreJoinedInTime) {
  // Checkpoints at the lane ends of the synthetic walk (a level device with
  // a flat accelerometer: no steps, so straight lines in time).
  SynthOptions so;
  so.lanes = 2;
  test::SynthSurvey s = MakeSynthSurvey(so);
  std::vector<ReferencePoint> cps;
  for (const ReferencePoint& r : s.log.reference)
    if (std::abs(r.east_m) < 0.01 || std::abs(r.east_m - so.lane_length_m) < 0.01) cps.push_back(r);
  s.log.reference = cps;
  ASSERT_EQ(DetectReferenceKind(s.log), ReferenceKind::kCheckpoints);
  const ReferenceTrajectory ref = BuildReferenceTrajectory(s.log, ReferenceKind::kAuto, nullptr);
  // Mid-lane on the first (straight, constant-speed) lane: exact.
  const double t_mid = 0.5 * so.lane_length_m / so.speed_mps;
  const PositionEstimate p = ref.At(t_mid);
  ASSERT_TRUE(p.valid);
  EXPECT_NEAR(p.p_en_m.x(), 0.5 * so.lane_length_m, 0.05);
  EXPECT_NEAR(p.p_en_m.y(), 0.0, 0.05);
  // The sigma grows away from the checkpoints.
  EXPECT_GT(p.sigma_m, ref.At(0.5).sigma_m);
  EXPECT_FALSE(ref.At(-1.0).valid);
}

TEST(MapLayersTest, CoverageIsTheDistanceToTheNearestSample) {
  const GridSpec g = GridSpec::FromExtent(0, 0, 20, 10, 0.5);
  const std::vector<Eigen::Vector2d> pts = {{3.1, 2.2}, {15.7, 8.9}, {10.0, 0.3}};
  const std::vector<double> d = DistanceToNearest(g, pts);
  double worst = 0.0;
  for (std::size_t k = 0; k < g.NodeCount(); ++k) {
    double best = 1e9;
    for (const Eigen::Vector2d& p : pts) best = std::min(best, (g.NodePosition(k) - p).norm());
    worst = std::max(worst, std::abs(d[k] - best));
  }
  EXPECT_LT(worst, 0.05);  // the propagated transform errs by centimetres at most
}

TEST(MapLayersTest, PatchVarianceOfAPriorAloneIsThePriorVariance) {
  const GridSpec g = GridSpec::FromExtent(0, 0, 5, 5, 0.5);
  GridInformation info(g);
  for (std::size_t k = 0; k < g.NodeCount(); ++k) info.Add(k, k, 1.0 / 4.0);  // sigma 2
  const std::vector<double> v = PatchVariance(info, std::vector<char>(g.NodeCount(), 0), 3);
  for (double x : v) EXPECT_NEAR(x, 4.0, 1e-12);
  // A measurement on one node lowers its variance: 1 / (1/4 + 1) = 0.8.
  info.Add(g.Index(5, 5), g.Index(5, 5), 1.0);
  std::vector<char> has(g.NodeCount(), 0);
  has[g.Index(5, 5)] = 1;
  EXPECT_NEAR(PatchVariance(info, has, 3)[g.Index(5, 5)], 0.8, 1e-12);
}

// The uncertainty calibration of the issue: on the simulator's truth,
// |delta - delta_true| <= 2 sigma at >= 90 % of the nodes within 1 m of the
// survey path. The first four minutes of the demo building's survey (its
// southern lanes, past the racks, the UPS and the columns).
TEST(MapSolverTest, DeviationUncertaintyIsCalibratedOnSimulatorTruth) {
  const GeomagneticModel model = GeomagneticModel::LoadDefault();
  const sim::Scenario sc = sim::LoadScenario(test::SourcePath("maps/demo-building.yaml"));
  const sim::MagneticScene scene = sim::BuildScene(sc, model);
  const sim::RouteSpec* route = nullptr;
  for (const sim::RouteSpec& r : sc.routes)
    if (r.name == "survey") route = &r;
  ASSERT_NE(route, nullptr);
  sim::RouteSimulation sim = sim::SimulateScenarioRoute(sc, scene, *route, 1, 240.0);
  sim.log.reference.clear();
  for (std::size_t k = 0; k < sim.truth.size(); k += 10) {
    ReferencePoint r;
    r.t_s = sim.truth[k].t_s;
    r.has_local = true;
    r.east_m = sim.truth[k].pose.p_enu_m.x();
    r.north_m = sim.truth[k].pose.p_enu_m.y();
    sim.log.reference.push_back(r);
  }
  const SurveyTrack track = BuildSurveyTrack(sim.log, TrackOptions{}, nullptr);
  const GridSpec g = GridSpec::FromExtent(-1.0, -1.0, 57.0, 11.0, 0.5);
  const Eigen::Vector3d earth = scene.earth().f0_enu_uT;
  const MapSolution sol = SolveSurveyMap({track}, {{0, 0.0, g}}, earth);
  const FloorMap& f = sol.map.floors.front();
  double h = 0.0;
  for (const sim::TruthRow& t : sim.truth) h += t.pose.p_enu_m.z();
  h /= static_cast<double>(sim.truth.size());
  const double decl0 = std::atan2(earth.x(), earth.y());
  const std::vector<double>& cov = f.FindLayer(layer::kCoverage)->values;
  const std::vector<double>& dev = f.FindLayer(layer::kDeviation)->values;
  const std::vector<double>& sig = f.FindLayer(layer::kSigmaDeviation)->values;
  std::size_t n = 0, within = 0;
  std::vector<double> sigmas;
  for (std::size_t k = 0; k < g.NodeCount(); ++k) {
    if (!(cov[k] <= 1.0)) continue;
    const Eigen::Vector2d p = g.NodePosition(k);
    const Eigen::Vector3d t = scene.StaticFieldAt_uT(Eigen::Vector3d(p.x(), p.y(), h));
    const double err = std::abs(RadToDeg(WrapPi(DegToRad(dev[k]) -
                                                (std::atan2(t.x(), t.y()) - decl0))));
    ++n;
    within += err <= 2.0 * sig[k] ? 1 : 0;
    sigmas.push_back(sig[k]);
  }
  std::printf("within 2 sigma: %zu of %zu nodes, median sigma %.2f deg\n", within, n, Median(sigmas));
  ASSERT_GT(n, 1000u);
  EXPECT_GE(static_cast<double>(within) / static_cast<double>(n), 0.90);
  // And not by being useless: the typical sigma stays a few degrees.
  EXPECT_LT(Median(sigmas), 6.0);
}

}  // namespace
}  // namespace magmap
