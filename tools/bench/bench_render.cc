// Benchmarks of the heatmap renderer (mapper/heatmap.h): a 2000 x 2000 PNG
// of a 1000 x 1000-node (1M) synthetic deviation layer held in memory, with
// and without the overlays; the time includes the PNG encoding, whose share
// is reported. Issue #9's target: <= 0.5 s.
#include <cmath>

#include "bench_registry.h"
#include "magmap/mapper/heatmap.h"

namespace magmap::bench {
namespace {

// A floor of n x n nodes at 0.1 m with a deviation field of dipole-like
// bumps on a lattice (smooth, signed, like a building's), a field layer for
// the arrows and a NaN corner.
FloorMap SyntheticFloor(int n) {
  FloorMap f;
  f.grid.origin_east_m = 0.0;
  f.grid.origin_north_m = 0.0;
  f.grid.spacing_m = 0.1;
  f.grid.nx = n;
  f.grid.ny = n;
  // All layers first: SetLayer may move the earlier ones.
  f.SetLayer(layer::kDeviation, "deg");
  f.SetLayer(layer::kFieldEast, "uT");
  f.SetLayer(layer::kFieldNorth, "uT");
  std::vector<double>& dev = f.FindLayer(layer::kDeviation)->values;
  std::vector<double>& fe = f.FindLayer(layer::kFieldEast)->values;
  std::vector<double>& fn = f.FindLayer(layer::kFieldNorth)->values;
  for (int j = 0; j < n; ++j) {
    for (int i = 0; i < n; ++i) {
      const Eigen::Vector2d p = f.grid.NodePosition(i, j);
      const double e = 1.5 + 4.0 * std::sin(p.x() * 0.9) * std::cos(p.y() * 0.7);
      const double nn = 21.0 + 3.0 * std::cos(p.x() * 0.5 + p.y() * 0.3);
      const std::size_t k = f.grid.Index(i, j);
      fe[k] = e;
      fn[k] = nn;
      dev[k] = std::atan2(e, nn) * 180.0 / M_PI - 4.0;
      if (i > 9 * n / 10 && j > 9 * n / 10) dev[k] = NAN;
    }
  }
  return f;
}

// Built once per process, only the one the run needs.
const FloorMap& FullFloor() {
  static const FloorMap f = SyntheticFloor(1000);
  return f;
}
const FloorMap& QuickFloor() {
  static const FloorMap f = SyntheticFloor(200);
  return f;
}

std::vector<Measurement> BenchRender(const BenchContext& ctx, bool overlays) {
  const int size = ctx.quick ? 400 : 2000;
  const FloorMap& floor = ctx.quick ? QuickFloor() : FullFloor();
  HeatmapOptions opt;
  opt.width_px = size;
  opt.height_px = size;
  opt.title = "synthetic floor: compass deviation";
  opt.subtitle = "1000 x 1000 nodes at 0.1 m";
  if (overlays) {
    opt.draw_arrows = true;
    HeatmapTrack t;
    for (int k = 0; k <= 2000; ++k)
      t.points_en_m.emplace_back(5.0 + 0.045 * k, 50.0 + 40.0 * std::sin(k * 0.01));
    opt.tracks = {t, t};
    for (Eigen::Vector2d& p : opt.tracks[1].points_en_m) p.y() -= 20.0;
  }
  double render_s = 0.0, encode_s = 0.0;
  std::size_t bytes = 0;
  const double total_s = TimeSeconds([&] {
    const Heatmap h = RenderHeatmap(floor, HeatmapLayer::kDeviation, opt);
    render_s = h.render_s;
    const double e = TimeSeconds([&] { bytes = EncodePng(h).size(); });
    encode_s = e;
  });
  auto le = [](double limit) { return [limit](double v) { return v <= limit; }; };
  return {{"render + PNG encode", total_s, "s", "<= 0.5 s", le(0.5)},
          {"render (no encode)", render_s, "s", "", {}},
          {"PNG encode share", 100.0 * encode_s / total_s, "%", "", {}},
          {"PNG size", bytes / 1e6, "MB", "", {}}};
}

MAGMAP_BENCH_CASE({"Heatmap rendering", "2000x2000 deviation heatmap",
                   "1M-node in-memory synthetic layer to a 2000 x 2000 PNG in memory "
                   "(colour bar, axes, scale bar, north arrow)",
                   [](const BenchContext& ctx) { return BenchRender(ctx, false); }});
MAGMAP_BENCH_CASE({"Heatmap rendering", "2000x2000 with arrows and tracks",
                   "the same with horizontal-field arrows and two 2000-point tracks",
                   [](const BenchContext& ctx) { return BenchRender(ctx, true); }});

}  // namespace
}  // namespace magmap::bench
