// Benchmarks of the geodesy and geomagnetic-model code in navcore.
#include <cmath>

#include "bench_registry.h"
#include "magmap/navcore/geodesy.h"
#include "magmap/navcore/geomag.h"

namespace magmap::bench {
namespace {

std::vector<Measurement> BenchWmm(const BenchContext& ctx) {
  static const GeomagneticModel model = GeomagneticModel::LoadDefault();
  const int n = ctx.quick ? 2000 : 200000;
  double sink = 0.0;
  const double s = TimeSeconds([&] {
    for (int i = 0; i < n; ++i) {
      const double lat = -89.0 + 178.0 * ((i * 7919) % n) / n;
      const double lon = -180.0 + 360.0 * ((i * 104729) % n) / n;
      sink += model.Evaluate(lat, lon, 100.0, 2026.5).declination_deg;
    }
  });
  volatile double keep = sink;
  (void)keep;
  return {{"evaluations per second", n / s, "1/s", "", {}},
          {"time per evaluation", s / n * 1e6, "us", "", {}}};
}

std::vector<Measurement> BenchEnu(const BenchContext& ctx) {
  const LocalEnu enu(46.5191, 6.5668, 400.0);
  const int n = ctx.quick ? 2000 : 1000000;
  double sink = 0.0;
  const double s = TimeSeconds([&] {
    for (int i = 0; i < n; ++i) {
      const Eigen::Vector3d p(std::fmod(i * 0.37, 10000.0), std::fmod(i * 0.91, 10000.0), 2.0);
      sink += enu.ToEnu(enu.ToGeodetic(p)).x();
    }
  });
  volatile double keep = sink;
  (void)keep;
  return {{"round trips per second", n / s, "1/s", "", {}}};
}

MAGMAP_BENCH_CASE({"Geodesy and geomagnetic model", "WMM2025 field, degree 12",
                   "200k evaluations of the full field at scattered points worldwide",
                   BenchWmm});
MAGMAP_BENCH_CASE({"Geodesy and geomagnetic model", "ENU round trip",
                   "1M ENU -> geodetic -> ENU conversions within 10 km of the origin",
                   BenchEnu});

}  // namespace
}  // namespace magmap::bench
