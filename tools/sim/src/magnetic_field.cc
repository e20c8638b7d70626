// The site's magnetic field: dipoles, line currents, the earth field and the
// spatial index (equations in magnetic_field.h).
#include "magmap/sim/magnetic_field.h"

#include <algorithm>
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
  cell_m_ = options_.dipole_cutoff_m;
  if (dipoles.empty()) return;
  double x0 = std::numeric_limits<double>::infinity(), y0 = x0, x1 = -x0, y1 = -x0;
  for (const Dipole& d : dipoles) {
    x0 = std::min(x0, d.p_enu_m.x());
    y0 = std::min(y0, d.p_enu_m.y());
    x1 = std::max(x1, d.p_enu_m.x());
    y1 = std::max(y1, d.p_enu_m.y());
  }
  grid_x0_ = x0;
  grid_y0_ = y0;
  nx_ = static_cast<int>(std::floor((x1 - x0) / cell_m_)) + 1;
  ny_ = static_cast<int>(std::floor((y1 - y0) / cell_m_)) + 1;
  auto cell_of = [&](const Dipole& d) {
    const int ix = std::min(nx_ - 1, static_cast<int>((d.p_enu_m.x() - grid_x0_) / cell_m_));
    const int iy = std::min(ny_ - 1, static_cast<int>((d.p_enu_m.y() - grid_y0_) / cell_m_));
    return static_cast<std::size_t>(iy) * nx_ + ix;
  };
  std::vector<std::size_t> order(dipoles.size());
  for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
  std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
    return cell_of(dipoles[a]) < cell_of(dipoles[b]);
  });
  cell_start_.assign(static_cast<std::size_t>(nx_) * ny_ + 1, 0);
  for (const Dipole& d : dipoles) ++cell_start_[cell_of(d) + 1];
  for (std::size_t c = 1; c < cell_start_.size(); ++c) cell_start_[c] += cell_start_[c - 1];
  for (std::size_t i : order) {
    const Dipole& d = dipoles[i];
    MAGMAP_CHECK(d.core_radius_m > 0.0, "dipole core radius must be positive");
    dx_.push_back(d.p_enu_m.x());
    dy_.push_back(d.p_enu_m.y());
    dz_.push_back(d.p_enu_m.z());
    mx_.push_back(d.moment_Am2.x());
    my_.push_back(d.moment_Am2.y());
    mz_.push_back(d.moment_Am2.z());
    core2_.push_back(d.core_radius_m * d.core_radius_m);
  }
}

Eigen::Vector3d MagneticScene::DipolesAt_uT(const Eigen::Vector3d& p) const {
  if (dx_.empty()) return Eigen::Vector3d::Zero();
  const double rc = options_.dipole_cutoff_m;
  const double rc2 = rc * rc;
  const double r_in = rc - options_.dipole_taper_m;
  const double r_in2 = r_in * r_in;
  const int cx = static_cast<int>(std::floor((p.x() - grid_x0_) / cell_m_));
  const int cy = static_cast<int>(std::floor((p.y() - grid_y0_) / cell_m_));
  double bx = 0.0, by = 0.0, bz = 0.0;
  for (int iy = std::max(0, cy - 1); iy <= std::min(ny_ - 1, cy + 1); ++iy) {
    const int ix0 = std::max(0, cx - 1), ix1 = std::min(nx_ - 1, cx + 1);
    if (ix0 > ix1) continue;
    const std::size_t begin = cell_start_[static_cast<std::size_t>(iy) * nx_ + ix0];
    const std::size_t end = cell_start_[static_cast<std::size_t>(iy) * nx_ + ix1 + 1];
    for (std::size_t i = begin; i < end; ++i) {
      const double rx = p.x() - dx_[i], ry = p.y() - dy_[i], rz = p.z() - dz_[i];
      const double d2 = rx * rx + ry * ry + rz * rz;
      if (d2 >= rc2) continue;
      double w = 1.0;
      if (d2 > r_in2) {  // cosine taper between r_in and the cut-off
        const double u = (std::sqrt(d2) - r_in) / options_.dipole_taper_m;
        w = 0.5 * (1.0 + std::cos(kPi * u));
      }
      const double r2 = d2 + core2_[i];
      const double inv_r = 1.0 / std::sqrt(r2);
      const double inv_r3 = inv_r * inv_r * inv_r;
      const double mdotr = mx_[i] * rx + my_[i] * ry + mz_[i] * rz;
      const double a = 3.0 * mdotr * inv_r3 * inv_r * inv_r * w;
      const double b = inv_r3 * w;
      bx += a * rx - b * mx_[i];
      by += a * ry - b * my_[i];
      bz += a * rz - b * mz_[i];
    }
  }
  return kMu0Over4Pi_uT * Eigen::Vector3d(bx, by, bz);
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
