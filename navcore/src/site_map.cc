// The site map's grid geometry and bilinear lookup (see site_map.h for the
// equations).
#include "magmap/navcore/site_map.h"

#include <algorithm>
#include <set>

#include "magmap/navcore/errors.h"

namespace magmap {
namespace {

// Positions computed as origin + i * spacing by another path (a CSV, the
// solver) may land a rounding error beyond the last node line; a tolerance
// of 1e-9 cells (1 nm at 1 m spacing) keeps them inside.
constexpr double kEdgeTol_cells = 1e-9;

bool ValidLayerName(const std::string& name) {
  if (name.empty()) return false;
  return std::all_of(name.begin(), name.end(), [](char c) {
    return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '_';
  });
}

// The cell and fraction along one axis of n nodes for grid coordinate g,
// clamped into [0, n-1]. With n == 1 there is no cell: index 0, fraction 0.
void AxisCell(double g, int n, int* cell, double* frac) {
  const double hi = static_cast<double>(n - 1);
  const double gc = std::clamp(g, 0.0, hi);
  if (n == 1) {
    *cell = 0;
    *frac = 0.0;
    return;
  }
  int c = static_cast<int>(std::floor(gc));
  if (c > n - 2) c = n - 2;  // the last node line belongs to the last cell
  *cell = c;
  *frac = gc - c;
}

}  // namespace

GridSpec GridSpec::FromExtent(double east0_m, double north0_m, double east1_m, double north1_m,
                              double spacing_m, const std::string& field) {
  if (!std::isfinite(east0_m) || !std::isfinite(north0_m) || !std::isfinite(east1_m) ||
      !std::isfinite(north1_m))
    throw InputError("", 0, field, "the extent must be finite numbers");
  if (!(east1_m > east0_m) || !(north1_m > north0_m))
    throw InputError("", 0, field, "the extent must have east1 > east0 and north1 > north0");
  if (!std::isfinite(spacing_m) || !(spacing_m > 0.0))
    throw InputError("", 0, "spacing", "the node spacing must be a positive number of metres");
  // ceil() of a span that is an exact multiple of the spacing up to rounding
  // (e.g. 0.3 / 0.1 = 2.9999999999999996) must not add a column.
  const auto count = [&](double span) {
    const double cells = span / spacing_m;
    const double rounded = std::round(cells);
    const double c = std::abs(cells - rounded) < 1e-9 * std::max(1.0, cells) ? rounded
                                                                              : std::ceil(cells);
    return c + 1.0;
  };
  const double nx = count(east1_m - east0_m);
  const double ny = count(north1_m - north0_m);
  if (nx * ny > static_cast<double>(kMaxNodes))
    throw InputError("", 0, field,
                     "the grid would have " + std::to_string(static_cast<long long>(nx * ny)) +
                         " nodes per floor (at most " + std::to_string(kMaxNodes) +
                         "); use a larger spacing or a smaller extent");
  GridSpec g;
  g.origin_east_m = east0_m;
  g.origin_north_m = north0_m;
  g.spacing_m = spacing_m;
  g.nx = static_cast<int>(nx);
  g.ny = static_cast<int>(ny);
  return g;
}

bool GridSpec::Contains(const Eigen::Vector2d& p_en_m) const {
  const Eigen::Vector2d g = ToGrid(p_en_m);
  return g.x() >= -kEdgeTol_cells && g.x() <= (nx - 1) + kEdgeTol_cells &&
         g.y() >= -kEdgeTol_cells && g.y() <= (ny - 1) + kEdgeTol_cells;
}

bool GridSpec::NearestNode(const Eigen::Vector2d& p_en_m, int* i, int* j) const {
  const Eigen::Vector2d g = ToGrid(p_en_m);
  const bool inside = Contains(p_en_m);
  // Clamp before converting: a far-away position must not overflow int.
  *i = static_cast<int>(std::lround(std::clamp(g.x(), 0.0, static_cast<double>(nx - 1))));
  *j = static_cast<int>(std::lround(std::clamp(g.y(), 0.0, static_cast<double>(ny - 1))));
  return inside;
}

BilinearWeights ComputeBilinearWeights(const GridSpec& grid, const Eigen::Vector2d& p_en_m) {
  MAGMAP_CHECK(grid.IsValid(), "bilinear lookup on an invalid grid");
  BilinearWeights b;
  const Eigen::Vector2d g = grid.ToGrid(p_en_m);
  b.inside = grid.Contains(p_en_m);
  int i = 0, j = 0;
  double u = 0.0, v = 0.0;
  // NaN positions: clamp would keep NaN; treat them as outside at node 0.
  AxisCell(std::isnan(g.x()) ? 0.0 : g.x(), grid.nx, &i, &u);
  AxisCell(std::isnan(g.y()) ? 0.0 : g.y(), grid.ny, &j, &v);
  if (std::isnan(g.x()) || std::isnan(g.y())) b.inside = false;
  const int i1 = grid.nx > 1 ? i + 1 : i;
  const int j1 = grid.ny > 1 ? j + 1 : j;
  b.node = {grid.Index(i, j), grid.Index(i1, j), grid.Index(i, j1), grid.Index(i1, j1)};
  b.w = {(1 - u) * (1 - v), u * (1 - v), (1 - u) * v, u * v};
  const double ds_e = grid.nx > 1 ? 1.0 / grid.spacing_m : 0.0;
  const double ds_n = grid.ny > 1 ? 1.0 / grid.spacing_m : 0.0;
  b.dw_de = {-(1 - v) * ds_e, (1 - v) * ds_e, -v * ds_e, v * ds_e};
  b.dw_dn = {-(1 - u) * ds_n, -u * ds_n, (1 - u) * ds_n, u * ds_n};
  return b;
}

LayerSample ApplyBilinear(const BilinearWeights& w, const std::vector<double>& values) {
  LayerSample s;
  s.inside = w.inside;
  double value = 0.0, de = 0.0, dn = 0.0;
  for (int k = 0; k < 4; ++k) {
    MAGMAP_CHECK(w.node[k] < values.size(), "layer smaller than its grid");
    const double f = values[w.node[k]];
    // A zero weight must not turn a NaN neighbour into a NaN result: on a
    // node line the far nodes do not contribute.
    if (w.w[k] != 0.0) value += w.w[k] * f;
    if (w.dw_de[k] != 0.0) de += w.dw_de[k] * f;
    if (w.dw_dn[k] != 0.0) dn += w.dw_dn[k] * f;
  }
  s.value = value;
  s.gradient_en_per_m = {de, dn};
  return s;
}

const MapLayer* FloorMap::FindLayer(const std::string& name) const {
  for (const MapLayer& l : layers)
    if (l.name == name) return &l;
  return nullptr;
}

MapLayer* FloorMap::FindLayer(const std::string& name) {
  for (MapLayer& l : layers)
    if (l.name == name) return &l;
  return nullptr;
}

MapLayer& FloorMap::SetLayer(const std::string& name, const std::string& unit, double fill) {
  MapLayer* l = FindLayer(name);
  if (l == nullptr) {
    layers.push_back(MapLayer{});
    l = &layers.back();
  }
  l->name = name;
  l->unit = unit;
  l->values.assign(grid.NodeCount(), fill);
  return *l;
}

LayerSample FloorMap::Lookup(const std::string& layer_name, const Eigen::Vector2d& p_en_m) const {
  const MapLayer* l = FindLayer(layer_name);
  if (l == nullptr) return LayerSample{};
  return ApplyBilinear(ComputeBilinearWeights(grid, p_en_m), l->values);
}

FieldSample FloorMap::LookupField(const Eigen::Vector2d& p_en_m) const {
  FieldSample f;
  const MapLayer* comp[3] = {FindLayer(layer::kFieldEast), FindLayer(layer::kFieldNorth),
                             FindLayer(layer::kFieldUp)};
  if (comp[0] == nullptr || comp[1] == nullptr || comp[2] == nullptr) return f;
  const BilinearWeights w = ComputeBilinearWeights(grid, p_en_m);
  f.inside = w.inside;
  for (int r = 0; r < 3; ++r) {
    const LayerSample s = ApplyBilinear(w, comp[r]->values);
    f.field_enu_uT[r] = s.value;
    f.J_field_p.row(r) = s.gradient_en_per_m.transpose();
  }
  return f;
}

const FloorMap* SiteMap::FindFloor(int floor_index) const {
  for (const FloorMap& f : floors)
    if (f.floor_index == floor_index) return &f;
  return nullptr;
}

FloorMap* SiteMap::FindFloor(int floor_index) {
  for (FloorMap& f : floors)
    if (f.floor_index == floor_index) return &f;
  return nullptr;
}

std::size_t SiteMap::NodeCount() const {
  std::size_t n = 0;
  for (const FloorMap& f : floors) n += f.grid.NodeCount();
  return n;
}

std::string SiteMap::Validate() const {
  std::set<int> seen_floors;
  for (const FloorMap& f : floors) {
    const std::string where = "floor " + std::to_string(f.floor_index);
    if (!seen_floors.insert(f.floor_index).second) return where + ": duplicate floor index";
    if (!f.grid.IsValid())
      return where + ": invalid grid (spacing must be positive, nx and ny at least 1)";
    if (!std::isfinite(f.height_m)) return where + ": height is not finite";
    std::set<std::string> seen_layers;
    for (const MapLayer& l : f.layers) {
      if (!ValidLayerName(l.name))
        return where + ": layer name '" + l.name + "' is not [A-Za-z0-9_]+";
      if (!seen_layers.insert(l.name).second) return where + ": duplicate layer '" + l.name + "'";
      if (l.values.size() != f.grid.NodeCount())
        return where + ": layer '" + l.name + "' has " + std::to_string(l.values.size()) +
               " values for " + std::to_string(f.grid.NodeCount()) + " nodes";
    }
  }
  return {};
}

}  // namespace magmap
