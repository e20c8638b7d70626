// Quality gates of a device calibration: each one a named figure with its
// limit, whether it passed, and, when it did not, what the user should do.
//
// This file keeps "is the calibration good enough" apart from the fitting
// (mag_calibration.h, compass_swing.h): the fits return figures, the gates
// judge them. The gates of the 3-D magnetometer calibration, in this order:
//   orientation_coverage   share of equal-area sphere regions the field
//                          direction visited in the body frame, % (first:
//                          when it fails the other figures come from a fit
//                          the data cannot support)
//   residual_rms           RMS of |mag| - F after calibration, % of F
//   field_strength         fitted field against the WMM field at the site, %
//                          (only with a location); field_strength_plausible
//                          without one (the earth's field is 22-67 uT, so a
//                          fit far outside means wrong units or a magnet)
//   soft_iron_condition    condition number of S (largest / smallest
//                          eigenvalue)
//   hard_iron_magnitude    |h|, uT
//   alignment_uncertainty  largest 1-sigma of the magnetometer-to-gyro
//                          rotation, deg, and alignment_consistency, its
//                          pair residual over the expected noise (only when
//                          the alignment was asked for; device_calibration.cc
//                          adds them)
// Orientation coverage uses the HEALPix partition of the sphere (Gorski et
// al. 2005, ApJ 622:759, Sec. 4 and Eqs. 4-8, ring scheme): 12 N^2 regions
// of exactly equal area; N = 2 gives 48 regions about 29 degrees across.
#pragma once

#include <cmath>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "magmap/calib/mag_calibration.h"
#include "magmap/navcore/sensor_log.h"

namespace magmap {

struct Gate {
  std::string name;        // e.g. "orientation_coverage"
  double value = NAN;      // the figure
  double limit = NAN;      // the limit it is compared with
  std::string unit;        // "%", "uT", "" (a ratio)
  bool upper = true;       // true: passes when value <= limit; false: when value >= limit
  bool passed = false;
  std::string advice;      // what to do when it failed (empty when passed)
};

// True when every gate passed (and there is at least one).
bool AllGatesPassed(const std::vector<Gate>& gates);
// "name 12.3 % (limit <= 2 %)".
std::string FormatGate(const Gate& gate);

// HEALPix ring-scheme index (0 .. 12 nside^2 - 1) of a direction (need not
// be unit length; a zero vector gives 0). nside >= 1.
int HealpixRingIndex(int nside, const Eigen::Vector3d& dir);
// Unit vector at the centre of a HEALPix ring-scheme region.
Eigen::Vector3d HealpixRingCenter(int nside, int index);

// Names of the sides of a device, for instructions: the side whose outward
// normal is +axis (sign +1) or -axis (sign -1) of the body frame, e.g.
// "screen" for +z of an Android phone, "nose" for +x of a FLU unit.
std::string BodySideName(AxisConvention axes, int axis, int sign);

struct CoverageSummary {
  int nside = 2;
  int regions_total = 0;
  int regions_visited = 0;
  double coverage_pct = 0.0;
  std::vector<int> missing_regions;           // HEALPix ring indices
  // Missing regions grouped by the body side their centre is nearest to,
  // most missing first: (side name, count, axis, sign).
  struct MissingSide {
    std::string side;
    int regions = 0;
    int axis = 0;
    int sign = 1;
  };
  std::vector<MissingSide> missing_sides;
};

// Coverage of field directions (body frame, any length; corrected samples
// are best) over the 12 nside^2 HEALPix regions; a region is visited when
// at least min_samples_per_region directions fall in it (one stray sample
// is not coverage).
CoverageSummary SphereCoverage(const std::vector<Eigen::Vector3d>& dirs_body,
                               AxisConvention axes, int nside = 2,
                               int min_samples_per_region = 2);

struct GateLimits {
  double residual_rms_pct = 2.0;        // <= ; noise is ~0.5-1 % on phones
  double field_strength_pct = 15.0;     // |fitted / WMM - 1| <= ; indoor steel reaches ~10 %
  double field_min_uT = 15.0;           // plausibility without a location (earth: 22-67 uT)
  double field_max_uT = 80.0;
  double coverage_pct = 50.0;           // >= ; a figure-eight dance reaches 70-90 %
  double soft_iron_condition = 1.5;     // <= ; phones and IMUs stay below ~1.2
  double hard_iron_max_uT = 1000.0;     // <= ; a Nexus 5 has ~420 uT of its own
  // 2-D (compass swing):
  double swing_residual_rms_deg = 2.0;  // <=
  double swing_heading_coverage_pct = 75.0;  // >= share of 30-degree heading sectors
  // Magnetometer-to-gyro alignment (mag_alignment.h), when asked for: the
  // largest 1-sigma of the rotation (deg). 0.5 deg is a tenth of a typical
  // heading budget; a 60-s dance about several axes reaches ~0.05 deg.
  double alignment_std_deg = 0.5;       // <=
  // Pair residual of the alignment over the noise it should have (sqrt(2) x
  // the magnetometer fit's residual): ~1 when the gyro predicts the field's
  // rotation.
  double alignment_residual_ratio = 2.0;  // <=
};

// The gates of a 3-D magnetometer calibration. expected_field_uT and
// inclination_deg come from the WMM at the site (NaN without a location;
// the instructions then assume the northern hemisphere and say so).
std::vector<Gate> EvaluateMagGates(const MagCalibrationSummary& mag,
                                   const CoverageSummary& coverage, const GateLimits& limits,
                                   double expected_field_uT, double inclination_deg,
                                   AxisConvention axes);

// The instruction for the missing directions: which side to point where,
// e.g. "turn the device screen down and roll it about that axis, then top
// edge down".
std::string CoverageAdvice(const CoverageSummary& coverage, double inclination_deg);

}  // namespace magmap
