// Quality gates, the HEALPix coverage partition and the instructions a
// failed gate gives (see calibration_gates.h).
#include "magmap/calib/calibration_gates.h"

#include <algorithm>
#include <cmath>
#include <map>

#include <fmt/core.h>
#include <Eigen/Eigenvalues>

#include "magmap/navcore/frames.h"

namespace magmap {
namespace {

// Integer modulo with a non-negative result.
int Modulo(int a, int n) {
  const int r = a % n;
  return r < 0 ? r + n : r;
}

// Unit conversions a wrongly scaled log can carry, as a factor on uT.
std::string UnitsAdvice(double ratio) {
  if (ratio > 300.0 && ratio < 3000.0)
    return "the values look like nanotesla, not microtesla: convert the log to uT (divide by "
           "1000) or fix the unit in the column map";
  if (ratio > 0.003 && ratio < 0.03)
    return "the values look like gauss, not microtesla: convert the log to uT (multiply by 100) "
           "or fix the unit in the column map";
  if (ratio > 3.0 || ratio < 0.3)
    return "the values are not in microtesla (the earth's field is 22-67 uT): check the "
           "magnetometer unit of the log";
  return "";
}

Gate MakeGate(std::string name, double value, double limit, std::string unit, bool upper) {
  Gate g;
  g.name = std::move(name);
  g.value = value;
  g.limit = limit;
  g.unit = std::move(unit);
  g.upper = upper;
  g.passed = std::isfinite(value) && (upper ? value <= limit : value >= limit);
  return g;
}

}  // namespace

bool AllGatesPassed(const std::vector<Gate>& gates) {
  if (gates.empty()) return false;
  return std::all_of(gates.begin(), gates.end(), [](const Gate& g) { return g.passed; });
}

std::string FormatGate(const Gate& g) {
  const std::string unit = g.unit.empty() ? "" : " " + g.unit;
  return fmt::format("{} {:.3g}{} (limit {} {:.3g}{})", g.name, g.value, unit,
                     g.upper ? "<=" : ">=", g.limit, unit);
}

int HealpixRingIndex(int nside, const Eigen::Vector3d& dir) {
  const double norm = dir.norm();
  if (!(norm > 0.0)) return 0;
  const double z = dir.z() / norm;
  const double za = std::fabs(z);
  const double phi = Wrap2Pi(std::atan2(dir.y(), dir.x()));
  const double tt = phi / (0.5 * kPi);  // in [0, 4)
  const int nl4 = 4 * nside;
  const int npix = 12 * nside * nside;
  const int ncap = 2 * nside * (nside - 1);
  if (za <= 2.0 / 3.0) {
    // Equatorial belt (Gorski et al. 2005, Eq. 4-5): rings of 4 nside regions.
    const double temp1 = nside * (0.5 + tt);
    const double temp2 = nside * z * 0.75;
    const int jp = static_cast<int>(temp1 - temp2);  // ascending edge line index
    const int jm = static_cast<int>(temp1 + temp2);  // descending edge line index
    const int ir = nside + 1 + jp - jm;              // ring 1 .. 2 nside + 1
    const int kshift = 1 - (ir & 1);
    const int ip = Modulo((jp + jm - nside + kshift + 1) / 2, nl4);
    return std::min(npix - 1, ncap + (ir - 1) * nl4 + ip);
  }
  // Polar caps (Eq. 6-8).
  const double tp = tt - std::floor(tt);
  const double tmp = nside * std::sqrt(3.0 * (1.0 - za));
  const int jp = static_cast<int>(tp * tmp);
  const int jm = static_cast<int>((1.0 - tp) * tmp);
  const int ir = std::max(1, std::min(nside, jp + jm + 1));  // ring counted from the pole
  const int ip = Modulo(static_cast<int>(tt * ir), 4 * ir);
  return z > 0.0 ? 2 * ir * (ir - 1) + ip : npix - 2 * ir * (ir + 1) + ip;
}

Eigen::Vector3d HealpixRingCenter(int nside, int index) {
  const int npix = 12 * nside * nside;
  const int ncap = 2 * nside * (nside - 1);
  const double n = nside;
  double z = 0.0, phi = 0.0;
  if (index < ncap) {
    const int iring = (1 + static_cast<int>(std::sqrt(1.0 + 2.0 * index))) / 2;
    const int iphi = index + 1 - 2 * iring * (iring - 1);
    z = 1.0 - iring * iring / (3.0 * n * n);
    phi = (iphi - 0.5) * kPi / (2.0 * iring);
  } else if (index < npix - ncap) {
    const int ip = index - ncap;
    const int iring = ip / (4 * nside) + nside;
    const int iphi = ip % (4 * nside) + 1;
    const double fodd = ((iring + nside) & 1) ? 1.0 : 0.5;
    z = (2.0 * n - iring) * 2.0 / (3.0 * n);
    phi = (iphi - fodd) * kPi / (2.0 * n);
  } else {
    const int ip = npix - index;
    const int iring = (1 + static_cast<int>(std::sqrt(2.0 * ip - 1.0))) / 2;
    const int iphi = 4 * iring + 1 - (ip - 2 * iring * (iring - 1));
    z = -1.0 + iring * iring / (3.0 * n * n);
    phi = (iphi - 0.5) * kPi / (2.0 * iring);
  }
  const double s = std::sqrt(std::max(0.0, 1.0 - z * z));
  return Eigen::Vector3d(s * std::cos(phi), s * std::sin(phi), z);
}

std::string BodySideName(AxisConvention axes, int axis, int sign) {
  static const char* kAndroid[3][2] = {
      {"left edge", "right edge"}, {"bottom edge", "top edge"}, {"back", "screen"}};
  static const char* kFlu[3][2] = {{"back", "front"}, {"right side", "left side"},
                                   {"bottom", "top"}};
  static const char* kFrd[3][2] = {{"back", "front"}, {"left side", "right side"},
                                   {"top", "bottom"}};
  const int s = sign > 0 ? 1 : 0;
  switch (axes) {
    case AxisConvention::kAndroid:
      return kAndroid[axis][s];
    case AxisConvention::kFlu:
      return kFlu[axis][s];
    case AxisConvention::kFrd:
      return kFrd[axis][s];
    case AxisConvention::kUnknown:
      break;
  }
  return fmt::format("{}{} axis", sign > 0 ? "+" : "-", "xyz"[axis]);
}

CoverageSummary SphereCoverage(const std::vector<Eigen::Vector3d>& dirs_body,
                               AxisConvention axes, int nside, int min_samples_per_region) {
  CoverageSummary c;
  c.nside = nside;
  c.regions_total = 12 * nside * nside;
  std::vector<int> counts(c.regions_total, 0);
  for (const auto& d : dirs_body) {
    if (d.allFinite() && d.norm() > 0.0) ++counts[HealpixRingIndex(nside, d)];
  }
  std::map<std::pair<int, int>, int> by_side;
  for (int i = 0; i < c.regions_total; ++i) {
    if (counts[i] >= min_samples_per_region) {
      ++c.regions_visited;
      continue;
    }
    c.missing_regions.push_back(i);
    const Eigen::Vector3d centre = HealpixRingCenter(nside, i);
    int axis = 0;
    centre.cwiseAbs().maxCoeff(&axis);
    ++by_side[{axis, centre(axis) > 0.0 ? 1 : -1}];
  }
  c.coverage_pct = 100.0 * c.regions_visited / c.regions_total;
  for (const auto& [key, count] : by_side) {
    c.missing_sides.push_back({BodySideName(axes, key.first, key.second), count, key.first,
                               key.second});
  }
  std::stable_sort(c.missing_sides.begin(), c.missing_sides.end(),
                   [](const auto& a, const auto& b) { return a.regions > b.regions; });
  return c;
}

std::string CoverageAdvice(const CoverageSummary& coverage, double inclination_deg) {
  if (coverage.missing_sides.empty()) return "";
  // The field direction in the body frame is along side X when side X points
  // along the field: down (and north) where the inclination is strongly
  // positive, up where it is strongly negative, towards magnetic north near
  // the magnetic equator.
  std::string where;
  std::string note;
  if (!std::isfinite(inclination_deg)) {
    where = "down";
    note = " (down assumes the northern hemisphere; give --lat/--lon for the exact direction)";
  } else if (inclination_deg >= 30.0) {
    where = "down";
  } else if (inclination_deg <= -30.0) {
    where = "up";
  } else {
    where = "towards magnetic north";
  }
  std::string text = "turn the device so that its ";
  const std::size_t n = std::min<std::size_t>(3, coverage.missing_sides.size());
  for (std::size_t i = 0; i < n; ++i) {
    if (i > 0) text += i + 1 == n ? ", and then its " : ", then its ";
    text += coverage.missing_sides[i].side + " points " + where;
  }
  text += ", and at each tilt and roll it slowly around that position";
  return text + note;
}

std::vector<Gate> EvaluateMagGates(const MagCalibrationSummary& mag,
                                   const CoverageSummary& coverage, const GateLimits& limits,
                                   double expected_field_uT, double inclination_deg,
                                   AxisConvention axes) {
  (void)axes;  // the side names are already in `coverage`
  std::vector<Gate> gates;

  // Coverage first: when it fails, the other figures come from a fit the
  // data cannot support, and more orientations are the remedy.
  Gate cov = MakeGate("orientation_coverage", coverage.coverage_pct, limits.coverage_pct, "%",
                      false);
  if (!cov.passed) {
    std::string missing;
    for (std::size_t i = 0; i < coverage.missing_sides.size() && i < 3; ++i) {
      if (i > 0) missing += ", ";
      missing += coverage.missing_sides[i].side;
    }
    cov.advice = fmt::format(
        "only {} of {} directions were covered (the field never pointed out of the device's "
        "{}): {}",
        coverage.regions_visited, coverage.regions_total, missing,
        CoverageAdvice(coverage, inclination_deg));
  }
  gates.push_back(cov);

  Gate rms = MakeGate("residual_rms", mag.residual_rms_pct, limits.residual_rms_pct, "%", true);
  if (!rms.passed) {
    rms.advice = fmt::format(
        "the corrected field magnitude varies by {:.2f} uT RMS: the field was not steady "
        "during the capture (a magnet or steel moved near the device, or the device was "
        "carried past metal); repeat the calibration in one place away from metal, with nothing "
        "magnetic moving near the device",
        mag.residual_rms_uT);
  }
  gates.push_back(rms);

  if (std::isfinite(expected_field_uT) && expected_field_uT > 0.0) {
    const double ratio = mag.fitted_field_uT / expected_field_uT;
    Gate g = MakeGate("field_strength", 100.0 * std::fabs(ratio - 1.0),
                      limits.field_strength_pct, "%", true);
    if (!g.passed) {
      g.advice = UnitsAdvice(ratio);
      if (g.advice.empty()) {
        g.advice = fmt::format(
            "the fitted field ({:.1f} uT) differs from the earth's field at the site ({:.1f} "
            "uT): calibrate outdoors or away from steel and electrical equipment, and check "
            "--lat/--lon",
            mag.fitted_field_uT, expected_field_uT);
      }
    }
    gates.push_back(g);
  } else {
    // Without a location: is the fitted field in the earth's range at all?
    const double f = mag.fitted_field_uT;
    const double lo = limits.field_min_uT, hi = limits.field_max_uT;
    // One-sided form: distance outside [lo, hi] in % of the nearer bound.
    const double outside = f < lo ? 100.0 * (lo - f) / lo : f > hi ? 100.0 * (f - hi) / hi : 0.0;
    Gate g = MakeGate("field_strength_plausible", outside, 0.0, "%", true);
    if (!g.passed) {
      g.advice = UnitsAdvice(f / 50.0);
      if (g.advice.empty()) {
        g.advice = fmt::format(
            "the fitted field ({:.1f} uT) is outside the earth's range ({:.0f}-{:.0f} uT): "
            "calibrate away from magnets and steel, and check the magnetometer unit",
            f, lo, hi);
      }
    }
    gates.push_back(g);
  }


  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(mag.calibration.soft_iron);
  const double cond = eig.eigenvalues().maxCoeff() / eig.eigenvalues().minCoeff();
  Gate c = MakeGate("soft_iron_condition", cond, limits.soft_iron_condition, "", true);
  if (!c.passed) {
    c.advice = fmt::format(
        "the soft iron is implausibly strong (axis gains differ by a factor {:.2f}): keep "
        "magnets and steel (a case clasp, a mount) away from the device, and cover more "
        "orientations",
        cond);
  }
  gates.push_back(c);

  Gate h = MakeGate("hard_iron_magnitude", mag.calibration.hard_iron_uT.norm(),
                    limits.hard_iron_max_uT, "uT", true);
  if (!h.passed) {
    h.advice = fmt::format(
        "an offset of {:.0f} uT is more than a device's own hard iron: a magnet or steel is "
        "fixed to or near the device (case clasp, mount, speaker); remove it and repeat, or "
        "check the magnetometer unit",
        h.value);
  }
  gates.push_back(h);
  return gates;
}

}  // namespace magmap
