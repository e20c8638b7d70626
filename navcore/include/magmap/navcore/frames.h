// Frames, angle conventions and unit conversions, defined once.
//
// Frames (a closed list):
//   enu  - local East-North-Up tangent plane at the site origin (WGS84);
//   body - the device's own sensor axes, as the device reports them;
//   grid - map node indices (column i along east, row j along north).
// Rotations R_a_b map coordinates in b to a: v_enu = R_enu_body * v_body.
//
// Azimuth (heading) is measured clockwise from true north, in radians inside
// the code: a step of length L at azimuth psi moves E += L sin(psi),
// N += L cos(psi). Magnetic declination decl_rad is the azimuth of the
// horizontal field, positive east: decl = atan2(F_E, F_N).
// Units are SI except the magnetic field, in microtesla (uT).
#pragma once

#include <cmath>

namespace magmap {

inline constexpr double kPi = 3.14159265358979323846;
inline constexpr double kDegPerRad = 180.0 / kPi;
inline constexpr double kRadPerDeg = kPi / 180.0;
inline constexpr double kUtPerNt = 1e-3;  // 1 nT = 1e-3 uT
inline constexpr double kStandardGravity_mps2 = 9.80665;

inline constexpr double DegToRad(double deg) { return deg * kRadPerDeg; }
inline constexpr double RadToDeg(double rad) { return rad * kDegPerRad; }

// Wraps an angle to (-pi, pi].
inline double WrapPi(double a_rad) {
  a_rad = std::remainder(a_rad, 2.0 * kPi);  // in [-pi, pi]
  return a_rad <= -kPi ? a_rad + 2.0 * kPi : a_rad;
}

// Wraps an angle to [0, 2 pi).
inline double Wrap2Pi(double a_rad) {
  double w = std::fmod(a_rad, 2.0 * kPi);
  if (w < 0.0) w += 2.0 * kPi;
  return w >= 2.0 * kPi ? 0.0 : w;
}

// Azimuth (clockwise from north) of a horizontal ENU vector (east, north).
inline double AzimuthOf(double east, double north) { return std::atan2(east, north); }

}  // namespace magmap
