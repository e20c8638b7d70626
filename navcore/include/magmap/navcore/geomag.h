// The main geomagnetic field from a spherical-harmonic model in NOAA's COF
// layout (WMM2025 ships in maps/models/; IGRF or a later WMM in the same
// layout can be loaded instead).
//
// Model (NOAA/BGS, "The US/UK World Magnetic Model for 2025-2030",
// Technical Report, Eqs. 2-19): the potential
//   V(r, phi', lambda, t) = a sum_{n=1}^{N} (a/r)^{n+1} sum_{m=0}^{n}
//       [g_n^m(t) cos(m lambda) + h_n^m(t) sin(m lambda)] P_n^m(sin phi')
// with g(t) = g(t0) + (t - t0) gdot (nT, nT/yr), a = 6371200 m, Schmidt
// semi-normalised associated Legendre functions P_n^m, and (r, phi',
// lambda) geocentric spherical coordinates of the WGS84 geodetic point.
// B = -grad V gives (X', Y', Z') in the geocentric frame; a rotation by
// (phi' - phi) turns them into the geodetic north, east, down components.
//
// To stay finite at the geographic poles the code carries
// Q_n^m = P_n^m / cos^m(phi') (a polynomial in sin phi'), so m P_n^m / cos
// phi' and dP_n^m/dphi' are evaluated without dividing by cos phi'.
#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>

#include "magmap/navcore/time.h"

namespace magmap {

// The field elements at one place and time. X north, Y east, Z down (nT),
// as the WMM report defines them; angles in degrees at this interface.
struct GeomagElements {
  double north_nT = 0.0;   // X
  double east_nT = 0.0;    // Y
  double down_nT = 0.0;    // Z
  double horizontal_nT = 0.0;  // H
  double total_nT = 0.0;       // F
  double inclination_deg = 0.0;  // I, positive down
  double declination_deg = 0.0;  // D, positive east of true north

  // The same field as an ENU vector in microtesla: (Y, X, -Z) / 1000.
  Eigen::Vector3d FieldEnu_uT() const {
    return Eigen::Vector3d(east_nT, north_nT, -down_nT) * 1e-3;
  }
};

class GeomagneticModel {
 public:
  // Reads a COF file: a header line "EPOCH NAME RELEASE-DATE" then lines
  // "n m g h gdot hdot", ended by a line of 9s or the end of the file.
  // Throws InputError naming the file, line and field on malformed content,
  // RuntimeError when the file cannot be opened.
  static GeomagneticModel LoadCof(const std::string& path);
  // The shipped WMM2025 model (found through FindDataFile()).
  static GeomagneticModel LoadDefault();

  // Field at a WGS84 geodetic point and decimal year. Height in metres
  // above the ellipsoid. Latitude is clamped to [-90, 90].
  GeomagElements Evaluate(double lat_deg, double lon_deg, double height_m,
                          double decimal_year) const;

  // Declination (rad, positive east) at a point: the azimuth of the
  // horizontal field.
  double DeclinationRad(double lat_deg, double lon_deg, double height_m,
                        double decimal_year) const;

  const std::string& name() const { return name_; }
  const std::string& path() const { return path_; }
  double epoch() const { return epoch_; }
  int max_degree() const { return max_degree_; }
  // Validity interval as decimal years: from the release date in the header
  // (or the epoch when the header has none) to five years after it.
  double valid_from() const { return valid_from_; }
  double valid_until() const { return valid_until_; }
  bool IsValidAt(double decimal_year) const {
    return decimal_year >= valid_from_ && decimal_year <= valid_until_;
  }
  // A warning line to print when decimal_year is outside the validity
  // interval; empty when it is inside.
  std::string ValidityWarning(double decimal_year) const;

 private:
  std::string name_;
  std::string path_;
  double epoch_ = 0.0;
  double valid_from_ = 0.0;
  double valid_until_ = 0.0;
  int max_degree_ = 0;
  // Coefficients indexed by n*(n+1)/2 + m (nT and nT/year).
  std::vector<double> g_, h_, gdot_, hdot_;
};

}  // namespace magmap
