// The tiled linear field solve (field_tiles.h). Assembly: unknown 3 k + a
// is component a (E, N, U) of node k of the tile. A residual row
//   r = sum_b c_b x_b,a - o_a        (one row per component, whitened)
// adds c_b c_b' to K(3b+a, 3b'+a) and c_b o_a to the right-hand side; a
// window adds w_k w_l A^T A / sigma^2 and w_k A^T y / sigma^2 (times its
// robust weight); the curl row couples E and N of the cell's four nodes.
#include "field_tiles.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <limits>
#include <mutex>
#include <thread>

#include <Eigen/Sparse>
#include <Eigen/SparseCholesky>
#ifdef MAGMAP_HAVE_CHOLMOD
#include <Eigen/CholmodSupport>
#endif

#include "magmap/navcore/errors.h"

namespace magmap::mapper_internal {

double RobustWeightOf(RobustLoss loss, double scale, double s) {
  switch (loss) {
    case RobustLoss::kNone: return 1.0;
    case RobustLoss::kHuber: return s <= scale * scale ? 1.0 : scale / std::sqrt(s);
    case RobustLoss::kCauchy: return 1.0 / (1.0 + s / (scale * scale));
  }
  return 1.0;
}

double RobustCostOf(RobustLoss loss, double scale, double s) {
  switch (loss) {
    case RobustLoss::kNone: return s;
    case RobustLoss::kHuber:
      return s <= scale * scale ? s : 2.0 * scale * std::sqrt(s) - scale * scale;
    case RobustLoss::kCauchy: return scale * scale * std::log1p(s / (scale * scale));
  }
  return s;
}

namespace {

// Whether h lies in cell (i, j) or on its border: closed, with a margin of
// rounding, so a current on a node or an edge frees every cell it touches.
bool OnCell(const GridSpec& g, int i, int j, const Eigen::Vector2d& h) {
  const Eigen::Vector2d d = h - g.NodePosition(i, j);
  const double eps = 1e-9 * g.spacing_m;
  return d.x() >= -eps && d.y() >= -eps && d.x() <= g.spacing_m + eps && d.y() <= g.spacing_m + eps;
}

Eigen::Vector2d CellCentre(const GridSpec& g, int i, int j) {
  return g.NodePosition(i, j) + Eigen::Vector2d(0.5 * g.spacing_m, 0.5 * g.spacing_m);
}

}  // namespace

bool CellInCurlHole(const GridSpec& g, int i, int j, const std::vector<Eigen::Vector2d>& holes_en_m,
                    double radius_m) {
  const Eigen::Vector2d centre = CellCentre(g, i, j);
  for (const Eigen::Vector2d& h : holes_en_m)
    if ((h - centre).norm() <= radius_m || OnCell(g, i, j, h)) return true;
  return false;
}

double CellCirculation_uT_m(const GridSpec& g, const std::vector<double>& F, int i, int j) {
  const auto E = [&](int a, int b) { return F[3 * g.Index(a, b)]; };
  const auto N = [&](int a, int b) { return F[3 * g.Index(a, b) + 1]; };
  return 0.5 * g.spacing_m *
         ((N(i + 1, j) - N(i, j)) + (N(i + 1, j + 1) - N(i, j + 1)) - (E(i, j + 1) - E(i, j)) -
          (E(i + 1, j + 1) - E(i + 1, j)));
}

std::vector<HoleCurrent> MeasureHoleCurrents(const GridSpec& g, const std::vector<double>& F,
                                             const std::vector<Eigen::Vector2d>& holes_en_m,
                                             double radius_m) {
  std::vector<HoleCurrent> out(holes_en_m.size());
  if (g.nx < 2 || g.ny < 2) return out;
  // Only the cells within reach of a hole: its radius plus one cell.
  const int r = static_cast<int>(std::min(std::ceil(radius_m / g.spacing_m),
                                          static_cast<double>(std::max(g.nx, g.ny)))) +
                1;
  std::vector<char> seen(static_cast<std::size_t>(g.nx - 1) * static_cast<std::size_t>(g.ny - 1), 0);
  for (const Eigen::Vector2d& h : holes_en_m) {
    const Eigen::Vector2d gc = g.ToGrid(h);
    if (!gc.allFinite()) continue;
    const int ic = static_cast<int>(std::clamp(gc.x(), -1.0 * r, g.nx + 1.0 * r));
    const int jc = static_cast<int>(std::clamp(gc.y(), -1.0 * r, g.ny + 1.0 * r));
    for (int j = std::max(0, jc - r); j <= std::min(g.ny - 2, jc + r); ++j)
      for (int i = std::max(0, ic - r); i <= std::min(g.nx - 2, ic + r); ++i) {
        char& done = seen[static_cast<std::size_t>(j) * (g.nx - 1) + i];
        if (done) continue;
        done = 1;
        // The cell's holes (CellInCurlHole's rule): a current in or on the
        // cell takes it first, else the one nearest to its centre.
        const Eigen::Vector2d centre = CellCentre(g, i, j);
        std::size_t best = holes_en_m.size();
        double best_d = std::numeric_limits<double>::infinity();
        bool best_on = false;
        for (std::size_t k = 0; k < holes_en_m.size(); ++k) {
          const bool on = OnCell(g, i, j, holes_en_m[k]);
          const double d = (holes_en_m[k] - centre).norm();
          if (!on && !(d <= radius_m)) continue;
          if ((on && !best_on) || (on == best_on && d < best_d)) {
            best = k;
            best_d = d;
            best_on = on;
          }
        }
        if (best == holes_en_m.size()) continue;
        out[best].current_A += CellCirculation_uT_m(g, F, i, j) / kMu0_uT_m_per_A;
        ++out[best].cells;
      }
  }
  return out;
}

namespace {

using Triplets = std::vector<Eigen::Triplet<double>>;

// The constant part (smoothness, curl, prior) of a grid's normal equations.
void AddPriorTerms(const GridSpec& g, const FieldTerms& t, Triplets* K, Eigen::VectorXd* rhs) {
  const double s = g.spacing_m;
  const double w_prior_h = 1.0 / (t.wmm_prior_sigma_uT * t.wmm_prior_sigma_uT);
  const double w_prior_u = 1.0 / (t.wmm_prior_sigma_up_uT * t.wmm_prior_sigma_up_uT);
  const double w_first = 1.0 / (t.gradient_roughness_uT * t.gradient_roughness_uT);
  const double w_second = 1.0 / std::pow(s * t.curvature_roughness_uT_per_m, 2);
  const double w_mixed = 2.0 / std::pow(s * t.curvature_roughness_uT_per_m, 2);
  const auto outer = [&](const std::size_t* nodes, const double* c, int n, double w) {
    for (int p = 0; p < n; ++p)
      for (int q = 0; q < n; ++q)
        for (int a = 0; a < 3; ++a)
          K->emplace_back(static_cast<int>(3 * nodes[p]) + a, static_cast<int>(3 * nodes[q]) + a,
                          w * c[p] * c[q]);
  };
  const double first[2] = {-1.0, 1.0};
  const double second[3] = {1.0, -2.0, 1.0};
  const double mixed[4] = {1.0, -1.0, -1.0, 1.0};
  const double kE[4] = {1.0, 1.0, -1.0, -1.0};   // curl row, E of nodes 00 10 01 11
  const double kN[4] = {-1.0, 1.0, -1.0, 1.0};   // and N
  const double w_curl = t.curl_sigma_uT > 0.0 ? 0.25 / (t.curl_sigma_uT * t.curl_sigma_uT) : 0.0;
  for (int j = 0; j < g.ny; ++j)
    for (int i = 0; i < g.nx; ++i) {
      const std::size_t c = g.Index(i, j);
      for (int a = 0; a < 3; ++a) {
        const double w_prior = a == 2 ? w_prior_u : w_prior_h;
        K->emplace_back(static_cast<int>(3 * c) + a, static_cast<int>(3 * c) + a, w_prior);
        (*rhs)(static_cast<Eigen::Index>(3 * c) + a) += w_prior * t.prior_enu_uT[a];
      }
      if (i + 1 < g.nx) {
        const std::size_t nd[2] = {c, g.Index(i + 1, j)};
        outer(nd, first, 2, w_first);
      }
      if (j + 1 < g.ny) {
        const std::size_t nd[2] = {c, g.Index(i, j + 1)};
        outer(nd, first, 2, w_first);
      }
      if (i > 0 && i + 1 < g.nx) {
        const std::size_t nd[3] = {g.Index(i - 1, j), c, g.Index(i + 1, j)};
        outer(nd, second, 3, w_second);
      }
      if (j > 0 && j + 1 < g.ny) {
        const std::size_t nd[3] = {g.Index(i, j - 1), c, g.Index(i, j + 1)};
        outer(nd, second, 3, w_second);
      }
      if (i + 1 < g.nx && j + 1 < g.ny) {
        const std::size_t nd[4] = {c, g.Index(i + 1, j), g.Index(i, j + 1), g.Index(i + 1, j + 1)};
        outer(nd, mixed, 4, w_mixed);
        if (w_curl > 0.0 && !CellInCurlHole(g, i, j, t.curl_holes_en_m, t.curl_hole_radius_m)) {
          int col[8];
          double v[8];
          for (int b = 0; b < 4; ++b) {
            col[2 * b] = static_cast<int>(3 * nd[b]);
            v[2 * b] = kE[b];
            col[2 * b + 1] = static_cast<int>(3 * nd[b]) + 1;
            v[2 * b + 1] = kN[b];
          }
          for (int p = 0; p < 8; ++p)
            for (int q = 0; q < 8; ++q) K->emplace_back(col[p], col[q], w_curl * v[p] * v[q]);
        }
      }
    }
}

struct Bound {
  BilinearWeights bw;
  const LinearWindow* w;
};

}  // namespace

const char* DirectFactorisationName() {
#ifdef MAGMAP_HAVE_CHOLMOD
  return "supernodal Cholesky (CHOLMOD)";
#else
  return "simplicial LDL^T";
#endif
}

std::vector<double> SolveFieldDirect(const GridSpec& g, const std::vector<LinearWindow>& windows,
                                     const FieldTerms& t, int* iterations, double* cost) {
  const Eigen::Index n = static_cast<Eigen::Index>(3 * g.NodeCount());
  std::vector<Bound> bound;
  bound.reserve(windows.size());
  for (const LinearWindow& w : windows) {
    Bound b{ComputeBilinearWeights(g, w.p_en_m), &w};
    if (b.bw.inside) bound.push_back(b);
  }
  Triplets prior;
  prior.reserve(static_cast<std::size_t>(n) * 40);
  Eigen::VectorXd rhs0 = Eigen::VectorXd::Zero(n);
  AddPriorTerms(g, t, &prior, &rhs0);
  Eigen::SparseMatrix<double> K0(n, n);
  K0.setFromTriplets(prior.begin(), prior.end());
  Triplets().swap(prior);

  std::vector<double> weight(bound.size(), 1.0);
  Eigen::VectorXd x = Eigen::VectorXd::Zero(n);
  for (Eigen::Index k = 0; k < n; ++k) x(k) = t.prior_enu_uT[static_cast<int>(k % 3)];
#ifdef MAGMAP_HAVE_CHOLMOD
  // Supernodal Cholesky (SuiteSparse, METIS/AMD ordering): dense blocks
  // along the separators of the grid, many times faster than a simplicial
  // factorisation of this 2-D stencil.
  Eigen::CholmodSupernodalLLT<Eigen::SparseMatrix<double>, Eigen::Lower> ldlt;
#else
  Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>, Eigen::Lower> ldlt;
#endif
  const int solves = 1 + (t.loss == RobustLoss::kNone ? 0 : std::max(0, t.robust_iterations));
  int done = 0;
  Triplets data;
  data.reserve(bound.size() * 144);
  for (int it = 0; it < solves; ++it) {
    data.clear();
    Eigen::VectorXd rhs = rhs0;
    for (std::size_t b = 0; b < bound.size(); ++b) {
      const Bound& bd = bound[b];
      const double wt = weight[b] / (bd.w->sigma_uT * bd.w->sigma_uT);
      const Eigen::Matrix3d AtA = bd.w->A.transpose() * bd.w->A * wt;
      const Eigen::Vector3d Aty = bd.w->A.transpose() * bd.w->y_uT * wt;
      for (int p = 0; p < 4; ++p) {
        const double wp = bd.bw.w[static_cast<std::size_t>(p)];
        const int rp = static_cast<int>(3 * bd.bw.node[static_cast<std::size_t>(p)]);
        for (int a = 0; a < 3; ++a) rhs(rp + a) += wp * Aty[a];
        for (int q = 0; q < 4; ++q) {
          const double wq = bd.bw.w[static_cast<std::size_t>(q)];
          const int rq = static_cast<int>(3 * bd.bw.node[static_cast<std::size_t>(q)]);
          // Exact zeros of A^T A (world-frame windows: A = I) are left out
          // of the pattern: the components then decouple (U from E, N), and
          // the ordering factorises the separate blocks without fill between
          // them (a third of the work of the coupled 3 x 3 blocks). The
          // pattern stays the same across reweighting (weights are > 0).
          for (int a = 0; a < 3; ++a)
            for (int c = 0; c < 3; ++c)
              if (AtA(a, c) != 0.0) data.emplace_back(rp + a, rq + c, wp * wq * AtA(a, c));
        }
      }
    }
    Eigen::SparseMatrix<double> K(n, n);
    K.setFromTriplets(data.begin(), data.end());
    K += K0;
    if (it == 0) ldlt.analyzePattern(K);
    ldlt.factorize(K);
    if (ldlt.info() != Eigen::Success)
      throw RuntimeError("the tiled map solve failed: a tile's normal matrix is not positive definite");
    const Eigen::VectorXd xn = ldlt.solve(rhs);
    const double change = (xn - x).lpNorm<Eigen::Infinity>();
    x = xn;
    ++done;
    // New robust weights at this solution.
    double c = 0.0;
    for (std::size_t b = 0; b < bound.size(); ++b) {
      const Bound& bd = bound[b];
      Eigen::Vector3d f = Eigen::Vector3d::Zero();
      for (int p = 0; p < 4; ++p)
        f += bd.bw.w[static_cast<std::size_t>(p)] *
             x.segment<3>(static_cast<Eigen::Index>(3 * bd.bw.node[static_cast<std::size_t>(p)]));
      const double s = ((bd.w->A * f - bd.w->y_uT) / bd.w->sigma_uT).squaredNorm();
      weight[b] = RobustWeightOf(t.loss, t.loss_scale, s);
      c += RobustCostOf(t.loss, t.loss_scale, s);
    }
    if (cost != nullptr) *cost = 0.5 * c;
    // Reweighting has converged when the field moved less than a
    // hundredth of a microtesla anywhere (far below any sigma).
    if (it > 0 && change < 0.01) break;
  }
  if (iterations != nullptr) *iterations = done;
  return std::vector<double>(x.data(), x.data() + n);
}

std::vector<double> SolveFieldTiled(const GridSpec& grid, const std::vector<LinearWindow>& windows,
                                    const FieldTerms& terms, const TileOptions& opt,
                                    const std::function<void(int, int, double)>& progress,
                                    TiledSolveStats* stats) {
  const int core = std::max(8, opt.core_nodes);
  const int margin = std::max(0, opt.overlap_nodes);
  const int tx = (grid.nx + core - 1) / core, ty = (grid.ny + core - 1) / core;
  const int tiles = tx * ty;
  // Windows by tile: a window serves every tile whose extended range holds
  // its cell (at most four with margin < core).
  std::vector<std::vector<std::size_t>> by_tile(static_cast<std::size_t>(tiles));
  for (std::size_t k = 0; k < windows.size(); ++k) {
    const Eigen::Vector2d gxy = grid.ToGrid(windows[k].p_en_m);
    if (!(gxy.x() >= 0.0 && gxy.y() >= 0.0 && gxy.x() <= grid.nx - 1 && gxy.y() <= grid.ny - 1))
      continue;
    const int ci = std::min(static_cast<int>(gxy.x()), grid.nx - 2);
    const int cj = std::min(static_cast<int>(gxy.y()), grid.ny - 2);
    for (int b = std::max(0, (cj - margin) / core); b <= std::min(ty - 1, (cj + 1 + margin) / core); ++b)
      for (int a = std::max(0, (ci - margin) / core); a <= std::min(tx - 1, (ci + 1 + margin) / core);
           ++a) {
        const int i0 = std::max(0, a * core - margin), i1 = std::min(grid.nx - 1, (a + 1) * core - 1 + margin);
        const int j0 = std::max(0, b * core - margin), j1 = std::min(grid.ny - 1, (b + 1) * core - 1 + margin);
        if (ci >= i0 && ci + 1 <= i1 && cj >= j0 && cj + 1 <= j1)
          by_tile[static_cast<std::size_t>(b * tx + a)].push_back(k);
      }
  }

  // Partition of unity: along one axis, a tile's weight ramps from 1 to 0
  // over `blend` nodes centred on each of its core boundaries that has a
  // neighbouring tile; the two tiles' weights there add up to one.
  const double blend = std::max(1.0, static_cast<double>(margin));
  const auto ramp = [blend](int x, int c0, int c1, bool lo, bool hi) {
    double m = 1e30;
    if (lo) m = std::min(m, x - (c0 - 0.5));
    if (hi) m = std::min(m, (c1 - 0.5) - x);
    return std::clamp(0.5 + m / blend, 0.0, 1.0);
  };
  std::vector<double> F(3 * grid.NodeCount(), 0.0), W(grid.NodeCount(), 0.0);
  std::mutex mu;
  std::atomic<int> next{0};
  int finished = 0;
  TiledSolveStats st;
  st.tiles = tiles;
  std::string failure;
  const auto worker = [&] {
    for (;;) {
      const int t = next.fetch_add(1);
      if (t >= tiles) return;
      const int a = t % tx, b = t / tx;
      const int c0i = a * core, c1i = std::min(grid.nx, (a + 1) * core);
      const int c0j = b * core, c1j = std::min(grid.ny, (b + 1) * core);
      const int i0 = std::max(0, c0i - margin), i1 = std::min(grid.nx - 1, c1i - 1 + margin);
      const int j0 = std::max(0, c0j - margin), j1 = std::min(grid.ny - 1, c1j - 1 + margin);
      GridSpec sub = grid;
      sub.origin_east_m = grid.origin_east_m + i0 * grid.spacing_m;
      sub.origin_north_m = grid.origin_north_m + j0 * grid.spacing_m;
      sub.nx = i1 - i0 + 1;
      sub.ny = j1 - j0 + 1;
      std::vector<LinearWindow> tw;
      tw.reserve(by_tile[static_cast<std::size_t>(t)].size());
      for (std::size_t k : by_tile[static_cast<std::size_t>(t)]) tw.push_back(windows[k]);
      int iters = 0;
      double cost = 0.0;
      std::vector<double> f;
      try {
        f = SolveFieldDirect(sub, tw, terms, &iters, &cost);
      } catch (const std::exception& e) {
        std::lock_guard<std::mutex> lock(mu);
        failure = e.what();
        return;
      }
      std::lock_guard<std::mutex> lock(mu);
      for (int j = j0; j <= j1; ++j) {
        const double wy = ramp(j, c0j, c1j, b > 0, b + 1 < ty);
        for (int i = i0; i <= i1; ++i) {
          const double w = wy * ramp(i, c0i, c1i, a > 0, a + 1 < tx);
          if (w <= 0.0) continue;
          const std::size_t k = grid.Index(i, j), ks = sub.Index(i - i0, j - j0);
          for (int c = 0; c < 3; ++c) F[3 * k + static_cast<std::size_t>(c)] += w * f[3 * ks + static_cast<std::size_t>(c)];
          W[k] += w;
        }
      }
      st.max_iterations = std::max(st.max_iterations, iters);
      st.max_tile_nodes = std::max(st.max_tile_nodes, sub.NodeCount());
      st.cost += cost;
      ++finished;
      if (progress) progress(finished, tiles, cost);
    }
  };
  const int threads = std::clamp(opt.num_threads, 1, std::max(1, tiles));
  std::vector<std::thread> pool;
  for (int k = 1; k < threads; ++k) pool.emplace_back(worker);
  worker();
  for (std::thread& th : pool) th.join();
  if (!failure.empty()) throw RuntimeError(failure);
  for (std::size_t k = 0; k < W.size(); ++k) {
    // Every node lies in some core, where its tile's weight is positive.
    MAGMAP_CHECK(W[k] > 0.0, "a node outside every tile");
    for (int c = 0; c < 3; ++c) F[3 * k + static_cast<std::size_t>(c)] /= W[k];
  }
  if (stats != nullptr) *stats = st;
  return F;
}

}  // namespace magmap::mapper_internal
