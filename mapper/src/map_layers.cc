// Derived layers and the uncertainty approximation (see map_layers.h).
#include "magmap/mapper/map_layers.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <tuple>

#include <Eigen/Cholesky>
#include <Eigen/Dense>

#include "magmap/navcore/errors.h"
#include "magmap/navcore/frames.h"

namespace magmap {
namespace {

constexpr int kExactCells = 2;  // exact nearest-point search radius (cells)

}  // namespace

void ComputeFieldLayers(FloorMap* floor, const Eigen::Vector3d& wmm_field_enu_uT) {
  const MapLayer* fe = floor->FindLayer(layer::kFieldEast);
  const MapLayer* fn = floor->FindLayer(layer::kFieldNorth);
  const MapLayer* fu = floor->FindLayer(layer::kFieldUp);
  MAGMAP_CHECK(fe != nullptr && fn != nullptr && fu != nullptr, "field layers missing");
  const std::vector<double> e = fe->values, n = fn->values, u = fu->values;
  const double decl0 = std::atan2(wmm_field_enu_uT.x(), wmm_field_enu_uT.y());
  const double total0 = wmm_field_enu_uT.norm();
  // SetLayer may grow the layer vector: add all, then take references.
  floor->SetLayer(layer::kDeviation, "deg");
  floor->SetLayer(layer::kIntensity, "uT");
  floor->SetLayer(layer::kAnomaly, "uT");
  floor->SetLayer(layer::kInclination, "deg");
  std::vector<double>& dev = floor->FindLayer(layer::kDeviation)->values;
  std::vector<double>& tot = floor->FindLayer(layer::kIntensity)->values;
  std::vector<double>& ano = floor->FindLayer(layer::kAnomaly)->values;
  std::vector<double>& inc = floor->FindLayer(layer::kInclination)->values;
  for (std::size_t k = 0; k < e.size(); ++k) {
    const double h = std::hypot(e[k], n[k]);
    const double f = std::sqrt(h * h + u[k] * u[k]);
    dev[k] = RadToDeg(WrapPi(std::atan2(e[k], n[k]) - decl0));
    tot[k] = f;
    ano[k] = f - total0;
    inc[k] = RadToDeg(std::atan2(-u[k], h));
  }
}

std::vector<double> DistanceToNearest(const GridSpec& grid,
                                      const std::vector<Eigen::Vector2d>& points) {
  const std::size_t n = grid.NodeCount();
  std::vector<double> dist(n, std::numeric_limits<double>::infinity());
  std::vector<std::int64_t> nearest(n, -1);
  if (points.empty()) return dist;
  // Exact within kExactCells of every point.
  for (std::size_t p = 0; p < points.size(); ++p) {
    const Eigen::Vector2d g = grid.ToGrid(points[p]);
    const int i0 = static_cast<int>(std::floor(g.x())), j0 = static_cast<int>(std::floor(g.y()));
    for (int j = std::max(0, j0 - kExactCells + 1); j <= std::min(grid.ny - 1, j0 + kExactCells);
         ++j)
      for (int i = std::max(0, i0 - kExactCells + 1);
           i <= std::min(grid.nx - 1, i0 + kExactCells); ++i) {
        const std::size_t k = grid.Index(i, j);
        const double d = (grid.NodePosition(i, j) - points[p]).norm();
        if (d < dist[k]) {
          dist[k] = d;
          nearest[k] = static_cast<std::int64_t>(p);
        }
      }
  }
  // Propagate the nearest point through the grid: forward and backward
  // raster passes over the 8-neighbourhood (Danielsson's vector transform).
  const auto relax = [&](int i, int j, int ni, int nj) {
    if (ni < 0 || nj < 0 || ni >= grid.nx || nj >= grid.ny) return;
    const std::int64_t c = nearest[grid.Index(ni, nj)];
    if (c < 0) return;
    const std::size_t k = grid.Index(i, j);
    const double d = (grid.NodePosition(i, j) - points[static_cast<std::size_t>(c)]).norm();
    if (d < dist[k]) {
      dist[k] = d;
      nearest[k] = c;
    }
  };
  for (int pass = 0; pass < 2; ++pass) {
    for (int j = 0; j < grid.ny; ++j) {
      for (int i = 0; i < grid.nx; ++i) {
        relax(i, j, i - 1, j);
        relax(i, j, i - 1, j - 1);
        relax(i, j, i, j - 1);
        relax(i, j, i + 1, j - 1);
      }
      for (int i = grid.nx - 1; i >= 0; --i) relax(i, j, i + 1, j);
    }
    for (int j = grid.ny - 1; j >= 0; --j) {
      for (int i = grid.nx - 1; i >= 0; --i) {
        relax(i, j, i + 1, j);
        relax(i, j, i + 1, j + 1);
        relax(i, j, i, j + 1);
        relax(i, j, i - 1, j + 1);
      }
      for (int i = 0; i < grid.nx; ++i) relax(i, j, i - 1, j);
    }
  }
  return dist;
}

GridInformation::GridInformation(const GridSpec& grid)
    : grid_(grid), coeff_(grid.NodeCount() * 25, 0.0) {}

int GridInformation::Slot(std::size_t a, std::size_t b) const {
  const std::size_t nx = static_cast<std::size_t>(grid_.nx);
  const int di = static_cast<int>(b % nx) - static_cast<int>(a % nx);
  const int dj = static_cast<int>(b / nx) - static_cast<int>(a / nx);
  if (di < -2 || di > 2 || dj < -2 || dj > 2) return -1;
  return (dj + 2) * 5 + (di + 2);
}

void GridInformation::Add(std::size_t a, std::size_t b, double v) {
  const int s = Slot(a, b);
  MAGMAP_CHECK(s >= 0, "information entry beyond the stencil");
  coeff_[a * 25 + static_cast<std::size_t>(s)] += v;
}

void GridInformation::AddOuter(const std::size_t* nodes, const double* c, int n, double scale) {
  for (int x = 0; x < n; ++x)
    for (int y = 0; y < n; ++y) Add(nodes[x], nodes[y], scale * c[x] * c[y]);
}

double GridInformation::Get(std::size_t a, std::size_t b) const {
  const int s = Slot(a, b);
  return s < 0 ? 0.0 : coeff_[a * 25 + static_cast<std::size_t>(s)];
}

std::vector<double> PatchVariance(const GridInformation& information,
                                  const std::vector<char>& has_data, int patch_radius) {
  const GridSpec& grid = information.grid();
  const std::size_t n = grid.NodeCount();
  MAGMAP_CHECK(has_data.size() == n, "has_data and grid disagree");
  // Prefix sums of has_data to tell empty patches in O(1).
  std::vector<int> sum(static_cast<std::size_t>((grid.nx + 1) * (grid.ny + 1)), 0);
  const auto S = [&](int i, int j) -> int& {
    return sum[static_cast<std::size_t>(j * (grid.nx + 1) + i)];
  };
  for (int j = 0; j < grid.ny; ++j)
    for (int i = 0; i < grid.nx; ++i)
      S(i + 1, j + 1) = S(i, j + 1) + S(i + 1, j) - S(i, j) + (has_data[grid.Index(i, j)] ? 1 : 0);

  std::vector<double> var(n, NAN);
  std::map<std::tuple<int, int, int, int, int>, double> empty_cache;
  Eigen::MatrixXd A;
  Eigen::VectorXd e;
  for (int j = 0; j < grid.ny; ++j) {
    for (int i = 0; i < grid.nx; ++i) {
      const int i0 = std::max(0, i - patch_radius), i1 = std::min(grid.nx - 1, i + patch_radius);
      const int j0 = std::max(0, j - patch_radius), j1 = std::min(grid.ny - 1, j + patch_radius);
      const int w = i1 - i0 + 1, h = j1 - j0 + 1;
      const bool empty = S(i1 + 1, j1 + 1) - S(i0, j1 + 1) - S(i1 + 1, j0) + S(i0, j0) == 0;
      // Patches touching the border see truncated stencils: part of the key.
      const int border = (i0 == 0) | (i1 == grid.nx - 1) << 1 | (j0 == 0) << 2 |
                         (j1 == grid.ny - 1) << 3;
      const std::tuple<int, int, int, int, int> key{w, h, i - i0, j - j0, border};
      // Interior empty patches are all alike (the smoothness and the prior
      // only); border ones differ by shape, hence the key.
      if (empty) {
        const auto it = empty_cache.find(key);
        if (it != empty_cache.end()) {
          var[grid.Index(i, j)] = it->second;
          continue;
        }
      }
      const int m = w * h;
      A.setZero(m, m);
      for (int jb = j0; jb <= j1; ++jb)
        for (int ib = i0; ib <= i1; ++ib) {
          const int c = (jb - j0) * w + (ib - i0);
          const std::size_t b = grid.Index(ib, jb);
          for (int ja = std::max(j0, jb - 2); ja <= std::min(j1, jb + 2); ++ja)
            for (int ia = std::max(i0, ib - 2); ia <= std::min(i1, ib + 2); ++ia)
              A((ja - j0) * w + (ia - i0), c) = information.Get(grid.Index(ia, ja), b);
        }
      const int centre = (j - j0) * w + (i - i0);
      e.setZero(m);
      e(centre) = 1.0;
      const Eigen::LLT<Eigen::MatrixXd> llt(A);
      // The prior makes A positive definite; a failure means a broken
      // information matrix: report no knowledge rather than a false one.
      const double v = llt.info() == Eigen::Success ? llt.solve(e)(centre) : NAN;
      var[grid.Index(i, j)] = v;
      if (empty) empty_cache.emplace(key, v);
    }
  }
  return var;
}

std::vector<double> HorizontalCurvature(const FloorMap& floor) {
  const GridSpec& g = floor.grid;
  const MapLayer* fe = floor.FindLayer(layer::kFieldEast);
  const MapLayer* fn = floor.FindLayer(layer::kFieldNorth);
  MAGMAP_CHECK(fe != nullptr && fn != nullptr, "field layers missing");
  const double s2 = g.spacing_m * g.spacing_m;
  const auto clampi = [&](int i) { return std::clamp(i, 1, std::max(1, g.nx - 2)); };
  const auto clampj = [&](int j) { return std::clamp(j, 1, std::max(1, g.ny - 2)); };
  std::vector<double> kappa(g.NodeCount(), 0.0);
  if (g.nx < 3 || g.ny < 3) return kappa;
  for (int j = 0; j < g.ny; ++j)
    for (int i = 0; i < g.nx; ++i) {
      const int ci = clampi(i), cj = clampj(j);
      double k2 = 0.0;
      for (const MapLayer* l : {fe, fn}) {
        const auto f = [&](int a, int b) { return l->values[g.Index(a, b)]; };
        const double fxx = (f(ci - 1, j) - 2.0 * f(ci, j) + f(ci + 1, j)) / s2;
        const double fyy = (f(i, cj - 1) - 2.0 * f(i, cj) + f(i, cj + 1)) / s2;
        const double fxy =
            (f(ci + 1, cj + 1) - f(ci + 1, cj - 1) - f(ci - 1, cj + 1) + f(ci - 1, cj - 1)) /
            (4.0 * s2);
        k2 += fxx * fxx + 2.0 * fxy * fxy + fyy * fyy;
      }
      kappa[g.Index(i, j)] = std::sqrt(k2);
    }
  return kappa;
}

void ComputeUncertaintyLayers(FloorMap* floor, const std::vector<double>& variance_uT2,
                              const std::vector<double>& coverage_m,
                              const std::vector<double>& gradient_sigma_uT,
                              double heading_sigma_rad, const UncertaintyOptions& options) {
  const GridSpec& g = floor->grid;
  const std::vector<double> kappa = HorizontalCurvature(*floor);
  const std::vector<double> e = floor->FindLayer(layer::kFieldEast)->values;
  const std::vector<double> n = floor->FindLayer(layer::kFieldNorth)->values;
  // Without any sample the distance is the grid's diagonal: the resolution
  // term then says "unknown", as it should.
  const double far_m = std::hypot(g.nx * g.spacing_m, g.ny * g.spacing_m);
  floor->SetLayer(layer::kSigmaFieldEast, "uT");
  floor->SetLayer(layer::kSigmaFieldNorth, "uT");
  floor->SetLayer(layer::kSigmaFieldUp, "uT");
  floor->SetLayer(layer::kSigmaDeviation, "deg");
  std::vector<double>& se = floor->FindLayer(layer::kSigmaFieldEast)->values;
  std::vector<double>& sn = floor->FindLayer(layer::kSigmaFieldNorth)->values;
  std::vector<double>& su = floor->FindLayer(layer::kSigmaFieldUp)->values;
  std::vector<double>& sd = floor->FindLayer(layer::kSigmaDeviation)->values;
  const double half_s2 = 0.25 * g.spacing_m * g.spacing_m;
  const auto cover = [&](std::size_t k) {
    return std::isfinite(coverage_m[k]) ? coverage_m[k] : far_m;
  };
  // D: the half gap between the data on either side of the node, the
  // largest coverage distance within the patch (between two lanes it peaks
  // at their midpoint); at least d itself (beyond the survey's edge the
  // node is extrapolated, and the bound below becomes d^2).
  const int r = std::max(1, options.patch_radius);
  std::vector<double> half_gap(g.NodeCount(), 0.0);
  for (int j = 0; j < g.ny; ++j)
    for (int i = 0; i < g.nx; ++i) {
      double m = 0.0;
      for (int jb = std::max(0, j - r); jb <= std::min(g.ny - 1, j + r); ++jb)
        for (int ib = std::max(0, i - r); ib <= std::min(g.nx - 1, i + r); ++ib)
          m = std::max(m, cover(g.Index(ib, jb)));
      half_gap[g.Index(i, j)] = m;
    }
  for (std::size_t k = 0; k < g.NodeCount(); ++k) {
    const double d = cover(k);
    const double D = std::max(d, half_gap[k]);
    const double res = options.resolution_gain * 0.5 * kappa[k] * (d * (2.0 * D - d) + half_s2);
    const double var = variance_uT2[k] + res * res + gradient_sigma_uT[k] * gradient_sigma_uT[k];
    const double sigma = std::sqrt(var);
    se[k] = sn[k] = su[k] = sigma;
    const double h = std::hypot(e[k], n[k]);
    const double sdev_rad =
        h > 0.0 ? std::sqrt(var / (h * h) + heading_sigma_rad * heading_sigma_rad) : kPi;
    sd[k] = std::min(RadToDeg(sdev_rad), options.max_sigma_deviation_deg);
  }
}

SurveyCoverage SurveyCoverageOf(const GridSpec& grid, const std::vector<Eigen::Vector2d>& points,
                                const std::vector<double>& coverage, double max_m) {
  SurveyCoverage c;
  if (points.size() < 3 || coverage.size() != grid.NodeCount()) return c;
  // Convex hull, Andrew's monotone chain, counter-clockwise.
  std::vector<Eigen::Vector2d> p;
  p.reserve(points.size());
  for (const Eigen::Vector2d& q : points)
    if (q.allFinite()) p.push_back(q);
  if (p.size() < 3) return c;
  std::sort(p.begin(), p.end(), [](const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
    return a.x() < b.x() || (a.x() == b.x() && a.y() < b.y());
  });
  const auto cross = [](const Eigen::Vector2d& o, const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
    return (a.x() - o.x()) * (b.y() - o.y()) - (a.y() - o.y()) * (b.x() - o.x());
  };
  std::vector<Eigen::Vector2d> h(2 * p.size());
  std::size_t k = 0;
  for (std::size_t i = 0; i < p.size(); ++i) {
    while (k >= 2 && cross(h[k - 2], h[k - 1], p[i]) <= 0.0) --k;
    h[k++] = p[i];
  }
  for (std::size_t i = p.size() - 1, t = k + 1; i-- > 0;) {
    while (k >= t && cross(h[k - 2], h[k - 1], p[i]) <= 0.0) --k;
    h[k++] = p[i];
  }
  h.resize(k - 1);
  if (h.size() < 3) return c;
  // Row by row: the hull's x-interval at the row's northing (O(rows x
  // hull + nodes), a curved route's hull may have thousands of vertices).
  std::vector<double> d;
  for (int j = 0; j < grid.ny; ++j) {
    const double y = grid.origin_north_m + j * grid.spacing_m;
    double x0 = std::numeric_limits<double>::infinity(), x1 = -x0;
    for (std::size_t e = 0; e < h.size(); ++e) {
      const Eigen::Vector2d& a = h[e];
      const Eigen::Vector2d& b = h[e + 1 < h.size() ? e + 1 : 0];
      if (y < std::min(a.y(), b.y()) || y > std::max(a.y(), b.y())) continue;
      const double x = a.y() == b.y() ? a.x() : a.x() + (y - a.y()) * (b.x() - a.x()) / (b.y() - a.y());
      const double xb = a.y() == b.y() ? b.x() : x;
      x0 = std::min({x0, x, xb});
      x1 = std::max({x1, x, xb});
    }
    if (!(x0 <= x1)) continue;
    const int i0 = std::max(0, static_cast<int>(std::ceil((x0 - grid.origin_east_m) / grid.spacing_m - 1e-9)));
    const int i1 = std::min(grid.nx - 1, static_cast<int>(std::floor((x1 - grid.origin_east_m) / grid.spacing_m + 1e-9)));
    for (int i = i0; i <= i1; ++i) {
      const double v = coverage[grid.Index(i, j)];
      if (v <= max_m) d.push_back(v);
    }
  }
  if (d.empty()) return c;
  std::sort(d.begin(), d.end());
  const auto pct = [&](double f) { return d[std::min(d.size() - 1, static_cast<std::size_t>(f * (d.size() - 1) + 0.5))]; };
  c.nodes = d.size();
  c.p50_m = pct(0.5);
  c.p90_m = pct(0.9);
  return c;
}

}  // namespace magmap
