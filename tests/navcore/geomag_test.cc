// The WMM2025 evaluator against NOAA's official test values, the poles and
// the date line, and the COF reader's errors.
#include "magmap/navcore/geomag.h"

#include <cmath>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "magmap/navcore/errors.h"
#include "magmap/navcore/frames.h"
#include "test_paths.h"

namespace magmap {
namespace {

// The official test values are given to 1e-6 nT and 0.01 degree; the issue
// asks for X, Y, Z within 1 nT and D, I within 0.01 degree. The angles in the
// file are rounded to 0.01 degree, so the rounding alone allows 0.005; keep
// the tolerance at the stated 0.01 (plus a hair for the rounding of exact
// halves).
constexpr double kFieldTol_nT = 1.0;
constexpr double kAngleTol_deg = 0.01 + 1e-9;

struct TestPoint {
  double year, height_km, lat, lon, X, Y, Z, H, F, I, D;
};

std::vector<TestPoint> ReadOfficialTestValues() {
  // A copy of ../shared/data/wmm/WMM2025_test_values.csv (NOAA, public domain).
  std::ifstream in(test::SourcePath("tests/data/wmm/WMM2025_test_values.csv"));
  std::vector<TestPoint> pts;
  std::string line;
  std::getline(in, line);  // header
  while (std::getline(in, line)) {
    if (line.empty()) continue;
    std::stringstream ss(line);
    std::vector<double> v;
    for (std::string tok; std::getline(ss, tok, ',');) v.push_back(std::stod(tok));
    if (v.size() < 11) continue;
    pts.push_back({v[0], v[1], v[2], v[3], v[4], v[5], v[6], v[7], v[8], v[9], v[10]});
  }
  return pts;
}

class GeomagTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    model_ = new GeomagneticModel(
        GeomagneticModel::LoadCof(test::SourcePath("maps/models/WMM2025.COF")));
  }
  static void TearDownTestSuite() { delete model_; }
  static GeomagneticModel* model_;
};
GeomagneticModel* GeomagTest::model_ = nullptr;

TEST_F(GeomagTest, ReadsTheShippedModel) {
  EXPECT_EQ(model_->name(), "WMM-2025");
  EXPECT_DOUBLE_EQ(model_->epoch(), 2025.0);
  EXPECT_EQ(model_->max_degree(), 12);
  // Release 2024-11-13, five years of validity.
  EXPECT_NEAR(model_->valid_from(), DecimalYear({2024, 11, 13}), 1e-9);
  EXPECT_NEAR(model_->valid_until(), model_->valid_from() + 5.0, 1e-9);
}

TEST_F(GeomagTest, MatchesAllOfficialTestValues) {
  const auto pts = ReadOfficialTestValues();
  ASSERT_EQ(pts.size(), 100u);
  for (const auto& p : pts) {
    const GeomagElements e = model_->Evaluate(p.lat, p.lon, p.height_km * 1000.0, p.year);
    SCOPED_TRACE(::testing::Message() << "lat " << p.lat << " lon " << p.lon << " h "
                                      << p.height_km << " km, year " << p.year);
    EXPECT_NEAR(e.north_nT, p.X, kFieldTol_nT);
    EXPECT_NEAR(e.east_nT, p.Y, kFieldTol_nT);
    EXPECT_NEAR(e.down_nT, p.Z, kFieldTol_nT);
    EXPECT_NEAR(e.horizontal_nT, p.H, kFieldTol_nT);
    EXPECT_NEAR(e.total_nT, p.F, kFieldTol_nT);
    EXPECT_NEAR(e.declination_deg, p.D, kAngleTol_deg);
    EXPECT_NEAR(e.inclination_deg, p.I, kAngleTol_deg);
  }
}

// At the geographic poles the geocentric formulas divide by cos(latitude);
// the evaluator must stay finite and continuous there.
TEST_F(GeomagTest, IsFiniteAndContinuousAtThePoles) {
  for (double lat : {90.0, -90.0}) {
    for (double lon : {-180.0, -45.0, 0.0, 120.0}) {
      const GeomagElements at = model_->Evaluate(lat, lon, 0.0, 2026.0);
      const double near_lat = lat > 0 ? lat - 1e-7 : lat + 1e-7;
      const GeomagElements near = model_->Evaluate(near_lat, lon, 0.0, 2026.0);
      ASSERT_TRUE(std::isfinite(at.north_nT) && std::isfinite(at.east_nT) &&
                  std::isfinite(at.down_nT));
      EXPECT_NEAR(at.north_nT, near.north_nT, 0.05);
      EXPECT_NEAR(at.east_nT, near.east_nT, 0.05);
      EXPECT_NEAR(at.down_nT, near.down_nT, 0.05);
      // Near the geographic poles the field is steep (the south magnetic pole
      // is far from the geographic one: I is about -72 degrees there).
      EXPECT_GT(std::abs(at.inclination_deg), 70.0);
    }
  }
  // The total intensity at a pole does not depend on the longitude given.
  const double f0 = model_->Evaluate(90.0, 0.0, 0.0, 2026.0).total_nT;
  const double f1 = model_->Evaluate(90.0, 137.0, 0.0, 2026.0).total_nT;
  EXPECT_NEAR(f0, f1, 1e-6);
}

TEST_F(GeomagTest, IsContinuousAcrossTheDateLine) {
  for (double lat : {-60.0, 0.0, 51.0}) {
    const GeomagElements east = model_->Evaluate(lat, 180.0, 0.0, 2026.0);
    const GeomagElements west = model_->Evaluate(lat, -180.0, 0.0, 2026.0);
    const GeomagElements wrapped = model_->Evaluate(lat, 540.0, 0.0, 2026.0);
    EXPECT_NEAR(east.north_nT, west.north_nT, 1e-6);
    EXPECT_NEAR(east.east_nT, west.east_nT, 1e-6);
    EXPECT_NEAR(east.down_nT, west.down_nT, 1e-6);
    EXPECT_NEAR(east.east_nT, wrapped.east_nT, 1e-6);
    const GeomagElements a = model_->Evaluate(lat, 179.9999, 0.0, 2026.0);
    const GeomagElements b = model_->Evaluate(lat, -179.9999, 0.0, 2026.0);
    EXPECT_NEAR(a.declination_deg, b.declination_deg, 1e-3);
  }
}

TEST_F(GeomagTest, FieldEnuIsEastNorthUpInMicrotesla) {
  const GeomagElements e = model_->Evaluate(46.5, 6.6, 400.0, 2026.0);
  const Eigen::Vector3d f = e.FieldEnu_uT();
  EXPECT_DOUBLE_EQ(f.x(), e.east_nT * 1e-3);
  EXPECT_DOUBLE_EQ(f.y(), e.north_nT * 1e-3);
  EXPECT_DOUBLE_EQ(f.z(), -e.down_nT * 1e-3);
  EXPECT_NEAR(RadToDeg(std::atan2(f.x(), f.y())), e.declination_deg, 1e-9);
}

TEST_F(GeomagTest, WarnsOutsideValidity) {
  EXPECT_TRUE(model_->ValidityWarning(2026.0).empty());
  EXPECT_NE(model_->ValidityWarning(2031.0).find("outside the validity"), std::string::npos);
  EXPECT_NE(model_->ValidityWarning(2024.5).find("WMM-2025"), std::string::npos);
}

class CofErrorTest : public ::testing::Test {
 protected:
  std::string Write(const std::string& name, const std::string& text) {
    const std::string path = ::testing::TempDir() + name;
    std::ofstream(path) << text;
    return path;
  }
};

TEST_F(CofErrorTest, NamesTheLineAndFieldOfABadNumber) {
  const std::string path = Write("bad1.cof",
                                 "    2025.0            WMM-2025     11/13/2024\n"
                                 "  1  0   -29351.8        0.0       12.0        0.0\n"
                                 "  1  1    -1410.8     45x5.4        9.7      -21.5\n");
  try {
    GeomagneticModel::LoadCof(path);
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_EQ(e.line(), 3u);
    EXPECT_EQ(e.field(), "h");
    EXPECT_NE(std::string(e.what()).find(path + ":3"), std::string::npos);
  }
}

TEST_F(CofErrorTest, RejectsTruncatedLinesAndBadOrders) {
  EXPECT_THROW(GeomagneticModel::LoadCof(Write("bad2.cof", "2025.0 X 11/13/2024\n 1 0 1.0 0.0\n")),
               InputError);
  EXPECT_THROW(
      GeomagneticModel::LoadCof(Write("bad3.cof", "2025.0 X 11/13/2024\n 1 2 1 0 0 0\n")),
      InputError);
  EXPECT_THROW(GeomagneticModel::LoadCof(Write("bad4.cof", "")), InputError);
  EXPECT_THROW(GeomagneticModel::LoadCof(Write("bad5.cof", "2025.0 X\n99999999\n")), InputError);
  EXPECT_THROW(GeomagneticModel::LoadCof(::testing::TempDir() + "does-not-exist.cof"),
               RuntimeError);
}

}  // namespace
}  // namespace magmap
