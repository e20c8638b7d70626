// The simulator's magnetic sources against their analytic formulas: point
// dipoles (on-axis and equatorial fields), straight currents (Biot-Savart's
// closed form against a numerical integration of the law, and the infinite
// wire), superposition, the spatial index and cut-off, induced moments and
// the earth-field gradient model.
#include <cmath>

#include <Eigen/Geometry>
#include <gtest/gtest.h>

#include "magmap/navcore/geodesy.h"
#include "magmap/navcore/geomag.h"
#include "magmap/sim/magnetic_field.h"
#include "magmap/sim/random.h"

namespace magmap::sim {
namespace {

constexpr double kMu0Over4Pi_uT = 0.1;  // mu0/(4 pi) = 1e-7 T m/A = 0.1 uT m/A
// A core radius small enough that softening changes the field by
// 2.5 (a/r)^2 < 1e-11 at the distances used.
constexpr double kTinyCore_m = 1e-6;
constexpr double kRelTol = 1e-9;

TEST(DipoleTest, OnAxisFieldIsTwoMOverRCubed) {
  for (double r : {0.3, 1.0, 2.5, 10.0}) {
    const Dipole d{Eigen::Vector3d(1.0, -2.0, 0.5), Eigen::Vector3d(0.0, 0.0, 7.0), kTinyCore_m};
    const Eigen::Vector3d b = DipoleField_uT(d, d.p_enu_m + Eigen::Vector3d(0.0, 0.0, r));
    const double expect = kMu0Over4Pi_uT * 2.0 * 7.0 / (r * r * r);
    EXPECT_NEAR(b.z(), expect, kRelTol * expect) << r;
    EXPECT_NEAR(b.x(), 0.0, 1e-15);
    EXPECT_NEAR(b.y(), 0.0, 1e-15);
    // Below the dipole on the axis: the same field (even in r_hat).
    EXPECT_NEAR(DipoleField_uT(d, d.p_enu_m - Eigen::Vector3d(0.0, 0.0, r)).z(), expect,
                kRelTol * expect);
  }
}

TEST(DipoleTest, EquatorialFieldIsMinusMOverRCubed) {
  for (double r : {0.3, 1.0, 4.0}) {
    const Dipole d{Eigen::Vector3d::Zero(), Eigen::Vector3d(0.0, 0.0, 7.0), kTinyCore_m};
    for (double az : {0.0, 1.0, 2.5}) {
      const Eigen::Vector3d p(r * std::cos(az), r * std::sin(az), 0.0);
      const Eigen::Vector3d b = DipoleField_uT(d, p);
      const double expect = -kMu0Over4Pi_uT * 7.0 / (r * r * r);
      EXPECT_NEAR(b.z(), expect, kRelTol * std::abs(expect));
      EXPECT_NEAR(b.head<2>().norm(), 0.0, 1e-15);
    }
  }
}

TEST(DipoleTest, AnyDirectionMatchesTheVectorFormula) {
  Rng rng(3, "dipole-test");
  for (int i = 0; i < 100; ++i) {
    const Dipole d{rng.Normal3(5.0), rng.Normal3(20.0), kTinyCore_m};
    const Eigen::Vector3d r = rng.Normal3(3.0);
    const double n = r.norm();
    const Eigen::Vector3d rh = r / n;
    const Eigen::Vector3d expect =
        kMu0Over4Pi_uT * (3.0 * rh * d.moment_Am2.dot(rh) - d.moment_Am2) / (n * n * n);
    const Eigen::Vector3d b = DipoleField_uT(d, d.p_enu_m + r);
    EXPECT_LT((b - expect).norm(), kRelTol * expect.norm() + 1e-15);
  }
}

TEST(DipoleTest, CoreRadiusKeepsTheCentreFinite) {
  const Dipole d{Eigen::Vector3d::Zero(), Eigen::Vector3d(1.0, 2.0, 3.0), 0.2};
  const Eigen::Vector3d b = DipoleField_uT(d, Eigen::Vector3d::Zero());
  ASSERT_TRUE(b.allFinite());
  // At the centre the softened field is -mu0/(4 pi) m / a^3.
  EXPECT_LT((b + kMu0Over4Pi_uT * d.moment_Am2 / 0.008).norm(), 1e-12);
}

// Biot-Savart's law dB = mu0/(4 pi) I dl x r / |r|^3 integrated numerically
// (composite Gauss-Legendre, 2 points per piece) along the segment.
Eigen::Vector3d NumericalBiotSavart(const Eigen::Vector3d& a, const Eigen::Vector3d& b, double i_A,
                                    const Eigen::Vector3d& p, int pieces) {
  const double g = 1.0 / std::sqrt(3.0);
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  const Eigen::Vector3d dl = (b - a) / pieces;
  for (int k = 0; k < pieces; ++k) {
    for (double x : {-g, g}) {
      const Eigen::Vector3d q = a + dl * (k + 0.5 + 0.5 * x);
      const Eigen::Vector3d r = p - q;
      sum += 0.5 * dl.cross(r) / std::pow(r.norm(), 3);
    }
  }
  return kMu0Over4Pi_uT * i_A * sum;
}

TEST(LineCurrentTest, SegmentMatchesBiotSavartIntegration) {
  Rng rng(5, "wire-test");
  constexpr double kTol = 1e-7;  // relative: integration error of 4000 pieces
  for (int i = 0; i < 30; ++i) {
    const Eigen::Vector3d a = rng.Normal3(3.0), b = rng.Normal3(3.0);
    const Eigen::Vector3d p = rng.Normal3(3.0);
    const Eigen::Vector3d closed = SegmentField_uT(a, b, 12.5, kTinyCore_m, p);
    const Eigen::Vector3d numeric = NumericalBiotSavart(a, b, 12.5, p, 4000);
    EXPECT_LT((closed - numeric).norm(), kTol * numeric.norm()) << i;
  }
}

TEST(LineCurrentTest, ClosedFormWithAngles) {
  // B = mu0 I / (4 pi d) (cos a1 - cos a2), direction u x rho_hat, for a
  // segment along +x from x = -1 to x = 3 and p at (0.5, 0, 2).
  const Eigen::Vector3d a(-1, 0, 0), b(3, 0, 0), p(0.5, 0.0, 2.0);
  const double d = 2.0, i_A = 4.0;
  const double cos1 = 1.5 / std::hypot(1.5, d), cos2 = -2.5 / std::hypot(2.5, d);
  const double expect = kMu0Over4Pi_uT * i_A / d * (cos1 - cos2);
  const Eigen::Vector3d field = SegmentField_uT(a, b, i_A, kTinyCore_m, p);
  // u = +x, rho_hat = +z: u x rho_hat = -y.
  EXPECT_NEAR(field.y(), -expect, kRelTol * expect);
  EXPECT_NEAR(field.x(), 0.0, 1e-15);
  EXPECT_NEAR(field.z(), 0.0, 1e-15);
}

TEST(LineCurrentTest, LongSegmentIsTheInfiniteWire) {
  // mu0 I / (2 pi d); a 20 km wire at 1.5 m differs by (d / L)^2 ~ 1e-8.
  const double i_A = 30.0, d = 1.5;
  const Eigen::Vector3d f = SegmentField_uT(Eigen::Vector3d(0, -1e4, 0), Eigen::Vector3d(0, 1e4, 0),
                                            i_A, kTinyCore_m, Eigen::Vector3d(d, 0.0, 0.0));
  const double expect = 2.0 * kMu0Over4Pi_uT * i_A / d;  // = mu0 I / (2 pi d) in uT
  EXPECT_NEAR(f.norm(), expect, 1e-7 * expect);
  // Right-hand rule: current +y, point at +x -> field -z.
  EXPECT_LT(f.z(), 0.0);
}

TEST(LineCurrentTest, OnTheAxisTheFieldIsZeroNotNaN) {
  const Eigen::Vector3d a(0, 0, 0), b(2, 0, 0);
  for (const Eigen::Vector3d& p : {Eigen::Vector3d(1, 0, 0), Eigen::Vector3d(0, 0, 0),
                                   Eigen::Vector3d(5, 0, 0)}) {
    const Eigen::Vector3d f = SegmentField_uT(a, b, 100.0, 0.05, p);
    ASSERT_TRUE(f.allFinite());
    EXPECT_EQ(f.norm(), 0.0);
  }
}

TEST(MagneticSceneTest, FieldsAdd) {
  const EarthField earth = UniformEarthField(Eigen::Vector3d(1.2, 22.0, -42.6));
  const Dipole d1{Eigen::Vector3d(1, 2, 0), Eigen::Vector3d(5, -3, 20), 0.1};
  const Dipole d2{Eigen::Vector3d(-3, 0, 1), Eigen::Vector3d(0, 8, -4), 0.1};
  LineCurrent l;
  l.a_enu_m = Eigen::Vector3d(-10, 5, 2.5);
  l.b_enu_m = Eigen::Vector3d(10, 5, 2.5);
  l.current_A = 15.0;
  l.core_radius_m = 0.05;
  MagneticScene::Options opt;
  opt.dipole_cutoff_m = 1000.0;  // no cut-off inside this test's few metres
  opt.dipole_taper_m = 0.0;
  opt.cluster_m = 0.0;  // every dipole exactly
  const MagneticScene scene(earth, {d1, d2}, {l}, opt);
  Rng rng(7, "fields-add");
  for (int i = 0; i < 50; ++i) {
    const Eigen::Vector3d p = rng.Normal3(4.0);
    const Eigen::Vector3d sum = earth.f0_enu_uT + DipoleField_uT(d1, p) + DipoleField_uT(d2, p) +
                                SegmentField_uT(l.a_enu_m, l.b_enu_m, 15.0, 0.05, p);
    EXPECT_LT((scene.FieldAt_uT(p, 0.0) - sum).norm(), 1e-12);
    EXPECT_LT((scene.StaticFieldAt_uT(p) - sum).norm(), 1e-12);
    EXPECT_LT((scene.DisturbanceAt_uT(p) - (sum - earth.f0_enu_uT)).norm(), 1e-12);
  }
}

TEST(MagneticSceneTest, SpatialIndexEqualsTheTaperedBruteForceSum) {
  std::vector<Dipole> dipoles;
  Rng rng(11, "index");
  for (int i = 0; i < 2000; ++i)
    dipoles.push_back(Dipole{Eigen::Vector3d(rng.Uniform(-60, 60), rng.Uniform(-40, 40),
                                             rng.Uniform(-1, 4)),
                             rng.Normal3(5.0), 0.3});
  MagneticScene::Options opt;
  opt.dipole_cutoff_m = 12.0;
  opt.dipole_taper_m = 3.0;
  opt.cluster_m = 0.0;
  const MagneticScene scene(UniformEarthField(Eigen::Vector3d::Zero()), dipoles, {}, opt);
  for (int k = 0; k < 40; ++k) {
    const Eigen::Vector3d p(rng.Uniform(-70, 70), rng.Uniform(-50, 50), 1.0);
    Eigen::Vector3d brute = Eigen::Vector3d::Zero();
    for (const Dipole& d : dipoles) {
      const double r = (p - d.p_enu_m).norm();
      if (r >= 12.0) continue;
      const double u = (r - 9.0) / 3.0;  // taper: 1 - smootherstep over the last 3 m
      const double w = r <= 9.0 ? 1.0 : 1.0 - u * u * u * (u * (6.0 * u - 15.0) + 10.0);
      brute += w * DipoleField_uT(d, p);
    }
    EXPECT_LT((scene.FieldAt_uT(p, 0.0) - brute).norm(), 1e-10) << k;
  }
}

TEST(MagneticSceneTest, FarClustersApproximateTheExactSumAndStaySmooth) {
  // A rebar-like mesh: 1 m cells over 60 x 40 m in two slabs, induced
  // (uniform) plus remanent (random) moments.
  std::vector<Dipole> dipoles;
  Rng rng(13, "clusters");
  for (double z : {-0.1, 3.4})
    for (int j = 0; j < 40; ++j)
      for (int i = 0; i < 60; ++i)
        dipoles.push_back(Dipole{Eigen::Vector3d(i + 0.5, j + 0.5, z),
                                 Eigen::Vector3d(0.0, 5.8, -0.6) + rng.Normal3(15.0), 1.0});
  MagneticScene::Options exact_opt;
  exact_opt.cluster_m = 0.0;
  const MagneticScene exact(UniformEarthField(Eigen::Vector3d::Zero()), dipoles, {}, exact_opt);
  const MagneticScene fast(UniformEarthField(Eigen::Vector3d::Zero()), dipoles, {});
  // Tolerance 0.05 uT: the quadrupole terms of the lumped 3 m cells beyond
  // 9 m (see magnetic_field.h; measured ~0.03 uT with 15 A m^2 of random
  // remanence per cell), a sixth of magnetometer noise, against fields of
  // several uT.
  constexpr double kClusterTol_uT = 0.05;
  double max_err = 0.0, max_field = 0.0;
  for (int k = 0; k < 200; ++k) {
    const Eigen::Vector3d p(rng.Uniform(-5, 65), rng.Uniform(-5, 45), 1.3);
    max_err = std::max(max_err, (fast.FieldAt_uT(p, 0) - exact.FieldAt_uT(p, 0)).norm());
    max_field = std::max(max_field, exact.FieldAt_uT(p, 0).norm());
  }
  EXPECT_LT(max_err, kClusterTol_uT);
  EXPECT_GT(max_field, 1.0);
  // Smooth along a line through the blend zones: no step between 1 cm samples
  // beyond what the field's own gradient gives.
  double max_step = 0.0;
  Eigen::Vector3d prev = fast.FieldAt_uT(Eigen::Vector3d(0, 20.2, 1.3), 0);
  for (double x = 0.01; x < 60.0; x += 0.01) {
    const Eigen::Vector3d b = fast.FieldAt_uT(Eigen::Vector3d(x, 20.2, 1.3), 0);
    max_step = std::max(max_step, (b - prev).norm());
    prev = b;
  }
  EXPECT_LT(max_step, 0.05);  // uT per cm: a 5 uT/m gradient at most
}

TEST(MagneticSceneTest, AcCurrentVariesAndStaticFieldUsesDc) {
  LineCurrent l;
  l.a_enu_m = Eigen::Vector3d(0, -50, 3);
  l.b_enu_m = Eigen::Vector3d(0, 50, 3);
  l.current_A = 10.0;
  l.ac_amplitude_A = 4.0;
  l.ac_frequency_hz = 50.0;
  const MagneticScene scene(UniformEarthField(Eigen::Vector3d::Zero()), {}, {l});
  const Eigen::Vector3d p(1, 0, 1);
  const Eigen::Vector3d dc = SegmentField_uT(l.a_enu_m, l.b_enu_m, 10.0, l.core_radius_m, p);
  EXPECT_LT((scene.StaticFieldAt_uT(p) - dc).norm(), 1e-12);
  const double t_peak = 0.25 / 50.0;  // sin = 1
  EXPECT_NEAR(scene.FieldAt_uT(p, t_peak).norm(), dc.norm() * 1.4, 1e-9);
}

TEST(InducedMomentTest, AxialAndTransverseSusceptibility) {
  // m = V chi B / mu0: 0.05 m^3, chi 60 along the axis, B = 40 uT along it.
  const double h_Apm = 40e-6 / kMu0;
  const Eigen::Vector3d along =
      InducedMoment_Am2(Eigen::Vector3d(0, 0, 40.0), 0.05, Eigen::Vector3d::UnitZ(), 60.0, 2.0);
  EXPECT_NEAR(along.z(), 0.05 * 60.0 * h_Apm, 1e-9);
  EXPECT_NEAR(along.head<2>().norm(), 0.0, 1e-12);
  const Eigen::Vector3d across =
      InducedMoment_Am2(Eigen::Vector3d(40.0, 0, 0), 0.05, Eigen::Vector3d::UnitZ(), 60.0, 2.0);
  EXPECT_NEAR(across.x(), 0.05 * 2.0 * h_Apm, 1e-9);
}

TEST(EarthFieldTest, GradientModelMatchesTheWmmKilometresAway) {
  const GeomagneticModel model = GeomagneticModel::LoadDefault();
  const LocalEnu enu(46.5191, 6.5668, 400.0);
  const EarthField f = MakeEarthField(model, enu, 2026.4);
  constexpr double kTol_uT = 0.002;  // 2 nT: curvature of the main field over 3 km
  for (const Eigen::Vector3d& p : {Eigen::Vector3d(3000, 0, 0), Eigen::Vector3d(-2000, 2500, 10),
                                   Eigen::Vector3d(0, -3000, 50)}) {
    const GeodeticPoint g = enu.ToGeodetic(p);
    const GeomagElements e = model.Evaluate(g.lat_deg, g.lon_deg, g.height_m, 2026.4);
    // Rotate the local ENU field into the origin's ENU frame via ECEF.
    auto ecef_from_enu = [](double lat, double lon) {
      const double ph = lat * M_PI / 180, la = lon * M_PI / 180;
      Eigen::Matrix3d r;
      r.col(0) << -std::sin(la), std::cos(la), 0;
      r.col(1) << -std::sin(ph) * std::cos(la), -std::sin(ph) * std::sin(la), std::cos(ph);
      r.col(2) << std::cos(ph) * std::cos(la), std::cos(ph) * std::sin(la), std::sin(ph);
      return r;
    };
    const Eigen::Vector3d expect = ecef_from_enu(46.5191, 6.5668).transpose() *
                                   ecef_from_enu(g.lat_deg, g.lon_deg) * e.FieldEnu_uT();
    EXPECT_LT((f.At_uT(p) - expect).norm(), kTol_uT) << p.transpose();
  }
  EXPECT_NEAR(f.declination_deg, model.Evaluate(46.5191, 6.5668, 400.0, 2026.4).declination_deg,
              1e-12);
}

}  // namespace
}  // namespace magmap::sim
