// The site map: per floor, a regular grid of nodes in the site's ENU frame
// holding the world-fixed magnetic field F_W(p) and the layers derived from
// it (deviation, intensity, anomaly, inclination, uncertainty, coverage).
//
// Grid geometry (frame `grid`, see frames.h): node (i, j) sits at
//   east  = origin_east_m  + i * spacing_m,   i = 0 .. nx-1 (column, east)
//   north = origin_north_m + j * spacing_m,   j = 0 .. ny-1 (row, north)
// and a layer stores its nx * ny values row-major: index = j * nx + i.
//
// Between nodes a layer is bilinear (DESIGN.md, "Survey mode": the solver's
// map model, so lookup here and the solver's residuals agree). With grid
// coordinates (gx, gy) = ((e - e0) / s, (n - n0) / s), the cell (i, j) =
// (floor gx, floor gy) and fractions u = gx - i, v = gy - j:
//   f(e, n) = (1-u)(1-v) f_ij + u(1-v) f_i+1,j + (1-u) v f_i,j+1 + u v f_i+1,j+1
//   df/de   = [(1-v)(f_i+1,j - f_ij) + v (f_i+1,j+1 - f_i,j+1)] / s
//   df/dn   = [(1-u)(f_i,j+1 - f_ij) + u (f_i+1,j+1 - f_i+1,j)] / s
// The gradient is the one of the cell the point falls in; on a cell border
// (a node line) it is the one of the cell to the north/east, except on the
// last node line where it is the cell to the south/west.
//
// This is a plain value type: no I/O (the site database, store/, reads and
// writes it), no dependence on the solver.
#pragma once

#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "magmap/navcore/geodesy.h"

namespace magmap {

// Names of the standard layers. The name carries the unit, as a column of
// the map export CSV does; MapLayer::unit repeats it for readers.
namespace layer {
inline constexpr const char* kFieldEast = "F_E_uT";    // world-fixed field, east (uT)
inline constexpr const char* kFieldNorth = "F_N_uT";   // north (uT)
inline constexpr const char* kFieldUp = "F_U_uT";      // up (uT)
// delta = atan2(F_E, F_N) - D_WMM (deg, east positive): the compass error.
inline constexpr const char* kDeviation = "deviation_deg";
inline constexpr const char* kSigmaDeviation = "sigma_deviation_deg";  // 1 sigma (deg)
inline constexpr const char* kIntensity = "intensity_uT";   // |F| (uT)
inline constexpr const char* kAnomaly = "anomaly_uT";       // |F| - |F_WMM| (uT)
inline constexpr const char* kInclination = "inclination_deg";  // positive down (deg)
inline constexpr const char* kCoverage = "coverage_m";      // distance to nearest sample (m)
inline constexpr const char* kSigmaFieldEast = "sigma_F_E_uT";   // 1 sigma per component (uT)
inline constexpr const char* kSigmaFieldNorth = "sigma_F_N_uT";
inline constexpr const char* kSigmaFieldUp = "sigma_F_U_uT";
inline constexpr const char* kSampleCount = "sample_count";  // samples weighing on the node
}  // namespace layer

// The grid of one floor. Invariant for a valid grid: spacing_m > 0 and
// finite, nx >= 1, ny >= 1 (IsValid()).
struct GridSpec {
  double origin_east_m = 0.0;   // ENU east of node (0, 0)
  double origin_north_m = 0.0;  // ENU north of node (0, 0)
  double spacing_m = 1.0;       // node spacing, the same along east and north
  int nx = 0;                   // nodes along east
  int ny = 0;                   // nodes along north

  // The smallest grid with this spacing whose nodes span the rectangle
  // [east0, east1] x [north0, north1] (m): node (0, 0) at (east0, north0),
  // nx = ceil((east1 - east0) / spacing) + 1 (a rectangle that is an exact
  // multiple of the spacing gets no extra column). Throws InputError
  // (field `field`) when the rectangle is empty or not finite, the spacing
  // not positive, or the grid would exceed kMaxNodes.
  static GridSpec FromExtent(double east0_m, double north0_m, double east1_m, double north1_m,
                             double spacing_m, const std::string& field = "extent");
  // Bound on the node count of one floor (4e8 nodes: 3.2 GB per double
  // layer), far above a campus (1e6) so that only nonsense is refused.
  static constexpr std::int64_t kMaxNodes = 400000000;

  bool IsValid() const {
    return std::isfinite(origin_east_m) && std::isfinite(origin_north_m) &&
           std::isfinite(spacing_m) && spacing_m > 0.0 && nx >= 1 && ny >= 1 &&
           static_cast<std::int64_t>(nx) * ny <= kMaxNodes;
  }
  std::size_t NodeCount() const {
    return static_cast<std::size_t>(nx) * static_cast<std::size_t>(ny);
  }
  std::size_t Index(int i, int j) const {
    return static_cast<std::size_t>(j) * static_cast<std::size_t>(nx) +
           static_cast<std::size_t>(i);
  }
  // ENU east/north (m) of node (i, j); any integers, also outside the grid.
  Eigen::Vector2d NodePosition(int i, int j) const {
    return {origin_east_m + i * spacing_m, origin_north_m + j * spacing_m};
  }
  Eigen::Vector2d NodePosition(std::size_t index) const {
    return NodePosition(static_cast<int>(index % static_cast<std::size_t>(nx)),
                        static_cast<int>(index / static_cast<std::size_t>(nx)));
  }
  // Continuous grid coordinates (gx, gy) of an ENU east/north position (m).
  Eigen::Vector2d ToGrid(const Eigen::Vector2d& p_en_m) const {
    return {(p_en_m.x() - origin_east_m) / spacing_m, (p_en_m.y() - origin_north_m) / spacing_m};
  }
  // ENU east/north of the last node (nx-1, ny-1) (m).
  double east_max_m() const { return origin_east_m + (nx - 1) * spacing_m; }
  double north_max_m() const { return origin_north_m + (ny - 1) * spacing_m; }
  // Whether the position lies within the node rectangle (borders included,
  // with a tolerance of 1e-9 cells for the rounding of the positions).
  bool Contains(const Eigen::Vector2d& p_en_m) const;
  // The node nearest to a position, clamped into the grid; false when the
  // position is outside (the clamped node is still returned).
  bool NearestNode(const Eigen::Vector2d& p_en_m, int* i, int* j) const;

  bool operator==(const GridSpec& o) const {
    return origin_east_m == o.origin_east_m && origin_north_m == o.origin_north_m &&
           spacing_m == o.spacing_m && nx == o.nx && ny == o.ny;
  }
  bool operator!=(const GridSpec& o) const { return !(*this == o); }
};

// The bilinear stencil of one position: the four nodes of its cell, their
// weights and the weights' derivatives along east and north (1/m), so that
// value = sum w[k] f[node[k]] and d value / d east = sum dw_de[k] f[node[k]].
// Computing it once serves every layer of the floor at that position.
struct BilinearWeights {
  bool inside = false;  // the position is within the grid (GridSpec::Contains)
  std::array<std::size_t, 4> node{};  // layer indices of the cell corners
  std::array<double, 4> w{};
  std::array<double, 4> dw_de{};  // (1/m)
  std::array<double, 4> dw_dn{};  // (1/m)
};

// Precision a layer's values need. In memory a layer is always double;
// kFloat32 lets the store halve the layer's size, rounding each value to
// the nearest float (a relative 6e-8, far below any map's uncertainty).
enum class LayerPrecision { kFloat64, kFloat32 };

struct MapLayer {
  std::string name;  // a layer:: constant or another name ([A-Za-z0-9_]+)
  std::string unit;  // "uT", "deg", "m", "" for counts
  LayerPrecision precision = LayerPrecision::kFloat64;
  std::vector<double> values;  // nx * ny, row-major (j * nx + i); NaN: no value
};

// A value looked up at a position with its gradient in the ENU plane.
struct LayerSample {
  bool inside = false;  // false: outside the grid (value from the clamped position)
  double value = NAN;
  Eigen::Vector2d gradient_en_per_m = Eigen::Vector2d::Zero();  // (d/d east, d/d north)
};

// The field vector at a position and its Jacobian with respect to the
// horizontal position: J_field_p(r, c) = d F_r / d p_c, rows (E, N, U),
// columns (east, north), uT/m.
struct FieldSample {
  bool inside = false;
  Eigen::Vector3d field_enu_uT = Eigen::Vector3d::Constant(NAN);
  Eigen::Matrix<double, 3, 2> J_field_p = Eigen::Matrix<double, 3, 2>::Zero();
};

// The stencil of a position. Outside the grid the position is clamped to the
// nearest point of the node rectangle (inside = false); the gradient there
// is the one of the edge cell. A grid of a single column (nx = 1) or row
// (ny = 1) is constant across that axis: its derivative along it is zero.
BilinearWeights ComputeBilinearWeights(const GridSpec& grid, const Eigen::Vector2d& p_en_m);
// Applies a stencil to a layer's values (size nx * ny of the same grid).
LayerSample ApplyBilinear(const BilinearWeights& w, const std::vector<double>& values);

// One floor of the map: its grid and its layers.
struct FloorMap {
  int floor_index = 0;   // 0 ground, negative below, as the site's floors
  double height_m = 0.0;  // ENU up of the floor above the site origin
  GridSpec grid;
  std::vector<MapLayer> layers;

  // nullptr when the floor has no layer of that name.
  const MapLayer* FindLayer(const std::string& name) const;
  MapLayer* FindLayer(const std::string& name);
  // Adds (or replaces) a layer of nx * ny values, all `fill`.
  MapLayer& SetLayer(const std::string& name, const std::string& unit, double fill = NAN);

  // Bilinear lookup of one layer at an ENU east/north position (m). A layer
  // the floor does not have gives inside = false and value NaN.
  LayerSample Lookup(const std::string& layer_name, const Eigen::Vector2d& p_en_m) const;
  // The field layers (F_E, F_N, F_U) at a position; NaN when one is missing.
  FieldSample LookupField(const Eigen::Vector2d& p_en_m) const;
};

struct SiteMap {
  GeodeticPoint origin;  // the site's ENU origin (for geodetic output)
  std::vector<FloorMap> floors;

  // nullptr when the map has no such floor.
  const FloorMap* FindFloor(int floor_index) const;
  FloorMap* FindFloor(int floor_index);
  // Total nodes over all floors.
  std::size_t NodeCount() const;
  // Empty when the map is consistent, else the first problem found: a floor
  // with an invalid grid, a duplicate floor index or layer name, a layer of
  // the wrong size or with a name outside [A-Za-z0-9_]+.
  std::string Validate() const;
};

}  // namespace magmap
