// The site's magnetic field: dipoles, line currents, the earth field and the
// spatial index (equations in magnetic_field.h).
#include "magmap/sim/magnetic_field.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>

#include <Eigen/Geometry>

#include "magmap/navcore/errors.h"
#include "magmap/navcore/frames.h"

namespace magmap::sim {
namespace {

// mu0/(4 pi) in uT m / A: B_uT = 0.1 * I / d for I in A, d in m.
constexpr double kMu0Over4Pi_uT = kMu0Over4Pi * kTeslaToMicrotesla;

// Columns of R_ecef_enu at a geodetic latitude/longitude: east, north, up.
Eigen::Matrix3d EcefFromEnu(double lat_deg, double lon_deg) {
  const double phi = DegToRad(lat_deg), lam = DegToRad(lon_deg);
  const double sp = std::sin(phi), cp = std::cos(phi), sl = std::sin(lam), cl = std::cos(lam);
  Eigen::Matrix3d r;
  r.col(0) << -sl, cl, 0.0;
  r.col(1) << -sp * cl, -sp * sl, cp;
  r.col(2) << cp * cl, cp * sl, sp;
  return r;
}

// Quintic smootherstep on [0, 1] (the exact -> lumped blend).
double SmoothBlend(double u) {
  u = std::clamp(u, 0.0, 1.0);
  return u * u * u * (u * (6.0 * u - 15.0) + 10.0);
}

}  // namespace

double LineCurrent::CurrentAt(double t_s) const {
  if (ac_amplitude_A == 0.0) return current_A;
  return current_A + ac_amplitude_A * std::sin(2.0 * kPi * ac_frequency_hz * t_s + ac_phase_rad);
}

Eigen::Vector3d DipoleField_uT(const Dipole& d, const Eigen::Vector3d& p_enu_m) {
  const Eigen::Vector3d r = p_enu_m - d.p_enu_m;
  const double r2 = r.squaredNorm() + d.core_radius_m * d.core_radius_m;
  const double inv_r = 1.0 / std::sqrt(r2);
  const double inv_r3 = inv_r * inv_r * inv_r;
  const double inv_r5 = inv_r3 * inv_r * inv_r;
  return kMu0Over4Pi_uT * (3.0 * r * d.moment_Am2.dot(r) * inv_r5 - d.moment_Am2 * inv_r3);
}

Eigen::Vector3d SegmentField_uT(const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                                double current_A, double core_radius_m,
                                const Eigen::Vector3d& p) {
  const Eigen::Vector3d ab = b - a;
  const double len = ab.norm();
  if (len <= 0.0 || current_A == 0.0) return Eigen::Vector3d::Zero();
  const Eigen::Vector3d u = ab / len;
  const Eigen::Vector3d r1 = p - a;
  const Eigen::Vector3d r2 = p - b;
  const Eigen::Vector3d rho = r1 - u * u.dot(r1);  // perpendicular from the line to p
  // |p - A| or |p - B| is 0 only on the axis, where rho = 0 and the field
  // vanishes whatever the cosines are; the floor keeps the division finite.
  constexpr double kTiny_m = 1e-12;
  const double cos1 = u.dot(r1) / std::max(r1.norm(), kTiny_m);
  const double cos2 = u.dot(r2) / std::max(r2.norm(), kTiny_m);
  const double d2 = rho.squaredNorm() + core_radius_m * core_radius_m;
  return kMu0Over4Pi_uT * current_A * (cos1 - cos2) * u.cross(rho) / d2;
}

Eigen::Vector3d InducedMoment_Am2(const Eigen::Vector3d& b_enu_uT, double volume_m3,
                                  const Eigen::Vector3d& axis, double chi_axial,
                                  double chi_transverse) {
  const Eigen::Vector3d h_Apm = b_enu_uT / kTeslaToMicrotesla / kMu0;  // H = B / mu0 (A/m)
  const Eigen::Vector3d a = axis.normalized();
  const Eigen::Vector3d h_axial = a * a.dot(h_Apm);
  const Eigen::Vector3d h_trans = h_Apm - h_axial;
  return volume_m3 * (chi_axial * h_axial + chi_transverse * h_trans);
}

EarthField MakeEarthField(const GeomagneticModel& model, const LocalEnu& enu,
                          double decimal_year) {
  const GeodeticPoint& o = enu.origin();
  const Eigen::Matrix3d enu0_from_ecef = EcefFromEnu(o.lat_deg, o.lon_deg).transpose();
  auto field_at = [&](const Eigen::Vector3d& p_enu_m) {
    const GeodeticPoint g = enu.ToGeodetic(p_enu_m);
    const GeomagElements e = model.Evaluate(g.lat_deg, g.lon_deg, g.height_m, decimal_year);
    return Eigen::Vector3d(enu0_from_ecef * EcefFromEnu(g.lat_deg, g.lon_deg) * e.FieldEnu_uT());
  };
  EarthField f;
  const GeomagElements e0 = model.Evaluate(o.lat_deg, o.lon_deg, o.height_m, decimal_year);
  f.f0_enu_uT = e0.FieldEnu_uT();
  f.declination_deg = e0.declination_deg;
  f.inclination_deg = e0.inclination_deg;
  f.total_nT = e0.total_nT;
  f.model_name = model.name();
  f.decimal_year = decimal_year;
  const double steps_m[3] = {500.0, 500.0, 50.0};
  for (int j = 0; j < 3; ++j) {
    Eigen::Vector3d dp = Eigen::Vector3d::Zero();
    dp(j) = steps_m[j];
    f.gradient_uT_per_m.col(j) = (field_at(dp) - field_at(-dp)) / (2.0 * steps_m[j]);
  }
  return f;
}

EarthField UniformEarthField(const Eigen::Vector3d& f_enu_uT) {
  EarthField f;
  f.f0_enu_uT = f_enu_uT;
  f.declination_deg = RadToDeg(std::atan2(f_enu_uT.x(), f_enu_uT.y()));
  const double h = std::hypot(f_enu_uT.x(), f_enu_uT.y());
  f.inclination_deg = RadToDeg(std::atan2(-f_enu_uT.z(), h));
  f.total_nT = f_enu_uT.norm() * 1e3;
  f.model_name = "uniform";
  return f;
}

MagneticScene::MagneticScene(EarthField earth, std::vector<Dipole> dipoles,
                             std::vector<LineCurrent> lines, Options options)
    : earth_(std::move(earth)), lines_(std::move(lines)), options_(options) {
  MAGMAP_CHECK(options_.dipole_cutoff_m > 0.0, "dipole cut-off must be positive");
  options_.dipole_taper_m = std::clamp(options_.dipole_taper_m, 0.0, options_.dipole_cutoff_m);
  // Exact members must never need the far taper: keep the blend inside it.
  const double r_taper = options_.dipole_cutoff_m - options_.dipole_taper_m;
  options_.blend_m = std::max(0.0, options_.blend_m);
  if (options_.exact_radius_m + options_.blend_m > r_taper) {
    options_.exact_radius_m = std::max(0.0, r_taper - options_.blend_m);
    if (options_.exact_radius_m == 0.0) options_.cluster_m = 0.0;
  }
  cell_m_ = options_.dipole_cutoff_m;
  if (dipoles.empty()) return;
  for (const Dipole& d : dipoles)
    MAGMAP_CHECK(d.core_radius_m > 0.0, "dipole core radius must be positive");
  // Cluster keys: a cubic cell per dipole, or the dipole itself.
  std::vector<std::size_t> order(dipoles.size());
  for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
  std::vector<std::array<long long, 3>> key(dipoles.size());
  for (std::size_t i = 0; i < dipoles.size(); ++i) {
    if (options_.cluster_m > 0.0) {
      for (int a = 0; a < 3; ++a)
        key[i][a] = static_cast<long long>(std::floor(dipoles[i].p_enu_m(a) / options_.cluster_m));
    } else {
      key[i] = {static_cast<long long>(i), 0, 0};
    }
  }
  std::stable_sort(order.begin(), order.end(),
                   [&](std::size_t a, std::size_t b) { return key[a] < key[b]; });
  struct Cluster {
    std::size_t begin, end;
    Eigen::Vector3d c, m;
    double core2;
  };
  std::vector<Cluster> clusters;
  for (std::size_t k = 0; k < order.size(); ++k) {
    const std::size_t i = order[k];
    if (clusters.empty() || key[i] != key[order[clusters.back().begin]]) {
      clusters.push_back(Cluster{k, k, Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero(), 0.0});
    }
    Cluster& cl = clusters.back();
    cl.end = k + 1;
    cl.c += dipoles[i].p_enu_m;
    cl.m += dipoles[i].moment_Am2;
    cl.core2 += dipoles[i].core_radius_m * dipoles[i].core_radius_m;
  }
  for (Cluster& cl : clusters) {
    cl.c /= static_cast<double>(cl.end - cl.begin);
    cl.core2 /= static_cast<double>(cl.end - cl.begin);
  }
  // Grid over the cluster centres.
  double x0 = std::numeric_limits<double>::infinity(), y0 = x0, x1 = -x0, y1 = -x0;
  for (const Cluster& cl : clusters) {
    x0 = std::min(x0, cl.c.x());
    y0 = std::min(y0, cl.c.y());
    x1 = std::max(x1, cl.c.x());
    y1 = std::max(y1, cl.c.y());
  }
  grid_x0_ = x0;
  grid_y0_ = y0;
  nx_ = static_cast<int>(std::floor((x1 - x0) / cell_m_)) + 1;
  ny_ = static_cast<int>(std::floor((y1 - y0) / cell_m_)) + 1;
  auto cell_of = [&](const Cluster& cl) {
    const int ix = std::min(nx_ - 1, static_cast<int>((cl.c.x() - grid_x0_) / cell_m_));
    const int iy = std::min(ny_ - 1, static_cast<int>((cl.c.y() - grid_y0_) / cell_m_));
    return static_cast<std::size_t>(iy) * nx_ + ix;
  };
  std::vector<std::size_t> corder(clusters.size());
  for (std::size_t i = 0; i < corder.size(); ++i) corder[i] = i;
  std::stable_sort(corder.begin(), corder.end(), [&](std::size_t a, std::size_t b) {
    return cell_of(clusters[a]) < cell_of(clusters[b]);
  });
  grid_start_.assign(static_cast<std::size_t>(nx_) * ny_ + 1, 0);
  for (const Cluster& cl : clusters) ++grid_start_[cell_of(cl) + 1];
  for (std::size_t g = 1; g < grid_start_.size(); ++g) grid_start_[g] += grid_start_[g - 1];
  member_start_.push_back(0);
  for (std::size_t ci : corder) {
    const Cluster& cl = clusters[ci];
    for (std::size_t k = cl.begin; k < cl.end; ++k) {
      const Dipole& d = dipoles[order[k]];
      dx_.push_back(d.p_enu_m.x());
      dy_.push_back(d.p_enu_m.y());
      dz_.push_back(d.p_enu_m.z());
      mx_.push_back(d.moment_Am2.x());
      my_.push_back(d.moment_Am2.y());
      mz_.push_back(d.moment_Am2.z());
      core2_.push_back(d.core_radius_m * d.core_radius_m);
    }
    member_start_.push_back(dx_.size());
    cx_.push_back(cl.c.x());
    cy_.push_back(cl.c.y());
    cz_.push_back(cl.c.z());
    cmx_.push_back(cl.m.x());
    cmy_.push_back(cl.m.y());
    cmz_.push_back(cl.m.z());
    ccore2_.push_back(cl.core2);
  }
}

namespace {
// Accumulates the (unscaled) field of one dipole: 3 r (m.r)/r^5 - m/r^3,
// times w, with r^2 softened by core2.
inline void AddDipole(double rx, double ry, double rz, double mx, double my, double mz,
                      double core2, double w, double* b) {
  const double r2 = rx * rx + ry * ry + rz * rz + core2;
  const double inv_r = 1.0 / std::sqrt(r2);
  const double inv_r3 = inv_r * inv_r * inv_r;
  const double a = 3.0 * (mx * rx + my * ry + mz * rz) * inv_r3 * inv_r * inv_r * w;
  const double c = inv_r3 * w;
  b[0] += a * rx - c * mx;
  b[1] += a * ry - c * my;
  b[2] += a * rz - c * mz;
}
}  // namespace

Eigen::Vector3d MagneticScene::DipolesAt_uT(const Eigen::Vector3d& p) const {
  if (dx_.empty()) return Eigen::Vector3d::Zero();
  const double rc = options_.dipole_cutoff_m;
  const double rc2 = rc * rc;
  const double r_in = rc - options_.dipole_taper_m;
  const double r_in2 = r_in * r_in;
  const bool clustered = options_.cluster_m > 0.0;
  const double r_ex = options_.exact_radius_m, r_bl = r_ex + options_.blend_m;
  const double r_ex2 = r_ex * r_ex, r_bl2 = r_bl * r_bl;
  const int gx = static_cast<int>(std::floor((p.x() - grid_x0_) / cell_m_));
  const int gy = static_cast<int>(std::floor((p.y() - grid_y0_) / cell_m_));
  double b[3] = {0.0, 0.0, 0.0};
  for (int iy = std::max(0, gy - 1); iy <= std::min(ny_ - 1, gy + 1); ++iy) {
    const int ix0 = std::max(0, gx - 1), ix1 = std::min(nx_ - 1, gx + 1);
    if (ix0 > ix1) continue;
    const std::size_t begin = grid_start_[static_cast<std::size_t>(iy) * nx_ + ix0];
    const std::size_t end = grid_start_[static_cast<std::size_t>(iy) * nx_ + ix1 + 1];
    for (std::size_t c = begin; c < end; ++c) {
      const double qx = p.x() - cx_[c], qy = p.y() - cy_[c], qz = p.z() - cz_[c];
      const double d2 = qx * qx + qy * qy + qz * qz;
      if (clustered && d2 >= r_ex2) {
        if (d2 >= rc2) continue;
        // Far: the lumped cell, blended in and tapered out.
        double w = 1.0;
        if (d2 < r_bl2) w = SmoothBlend((std::sqrt(d2) - r_ex) / options_.blend_m);
        if (d2 > r_in2) {
          const double u = (std::sqrt(d2) - r_in) / options_.dipole_taper_m;
          w *= 1.0 - SmoothBlend(u);
        }
        AddDipole(qx, qy, qz, cmx_[c], cmy_[c], cmz_[c], ccore2_[c], w, b);
        if (w == 1.0 || d2 >= r_bl2) continue;
        // Blend zone: the exact members take the rest.
        const double we = 1.0 - w;
        for (std::size_t i = member_start_[c]; i < member_start_[c + 1]; ++i)
          AddDipole(p.x() - dx_[i], p.y() - dy_[i], p.z() - dz_[i], mx_[i], my_[i], mz_[i],
                    core2_[i], we, b);
        continue;
      }
      // Near (or no clustering): member by member, tapered by their own distance.
      for (std::size_t i = member_start_[c]; i < member_start_[c + 1]; ++i) {
        const double rx = p.x() - dx_[i], ry = p.y() - dy_[i], rz = p.z() - dz_[i];
        const double r2 = rx * rx + ry * ry + rz * rz;
        if (r2 >= rc2) continue;
        double w = 1.0;
        if (r2 > r_in2) {
          const double u = (std::sqrt(r2) - r_in) / options_.dipole_taper_m;
          w = 1.0 - SmoothBlend(u);
        }
        AddDipole(rx, ry, rz, mx_[i], my_[i], mz_[i], core2_[i], w, b);
      }
    }
  }
  return kMu0Over4Pi_uT * Eigen::Vector3d(b[0], b[1], b[2]);
}

Eigen::Vector3d MagneticScene::LinesAt_uT(const Eigen::Vector3d& p, bool dc_only,
                                          double t_s) const {
  Eigen::Vector3d b = Eigen::Vector3d::Zero();
  for (const LineCurrent& l : lines_) {
    const double i_A = dc_only ? l.current_A : l.CurrentAt(t_s);
    b += SegmentField_uT(l.a_enu_m, l.b_enu_m, i_A, l.core_radius_m, p);
  }
  return b;
}

Eigen::Vector3d MagneticScene::FieldAt_uT(const Eigen::Vector3d& p_enu_m, double t_s) const {
  return earth_.At_uT(p_enu_m) + DipolesAt_uT(p_enu_m) + LinesAt_uT(p_enu_m, false, t_s);
}

Eigen::Vector3d MagneticScene::StaticFieldAt_uT(const Eigen::Vector3d& p_enu_m) const {
  return earth_.At_uT(p_enu_m) + DisturbanceAt_uT(p_enu_m);
}

Eigen::Vector3d MagneticScene::DisturbanceAt_uT(const Eigen::Vector3d& p_enu_m) const {
  return DipolesAt_uT(p_enu_m) + LinesAt_uT(p_enu_m, true, 0.0);
}

}  // namespace magmap::sim
