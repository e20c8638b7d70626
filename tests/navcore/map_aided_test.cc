// Map-aided navigation: the compass corrected by a site map with a known
// rotation field, the fallback outside the map, and the field gate fed by
// the map's expected magnitude.
#include <cmath>

#include <gtest/gtest.h>

#include "magmap/navcore/geomag.h"
#include "magmap/navcore/map_field_reference.h"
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

constexpr double kYear = 2026.41;  // DecimalYearFromUnix(1780000000)

// A disturbance that rotates the horizontal field by delta(E) and scales
// the magnitude by (1 + a(E)): strong (+-25 degrees), changing by up to
// 2 degrees per metre as near a row of steel columns, steady in time.
double DeltaDeg(double e) { return 25.0 * std::sin(2.0 * kPi * e / 80.0); }
double Scale(double e) { return 1.0 + 0.25 * std::sin(2.0 * kPi * e / 55.0 + 1.0); }

Eigen::Vector3d FieldAt(const Eigen::Vector3d& wmm, double e) {
  // Rotating the field clockwise by delta raises the local declination by delta.
  return Scale(e) * (Eigen::AngleAxisd(-DegToRad(DeltaDeg(e)), Eigen::Vector3d::UnitZ()) * wmm);
}

struct Fixture {
  Eigen::Vector3d wmm;
  SiteMap map;
  Fixture() {
    wmm = Model().Evaluate(46.5191, 6.5668, 0.0, kYear).FieldEnu_uT();
    map.origin = {46.5191, 6.5668, 0.0};
    FloorMap f;
    f.floor_index = 0;
    f.grid = GridSpec::FromExtent(-10.0, -10.0, 130.0, 10.0, 0.5);
    // (SetLayer may reallocate the layer list: look the layers up after.)
    f.SetLayer(layer::kFieldEast, "uT");
    f.SetLayer(layer::kFieldNorth, "uT");
    f.SetLayer(layer::kFieldUp, "uT");
    f.SetLayer(layer::kDeviation, "deg");
    f.SetLayer(layer::kSigmaDeviation, "deg", 0.5);
    f.SetLayer(layer::kCoverage, "m", 0.2);
    auto& fe = *f.FindLayer(layer::kFieldEast);
    auto& fn = *f.FindLayer(layer::kFieldNorth);
    auto& fu = *f.FindLayer(layer::kFieldUp);
    auto& dev = *f.FindLayer(layer::kDeviation);
    const double decl = std::atan2(wmm.x(), wmm.y());
    for (std::size_t k = 0; k < f.grid.NodeCount(); ++k) {
      const Eigen::Vector2d p = f.grid.NodePosition(k);
      const Eigen::Vector3d F = FieldAt(wmm, p.x());
      fe.values[k] = F.x();
      fn.values[k] = F.y();
      fu.values[k] = F.z();
      dev.values[k] = RadToDeg(WrapPi(std::atan2(F.x(), F.y()) - decl));
    }
    map.floors.push_back(f);
  }
};

test::WalkConfig Config(const Eigen::Vector3d& wmm) {
  test::WalkConfig c;
  c.field_at = [wmm](double e, double) { return FieldAt(wmm, e); };
  c.gyro_bias_dps = 0.4;  // uncalibrated: only the compass can tell
  return c;
}

NavigatorOptions Options() {
  NavigatorOptions o;
  o.model = &Model();
  o.origin_lat_deg = o.start_lat_deg = 46.5191;
  o.origin_lon_deg = o.start_lon_deg = 6.5668;
  o.start_azimuth_deg = 90.0;
  // The walker's step model is calibrated (0.72 m at 1.8 Hz): without GNSS
  // an along-track error would move the map lookup, and where the deviation
  // changes by degrees per metre that is a heading error of its own.
  o.step_length.a_m = 0.27;
  return o;
}

double HeadingRmsDeg(const NavResult& r, const test::WalkTruth& truth) {
  double s = 0;
  int n = 0;
  for (const auto& p : r.points) {
    const std::size_t i = std::min(truth.t_s.size() - 1, static_cast<std::size_t>(std::lround(p.t_s * 100.0)));
    if (!std::isfinite(p.heading_rad)) continue;
    const double d = RadToDeg(WrapPi(p.heading_rad - truth.heading_rad[i]));
    s += d * d;
    ++n;
  }
  return std::sqrt(s / n);
}

TEST(MapAidedTest, TheMapCorrectsTheCompassInAStrongDisturbance) {
  Fixture fx;
  test::WalkTruth truth;
  // East and back west along the disturbed corridor: ~240 m, 6 minutes.
  const SensorLog log = test::SimulateWalk({{90.0, 160}, {270.0, 160}}, Config(fx.wmm), &truth);
  NavigatorOptions plain = Options();
  const NavResult without = Navigate(log, plain);
  MapFieldReferenceOptions mo;
  mo.wmm_declination_rad = std::atan2(fx.wmm.x(), fx.wmm.y());
  const MapFieldReference ref(fx.map, mo);
  NavigatorOptions aided = Options();
  aided.field_reference = &ref;
  const NavResult with = Navigate(log, aided);
  const double h_with = HeadingRmsDeg(with, truth), h_without = HeadingRmsDeg(without, truth);
  EXPECT_LT(h_with, 2.0);          // the heading target with the map
  EXPECT_GT(h_without, 3.0 * h_with);
  int map_points = 0;
  for (const auto& p : with.points) map_points += p.map_used;
  EXPECT_GT(map_points, 100);
  EXPECT_GT(with.summary.compass_fused, 0.8 * (with.summary.compass_fused + with.summary.compass_rejected));
  // The gyro bias is learnt from the corrected compass.
  EXPECT_NEAR(with.summary.final_gyro_bias_deg_s, 0.4, 0.1);
  const auto& last = with.points.back();
  const std::size_t i = truth.t_s.size() - 1;
  EXPECT_LT(std::hypot(last.east_m - truth.east_m[i], last.north_m - truth.north_m[i]),
            0.02 * truth.distance_m);
}

TEST(MapAidedTest, FallsBackToTheModelOutsideTheMap) {
  Fixture fx;
  test::WalkConfig c = Config(fx.wmm);
  // Walk from inside the map (E = 100) eastward out of it (the grid ends at
  // E = 130); outside, the field is the plain earth field.
  c.start_east_m = 100.0;
  c.field_at = [wmm = fx.wmm](double e, double) { return e <= 130.0 ? FieldAt(wmm, e) : wmm; };
  test::WalkTruth truth;
  const SensorLog log = test::SimulateWalk({{90.0, 120}}, c, &truth);
  MapFieldReferenceOptions mo;
  mo.wmm_declination_rad = std::atan2(fx.wmm.x(), fx.wmm.y());
  const MapFieldReference ref(fx.map, mo);
  NavigatorOptions o = Options();
  o.field_reference = &ref;
  // The walk starts at E = 100 in the site frame.
  const GeodeticPoint start = LocalEnu(46.5191, 6.5668, 0.0).ToGeodetic(Eigen::Vector3d(100.0, 0.0, 0.0));
  o.start_lat_deg = start.lat_deg;
  o.start_lon_deg = start.lon_deg;
  const NavResult r = Navigate(log, o);
  int inside_map = 0, outside_model = 0, outside_fused = 0;
  for (const auto& p : r.points) {
    if (p.compass == CompassDecision::kNone) continue;
    if (p.east_m < 125.0) inside_map += p.map_used;
    if (p.east_m > 135.0) {
      outside_model += !p.map_used;
      outside_fused += IsFused(p.compass);
    }
  }
  EXPECT_GT(inside_map, 20);
  EXPECT_GT(outside_model, 20);
  EXPECT_GT(outside_fused, 0.8 * outside_model);  // the model serves out there
  EXPECT_LT(HeadingRmsDeg(r, truth), 2.0);
}

TEST(MapAidedTest, GateUsesTheMapsExpectedMagnitude) {
  Fixture fx;
  // A uniform but strong anomaly: the field is 30 % stronger than the
  // model's everywhere on the map, with no rotation.
  for (auto& l : fx.map.floors[0].layers) {
    if (l.name == layer::kDeviation) std::fill(l.values.begin(), l.values.end(), 0.0);
  }
  auto* fe = fx.map.floors[0].FindLayer(layer::kFieldEast);
  auto* fn = fx.map.floors[0].FindLayer(layer::kFieldNorth);
  auto* fu = fx.map.floors[0].FindLayer(layer::kFieldUp);
  for (std::size_t k = 0; k < fe->values.size(); ++k) {
    fe->values[k] = 1.3 * fx.wmm.x();
    fn->values[k] = 1.3 * fx.wmm.y();
    fu->values[k] = 1.3 * fx.wmm.z();
  }
  test::WalkConfig c = Config(fx.wmm);
  c.field_at = [wmm = fx.wmm](double, double) { return Eigen::Vector3d(1.3 * wmm); };
  test::WalkTruth truth;
  const SensorLog log = test::SimulateWalk({{90.0, 150}}, c, &truth);
  NavigatorOptions plain = Options();
  plain.compass_gate.adaptive_field = false;  // the model alone, no running local field
  const NavResult without = Navigate(log, plain);
  MapFieldReferenceOptions mo;
  const MapFieldReference ref(fx.map, mo);
  NavigatorOptions aided = Options();
  aided.field_reference = &ref;
  const NavResult with = Navigate(log, aided);
  // Against the model the magnitude is 30 % off: every window is rejected
  // for its field; against the map it is as expected.
  EXPECT_EQ(without.summary.compass_fused, 0);
  EXPECT_GT(without.summary.compass_rejected, 100);
  EXPECT_GT(with.summary.compass_fused, 100);
  EXPECT_LT(with.summary.compass_rejected, 5);
}

TEST(MapAidedTest, LookupGivesDeviationGradientAndExpectation) {
  Fixture fx;
  MapFieldReferenceOptions mo;
  mo.wmm_declination_rad = std::atan2(fx.wmm.x(), fx.wmm.y());
  const MapFieldReference ref(fx.map, mo);
  FieldExpectation fe;
  ASSERT_TRUE(ref.Lookup(Eigen::Vector2d(20.0, 0.0), 0, &fe));
  EXPECT_NEAR(RadToDeg(fe.deviation_rad), DeltaDeg(20.0), 0.05);
  // d delta / dE = 25 deg * 2 pi / 80 * cos(2 pi E / 80) at E = 20 m: 0 (a peak).
  EXPECT_NEAR(fe.deviation_gradient_rad_per_m.x(), 0.0, 0.002);
  ASSERT_TRUE(ref.Lookup(Eigen::Vector2d(40.0, 0.0), 0, &fe));
  EXPECT_NEAR(fe.deviation_gradient_rad_per_m.x(), DegToRad(-25.0 * 2.0 * kPi / 80.0), 0.002);
  EXPECT_NEAR(fe.magnitude_uT, Scale(40.0) * fx.wmm.norm(), 0.05);
  EXPECT_NEAR(fe.deviation_sigma_rad, DegToRad(0.5), 1e-9);
  EXPECT_TRUE(fe.from_map);
  EXPECT_FALSE(ref.Lookup(Eigen::Vector2d(200.0, 0.0), 0, &fe));  // outside
  // Poor coverage: not trusted.
  fx.map.floors[0].FindLayer(layer::kCoverage)->values.assign(fx.map.floors[0].grid.NodeCount(), 8.0);
  EXPECT_FALSE(ref.Lookup(Eigen::Vector2d(10.0, 0.0), 0, &fe));
}

TEST(MapAidedTest, SigmaScaleAndPoorMapRejection) {
  // The map's sigma layer (0.5 deg here) times sigma_scale is what the
  // navigator adds to the compass variance; above max_sigma_deviation_rad
  // the map is not trusted and the lookup falls back (returns false).
  Fixture fx;
  MapFieldReferenceOptions mo;
  mo.wmm_declination_rad = std::atan2(fx.wmm.x(), fx.wmm.y());
  mo.sigma_scale = 3.0;
  FieldExpectation fe;
  ASSERT_TRUE(MapFieldReference(fx.map, mo).Lookup(Eigen::Vector2d(20.0, 0.0), 0, &fe));
  EXPECT_NEAR(fe.deviation_sigma_rad, DegToRad(1.5), 1e-9);
  mo.max_sigma_deviation_rad = DegToRad(1.0);
  EXPECT_FALSE(MapFieldReference(fx.map, mo).Lookup(Eigen::Vector2d(20.0, 0.0), 0, &fe));
  mo.sigma_scale = 1.0;
  EXPECT_TRUE(MapFieldReference(fx.map, mo).Lookup(Eigen::Vector2d(20.0, 0.0), 0, &fe));
}

TEST(MapAidedTest, OneFloorOfATallerBuildingServesOnlyItsFloor) {
  // A map of floor 0 only: by default it serves every floor (a one-floor
  // building whose barometer drifts); with single_floor_for_all off, a
  // walker on floor 1 falls back to the model.
  Fixture fx;
  MapFieldReferenceOptions mo;
  mo.wmm_declination_rad = std::atan2(fx.wmm.x(), fx.wmm.y());
  FieldExpectation fe;
  EXPECT_TRUE(MapFieldReference(fx.map, mo).Lookup(Eigen::Vector2d(20.0, 0.0), 1, &fe));
  mo.single_floor_for_all = false;
  EXPECT_FALSE(MapFieldReference(fx.map, mo).Lookup(Eigen::Vector2d(20.0, 0.0), 1, &fe));
  EXPECT_TRUE(MapFieldReference(fx.map, mo).Lookup(Eigen::Vector2d(20.0, 0.0), 0, &fe));
}

}  // namespace
}  // namespace magmap
