// Local ENU conversions: round trips, known offsets, bad origins.
#include "magmap/navcore/geodesy.h"

#include <random>

#include <gtest/gtest.h>

#include "magmap/navcore/errors.h"

namespace magmap {
namespace {

constexpr double kRoundTripTol_m = 1e-3;  // the 1 mm over 10 km

TEST(LocalEnuTest, RoundTripsWithinAMillimetreOver10Km) {
  std::mt19937 rng(42);
  std::uniform_real_distribution<double> horiz(-10000.0, 10000.0), up(-100.0, 500.0);
  for (const GeodeticPoint origin : {GeodeticPoint{46.5191, 6.5668, 400.0},
                                     GeodeticPoint{-33.9, 151.2, 20.0},
                                     GeodeticPoint{0.0, 179.99, 0.0},
                                     GeodeticPoint{89.5, -30.0, 10.0}}) {
    const LocalEnu enu(origin);
    for (int i = 0; i < 2000; ++i) {
      const Eigen::Vector3d p(horiz(rng), horiz(rng), up(rng));
      const Eigen::Vector3d back = enu.ToEnu(enu.ToGeodetic(p));
      ASSERT_LT((back - p).norm(), kRoundTripTol_m) << "origin lat " << origin.lat_deg;
    }
  }
}

TEST(LocalEnuTest, OriginIsZeroAndAxesPointEastNorthUp) {
  const LocalEnu enu(46.5191, 6.5668, 400.0);
  EXPECT_LT(enu.ToEnu(46.5191, 6.5668, 400.0).norm(), 1e-9);
  // 0.001 degree of latitude is M dphi = 111.16 m north; of longitude
  // N cos(phi) dlambda = 76.74 m east at 46.52 N (WGS84 radii of curvature
  // M = 6.3689e6 m, N = 6.3894e6 m).
  const Eigen::Vector3d n = enu.ToEnu(46.5201, 6.5668, 400.0);
  EXPECT_NEAR(n.y(), 111.16, 0.05);
  EXPECT_NEAR(n.x(), 0.0, 1e-6);
  const Eigen::Vector3d e = enu.ToEnu(46.5191, 6.5678, 400.0);
  EXPECT_NEAR(e.x(), 76.74, 0.02);
  EXPECT_NEAR(e.y(), 0.0, 1e-3);
  EXPECT_NEAR(enu.ToEnu(46.5191, 6.5668, 410.0).z(), 10.0, 1e-6);
}

TEST(LocalEnuTest, CrossesTheDateLine) {
  const LocalEnu enu(10.0, 179.999, 0.0);
  const Eigen::Vector3d p = enu.ToEnu(10.0, -179.999, 0.0);
  EXPECT_NEAR(p.x(), 219.2, 0.2);  // 0.002 degree at 10 N
  const GeodeticPoint g = enu.ToGeodetic(p);
  EXPECT_NEAR(g.lon_deg, -179.999, 1e-9);
}

TEST(LocalEnuTest, RejectsInvalidOrigins) {
  EXPECT_THROW(LocalEnu(91.0, 0.0), InputError);
  EXPECT_THROW(LocalEnu(std::nan(""), 0.0), InputError);
  EXPECT_THROW(LocalEnu(0.0, 1000.0), InputError);
}

TEST(LocalEnuTest, CopiesAreIndependent) {
  LocalEnu a(46.0, 6.0);
  const LocalEnu b(10.0, 20.0);
  LocalEnu c = a;
  a = b;
  EXPECT_NEAR(c.origin().lat_deg, 46.0, 0.0);
  EXPECT_LT(c.ToEnu(46.0, 6.0).norm(), 1e-9);
  EXPECT_LT(a.ToEnu(10.0, 20.0).norm(), 1e-9);
}

}  // namespace
}  // namespace magmap
