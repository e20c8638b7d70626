// The magnetic field of a simulated site: the earth's main field plus the
// site's own sources, all as ENU vectors in microtesla at ENU positions in
// metres. Fields of independent sources add (superposition: Maxwell's
// equations are linear in the sources; mutual induction between steel parts
// is neglected, a first-order model).
//
// Sources:
//
//  * Point dipole with moment m (A m^2) at r0; with r = p - r0, r_hat = r/|r|
//    (Jackson, Classical Electrodynamics, 3rd ed., Eq. 5.56):
//        B(p) = mu0/(4 pi) (3 r_hat (m . r_hat) - m) / |r|^3
//    mu0/(4 pi) = 1e-7 T m/A exactly enough (SI 2019: to 1e-10), so
//    B_uT = 0.1 (3 r (m.r) / |r|^5 - m / |r|^3) with |r| in metres.
//    Singularity guard: |r|^2 is replaced by |r|^2 + a^2 with a = the
//    source's core radius (Plummer softening). For |r| >> a it is the exact
//    formula (relative change 2.5 (a/|r|)^2); at |r| = 0 the field is
//    -0.1 m / a^3, finite, so no sample or grid node is ever NaN or Inf.
//    A physical source has a size; a is that size (a column's half width).
//
//  * Induced dipoles of steel magnetised by the earth field. A piece of steel
//    of volume V (m^3) in the field B_e (T) takes the moment
//        m = V / mu0 * chi_eff * B_e
//    (the magnetisation M = chi_eff H, H = B_e / mu0 in air). chi_eff is the
//    apparent susceptibility: the material's chi (10^2..10^3 for mild steel)
//    reduced by demagnetisation, chi_eff = chi / (1 + N chi) ~ 1 / N for
//    chi >> 1/N (Jiles, Introduction to Magnetism and Magnetic Materials,
//    2nd ed., sect. 2.2). For an elongated part (a column, a rebar) N ~ 0
//    along the axis and ~ 1/2 across it, so chi_eff is a tensor:
//        chi_eff = chi_axial a a^T + chi_transverse (I - a a^T)
//    with a the unit axis; chi_axial ~ 20..200 for slender parts (limited by
//    the length/diameter ratio), chi_transverse ~ 2. Steel also carries a
//    remanent moment (from rolling, welding, handling), random per part and
//    often larger than the induced one; the generators draw it per dipole
//    from N(0, sigma_rem^2 I) with a seeded stream, so the site is fixed.
//    A column is split into dipoles every `dipole_spacing_m` along its
//    height, each with its share of V; a rebar mesh into cells of `cell_m`,
//    each with the steel volume of its area (steel_m3_per_m2 * cell^2) and
//    an in-plane/normal tensor (bars in both horizontal directions). The
//    lumped dipole is accurate at distances beyond about one spacing; the
//    core radius (default: the spacing) smooths the field nearer.
//
//  * Straight segment carrying current I (A) from A to B (Biot-Savart law
//    integrated along the segment; Griffiths, Introduction to
//    Electrodynamics, 4th ed., Example 5.5):
//        B(p) = mu0 I / (4 pi d) (cos a1 - cos a2) * (u x rho_hat)
//    u = (B - A)/|B - A|, rho = the perpendicular from the line to p,
//    d = |rho|, cos a1 = u . (p - A)/|p - A|, cos a2 = u . (p - B)/|p - B|.
//    The infinite-wire limit (cos a1 -> 1, cos a2 -> -1) is mu0 I / (2 pi d).
//    Singularity guard: 1/d * rho_hat = rho / d^2 is replaced by
//    rho / (d^2 + a^2) (a = the conductor's core radius): exact for d >> a,
//    zero on the axis. A polyline is a chain of segments. The current may be
//    I(t) = I_dc + I_ac sin(2 pi f t + phase): mains (50 Hz) sampled at 100 Hz
//    aliases, as it does in real magnetometers without an anti-alias filter.
//
// Dipole cut-off: a dipole's field falls as |r|^-3; dipoles farther than
// `dipole_cutoff_m` are left out, with a taper w = 1 - S(u) (S the quintic
// smootherstep, u from 0 to 1 over the last `dipole_taper_m`) so the field
// stays smooth (C2). The error this makes is at
// most sum_far 0.2 |m| / r_cut^3 uT (0.2 * 100 A m^2 / 20^3 m^3 = 2.5 nT for
// a car at 20 m), far below magnetometer noise. Conductors are never cut
// (their field falls only as 1/d).
//
// Far dipoles in clusters: the dipoles are grouped into cubic cells of
// `cluster_m`; a cell whose centre is farther than `exact_radius_m` from
// the observer acts as one dipole with the cell's total moment at the
// centroid of its members (the leading term of its multipole expansion;
// the neglected quadrupole term is at most ~ (cell half-diagonal / r) of
// the cell's members' own fields: ~0.3 x 4 nT x 3 for a rebar cell at 9 m).
// Between exact_radius_m and exact_radius_m + `blend_m` the exact and the
// lumped sums are blended with a smootherstep, so the field stays smooth.
// Uniform arrays (a rebar mesh magnetised by the earth field, whose
// infinite-sheet field is zero) keep their cancellation: the total moment
// of a cell is exact. cluster_m = 0 sums every dipole exactly.
//
// Earth field: the WMM at the site origin plus its gradient, evaluated once
// (central differences over +-500 m east/north and +-50 m up, each local
// field rotated into the origin's ENU frame): F_e(p) = F0 + J p. Over 5 km
// the neglected curvature of the main field is below 0.01 nT, and the field
// is constant in time over a run (secular change ~ 0.01 nT/hour; external
// diurnal variation of 10..50 nT is not modelled).
#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>

#include "magmap/navcore/geodesy.h"
#include "magmap/navcore/geomag.h"

namespace magmap::sim {

inline constexpr double kMu0Over4Pi = 1e-7;   // T m / A
inline constexpr double kMu0 = 4e-7 * 3.14159265358979323846;  // T m / A
inline constexpr double kTeslaToMicrotesla = 1e6;

struct Dipole {
  Eigen::Vector3d p_enu_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d moment_Am2 = Eigen::Vector3d::Zero();
  double core_radius_m = 0.05;  // softening length, > 0
};

struct LineCurrent {
  Eigen::Vector3d a_enu_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d b_enu_m = Eigen::Vector3d::Zero();
  double current_A = 0.0;       // DC part, flowing from a to b
  double ac_amplitude_A = 0.0;  // peak of the AC part
  double ac_frequency_hz = 50.0;
  double ac_phase_rad = 0.0;
  double core_radius_m = 0.02;  // softening length, > 0

  double CurrentAt(double t_s) const;
};

// Field of one dipole (uT) at p (see the file comment).
Eigen::Vector3d DipoleField_uT(const Dipole& d, const Eigen::Vector3d& p_enu_m);
// Field of one straight segment carrying `current_A` (uT) at p.
Eigen::Vector3d SegmentField_uT(const Eigen::Vector3d& a_enu_m, const Eigen::Vector3d& b_enu_m,
                                double current_A, double core_radius_m,
                                const Eigen::Vector3d& p_enu_m);

// Induced moment (A m^2) of a steel part of volume V (m^3) with the
// anisotropic apparent susceptibility chi_axial along `axis` (unit vector)
// and chi_transverse across it, in the field b_enu_uT.
Eigen::Vector3d InducedMoment_Am2(const Eigen::Vector3d& b_enu_uT, double volume_m3,
                                  const Eigen::Vector3d& axis, double chi_axial,
                                  double chi_transverse);

// The earth's main field near the site origin: F0 + J p (see the file comment).
struct EarthField {
  Eigen::Vector3d f0_enu_uT = Eigen::Vector3d::Zero();
  Eigen::Matrix3d gradient_uT_per_m = Eigen::Matrix3d::Zero();  // J(i, j) = dF_i / dp_j
  double declination_deg = 0.0;   // at the origin, from the model
  double inclination_deg = 0.0;
  double total_nT = 0.0;
  std::string model_name;
  double decimal_year = 0.0;

  Eigen::Vector3d At_uT(const Eigen::Vector3d& p_enu_m) const {
    return f0_enu_uT + gradient_uT_per_m * p_enu_m;
  }
};
// Evaluates the model at the origin of `enu` and its gradient.
EarthField MakeEarthField(const GeomagneticModel& model, const LocalEnu& enu,
                          double decimal_year);
// A uniform field (tests): no gradient.
EarthField UniformEarthField(const Eigen::Vector3d& f_enu_uT);

// The earth field plus all sources, with a spatial index over the dipoles.
class MagneticScene {
 public:
  struct Options {
    double dipole_cutoff_m = 20.0;  // dipoles beyond are left out (see above)
    double dipole_taper_m = 4.0;    // cosine taper width inside the cut-off
    double cluster_m = 3.0;         // far-field cells; 0: every dipole exactly
    double exact_radius_m = 9.0;    // cells nearer than this: member by member
    double blend_m = 2.0;           // exact -> lumped blend width
  };

  MagneticScene(EarthField earth, std::vector<Dipole> dipoles, std::vector<LineCurrent> lines,
                Options options);
  MagneticScene(EarthField earth, std::vector<Dipole> dipoles, std::vector<LineCurrent> lines)
      : MagneticScene(std::move(earth), std::move(dipoles), std::move(lines), Options{}) {}

  // Total field (uT) at p and time t (AC currents at that instant).
  Eigen::Vector3d FieldAt_uT(const Eigen::Vector3d& p_enu_m, double t_s) const;
  // The time-independent part: earth + dipoles + DC currents (the site map).
  Eigen::Vector3d StaticFieldAt_uT(const Eigen::Vector3d& p_enu_m) const;
  // The sources alone (no earth field), time-independent part.
  Eigen::Vector3d DisturbanceAt_uT(const Eigen::Vector3d& p_enu_m) const;

  const EarthField& earth() const { return earth_; }
  std::size_t dipole_count() const { return dx_.size(); }
  const std::vector<LineCurrent>& lines() const { return lines_; }
  const Options& options() const { return options_; }

 private:
  Eigen::Vector3d DipolesAt_uT(const Eigen::Vector3d& p) const;
  Eigen::Vector3d LinesAt_uT(const Eigen::Vector3d& p, bool dc_only, double t_s) const;

  EarthField earth_;
  std::vector<LineCurrent> lines_;
  Options options_;
  // Dipoles, structure of arrays, sorted by cluster.
  std::vector<double> dx_, dy_, dz_, mx_, my_, mz_, core2_;
  // Clusters (cells of cluster_m; one dipole each when clustering is off):
  // members [member_start_[c], member_start_[c + 1]), centroid, total moment.
  std::vector<std::size_t> member_start_;
  std::vector<double> cx_, cy_, cz_, cmx_, cmy_, cmz_, ccore2_;  // ccore2_: mean member core^2
  // Uniform 2D grid (cell = cut-off) over the clusters' bounding box; grid
  // cell g holds clusters [grid_start_[g], grid_start_[g + 1]).
  double grid_x0_ = 0.0, grid_y0_ = 0.0, cell_m_ = 1.0;
  int nx_ = 0, ny_ = 0;
  std::vector<std::size_t> grid_start_;
};

}  // namespace magmap::sim
