// Uses the installed navcore: ENU round trip and the shipped WMM model.
#include <cmath>
#include <cstdio>

#include "magmap/navcore/geodesy.h"
#include "magmap/navcore/geomag.h"

int main() {
  const magmap::LocalEnu enu(46.5191, 6.5668, 400.0);
  const auto g = enu.ToGeodetic(Eigen::Vector3d(100.0, 200.0, 3.0));
  const Eigen::Vector3d back = enu.ToEnu(g);
  if ((back - Eigen::Vector3d(100.0, 200.0, 3.0)).norm() > 1e-6) return 1;
  const auto model = magmap::GeomagneticModel::LoadDefault();
  const auto e = model.Evaluate(46.5191, 6.5668, 400.0, 2026.5);
  std::printf("consumer: D = %.2f deg, F = %.0f nT\n", e.declination_deg, e.total_nT);
  return std::isfinite(e.declination_deg) && e.total_nT > 40000.0 ? 0 : 1;
}
