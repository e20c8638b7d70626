// The survey map solve against known truth: a synthetic survey
// (survey_synth.h) with a known field, hard iron and gyro bias; the robust
// loss against bursts of corrupted samples; world-frame samples; and the
// uncertainty calibration on the simulator's demo building.
#include <algorithm>
#include <cmath>
#include <memory>
#include <cstdio>
#include <random>
#include <string>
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

// The riser of the declared-current tests: 10 A up at (8, 3.75), between
// the lanes at y = 2.5 and 5 of a survey with lanes 2.5 m apart.
const Eigen::Vector2d kRiser_m(8.0, 3.75);
SynthOptions RiserSurvey() {
  SynthOptions so;
  so.lane_spacing_m = 2.5;
  so.lanes = 4;  // y = 0, 2.5, 5, 7.5
  so.currents = {{kRiser_m, 10.0}};
  return so;
}

// The map's horizontal field error (RMS, uT) against `truth` in the strip
// between the lanes at y = 2.5 and 5, more than 1.5 m from the riser (its
// own near field the grid cannot follow).
double StripRmsError_uT(const SynthOptions& truth, const FloorMap& f) {
  const std::vector<double>& fe = f.FindLayer(layer::kFieldEast)->values;
  const std::vector<double>& fn = f.FindLayer(layer::kFieldNorth)->values;
  double s2 = 0.0;
  int n = 0;
  for (std::size_t k = 0; k < f.grid.NodeCount(); ++k) {
    const Eigen::Vector2d p = f.grid.NodePosition(k);
    if (p.y() < 3.0 || p.y() > 4.5 || p.x() < 0.0 || p.x() > 20.0 || (p - kRiser_m).norm() < 1.5)
      continue;
    const Eigen::Vector3d t = SynthField(truth, Eigen::Vector3d(p.x(), p.y(), 0.0));
    s2 += std::pow(fe[k] - t.x(), 2) + std::pow(fn[k] - t.y(), 2);
    ++n;
  }
  return std::sqrt(s2 / n);
}

// A riser between two lanes 2.5 m apart: with the curl-free term
// everywhere, the solve spreads the current's circulation (mu0 I) over the
// unobserved strip between the lanes; declared, the term is off around it,
// the strip's field follows the current's and the map holds its current.
// Declared on a site without one, the map holds none there and is no
// worse. (Declared 7 m from a real one in the same strip it takes part of
// its circulation: 3.4 A of 10 here, the strip 5 % worse than undeclared.)
TEST(MapSolverTest, ADeclaredVerticalCurrentIsKeptOutOfTheCurlTerm) {
  const SynthOptions so = RiserSurvey();
  SynthOptions none = so;
  none.currents.clear();
  MapSolverOptions declared;
  declared.vertical_currents = {{0, kRiser_m.x(), kRiser_m.y()}};
  const SynthErrors with = SolveSynth(so, declared);
  const SynthErrors without = SolveSynth(so, MapSolverOptions{});
  const SynthErrors none_declared = SolveSynth(none, declared);
  const SynthErrors none_undeclared = SolveSynth(none, MapSolverOptions{});
  const MapSolveSummary& s = with.solution.summary;
  ASSERT_TRUE(s.success) << s.message;
  ASSERT_EQ(s.currents.size(), 1u);
  const VerticalCurrent& c = s.currents.front();
  // Upward: positive; within 20 %.
  EXPECT_NEAR(c.current_A, 10.0, 2.0);
  EXPECT_EQ(c.cells, 12u);  // the cells within 1 m of it, at 0.5 m
  ASSERT_EQ(none_declared.solution.summary.currents.size(), 1u);
  const double none_A = none_declared.solution.summary.currents.front().current_A;
  EXPECT_LT(std::abs(none_A), 1.0);
  const auto strip_rms = [](const SynthOptions& truth, const SynthErrors& e) {
    return StripRmsError_uT(truth, e.solution.map.floors.front());
  };
  const double rms_with = strip_rms(so, with), rms_without = strip_rms(so, without);
  const double rms_none_declared = strip_rms(none, none_declared),
               rms_none = strip_rms(none, none_undeclared);
  std::printf("current %.2f A; strip horizontal RMS error %.3f uT declared, %.3f undeclared; "
              "no current: %.2f A, %.3f uT declared, %.3f undeclared\n",
              c.current_A, rms_with, rms_without, none_A, rms_none_declared, rms_none);
  EXPECT_LT(rms_with, 0.5 * rms_without);
  EXPECT_LT(rms_none_declared, 1.1 * rms_none);
}

// The survey of `so` as world-frame samples (no gyro: the field vectors
// themselves, with 0.3 uT of noise), the tiled solve's usual input.
SurveyTrack WorldFrameTrack(const SynthOptions& so) {
  test::SynthSurvey s = MakeSynthSurvey(so);
  std::mt19937 rng(3);
  std::normal_distribution<double> noise(0.0, 0.3);
  for (std::size_t k = 0; k < s.log.mag_uT.size(); ++k)
    s.log.mag_uT[k].v = SynthField(so, Eigen::Vector3d(s.path[k].x(), s.path[k].y(), 0.0)) +
                        Eigen::Vector3d(noise(rng), noise(rng), noise(rng));
  s.log.gyro_radps.clear();
  return BuildSurveyTrack(s.log, TrackOptions{}, nullptr);
}

// A steel column between two lanes 2.5 m apart (at (8, 3.75), lanes at y =
// 2.5 and 5): 16 pieces of 0.25 m from 1.6 m below the walking plane to
// 2.2 m above it, each with the axial moment the earth field induces (7.5
// A m^2, down) and a remanent one of its own (6 A m^2 per axis, seeded).
// The column alone (the map's error is then the column's); without it, the
// default dipoles below the plane.
const Eigen::Vector2d kColumn_m(8.0, 3.75);
SynthOptions ColumnSurvey(bool with_column) {
  SynthOptions so;
  so.lane_spacing_m = 2.5;
  so.lanes = 4;  // y = 0, 2.5, 5, 7.5
  if (!with_column) return so;
  so.dipoles.clear();
  std::mt19937 rng(5);
  std::normal_distribution<double> rem(0.0, 6.0);
  for (int k = 0; k < 16; ++k) {
    const double z = -1.6 + 0.125 + 0.25 * k;
    so.dipoles.push_back({{kColumn_m.x(), kColumn_m.y(), z},
                          Eigen::Vector3d(rem(rng), rem(rng), -7.5 + rem(rng))});
  }
  return so;
}

// The map's field error (vector RMS, uT) against `truth` at the nodes
// within [r0, r1) m of the column, x within 4 m of it, y between the lanes
// at 0 and 7.5.
double ColumnBandError_uT(const SynthOptions& truth, const FloorMap& f, double r0, double r1) {
  const std::vector<double>& fe = f.FindLayer(layer::kFieldEast)->values;
  const std::vector<double>& fn = f.FindLayer(layer::kFieldNorth)->values;
  const std::vector<double>& fu = f.FindLayer(layer::kFieldUp)->values;
  double s2 = 0.0;
  int n = 0;
  for (std::size_t k = 0; k < f.grid.NodeCount(); ++k) {
    const Eigen::Vector2d p = f.grid.NodePosition(k);
    const double r = (p - kColumn_m).norm();
    if (r < r0 || r >= r1 || std::abs(p.x() - kColumn_m.x()) > 4.0 || p.y() < 0.0 || p.y() > 7.5)
      continue;
    const Eigen::Vector3d t = SynthField(truth, Eigen::Vector3d(p.x(), p.y(), 0.0));
    s2 += (Eigen::Vector3d(fe[k], fn[k], fu[k]) - t).squaredNorm();
    ++n;
  }
  return std::sqrt(s2 / n);
}

// Undeclared, the smoothness carries the column's near field, which the
// lanes see 1.25 m from it, too far between and beyond them; declared, the
// solve fits its pieces' moments and the field falls off as the column's
// does. Declared where there is no column, the map is no worse.
TEST(MapSolverTest, ADeclaredColumnIsFittedAsASource) {
  const SynthOptions so = ColumnSurvey(true), none = ColumnSurvey(false);
  MapSolverOptions declared;
  declared.magnetic_columns = {{0, kColumn_m.x(), kColumn_m.y(), -1.6, 2.2}};
  const SynthErrors with = SolveSynth(so, declared);
  const SynthErrors without = SolveSynth(so, MapSolverOptions{});
  const SynthErrors none_declared = SolveSynth(none, declared);
  const SynthErrors none_undeclared = SolveSynth(none, MapSolverOptions{});
  ASSERT_TRUE(with.solution.summary.success) << with.solution.summary.message;
  ASSERT_EQ(with.solution.summary.columns.size(), 1u);
  ASSERT_EQ(none_declared.solution.summary.columns.size(), 1u);
  const Eigen::Vector3d m = with.solution.summary.columns.front().moment_Am2;
  const Eigen::Vector3d m_none = none_declared.solution.summary.columns.front().moment_Am2;
  const auto band = [](const SynthOptions& t, const SynthErrors& e, double r0, double r1) {
    return ColumnBandError_uT(t, e.solution.map.floors.front(), r0, r1);
  };
  // Between the lanes beside it (0.75-1.5 m), and beyond them (1.5-3 m,
  // where a route between the next lanes passes).
  const double near_with = band(so, with, 0.75, 1.5), near_without = band(so, without, 0.75, 1.5);
  const double far_with = band(so, with, 1.5, 3.0), far_without = band(so, without, 1.5, 3.0);
  const double none_with = band(none, none_declared, 0.75, 3.0),
               none_without = band(none, none_undeclared, 0.75, 3.0);
  std::printf("column moment (%.1f, %.1f, %.1f) A m^2 (none: |%.1f|); error 0.75-1.5 m %.3f "
              "declared, %.3f undeclared; 1.5-3 m %.3f / %.3f; no column %.3f / %.3f uT\n",
              m.x(), m.y(), m.z(), m_none.norm(), near_with, near_without, far_with, far_without,
              none_with, none_without);
  EXPECT_LT(near_with, 0.3 * near_without);
  EXPECT_LT(far_with, 0.5 * far_without);
  EXPECT_LT(none_with, 1.1 * none_without);
}

// World-frame samples of the same column: the tiled solve, their usual
// path, has no column unknowns, so with columns declared they take the
// joint one (and a tiled solve asked for is refused).
TEST(MapSolverTest, ColumnsTakeTheJointSolve) {
  const SynthOptions so = ColumnSurvey(true);
  const SurveyTrack track = WorldFrameTrack(so);
  ASSERT_EQ(track.frame, MagFrame::kWorld);
  MapSolverOptions declared;
  declared.magnetic_columns = {{0, kColumn_m.x(), kColumn_m.y(), -1.6, 2.2}};
  const MapSolution with = SolveSurveyMap({track}, {{0, 0.0, SynthGrid()}}, so.earth_enu_uT, declared);
  const MapSolution without =
      SolveSurveyMap({track}, {{0, 0.0, SynthGrid()}}, so.earth_enu_uT, MapSolverOptions{});
  EXPECT_NE(with.summary.linear_solver.find("sparse_normal_cholesky"), std::string::npos)
      << with.summary.linear_solver;
  EXPECT_NE(without.summary.linear_solver.find("tiled"), std::string::npos);
  const double e_with = ColumnBandError_uT(so, with.map.floors.front(), 0.75, 1.5);
  const double e_without = ColumnBandError_uT(so, without.map.floors.front(), 0.75, 1.5);
  std::printf("world frame: error 0.75-1.5 m from the column %.3f declared, %.3f undeclared\n",
              e_with, e_without);
  EXPECT_LT(e_with, 0.3 * e_without);
  // A floor beyond cgnr_above_nodes takes auto's CGNR for the joint solve
  // (until session 14 the columns' fallback from the tiles was always the
  // direct factorisation).
  MapSolverOptions large = declared;
  large.cgnr_above_nodes = 10;
  const MapSolution cgnr = SolveSurveyMap({track}, {{0, 0.0, SynthGrid()}}, so.earth_enu_uT, large);
  EXPECT_NE(cgnr.summary.linear_solver.find("cgnr"), std::string::npos) << cgnr.summary.linear_solver;
  EXPECT_LT(ColumnBandError_uT(so, cgnr.map.floors.front(), 0.75, 1.5), 0.3 * e_without);
  declared.linear_solver = LinearSolver::kTiled;
  EXPECT_THROW(SolveSurveyMap({track}, {{0, 0.0, SynthGrid()}}, so.earth_enu_uT, declared),
               InputError);
}

// The same riser seen by world-frame samples (the tiled path, and its
// roughness by hold-out): the holes are in those solves too.
TEST(MapSolverTest, TiledSolveKeepsADeclaredCurrentOutOfTheCurlTerm) {
  const SynthOptions so = RiserSurvey();
  const SurveyTrack track = WorldFrameTrack(so);
  ASSERT_EQ(track.frame, MagFrame::kWorld);
  const auto strip_rms = [&](const MapSolverOptions& o, double* current_A) {
    const MapSolution sol = SolveSurveyMap({track}, {{0, 0.0, SynthGrid()}}, so.earth_enu_uT, o);
    EXPECT_NE(sol.summary.linear_solver.find("tiled"), std::string::npos)
        << sol.summary.linear_solver;
    if (current_A != nullptr && !sol.summary.currents.empty())
      *current_A = sol.summary.currents.front().current_A;
    return StripRmsError_uT(so, sol.map.floors.front());
  };
  MapSolverOptions declared;
  declared.vertical_currents = {{0, kRiser_m.x(), kRiser_m.y()}};
  MapSolverOptions declared_holdout = declared;
  declared_holdout.select_roughness = true;
  MapSolverOptions holdout;
  holdout.select_roughness = true;
  double amps = NAN, amps_holdout = NAN;
  const double rms_declared = strip_rms(declared, &amps);
  const double rms_undeclared = strip_rms(MapSolverOptions{}, nullptr);
  const double rms_declared_holdout = strip_rms(declared_holdout, &amps_holdout);
  const double rms_holdout = strip_rms(holdout, nullptr);
  std::printf("tiled: strip RMS %.3f declared (%.2f A), %.3f undeclared; with hold-out %.3f (%.2f "
              "A), %.3f\n",
              rms_declared, amps, rms_undeclared, rms_declared_holdout, amps_holdout, rms_holdout);
  EXPECT_LT(rms_declared, 0.5 * rms_undeclared);
  EXPECT_LT(rms_declared_holdout, 0.5 * rms_holdout);
  EXPECT_NEAR(amps, 10.0, 2.0);
  EXPECT_NEAR(amps_holdout, 10.0, 2.0);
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
  // The corrupted windows are the ones the loss calls outliers, or, fitted
  // with an offset per burst, the episodes' (MapSolverOptions::
  // episode_offsets).
  const MapSolveSummary& rs = robust.solution.summary;
  EXPECT_NEAR(rs.outlier_share + static_cast<double>(rs.episode_windows) /
                                     static_cast<double>(rs.windows),
              0.05, 0.02);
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

// ---- The tiled solve (field_tiles.h) against the joint one -----------------

// World-frame windows of the synthetic dipole field (survey_synth.h) on
// lanes 1 m apart over 40 x 30 m, 0.3 uT noise, 2 % of the windows off by
// 30 uT (outliers for the Cauchy loss).
SurveyTrack WorldLanes(const SynthOptions& so) {
  SurveyTrack t;
  t.frame = MagFrame::kWorld;
  t.mag_noise_uT = 0.3;
  std::mt19937 rng(3);
  std::normal_distribution<double> g(0.0, 0.3 / std::sqrt(8.0));
  for (int k = 0; k <= 30; ++k)
    for (double x = 0.0; x <= 40.0; x += 0.1) {
      TrackSample s;
      s.p_en_m = Eigen::Vector2d(x, k);
      s.t_s = 0.1 * static_cast<double>(t.samples.size());
      s.count = 8;
      s.sigma_pos_m = 0.05;
      // The four dipoles of the synthetic survey repeated every 20 m.
      const Eigen::Vector3d p(std::fmod(x, 20.0), std::fmod(static_cast<double>(k), 10.0), 0.0);
      s.mag_uT = SynthField(so, p) + Eigen::Vector3d(g(rng), g(rng), g(rng));
      if (t.samples.size() % 50 == 17) s.mag_uT += Eigen::Vector3d(30.0, -20.0, 10.0);
      t.samples.push_back(s);
    }
  t.t_end_s = t.samples.back().t_s;
  return t;
}

struct FieldDifference {
  double rms_uT = 0.0, max_uT = 0.0;
};

FieldDifference Difference(const FloorMap& a, const FloorMap& b) {
  FieldDifference d;
  std::size_t n = 0;
  for (const char* l : {layer::kFieldEast, layer::kFieldNorth, layer::kFieldUp}) {
    const std::vector<double>& va = a.FindLayer(l)->values;
    const std::vector<double>& vb = b.FindLayer(l)->values;
    for (std::size_t k = 0; k < va.size(); ++k) {
      d.rms_uT += (va[k] - vb[k]) * (va[k] - vb[k]);
      d.max_uT = std::max(d.max_uT, std::abs(va[k] - vb[k]));
      ++n;
    }
  }
  d.rms_uT = std::sqrt(d.rms_uT / static_cast<double>(n));
  return d;
}

// Tiles of 30 x 30 nodes with 16-node (8 m) margins on a 81 x 61 grid: the
// smoothness truncated at a tile's edge has decayed across the margin, so
// the blended field is the joint one far below the 0.3 uT noise of a sample
// (measured: RMS 0.0006 uT, largest 0.009 uT; the bounds leave a factor of
// 5-8 for other compilers and BLAS).
constexpr double kTiledRms_uT = 0.005;
constexpr double kTiledMax_uT = 0.05;

// The world-frame lanes on a 40 x 30 m grid and their joint Ceres solve,
// converged: the default tolerance stops the joint solve a few hundredths
// of a uT short of the optimum the direct and tiled solves reach. The
// reference of the tests below (solved once per test process).
struct WorldLanesJoint {
  SynthOptions so;
  SurveyTrack track;
  GridSpec grid;
  MapSolverOptions options;  // function_tolerance 1e-6, for both solves
  MapSolution joint;
};

const WorldLanesJoint& JointWorldLanes() {
  static const WorldLanesJoint c = [] {
    WorldLanesJoint w;
    w.track = WorldLanes(w.so);
    w.grid = GridSpec::FromExtent(0.0, 0.0, 40.0, 30.0, 0.5);
    w.options.function_tolerance = 1e-6;
    MapSolverOptions joint = w.options;
    joint.linear_solver = LinearSolver::kSparseCholesky;
    w.joint = SolveSurveyMap({w.track}, {{0, 0.0, w.grid}}, w.so.earth_enu_uT, joint);
    return w;
  }();
  return c;
}

TEST(MapSolverTest, TiledSolveMatchesTheJointSolveOnWorldFrameSamples) {
  const WorldLanesJoint& c = JointWorldLanes();
  const MapSolution& joint = c.joint;
  // Automatic choice (world-frame samples only), tiles of 30 x 30 nodes.
  MapSolverOptions opt = c.options;
  opt.linear_solver = LinearSolver::kAuto;
  opt.tile_above_nodes = 1000;
  opt.tile_core_nodes = 30;
  const MapSolution tiled = SolveSurveyMap({c.track}, {{0, 0.0, c.grid}}, c.so.earth_enu_uT, opt);
  ASSERT_TRUE(tiled.summary.success);
  EXPECT_EQ(tiled.summary.linear_solver.rfind("tiled: 9 tiles", 0), 0u) << tiled.summary.linear_solver;
  const FieldDifference d = Difference(joint.map.floors.front(), tiled.map.floors.front());
  std::printf("tiled vs joint: RMS %.4f uT, max %.4f uT; outliers %.3f / %.3f\n", d.rms_uT,
              d.max_uT, joint.summary.outlier_share, tiled.summary.outlier_share);
  EXPECT_LT(d.rms_uT, kTiledRms_uT);
  EXPECT_LT(d.max_uT, kTiledMax_uT);
  // The robust loss still finds the 2 % of corrupted windows.
  EXPECT_NEAR(tiled.summary.outlier_share, 0.02, 0.005);
  // Every layer is there, as from the joint solve.
  EXPECT_EQ(tiled.map.floors.front().layers.size(), joint.map.floors.front().layers.size());
}

// World-frame samples only: the problem is linear in the field apart from
// the robust loss, so the automatic choice is the direct reweighted solve
// (one tile on a grid this size), and it reaches the joint Ceres solve's
// minimum (same bounds as the tiles above). Body
// tracks keep the joint solve (their heading knots and iron are unknowns).
TEST(MapSolverTest, WorldFrameSamplesTakeTheDirectSolveWithTheSameMinimum) {
  const WorldLanesJoint& c = JointWorldLanes();
  const MapSolution& joint = c.joint;
  MapSolverOptions opt = c.options;
  opt.linear_solver = LinearSolver::kAuto;
  const MapSolution direct = SolveSurveyMap({c.track}, {{0, 0.0, c.grid}}, c.so.earth_enu_uT, opt);
  ASSERT_TRUE(direct.summary.success);
  EXPECT_EQ(direct.summary.linear_solver.rfind("tiled: 1 tiles", 0), 0u)
      << direct.summary.linear_solver;
  const FieldDifference d = Difference(joint.map.floors.front(), direct.map.floors.front());
  std::printf("direct vs joint: RMS %.5f uT, max %.5f uT\n", d.rms_uT, d.max_uT);
  EXPECT_LT(d.rms_uT, kTiledRms_uT);
  EXPECT_LT(d.max_uT, kTiledMax_uT);
  EXPECT_NEAR(direct.summary.outlier_share, joint.summary.outlier_share, 0.002);
}

// Soft iron estimated in the survey (IronEstimation::kAuto without a
// profile): a device with 4 % of horizontal anisotropy and a cross term.
// Held at the identity, that soft iron is a heading-dependent error of the
// map; estimated, the map and S come closer to the truth. The walk is
// level (z up), so only the horizontal block of S is observable, and only
// through the turns and the smoothness between lanes walked both ways.
constexpr double kSoftIronGain = 0.6;  // |S_est - S| below 60 % of |I - S| (horizontal block)

// The vertical scale of S (truth 1): held by its prior at 0.002; without
// it the smoothness shrinks the horizontal map and S_zz drifts to make up
// the trace (1.011 on this survey).
constexpr double kSoftIronAxisScaleTol = 0.005;

TEST(MapSolverTest, EstimatesTheSoftIronWhenNoProfileIsGiven) {
  SynthOptions so;
  so.soft_iron << 1.04, 0.02, 0.0, 0.02, 0.96, 0.0, 0.0, 0.0, 1.0;  // trace 3
  MapSolverOptions held;
  held.iron = IronEstimation::kHard;
  const SynthErrors h = SolveSynth(so, held);
  const SynthErrors e = SolveSynth(so, MapSolverOptions{});  // auto: hard and soft
  ASSERT_TRUE(e.solution.summary.success) << e.solution.summary.message;
  const TrackSolution& t = e.solution.summary.tracks.front();
  const Eigen::Matrix2d S = so.soft_iron.topLeftCorner<2, 2>();
  const double err_est = (t.soft_iron.topLeftCorner<2, 2>() - S).norm();
  const double err_id = (Eigen::Matrix2d::Identity() - S).norm();
  std::printf("soft iron: |S - S_true| %.4f (identity: %.4f); deviation %.3f deg (S held: %.3f), "
              "horizontal %.3f uT (S held: %.3f)\n",
              err_est, err_id, e.deviation_median_deg, h.deviation_median_deg,
              e.horizontal_median_uT, h.horizontal_median_uT);
  EXPECT_LT(err_est, kSoftIronGain * err_id);
  EXPECT_LT(e.horizontal_median_uT, h.horizontal_median_uT);
  EXPECT_LT(e.deviation_median_deg, kDeviationTol_deg);
  // The isotropic scale is the map's and stays where the prior put it.
  EXPECT_NEAR(t.soft_iron.trace(), 3.0, 10.0 * 3.0 * MapSolverOptions{}.soft_iron_scale_sigma);
  // With the axis prior, so does the split between the vertical and the
  // horizontal plane (SoftIronAxisScaleCost), which a level walk cannot
  // observe either (without it S_zz = 1.011 here).
  MapSolverOptions axis;
  axis.soft_iron_axis_scale_sigma = 0.002;
  const SynthErrors x = SolveSynth(so, axis);
  ASSERT_TRUE(x.solution.summary.success) << x.solution.summary.message;
  EXPECT_NEAR(x.solution.summary.tracks.front().soft_iron(2, 2), 1.0, kSoftIronAxisScaleTol);
}

// Bursts of corrupted samples against the device iron: under the Cauchy
// loss each corrupted window still pulls with c^2 / r, and hundreds of them
// move the weakly observed soft iron. Dropped at the robust solution, the
// corrupted survey gives the clean survey's iron and heading offset. 3 %
// soft iron as the demo device; bursts of 40 uT (about 100 window sigmas,
// beyond the 10-scale drop threshold) over 5 % of the time.
constexpr double kBurstIronTol_uT = 0.15;    // hard iron, corrupted vs clean (horizontal)
constexpr double kBurstSoftIronTol = 0.004;  // soft iron element, corrupted vs clean
constexpr double kBurstOffsetTol_deg = 0.1;  // heading offset, corrupted vs clean

TEST(MapSolverTest, BurstsOfCorruptedSamplesAreDroppedBeforeTheIronSettles) {
  SynthOptions clean;
  clean.soft_iron << 1.03, 0.02, 0.0, 0.02, 0.97, 0.0, 0.0, 0.0, 1.0;
  SynthOptions bad = clean;
  bad.outlier_fraction = 0.05;
  bad.outlier_uT = 40.0;
  bad.burst_s = 2.0;
  // One stage at 3 uT/m, where a kept burst bends the solution: at the
  // defaults (8 uT/m after a start at 3, the travel sigmas estimated again
  // after the switch) the same bursts kept under the loss move the heading
  // offset by only 0.017 deg, and the test could not see the dropping
  // (MapSolverTest.ARoughMapStartsSmoothSoBurstsAreNotFitted checks the
  // start).
  MapSolverOptions base;
  base.curvature_roughness_uT_per_m = 3.0;
  base.start_curvature_roughness_uT_per_m = 0.0;
  const SynthErrors ref = SolveSynth(clean, base);
  const SynthErrors dropped = SolveSynth(bad, base);
  MapSolverOptions keep = base;
  keep.drop_outlier_scales = 0.0;
  const SynthErrors kept = SolveSynth(bad, keep);
  const TrackSolution& r = ref.solution.summary.tracks.front();
  const TrackSolution& d = dropped.solution.summary.tracks.front();
  const TrackSolution& k = kept.solution.summary.tracks.front();
  const auto soft_diff = [](const TrackSolution& a, const TrackSolution& b) {
    return (a.soft_iron - b.soft_iron).cwiseAbs().maxCoeff();
  };
  std::printf("vs clean: dropped |dh| %.3f uT |dS| %.4f d offset %.3f deg (%zu windows dropped, "
              "%zu in episodes); "
              "kept |dh| %.3f uT |dS| %.4f d offset %.3f deg\n",
              (d.hard_iron_uT - r.hard_iron_uT).head<2>().norm(), soft_diff(d, r),
              std::abs(d.heading_offset_deg - r.heading_offset_deg),
              dropped.solution.summary.dropped_windows, dropped.solution.summary.episode_windows,
              (k.hard_iron_uT - r.hard_iron_uT).head<2>().norm(), soft_diff(k, r),
              std::abs(k.heading_offset_deg - r.heading_offset_deg));
  ASSERT_TRUE(dropped.solution.summary.success) << dropped.solution.summary.message;
  EXPECT_EQ(ref.solution.summary.dropped_windows, 0u);  // nothing to drop in a clean survey
  EXPECT_EQ(ref.solution.summary.episodes, 0u);
  // The bursts' windows are dropped or, fitted with an offset each, kept
  // as episodes (MapSolverOptions::episode_offsets): either way found.
  const double share = static_cast<double>(dropped.solution.summary.dropped_windows +
                                           dropped.solution.summary.episode_windows) /
                       static_cast<double>(dropped.solution.summary.windows);
  EXPECT_NEAR(share, bad.outlier_fraction, 0.02);
  EXPECT_LT((d.hard_iron_uT - r.hard_iron_uT).head<2>().norm(), kBurstIronTol_uT);
  EXPECT_LT(soft_diff(d, r), kBurstSoftIronTol);
  EXPECT_LT(std::abs(d.heading_offset_deg - r.heading_offset_deg), kBurstOffsetTol_deg);
  // Kept under the loss, the same bursts do move the heading offset beyond
  // the tolerance (0.15 deg): the test sees the dropping, not luck.
  EXPECT_GT(std::abs(k.heading_offset_deg - r.heading_offset_deg), kBurstOffsetTol_deg);
  EXPECT_LT(dropped.horizontal_median_uT, 1.1 * ref.horizontal_median_uT + 0.02);
  // The drop alone (episodes off): the bursts' windows are all dropped, and
  // the iron and heading hold as well.
  MapSolverOptions drop_only = base;
  drop_only.episode_offsets = false;
  const SynthErrors only = SolveSynth(bad, drop_only);
  ASSERT_TRUE(only.solution.summary.success) << only.solution.summary.message;
  const TrackSolution& o = only.solution.summary.tracks.front();
  EXPECT_EQ(only.solution.summary.episode_windows, 0u);
  EXPECT_NEAR(static_cast<double>(only.solution.summary.dropped_windows) /
                  static_cast<double>(only.solution.summary.windows),
              bad.outlier_fraction, 0.02);
  EXPECT_LT((o.hard_iron_uT - r.hard_iron_uT).head<2>().norm(), kBurstIronTol_uT);
  EXPECT_LT(soft_diff(o, r), kBurstSoftIronTol);
  EXPECT_LT(std::abs(o.heading_offset_deg - r.heading_offset_deg), kBurstOffsetTol_deg);
}

// Disturbance episodes (MapSolverOptions::episode_offsets): bursts of a
// constant offset (2 s, 40 uT, body frame: a phone call) on lanes 2 m
// apart. Dropped, each burst leaves a 2-m hole in its lane that the map
// fills from the lanes beside it; fitted with an offset per burst, the
// burst's windows still give the field's variation along the lane. The
// clean survey is the same log with the offsets taken out again (the same
// noise), so the difference of the two maps is what the bursts did to the
// map. Judged at the nodes within 1 m of the bursts' path. An episode's
// level (its offset) is pinned by the windows at its two ends, to about
// what the bilinear grid cannot represent there (model_sigma_uT 0.3 over
// the few windows of a boundary cell): the tolerances.
constexpr double kEpisodeMapTol_uT = 0.25;    // RMS of corrupted minus clean map there
constexpr double kEpisodeOffsetTol_uT = 0.5;  // per component, of a 40-uT offset

// The survey of the episode tests: five lanes 2 m apart, 10 % of the time
// in 2-s bursts of 40 uT.
SynthOptions EpisodeBurstSurvey() {
  SynthOptions so;
  so.lane_spacing_m = 2.0;
  so.lanes = 5;
  so.outlier_fraction = 0.1;
  so.outlier_uT = 40.0;
  so.burst_s = 2.0;
  return so;
}

TEST(MapSolverTest, BurstsFittedWithAnOffsetEachGiveTheCleanMap) {
  const SynthOptions bad = EpisodeBurstSurvey();
  const test::SynthSurvey s_bad = MakeSynthSurvey(bad);
  SensorLog clean_log = s_bad.log;
  const auto burst_of = [&](double t) {
    for (std::size_t b = 0; b < s_bad.burst_start_s.size(); ++b)
      if (t >= s_bad.burst_start_s[b] && t < s_bad.burst_start_s[b] + bad.burst_s)
        return static_cast<int>(b);
    return -1;
  };
  for (Vec3Sample& m : clean_log.mag_uT) {
    const int b = burst_of(m.t_s);
    if (b >= 0) m.v -= s_bad.burst_offset_body_uT[static_cast<std::size_t>(b)];
  }
  // The nodes within 1 m of the path during a burst.
  const GridSpec g = SynthGrid();
  std::vector<std::size_t> near;
  for (std::size_t k = 0; k < g.NodeCount(); ++k)
    for (std::size_t i = 0; i < s_bad.path.size(); ++i)
      if (burst_of(s_bad.log.mag_uT[i].t_s) >= 0 &&
          (s_bad.path[i] - g.NodePosition(k)).norm() <= 1.0) {
        near.push_back(k);
        break;
      }
  ASSERT_GT(near.size(), 20u);
  const auto solve = [&](const SensorLog& log, const MapSolverOptions& opt) {
    SurveyTrack track = BuildSurveyTrack(log, TrackOptions{}, nullptr);
    track.id = 1;
    return SolveSurveyMap({track}, {{0, 0.0, g}}, bad.earth_enu_uT, opt);
  };
  MapSolverOptions with;
  MapSolverOptions without = with;
  without.episode_offsets = false;
  const MapSolution ref = solve(clean_log, with);
  const MapSolution ep = solve(s_bad.log, with);
  const MapSolution drop = solve(s_bad.log, without);
  ASSERT_TRUE(ep.summary.success) << ep.summary.message;
  ASSERT_TRUE(drop.summary.success) << drop.summary.message;
  // RMS of the field vector difference from the clean map at those nodes,
  // and the RMS error of the clean map there against the truth.
  const auto diff_rms = [&](const MapSolution& sol) {
    double q = 0.0;
    for (std::size_t k : near) {
      Eigen::Vector3d d;
      int a = 0;
      for (const char* name : {layer::kFieldEast, layer::kFieldNorth, layer::kFieldUp}) {
        d[a++] = sol.map.floors.front().FindLayer(name)->values[k] -
                 ref.map.floors.front().FindLayer(name)->values[k];
      }
      q += d.squaredNorm();
    }
    return std::sqrt(q / static_cast<double>(near.size()));
  };
  const double d_ep = diff_rms(ep), d_drop = diff_rms(drop);
  std::printf("%zu bursts, %zu nodes within 1 m: map minus clean map RMS %.3f uT with episodes "
              "(%zu episodes, %zu windows; %zu dropped), %.3f uT dropped (%zu windows)\n",
              s_bad.burst_start_s.size(), near.size(), d_ep, ep.summary.episodes,
              ep.summary.episode_windows, ep.summary.dropped_windows, d_drop,
              drop.summary.dropped_windows);
  EXPECT_EQ(ref.summary.episodes, 0u);
  ASSERT_EQ(ep.summary.episodes, s_bad.burst_start_s.size());
  // Each burst is an episode, its offset recovered.
  for (const EpisodeSolution& e : ep.summary.tracks.front().episodes) {
    const int b = burst_of(0.5 * (e.t_begin_s + e.t_end_s));
    ASSERT_GE(b, 0) << "an episode at " << e.t_begin_s << " s outside every burst";
    const Eigen::Vector3d d =
        e.offset_body_uT - s_bad.burst_offset_body_uT[static_cast<std::size_t>(b)];
    std::printf("  episode %.2f-%.2f s, %zu windows, offset error %.2f %.2f %.2f uT\n",
                e.t_begin_s, e.t_end_s, e.windows, d.x(), d.y(), d.z());
    EXPECT_LT(d.cwiseAbs().maxCoeff(), kEpisodeOffsetTol_uT);
  }
  EXPECT_LT(d_ep, kEpisodeMapTol_uT);
  // Dropped instead, the same bursts move the map there beyond the
  // tolerance: the test sees the offsets, not luck.
  EXPECT_GT(d_drop, kEpisodeMapTol_uT);
}

// A disturbance that is not an offset (an elevator approaching: 20 to 60
// uT over 2 s) is found as a run of outliers like a burst, but a constant
// offset leaves its windows far beyond the loss scale: the episode is
// dropped after all, and the map is the one without those windows.
constexpr double kRampMapTol_uT = 0.05;  // RMS, against the solve that drops the bursts at once

TEST(MapSolverTest, ADisturbanceThatIsNotAnOffsetIsDroppedAfterAll) {
  const SynthOptions bad = EpisodeBurstSurvey();
  test::SynthSurvey s = MakeSynthSurvey(bad);
  // Each burst's offset o becomes a ramp from o / 2 to 3 o / 2.
  for (Vec3Sample& m : s.log.mag_uT)
    for (std::size_t b = 0; b < s.burst_start_s.size(); ++b) {
      const double u = (m.t_s - s.burst_start_s[b]) / bad.burst_s;
      if (u >= 0.0 && u < 1.0) m.v += (u - 0.5) * s.burst_offset_body_uT[b];
    }
  SurveyTrack track = BuildSurveyTrack(s.log, TrackOptions{}, nullptr);
  track.id = 1;
  const GridSpec g = SynthGrid();
  MapSolverOptions without;
  without.episode_offsets = false;
  const MapSolution with_ep = SolveSurveyMap({track}, {{0, 0.0, g}}, bad.earth_enu_uT);
  const MapSolution drop = SolveSurveyMap({track}, {{0, 0.0, g}}, bad.earth_enu_uT, without);
  ASSERT_TRUE(with_ep.summary.success) << with_ep.summary.message;
  double q = 0.0;
  std::size_t n = 0;
  const std::vector<double>& cov = drop.map.floors.front().FindLayer(layer::kCoverage)->values;
  for (std::size_t k = 0; k < g.NodeCount(); ++k) {
    if (!(cov[k] <= 1.0)) continue;
    for (const char* name : {layer::kFieldEast, layer::kFieldNorth, layer::kFieldUp}) {
      const double d = with_ep.map.floors.front().FindLayer(name)->values[k] -
                       drop.map.floors.front().FindLayer(name)->values[k];
      q += d * d;
    }
    ++n;
  }
  const double rms = std::sqrt(q / static_cast<double>(n));
  std::printf("ramps: %zu episodes kept, %zu windows dropped (%zu without episodes); map minus "
              "the dropping solve's RMS %.4f uT over %zu nodes\n",
              with_ep.summary.episodes, with_ep.summary.dropped_windows,
              drop.summary.dropped_windows, rms, n);
  EXPECT_EQ(with_ep.summary.episodes, 0u);
  EXPECT_EQ(with_ep.summary.episode_windows, 0u);
  EXPECT_GT(with_ep.summary.dropped_windows, drop.summary.dropped_windows / 2);
  EXPECT_LT(rms, kRampMapTol_uT);
}

// The direction-of-travel sigma is a guess of the track builder; the
// variance component estimate measures it from the walk. The synthetic
// walk has no sway (its travel directions are good to a few hundredths of
// a degree), so white noise of a known sigma added to them is what the
// estimate must find, whatever sigma the track was built with.
constexpr double kInjectedHeadingNoise_deg = 1.5;
constexpr double kSigmaEstimateRelTol = 0.3;  // a robust scale from ~80 observations

TEST(MapSolverTest, HeadingSigmaIsEstimatedFromTheWalk) {
  const SynthOptions so;
  const test::SynthSurvey s = MakeSynthSurvey(so);
  SurveyTrack track = BuildSurveyTrack(s.log, TrackOptions{}, nullptr);
  track.id = 1;
  std::mt19937 rng(3);
  std::normal_distribution<double> noise(0.0, DegToRad(kInjectedHeadingNoise_deg));
  for (HeadingObservation& h : track.headings) h.travel_azimuth_rad += noise(rng);
  // Built 3x too small to 4x too large (the factor is bounded to [0.2, 4]).
  for (double built_deg : {0.5, 4.0, 6.0}) {
    SurveyTrack t = track;
    for (HeadingObservation& h : t.headings) h.sigma_rad = DegToRad(built_deg);
    const MapSolution sol = SolveSurveyMap({t}, {{0, 0.0, SynthGrid()}}, so.earth_enu_uT);
    const double f = sol.summary.tracks.front().heading_sigma_factor;
    std::printf("heading sigma built %.1f deg: factor %.3f, estimated %.2f deg (%zu observations)\n",
                built_deg, f, built_deg * f, t.headings.size());
    EXPECT_NEAR(built_deg * f, kInjectedHeadingNoise_deg,
                kSigmaEstimateRelTol * kInjectedHeadingNoise_deg);
  }
  MapSolverOptions opt;
  opt.estimate_heading_sigma = false;
  const MapSolution fixed = SolveSurveyMap({track}, {{0, 0.0, SynthGrid()}}, so.earth_enu_uT, opt);
  EXPECT_EQ(fixed.summary.tracks.front().heading_sigma_factor, 1.0);
}

// A body track: the headings and the hard iron come from the coarse global
// solve (1 m here), the field from the tiles; the map matches the joint
// one within a fraction of the sample noise (the headings differ by the
// coarse grid's resolution error; measured RMS 0.026 uT, largest 0.09 uT),
// and both recover the truth.
constexpr double kTiledBodyRms_uT = 0.08;

TEST(MapSolverTest, TiledSolveOfABodyTrackTakesHeadingsFromTheCoarseSolve) {
  const SynthOptions so;
  MapSolverOptions opt;
  opt.linear_solver = LinearSolver::kSparseCholesky;
  const SynthErrors joint = SolveSynth(so, opt);
  opt.linear_solver = LinearSolver::kTiled;
  opt.tile_core_nodes = 16;
  opt.tile_coarse_nodes = 400;
  const SynthErrors tiled = SolveSynth(so, opt);
  ASSERT_TRUE(tiled.solution.summary.success);
  EXPECT_NE(tiled.solution.summary.linear_solver.find("global solve at 1 m"), std::string::npos)
      << tiled.solution.summary.linear_solver;
  const FieldDifference d =
      Difference(joint.solution.map.floors.front(), tiled.solution.map.floors.front());
  std::printf("body, tiled vs joint: RMS %.4f uT, max %.4f uT; deviation %.3f / %.3f deg\n",
              d.rms_uT, d.max_uT, joint.deviation_median_deg, tiled.deviation_median_deg);
  EXPECT_LT(d.rms_uT, kTiledBodyRms_uT);
  EXPECT_LT(tiled.deviation_median_deg, kDeviationTol_deg);
  EXPECT_LT(tiled.horizontal_median_uT, kHorizontalTol_uT);
  EXPECT_NEAR(tiled.solution.summary.tracks.front().mean_gyro_bias_deg_s,
              RadToDeg(so.gyro_bias_z_radps), kGyroBiasTol_deg_s);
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

// The options' own check names the first unusable option, and the solve
// refuses such options with an InputError naming it (before any work).
TEST(MapSolverTest, OptionsThatCannotBeSolvedWithAreNamed) {
  EXPECT_TRUE(MapSolverOptions{}.Validate().empty());
  const auto bad = [](auto&& set) {
    MapSolverOptions o;
    set(o);
    return o.Validate().Text();
  };
  EXPECT_EQ(bad([](MapSolverOptions& o) { o.loss_scale = 0.0; }), "loss_scale: must be > 0");
  EXPECT_EQ(bad([](MapSolverOptions& o) { o.curvature_roughness_uT_per_m = NAN; }),
            "curvature_roughness_uT_per_m: must be > 0");
  EXPECT_EQ(bad([](MapSolverOptions& o) { o.model_sigma_uT = -0.1; }), "model_sigma_uT: must be >= 0");
  EXPECT_EQ(bad([](MapSolverOptions& o) { o.drop_outlier_scales = 0.5; }),
            "drop_outlier_scales: must be 0 (off) or >= 1 (loss scales)");
  EXPECT_EQ(bad([](MapSolverOptions& o) { o.heading_sigma_factor_min = 5.0; }),
            "heading_sigma_factor_max: must be >= heading_sigma_factor_min");
  EXPECT_EQ(bad([](MapSolverOptions& o) { o.tile_core_nodes = 4; }), "tile_core_nodes: must be >= 8");
  EXPECT_EQ(bad([](MapSolverOptions& o) { o.num_threads = -1; }), "num_threads: must be >= 0");
  EXPECT_EQ(bad([](MapSolverOptions& o) { o.max_iterations = -1; }), "max_iterations: must be >= 0");
  // 100000 had run for hours in the patch inversions.
  EXPECT_EQ(bad([](MapSolverOptions& o) { o.uncertainty.patch_radius = 21; }),
            "patch_radius: must be within 0 .. 20 nodes");
  EXPECT_EQ(bad([](MapSolverOptions& o) { o.uncertainty.patch_radius = 20; }), "");
  EXPECT_EQ(bad([](MapSolverOptions& o) { o.current_radius_m = 0.0; }),
            "current_radius_m: must be > 0");
  EXPECT_EQ(bad([](MapSolverOptions& o) { o.vertical_currents = {{0, 1.0, NAN}}; }),
            "vertical_currents: a location is not finite");
  // Off switches stay valid.
  EXPECT_EQ(bad([](MapSolverOptions& o) {
              o.curl_sigma_uT = 0.0;
              o.drop_outlier_scales = 0.0;
              o.start_curvature_roughness_uT_per_m = 0.0;
              o.num_threads = 0;  // one thread
            }),
            "");

  const test::SynthSurvey s = MakeSynthSurvey(SynthOptions{});
  const SurveyTrack track = BuildSurveyTrack(s.log, TrackOptions{}, nullptr);
  MapSolverOptions o;
  o.knot_interval_s = 0.0;  // would divide the track into infinitely many knots
  try {
    SolveSurveyMap({track}, {{0, 0.0, SynthGrid()}}, Eigen::Vector3d(1, 22, -42), o);
    ADD_FAILURE() << "no InputError";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("knot_interval_s"), std::string::npos) << e.what();
  }
  // A current outside the grid of its floor; on a floor not solved it is ignored.
  o = MapSolverOptions{};
  o.vertical_currents = {{0, 30.0, 3.0}};
  try {
    SolveSurveyMap({track}, {{0, 0.0, SynthGrid()}}, Eigen::Vector3d(1, 22, -42), o);
    ADD_FAILURE() << "no InputError";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("vertical_currents"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("outside the grid of floor 0"), std::string::npos)
        << e.what();
  }
  o.vertical_currents = {{1, 30.0, 3.0}};
  EXPECT_TRUE(
      SolveSurveyMap({track}, {{0, 0.0, SynthGrid()}}, Eigen::Vector3d(1, 22, -42), o)
          .summary.currents.empty());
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

// Lines walked s apart leave the nodes between them up to s/2 from a
// sample: over the surveyed area (the hull of the samples, without the
// margin beyond it) the median is ~s/4 and the 90th percentile ~0.45 s.
// Collinear samples span no area.
TEST(MapLayersTest, SurveyCoverageReadsTheLineSpacing) {
  const GridSpec g = GridSpec::FromExtent(-5, -5, 45, 35, 0.25);
  for (const double s : {1.0, 2.5}) {
    std::vector<Eigen::Vector2d> pts;
    for (double y = 0.0; y <= 30.0 + 1e-9; y += s)
      for (double x = 0.0; x <= 40.0; x += 0.2) pts.emplace_back(x, y);
    const SurveyCoverage c = SurveyCoverageOf(g, pts, DistanceToNearest(g, pts));
    EXPECT_GT(c.nodes, 15000u) << s;  // the 40 x 30 m inside, not the 5-m margin
    EXPECT_LT(c.nodes, 21000u) << s;
    EXPECT_NEAR(c.p50_m, 0.25 * s, 0.06 * s) << s;
    EXPECT_NEAR(c.p90_m, 0.45 * s, 0.06 * s) << s;
  }
  std::vector<Eigen::Vector2d> line;
  for (double x = 0.0; x <= 40.0; x += 0.2) line.emplace_back(x, 3.0);
  const SurveyCoverage none = SurveyCoverageOf(g, line, DistanceToNearest(g, line));
  EXPECT_EQ(none.nodes, 0u);
  EXPECT_TRUE(std::isnan(none.p90_m));
  // One place three times, two places repeated: no area either.
  const std::vector<Eigen::Vector2d> one(3, Eigen::Vector2d(5.0, 5.0));
  EXPECT_EQ(SurveyCoverageOf(g, one, DistanceToNearest(g, one)).nodes, 0u);
  const std::vector<Eigen::Vector2d> two = {{1.0, 1.0}, {9.0, 4.0}, {1.0, 1.0}, {9.0, 4.0}};
  EXPECT_EQ(SurveyCoverageOf(g, two, DistanceToNearest(g, two)).nodes, 0u);
  // A position that is not a number is left out of the hull.
  std::vector<Eigen::Vector2d> square = {{0.0, 0.0}, {10.0, 0.0}, {10.0, 10.0}, {0.0, 10.0}};
  const std::vector<double> cov = DistanceToNearest(g, square);
  const SurveyCoverage clean = SurveyCoverageOf(g, square, cov);
  square.emplace_back(NAN, 3.0);
  const SurveyCoverage with_nan = SurveyCoverageOf(g, square, cov);
  EXPECT_GT(clean.nodes, 0u);
  EXPECT_EQ(with_nan.nodes, clean.nodes);
  EXPECT_EQ(with_nan.p90_m, clean.p90_m);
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

// ---- The roughness by hold-out (MapSolverOptions::select_roughness) -------

// World-frame windows on lanes 1 m apart over 20 x 10 m of the field
//   F = F0 + a (sin(2 pi x / lx) cos(2 pi y / ly), cos(2 pi x / lx), 0.5 sin(2 pi y / ly)),
// one sample per window with `noise_uT` of white noise.
struct WaveField {
  double a_uT = 5.0, lx_m = 10.0, ly_m = 16.0, noise_uT = 0.5;
  Eigen::Vector3d At(const Eigen::Vector2d& p) const {
    const double cx = 2.0 * kPi * p.x() / lx_m, cy = 2.0 * kPi * p.y() / ly_m;
    return Eigen::Vector3d(2.0, 22.0, -42.0) +
           a_uT * Eigen::Vector3d(std::sin(cx) * std::cos(cy), std::cos(cx), 0.5 * std::sin(cy));
  }
};

SurveyTrack WaveLanes(const WaveField& f) {
  SurveyTrack t;
  t.frame = MagFrame::kWorld;
  t.mag_noise_uT = f.noise_uT;
  std::mt19937 rng(7);
  std::normal_distribution<double> g(0.0, f.noise_uT);
  for (int k = 0; k <= 10; ++k)
    for (double x = 0.0; x <= 20.0; x += 0.1) {
      TrackSample s;
      s.p_en_m = Eigen::Vector2d(k % 2 == 0 ? x : 20.0 - x, k);
      s.t_s = 0.1 * static_cast<double>(t.samples.size());
      s.count = 1;
      s.sigma_pos_m = 0.02;
      s.mag_uT = f.At(s.p_en_m) + Eigen::Vector3d(g(rng), g(rng), g(rng));
      t.samples.push_back(s);
    }
  t.t_end_s = t.samples.back().t_s;
  return t;
}

// RMS field error of the map between the lanes (y = k + 1/2), the map's job.
double BetweenLaneRms_uT(const FloorMap& m, const WaveField& f) {
  double sq = 0.0;
  std::size_t n = 0;
  for (int k = 0; k < 10; ++k)
    for (double x = 0.5; x <= 19.5; x += 0.25) {
      const Eigen::Vector2d p(x, k + 0.5);
      sq += (m.LookupField(p).field_enu_uT - f.At(p)).squaredNorm();
      ++n;
    }
  return std::sqrt(sq / static_cast<double>(n));
}

// Started a factor of 16 away from a good roughness, the hold-out moves it
// by at least a factor of 2 the right way (not more than roughness_factor_max)
// and the map between the lanes is better than with the roughness it was
// given. Fixed seed; the errors are printed.
constexpr double kMinRoughnessStep = 2.0;

void ExpectRoughnessMovesToward(const WaveField& f, double rho0, bool up) {
  const SurveyTrack t = WaveLanes(f);
  const GridSpec g = GridSpec::FromExtent(-1.0, -1.0, 21.0, 11.0, 0.5);
  MapSolverOptions fixed;
  fixed.curvature_roughness_uT_per_m = rho0;
  MapSolverOptions sel = fixed;
  sel.select_roughness = true;
  const Eigen::Vector3d f0(2.0, 22.0, -42.0);
  const MapSolution a = SolveSurveyMap({t}, {{0, 0.0, g}}, f0, fixed);
  const MapSolution b = SolveSurveyMap({t}, {{0, 0.0, g}}, f0, sel);
  ASSERT_TRUE(b.summary.success) << b.summary.message;
  const double rho = b.summary.curvature_roughness_uT_per_m;
  const double ea = BetweenLaneRms_uT(a.map.floors.front(), f);
  const double eb = BetweenLaneRms_uT(b.map.floors.front(), f);
  std::printf("rho %.3g -> %.3g uT/m (%zu candidates); between lanes %.3f -> %.3f uT\n", rho0,
              rho, b.summary.roughness_candidates_uT_per_m.size(), ea, eb);
  EXPECT_EQ(a.summary.curvature_roughness_uT_per_m, rho0);
  EXPECT_TRUE(a.summary.roughness_candidates_uT_per_m.empty());
  ASSERT_EQ(b.summary.roughness_candidates_uT_per_m.size(),
            b.summary.roughness_holdout_scores.size());
  EXPECT_GE(b.summary.roughness_candidates_uT_per_m.size(), 3u);
  if (up) {
    EXPECT_GE(rho, kMinRoughnessStep * rho0);
  } else {
    EXPECT_LE(rho, rho0 / kMinRoughnessStep);
  }
  EXPECT_LE(std::max(rho / rho0, rho0 / rho), sel.roughness_factor_max * (1.0 + 1e-9));
  EXPECT_LT(eb, ea);
}

TEST(MapSolverTest, RoughnessByHoldOutSmoothsANoisySmoothField) {
  WaveField f;
  f.lx_m = 16.0;
  f.noise_uT = 1.5;
  ExpectRoughnessMovesToward(f, 48.0, false);
}

TEST(MapSolverTest, RoughnessByHoldOutFollowsARoughField) {
  WaveField f;
  f.lx_m = 2.5;
  f.ly_m = 8.0;
  f.noise_uT = 0.2;
  ExpectRoughnessMovesToward(f, 0.75, true);
}

// The demo building's survey simulated for `duration_s`, with the truth as
// its reference trajectory (every 10th truth row).
struct DemoSurvey {
  GeomagneticModel model = GeomagneticModel::LoadDefault();
  sim::Scenario scenario;
  std::unique_ptr<sim::MagneticScene> scene;
  sim::RouteSimulation sim;

  // The device's mean height over the walk (the map's plane).
  double MeanHeight_m() const {
    double h = 0.0;
    for (const sim::TruthRow& t : sim.truth) h += t.pose.p_enu_m.z();
    return h / static_cast<double>(sim.truth.size());
  }
};

std::unique_ptr<DemoSurvey> SimulateDemoSurvey(double duration_s) {
  auto d = std::make_unique<DemoSurvey>();
  d->scenario = sim::LoadScenario(test::SourcePath("maps/demo-building.yaml"));
  d->scene = std::make_unique<sim::MagneticScene>(sim::BuildScene(d->scenario, d->model));
  for (const sim::RouteSpec& r : d->scenario.routes)
    if (r.name == "survey") d->sim = sim::SimulateScenarioRoute(d->scenario, *d->scene, r, 1, duration_s);
  d->sim.log.reference.clear();
  for (std::size_t k = 0; k < d->sim.truth.size(); k += 10) {
    ReferencePoint r;
    r.t_s = d->sim.truth[k].t_s;
    r.has_local = true;
    r.east_m = d->sim.truth[k].pose.p_enu_m.x();
    r.north_m = d->sim.truth[k].pose.p_enu_m.y();
    d->sim.log.reference.push_back(r);
  }
  return d;
}

// The uncertainty calibration of the issue: on the simulator's truth,
// |delta - delta_true| <= 2 sigma at >= 90 % of the nodes within 1 m of the
// survey path. The first four minutes of the demo building's survey (its
// southern lanes, past the racks, the UPS and the columns).
constexpr double kFieldWithin2SigmaMin = 0.90;
constexpr double kFieldWithin2SigmaMax = 0.99;

TEST(MapSolverTest, DeviationUncertaintyIsCalibratedOnSimulatorTruth) {
  const std::unique_ptr<DemoSurvey> d = SimulateDemoSurvey(240.0);
  ASSERT_FALSE(d->sim.truth.empty());  // the scenario has its survey route
  const sim::MagneticScene& scene = *d->scene;
  const SurveyTrack track = BuildSurveyTrack(d->sim.log, TrackOptions{}, nullptr);
  const GridSpec g = GridSpec::FromExtent(-1.0, -1.0, 57.0, 11.0, 0.5);
  const Eigen::Vector3d earth = scene.earth().f0_enu_uT;
  const MapSolution sol = SolveSurveyMap({track}, {{0, 0.0, g}}, earth);
  const FloorMap& f = sol.map.floors.front();
  const double h = d->MeanHeight_m();
  const double decl0 = std::atan2(earth.x(), earth.y());
  const std::vector<double>& cov = f.FindLayer(layer::kCoverage)->values;
  const std::vector<double>& dev = f.FindLayer(layer::kDeviation)->values;
  const std::vector<double>& sig = f.FindLayer(layer::kSigmaDeviation)->values;
  const std::vector<double>* field[3] = {&f.FindLayer(layer::kFieldEast)->values,
                                         &f.FindLayer(layer::kFieldNorth)->values,
                                         &f.FindLayer(layer::kFieldUp)->values};
  const std::vector<double>* field_sigma[3] = {&f.FindLayer(layer::kSigmaFieldEast)->values,
                                               &f.FindLayer(layer::kSigmaFieldNorth)->values,
                                               &f.FindLayer(layer::kSigmaFieldUp)->values};
  std::size_t n = 0, within = 0, field_within[3] = {0, 0, 0};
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
    for (int a = 0; a < 3; ++a)
      field_within[a] += std::abs((*field[a])[k] - t[a]) <= 2.0 * (*field_sigma[a])[k] ? 1 : 0;
  }
  std::printf("field within 2 sigma: E %zu N %zu U %zu of %zu nodes\n", field_within[0],
              field_within[1], field_within[2], n);
  std::printf("within 2 sigma: %zu of %zu nodes, median sigma %.2f deg\n", within, n, Median(sigmas));
  ASSERT_GT(n, 1000u);
  EXPECT_GE(static_cast<double>(within) / static_cast<double>(n), 0.90);
  // And not by being useless: the typical sigma stays a few degrees.
  EXPECT_LT(Median(sigmas), 6.0);
  // The field sigma per component too, neither overconfident nor so wide
  // that every node is inside (a Gaussian gives 95.4 % within 2 sigma).
  for (int a = 0; a < 3; ++a) {
    const double share = static_cast<double>(field_within[a]) / static_cast<double>(n);
    EXPECT_GE(share, kFieldWithin2SigmaMin) << "component " << a;
    EXPECT_LE(share, kFieldWithin2SigmaMax) << "component " << a;
  }
}

// RMS angle (deg) between the windows' vertical in the body frame and the
// truth's at the window time.
double WindowTiltErrorRms_deg(const SurveyTrack& track, const std::vector<sim::TruthRow>& truth) {
  std::size_t k = 0;
  double sum = 0.0;
  for (const TrackSample& w : track.samples) {
    while (k + 1 < truth.size() && truth[k + 1].t_s <= w.t_s) ++k;
    const Eigen::Vector3d up_truth = truth[k].pose.R_enu_body.transpose() * Eigen::Vector3d::UnitZ();
    const Eigen::Vector3d up = (w.R_lvl_body.transpose() * Eigen::Vector3d::UnitZ()).normalized();
    sum += std::pow(std::acos(std::min(1.0, up.dot(up_truth))), 2);
  }
  return RadToDeg(std::sqrt(sum / static_cast<double>(track.samples.size())));
}

// The attitude filter's causal tilt follows the low-frequency part of the
// walking accelerations (0.85 deg RMS over the whole demo survey); the
// offline smoothing (TrackOptions::tilt_half_window_s) takes the vertical
// from the specific force over whole strides, rotated by the gyro, less the
// reference's acceleration in the turns: 0.07 deg over the whole survey.
constexpr double kSmoothedTiltMax_deg = 0.2;
constexpr double kFilterTiltMin_deg = 0.5;

TEST(SurveyTrackTest, TiltIsSmoothedOfflineAgainstTheWalkingAccelerations) {
  const std::unique_ptr<DemoSurvey> d = SimulateDemoSurvey(180.0);
  TrackOptions smooth, causal;
  causal.tilt_half_window_s = 0.0;
  const SurveyTrack a = BuildSurveyTrack(d->sim.log, smooth, nullptr);
  const SurveyTrack b = BuildSurveyTrack(d->sim.log, causal, nullptr);
  const double ea = WindowTiltErrorRms_deg(a, d->sim.truth);
  const double eb = WindowTiltErrorRms_deg(b, d->sim.truth);
  std::printf("window tilt error RMS: smoothed %.3f deg, filter %.3f deg (%zu windows)\n", ea, eb,
              a.samples.size());
  ASSERT_GT(a.samples.size(), 1000u);
  EXPECT_LT(ea, kSmoothedTiltMax_deg);
  EXPECT_GT(eb, kFilterTiltMin_deg);  // the walk does tilt the filter: the test sees the smoothing
}

// A reference of metres (GNSS outdoors, a trajectory of 1-m sigma with
// 1-m noise): its second difference would tilt the vertical by degrees, so
// the smoothing leaves the filter's tilt (reviewed: 1-m white noise on a 1-Hz
// reference had taken the survey's tilt error from 0.88 to 5.2 deg).
TEST(SurveyTrackTest, TiltIsLeftToTheFilterWhereTheReferenceIsImprecise) {
  std::unique_ptr<DemoSurvey> d = SimulateDemoSurvey(120.0);
  std::mt19937 rng(5);
  std::normal_distribution<double> n01(0.0, 1.0);
  for (ReferencePoint& r : d->sim.log.reference) {
    r.east_m += n01(rng);
    r.north_m += n01(rng);
  }
  TrackOptions smooth, causal;
  smooth.reference_options.trajectory_sigma_m = 1.0;
  causal.reference_options.trajectory_sigma_m = 1.0;
  causal.tilt_half_window_s = 0.0;
  const double ea = WindowTiltErrorRms_deg(BuildSurveyTrack(d->sim.log, smooth, nullptr), d->sim.truth);
  const double eb = WindowTiltErrorRms_deg(BuildSurveyTrack(d->sim.log, causal, nullptr), d->sim.truth);
  std::printf("imprecise reference: smoothed %.3f deg, filter %.3f deg\n", ea, eb);
  EXPECT_NEAR(ea, eb, 1e-6);
}

// Bursts of corrupted samples (2 s, 20-60 uT, an elevator passing) and a
// rough map: fitted in plain least squares from the start, the map bends
// into the bursts and the robust loss finds nothing left to reject; started
// at the smooth roughness (MapSolverOptions::start_curvature_roughness), the
// bursts stand out, are dropped, and the map goes on at its own roughness.
TEST(MapSolverTest, ARoughMapStartsSmoothSoBurstsAreNotFitted) {
  const std::unique_ptr<DemoSurvey> d = SimulateDemoSurvey(240.0);
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  std::normal_distribution<double> n01(0.0, 1.0);
  SensorLog bad = d->sim.log;
  const double dur = bad.mag_uT.back().t_s;
  for (int b = 0; b < static_cast<int>(std::round(0.05 * dur / 2.0)); ++b) {
    const double t0 = u01(rng) * (dur - 2.0);
    const Eigen::Vector3d off =
        (20.0 + 40.0 * u01(rng)) * Eigen::Vector3d(n01(rng), n01(rng), n01(rng)).normalized();
    for (Vec3Sample& m : bad.mag_uT)
      if (m.t_s >= t0 && m.t_s < t0 + 2.0) m.v += off;
  }
  SurveyTrack clean_track = BuildSurveyTrack(d->sim.log, TrackOptions{}, nullptr);
  SurveyTrack bad_track = BuildSurveyTrack(bad, TrackOptions{}, nullptr);
  for (SurveyTrack* t : {&clean_track, &bad_track}) {
    t->soft_iron = d->sim.device.mag_soft_iron;
    t->hard_iron_uT = d->sim.device.mag_hard_iron_uT;
    t->iron_known = true;
  }
  const GridSpec g = GridSpec::FromExtent(-1.0, -1.0, 57.0, 11.0, 0.5);
  const Eigen::Vector3d earth = d->scene->earth().f0_enu_uT;
  const double h = d->MeanHeight_m();
  // Median field vector error at the nodes within 1 m of the path.
  const auto node_error = [&](const MapSolution& sol) {
    const FloorMap& f = sol.map.floors.front();
    const std::vector<double>& cov = f.FindLayer(layer::kCoverage)->values;
    std::vector<double> e;
    for (std::size_t k = 0; k < g.NodeCount(); ++k) {
      if (!(cov[k] <= 1.0)) continue;
      const Eigen::Vector2d p = g.NodePosition(k);
      const Eigen::Vector3d est(f.FindLayer(layer::kFieldEast)->values[k],
                                f.FindLayer(layer::kFieldNorth)->values[k],
                                f.FindLayer(layer::kFieldUp)->values[k]);
      e.push_back((est - d->scene->StaticFieldAt_uT(Eigen::Vector3d(p.x(), p.y(), h))).norm());
    }
    return Median(e);
  };
  MapSolverOptions opt;
  opt.curvature_roughness_uT_per_m = 12.0;
  MapSolverOptions at_once = opt;
  at_once.start_curvature_roughness_uT_per_m = 0.0;
  const double e_clean = node_error(SolveSurveyMap({clean_track}, {{0, 0.0, g}}, earth, opt));
  const MapSolution started = SolveSurveyMap({bad_track}, {{0, 0.0, g}}, earth, opt);
  const MapSolution direct = SolveSurveyMap({bad_track}, {{0, 0.0, g}}, earth, at_once);
  const double e_started = node_error(started), e_direct = node_error(direct);
  std::printf("node field median: clean %.3f uT, corrupted %.3f uT started smooth "
              "(%zu windows dropped), %.3f uT at once (%zu dropped)\n",
              e_clean, e_started, started.summary.dropped_windows, e_direct,
              direct.summary.dropped_windows);
  EXPECT_LT(e_started, 1.1 * e_clean);
  EXPECT_GT(e_direct, 1.2 * e_clean);
}

}  // namespace
}  // namespace magmap
