// Scenario -> scene, trajectories, route simulations and the truth grid
// (simulator.h). The expansion of steel structure into induced dipoles
// follows magnetic_field.h.
#include "magmap/sim/simulator.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "magmap/navcore/errors.h"
#include "magmap/navcore/frames.h"
#include "magmap/sim/random.h"

namespace magmap::sim {

MagneticScene BuildScene(const Scenario& sc, const GeomagneticModel& model) {
  const LocalEnu enu(sc.site.origin);
  EarthField earth = MakeEarthField(model, enu, DecimalYear(sc.site.date));
  std::vector<Dipole> dipoles;
  std::vector<LineCurrent> lines;
  const SourcesSpec& src = sc.sources;
  for (const DipoleSpec& d : src.dipoles)
    dipoles.push_back(Dipole{d.p_enu_m, d.moment_Am2, d.core_radius_m});
  for (const DipoleRowSpec& r : src.dipole_rows) {
    Rng rng(sc.site.seed, "dipole_rows/" + r.name);
    const double len = (r.to_m - r.from_m).norm();
    const int n = std::max(1, static_cast<int>(std::floor(len / r.spacing_m)) + 1);
    for (int i = 0; i < n; ++i) {
      const bool occupied = rng.Uniform() < r.probability;
      const Eigen::Vector3d m = rng.Normal3(r.moment_std_Am2);  // drawn always: stable streams
      if (!occupied) continue;
      const double u = n > 1 ? static_cast<double>(i) / (n - 1) : 0.0;
      dipoles.push_back(Dipole{r.from_m + u * (r.to_m - r.from_m), m, r.core_radius_m});
    }
  }
  for (const ColumnSpec& c : src.columns) {
    Rng rng(sc.site.seed, "columns/" + c.name);
    const int n = std::max(1, static_cast<int>(std::ceil(c.height_m / c.dipole_spacing_m)));
    for (const Eigen::Vector2d& xy : c.positions_m) {
      // Remanence: a part shared by the column plus one per piece (welds,
      // bolted joints, handling marks make it patchy along the column).
      const Eigen::Vector3d rem = rng.Normal3(c.remanent_std_Am2);
      for (int i = 0; i < n; ++i) {
        const Eigen::Vector3d p(xy.x(), xy.y(), c.base_m + (i + 0.5) * c.height_m / n);
        Eigen::Vector3d m = InducedMoment_Am2(earth.At_uT(p), c.volume_m3 / n,
                                              Eigen::Vector3d::UnitZ(), c.chi_axial,
                                              c.chi_transverse);
        m += rem / n + rng.Normal3(c.piece_remanent_std_Am2);
        dipoles.push_back(Dipole{p, m, c.core_radius_m});
      }
    }
  }
  for (const RebarSpec& r : src.rebar) {
    Rng rng(sc.site.seed, "rebar/" + r.name);
    const Eigen::Vector2d size = r.max_m - r.min_m;
    const int nx = std::max(1, static_cast<int>(std::round(size.x() / r.cell_m)));
    const int ny = std::max(1, static_cast<int>(std::round(size.y() / r.cell_m)));
    const double cx = size.x() / nx, cy = size.y() / ny;
    const double vol = r.steel_m3_per_m2 * cx * cy;
    const double core = r.core_radius_m > 0.0 ? r.core_radius_m : std::max(cx, cy);
    for (int j = 0; j < ny; ++j) {
      for (int i = 0; i < nx; ++i) {
        const Eigen::Vector3d p(r.min_m.x() + (i + 0.5) * cx, r.min_m.y() + (j + 0.5) * cy, r.z_m);
        Eigen::Vector3d m = InducedMoment_Am2(earth.At_uT(p), vol, Eigen::Vector3d::UnitZ(),
                                              r.chi_normal, r.chi_in_plane);
        m += rng.Normal3(r.remanent_std_Am2);
        dipoles.push_back(Dipole{p, m, core});
      }
    }
  }
  for (const ConductorSpec& c : src.conductors) {
    Rng rng(sc.site.seed, "conductors/" + c.name);
    const double phase = rng.Uniform(0.0, 2.0 * kPi);
    for (std::size_t i = 0; i + 1 < c.points_m.size(); ++i) {
      LineCurrent l;
      l.a_enu_m = c.points_m[i];
      l.b_enu_m = c.points_m[i + 1];
      l.current_A = c.current_A;
      l.ac_amplitude_A = c.ac_amplitude_A;
      l.ac_frequency_hz = c.ac_frequency_hz;
      l.ac_phase_rad = phase;
      l.core_radius_m = c.core_radius_m;
      lines.push_back(l);
    }
  }
  MagneticScene::Options opt;
  opt.dipole_cutoff_m = src.dipole_cutoff_m;
  opt.dipole_taper_m = src.dipole_taper_m;
  return MagneticScene(std::move(earth), std::move(dipoles), std::move(lines), opt);
}

Trajectory BuildTrajectory(const Scenario& sc, const RouteSpec& route, std::uint64_t run_seed) {
  return Trajectory::Build(route, sc.site.floors, sc.gait, sc.device.mount,
                           StreamSeed(run_seed, "walk/" + route.name));
}

RouteSimulation SimulateScenarioRoute(const Scenario& sc, const MagneticScene& scene,
                                      const RouteSpec& route, std::uint64_t run_seed,
                                      double duration_s,
                                      const std::function<void(double)>& progress) {
  const Trajectory tr = BuildTrajectory(sc, route, run_seed);
  const LocalEnu enu(sc.site.origin);
  SimulationOptions opt;
  opt.run_seed = StreamSeed(run_seed, "route/" + route.name);
  opt.device_seed = sc.device_seed;
  opt.duration_s = duration_s;
  opt.truth_rate_hz = sc.truth_rate_hz;
  opt.start_unix_s = sc.site.start_unix_s + route.start_offset_s;
  for (const BuildingSpec& b : sc.site.buildings) opt.building_outlines.push_back(b.outline_m);
  opt.progress = progress;
  return SimulateRoute(tr, scene, enu, sc.device, opt);
}

GridSpec ResolveGrid(const Scenario& sc) {
  GridSpec g = sc.site.grid;
  if (!g.given) {
    Eigen::Vector2d lo = Eigen::Vector2d::Constant(std::numeric_limits<double>::infinity());
    Eigen::Vector2d hi = -lo;
    auto add = [&](const Eigen::Vector2d& p) {
      lo = lo.cwiseMin(p);
      hi = hi.cwiseMax(p);
    };
    for (const RouteSpec& r : sc.routes) {
      if (r.type == RouteType::kRotations) add(r.position_m);
      for (const RouteVertex& v : r.vertices) add(v.p_m);
    }
    for (const BuildingSpec& b : sc.site.buildings)
      for (const Eigen::Vector2d& p : b.outline_m) add(p);
    if (!std::isfinite(lo.x())) lo = hi = Eigen::Vector2d::Zero();
    g.min_m = lo - Eigen::Vector2d::Constant(5.0);
    g.max_m = hi + Eigen::Vector2d::Constant(5.0);
    g.given = true;
  }
  constexpr double kMaxNodes = 250000.0;  // per floor: keeps the files and the run small
  const Eigen::Vector2d size = g.max_m - g.min_m;
  while ((size.x() / g.spacing_m + 1.0) * (size.y() / g.spacing_m + 1.0) > kMaxNodes)
    g.spacing_m *= 2.0;
  return g;
}

std::vector<FloorGrid> TruthGrid(const Scenario& sc, const MagneticScene& scene) {
  const GridSpec g = ResolveGrid(sc);
  std::vector<FloorGrid> out;
  std::vector<FloorLevel> floors = sc.site.floors;
  if (floors.empty()) floors.push_back(FloorLevel{0, 0.0, "ground"});
  for (const FloorLevel& f : floors) {
    FloorGrid fg;
    fg.floor = f.id;
    fg.height_m = f.height_m + g.height_above_floor_m;
    fg.spacing_m = g.spacing_m;
    fg.nx = static_cast<int>(std::floor((g.max_m.x() - g.min_m.x()) / g.spacing_m + 1e-9)) + 1;
    fg.ny = static_cast<int>(std::floor((g.max_m.y() - g.min_m.y()) / g.spacing_m + 1e-9)) + 1;
    fg.nodes.reserve(static_cast<std::size_t>(fg.nx) * fg.ny);
    for (int j = 0; j < fg.ny; ++j) {
      for (int i = 0; i < fg.nx; ++i) {
        GridNode n;
        n.east_m = g.min_m.x() + i * g.spacing_m;
        n.north_m = g.min_m.y() + j * g.spacing_m;
        const Eigen::Vector3d p(n.east_m, n.north_m, fg.height_m);
        n.field_enu_uT = scene.StaticFieldAt_uT(p);
        const Eigen::Vector3d e = scene.earth().At_uT(p);
        n.deviation_deg = RadToDeg(WrapPi(std::atan2(n.field_enu_uT.x(), n.field_enu_uT.y()) -
                                          std::atan2(e.x(), e.y())));
        fg.nodes.push_back(n);
      }
    }
    out.push_back(std::move(fg));
  }
  return out;
}

std::vector<Eigen::Vector2d> ConductorCrossings(const Scenario& s, double z_m) {
  std::vector<Eigen::Vector2d> out;
  for (const ConductorSpec& c : s.sources.conductors) {
    if (c.current_A == 0.0) continue;
    for (std::size_t k = 0; k + 1 < c.points_m.size(); ++k) {
      const Eigen::Vector3d& a = c.points_m[k];
      const Eigen::Vector3d& b = c.points_m[k + 1];
      // Half-open: a vertex at z_m counts once, a segment in the plane never.
      if ((a.z() < z_m) == (b.z() < z_m)) continue;
      const double u = (z_m - a.z()) / (b.z() - a.z());
      out.push_back((a + u * (b - a)).head<2>());
    }
  }
  return out;
}

std::vector<Eigen::Vector2d> RisersOnFloor(const Scenario& s, double floor_height_m) {
  return ConductorCrossings(s, floor_height_m + s.site.grid.height_above_floor_m);
}

std::vector<PlanColumn> ColumnsOnFloor(const Scenario& s, double floor_height_m) {
  const double z = floor_height_m + s.site.grid.height_above_floor_m;
  std::vector<PlanColumn> out;
  for (const ColumnSpec& c : s.sources.columns) {
    if (!(c.base_m < z && c.base_m + c.height_m > z)) continue;
    for (const Eigen::Vector2d& p : c.positions_m) out.push_back({p, c.base_m - z, c.base_m + c.height_m - z});
  }
  return out;
}

}  // namespace magmap::sim
