// The site map's grid geometry and bilinear lookup: exact on a linear (and
// bilinear) field, with its gradient; edges, corners, single-row grids,
// positions outside; grids from an extent; validation.
#include "magmap/navcore/site_map.h"

#include <cmath>
#include <random>

#include <gtest/gtest.h>

#include "magmap/navcore/errors.h"

namespace magmap {
namespace {

// Bilinear interpolation reproduces any f = a + b e + c n + d e n exactly;
// the only error is floating-point rounding of values of order 1e2.
constexpr double kExactTol = 1e-9;

GridSpec TestGrid() {
  GridSpec g;
  g.origin_east_m = -12.5;
  g.origin_north_m = 3.0;
  g.spacing_m = 0.5;
  g.nx = 41;
  g.ny = 23;
  return g;
}

// f(e, n) = 2 + 0.7 e - 1.3 n + 0.05 e n, and its gradient.
double Field(double e, double n) { return 2.0 + 0.7 * e - 1.3 * n + 0.05 * e * n; }
Eigen::Vector2d FieldGradient(double e, double n) { return {0.7 + 0.05 * n, -1.3 + 0.05 * e}; }

FloorMap FloorWithField(const GridSpec& g) {
  FloorMap f;
  f.grid = g;
  MapLayer& l = f.SetLayer("test", "uT");
  for (int j = 0; j < g.ny; ++j)
    for (int i = 0; i < g.nx; ++i) {
      const Eigen::Vector2d p = g.NodePosition(i, j);
      l.values[g.Index(i, j)] = Field(p.x(), p.y());
    }
  return f;
}

TEST(SiteMapTest, NodePositionAndIndexRoundTrip) {
  const GridSpec g = TestGrid();
  EXPECT_EQ(g.NodeCount(), 41u * 23u);
  for (int j : {0, 7, 22})
    for (int i : {0, 13, 40}) {
      const Eigen::Vector2d p = g.NodePosition(i, j);
      EXPECT_DOUBLE_EQ(p.x(), -12.5 + 0.5 * i);
      EXPECT_DOUBLE_EQ(p.y(), 3.0 + 0.5 * j);
      const Eigen::Vector2d back = g.NodePosition(g.Index(i, j));
      EXPECT_EQ(back, p);
      int ii = -1, jj = -1;
      // Off by 0.2 m (less than half the spacing) east and south: outside
      // beyond the last column or below the first row, clamped there.
      const bool inside = i < g.nx - 1 && j > 0;
      EXPECT_EQ(g.NearestNode(p + Eigen::Vector2d(0.2, -0.2), &ii, &jj), inside);
      EXPECT_EQ(ii, i);
      EXPECT_EQ(jj, j);
      const Eigen::Vector2d gc = g.ToGrid(p);
      EXPECT_NEAR(gc.x(), i, kExactTol);
      EXPECT_NEAR(gc.y(), j, kExactTol);
    }
  EXPECT_DOUBLE_EQ(g.east_max_m(), 7.5);
  EXPECT_DOUBLE_EQ(g.north_max_m(), 14.0);
}

TEST(SiteMapTest, BilinearIsExactOnABilinearFieldWithItsGradient) {
  const GridSpec g = TestGrid();
  const FloorMap f = FloorWithField(g);
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> ue(g.origin_east_m, g.east_max_m());
  std::uniform_real_distribution<double> un(g.origin_north_m, g.north_max_m());
  for (int k = 0; k < 2000; ++k) {
    const Eigen::Vector2d p(ue(rng), un(rng));
    const LayerSample s = f.Lookup("test", p);
    ASSERT_TRUE(s.inside);
    EXPECT_NEAR(s.value, Field(p.x(), p.y()), kExactTol);
    // f lies in the bilinear span, so within each cell the interpolant is f
    // itself and its gradient is f's gradient.
    const Eigen::Vector2d grad = FieldGradient(p.x(), p.y());
    EXPECT_NEAR(s.gradient_en_per_m.x(), grad.x(), kExactTol);
    EXPECT_NEAR(s.gradient_en_per_m.y(), grad.y(), kExactTol);
  }
}

TEST(SiteMapTest, GradientMatchesFiniteDifferencesOnARoughField) {
  GridSpec g = TestGrid();
  FloorMap f;
  f.grid = g;
  MapLayer& l = f.SetLayer("rough", "deg");
  std::mt19937 rng(11);
  std::normal_distribution<double> noise(0.0, 5.0);
  for (double& v : l.values) v = noise(rng);
  const double h = 1e-6;  // m; well inside a 0.5 m cell
  // Central differences of a piecewise bilinear function are exact away from
  // cell borders, up to rounding of values of order 10: ~1e-15 * 10 / h.
  constexpr double kFdTol = 1e-6;
  for (const Eigen::Vector2d& p : {Eigen::Vector2d(-3.21, 7.13), Eigen::Vector2d(5.07, 4.44)}) {
    const LayerSample s = f.Lookup("rough", p);
    const double de = (f.Lookup("rough", p + Eigen::Vector2d(h, 0)).value -
                       f.Lookup("rough", p - Eigen::Vector2d(h, 0)).value) / (2 * h);
    const double dn = (f.Lookup("rough", p + Eigen::Vector2d(0, h)).value -
                       f.Lookup("rough", p - Eigen::Vector2d(0, h)).value) / (2 * h);
    EXPECT_NEAR(s.gradient_en_per_m.x(), de, kFdTol);
    EXPECT_NEAR(s.gradient_en_per_m.y(), dn, kFdTol);
  }
}

TEST(SiteMapTest, NodesReturnTheirValuesIncludingTheLastRowAndColumn) {
  const GridSpec g = TestGrid();
  const FloorMap f = FloorWithField(g);
  for (int j : {0, 1, g.ny - 2, g.ny - 1})
    for (int i : {0, 1, g.nx - 2, g.nx - 1}) {
      const LayerSample s = f.Lookup("test", g.NodePosition(i, j));
      EXPECT_TRUE(s.inside) << i << "," << j;
      EXPECT_EQ(s.value, f.layers[0].values[g.Index(i, j)]) << i << "," << j;
    }
  // The last node line: gradient of the last cell, still exact for this field.
  const Eigen::Vector2d corner = g.NodePosition(g.nx - 1, g.ny - 1);
  const LayerSample s = f.Lookup("test", corner);
  EXPECT_NEAR(s.gradient_en_per_m.x(), FieldGradient(corner.x(), corner.y()).x(), kExactTol);
  EXPECT_NEAR(s.gradient_en_per_m.y(), FieldGradient(corner.x(), corner.y()).y(), kExactTol);
}

TEST(SiteMapTest, NanNeighbourDoesNotLeakOntoANodeLine) {
  const GridSpec g = TestGrid();
  FloorMap f = FloorWithField(g);
  // Node (6, 5) has no value; a point on node line i = 5 between rows 4 and 5
  // only uses column 5.
  f.layers[0].values[g.Index(6, 5)] = NAN;
  const Eigen::Vector2d p = g.NodePosition(5, 4) + Eigen::Vector2d(0.0, 0.2);
  EXPECT_NEAR(f.Lookup("test", p).value, Field(p.x(), p.y()), kExactTol);
  // Inside the cell that touches it, the value is NaN (no silent zero).
  EXPECT_TRUE(std::isnan(f.Lookup("test", p + Eigen::Vector2d(0.25, 0.0)).value));
}

TEST(SiteMapTest, OutsideIsFlaggedAndClampedToTheBorder) {
  const GridSpec g = TestGrid();
  const FloorMap f = FloorWithField(g);
  const Eigen::Vector2d west(g.origin_east_m - 3.0, 5.2);
  const LayerSample s = f.Lookup("test", west);
  EXPECT_FALSE(s.inside);
  EXPECT_NEAR(s.value, Field(g.origin_east_m, 5.2), kExactTol);
  // Just beyond the last node line by more than the tolerance: outside.
  const Eigen::Vector2d north(0.0, g.north_max_m() + 1e-6);
  EXPECT_FALSE(f.Lookup("test", north).inside);
  EXPECT_FALSE(g.Contains(north));
  // By a rounding error: inside.
  EXPECT_TRUE(g.Contains(Eigen::Vector2d(0.0, g.north_max_m() + 1e-12)));
  // Far away (no overflow) and NaN.
  int i = 0, j = 0;
  EXPECT_FALSE(g.NearestNode(Eigen::Vector2d(1e300, -1e300), &i, &j));
  EXPECT_EQ(i, g.nx - 1);
  EXPECT_EQ(j, 0);
  EXPECT_FALSE(f.Lookup("test", Eigen::Vector2d(NAN, 0.0)).inside);
  // A missing layer.
  const LayerSample missing = f.Lookup("no_such_layer", Eigen::Vector2d(0.0, 5.0));
  EXPECT_FALSE(missing.inside);
  EXPECT_TRUE(std::isnan(missing.value));
}

TEST(SiteMapTest, SingleRowGridIsLinearAlongEastAndFlatAlongNorth) {
  GridSpec g;
  g.origin_east_m = 0.0;
  g.origin_north_m = 10.0;
  g.spacing_m = 2.0;
  g.nx = 5;
  g.ny = 1;
  FloorMap f;
  f.grid = g;
  MapLayer& l = f.SetLayer("x", "m");
  for (int i = 0; i < 5; ++i) l.values[i] = 3.0 * i;
  const LayerSample s = f.Lookup("x", Eigen::Vector2d(3.0, 10.0));
  EXPECT_TRUE(s.inside);
  EXPECT_NEAR(s.value, 4.5, kExactTol);
  EXPECT_NEAR(s.gradient_en_per_m.x(), 1.5, kExactTol);
  EXPECT_EQ(s.gradient_en_per_m.y(), 0.0);
  EXPECT_FALSE(f.Lookup("x", Eigen::Vector2d(3.0, 10.5)).inside);
}

TEST(SiteMapTest, FieldLookupHasTheJacobianOfEachComponent) {
  const GridSpec g = TestGrid();
  FloorMap f;
  f.grid = g;
  const double a[3] = {1.0, -2.0, 0.5}, b[3] = {0.3, 0.1, -0.2};
  const char* names[3] = {layer::kFieldEast, layer::kFieldNorth, layer::kFieldUp};
  for (int r = 0; r < 3; ++r) {
    MapLayer& l = f.SetLayer(names[r], "uT");
    for (std::size_t k = 0; k < g.NodeCount(); ++k) {
      const Eigen::Vector2d p = g.NodePosition(k);
      l.values[k] = 20.0 * r + a[r] * p.x() + b[r] * p.y();
    }
  }
  const Eigen::Vector2d p(1.234, 9.876);
  const FieldSample s = f.LookupField(p);
  ASSERT_TRUE(s.inside);
  for (int r = 0; r < 3; ++r) {
    EXPECT_NEAR(s.field_enu_uT[r], 20.0 * r + a[r] * p.x() + b[r] * p.y(), kExactTol);
    EXPECT_NEAR(s.J_field_p(r, 0), a[r], kExactTol);
    EXPECT_NEAR(s.J_field_p(r, 1), b[r], kExactTol);
  }
  FloorMap partial;
  partial.grid = g;
  partial.SetLayer(layer::kFieldEast, "uT", 1.0);
  EXPECT_FALSE(partial.LookupField(p).inside);
}

TEST(SiteMapTest, GridFromExtentCoversTheRectangle) {
  const GridSpec g = GridSpec::FromExtent(-10.0, -5.0, 10.0, 5.0, 0.5);
  EXPECT_EQ(g.nx, 41);
  EXPECT_EQ(g.ny, 21);
  EXPECT_DOUBLE_EQ(g.east_max_m(), 10.0);
  // Not a multiple of the spacing: one more node covers the rest.
  const GridSpec h = GridSpec::FromExtent(0.0, 0.0, 10.2, 1.0, 1.0);
  EXPECT_EQ(h.nx, 12);
  EXPECT_GE(h.east_max_m(), 10.2);
  // A multiple up to rounding (0.3 / 0.1 = 2.9999999999999996) adds nothing.
  EXPECT_EQ(GridSpec::FromExtent(0.0, 0.0, 0.3, 0.3, 0.1).nx, 4);
  EXPECT_THROW(GridSpec::FromExtent(0, 0, 0, 1, 1), InputError);
  EXPECT_THROW(GridSpec::FromExtent(0, 0, 1, 1, 0), InputError);
  EXPECT_THROW(GridSpec::FromExtent(0, 0, 1, 1, -1), InputError);
  EXPECT_THROW(GridSpec::FromExtent(0, 0, NAN, 1, 1), InputError);
  EXPECT_THROW(GridSpec::FromExtent(0, 0, 1e6, 1e6, 0.01), InputError);
}

TEST(SiteMapTest, ValidateNamesTheProblem) {
  SiteMap m;
  m.floors.resize(2);
  m.floors[0].grid = TestGrid();
  m.floors[0].floor_index = 0;
  m.floors[0].SetLayer(layer::kFieldEast, "uT", 1.0);
  m.floors[1].grid = TestGrid();
  m.floors[1].floor_index = 1;
  EXPECT_EQ(m.Validate(), "");
  EXPECT_EQ(m.NodeCount(), 2 * TestGrid().NodeCount());
  EXPECT_NE(m.FindFloor(1), nullptr);
  EXPECT_EQ(m.FindFloor(5), nullptr);

  SiteMap dup = m;
  dup.floors[1].floor_index = 0;
  EXPECT_NE(dup.Validate().find("duplicate floor"), std::string::npos);
  SiteMap wrong_size = m;
  wrong_size.floors[0].layers[0].values.pop_back();
  EXPECT_NE(wrong_size.Validate().find("values for"), std::string::npos);
  SiteMap bad_name = m;
  bad_name.floors[0].layers[0].name = "F E";
  EXPECT_NE(bad_name.Validate().find("not [A-Za-z0-9_]+"), std::string::npos);
  SiteMap bad_grid = m;
  bad_grid.floors[1].grid.spacing_m = 0.0;
  EXPECT_NE(bad_grid.Validate().find("invalid grid"), std::string::npos);
}

}  // namespace
}  // namespace magmap
