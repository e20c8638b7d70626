// The compass-swing deviation fit (model and reference in compass_swing.h).
#include "magmap/calib/compass_swing.h"

#include <algorithm>
#include <cmath>

#include <Eigen/Dense>
#include <fmt/core.h>

#include "magmap/calib/mag_calibration.h"
#include "magmap/navcore/errors.h"
#include "magmap/navcore/frames.h"

namespace magmap {
namespace {

constexpr std::size_t kMinSwingSamples = 20;
constexpr int kSectors = 12;
constexpr int kMinSectors = 6;  // below half a turn the sin 2psi terms are not separable

Eigen::Matrix<double, 5, 1> Regressors(double psi_c) {
  Eigen::Matrix<double, 5, 1> x;
  x << 1.0, std::sin(psi_c), std::cos(psi_c), std::sin(2.0 * psi_c), std::cos(2.0 * psi_c);
  return x;
}

// Linear interpolation of a sampled series at t (clamped at the ends).
template <typename V>
V Interp(const std::vector<double>& ts, const std::vector<V>& vs, double t) {
  if (t <= ts.front()) return vs.front();
  if (t >= ts.back()) return vs.back();
  const auto it = std::upper_bound(ts.begin(), ts.end(), t);
  const std::size_t k = static_cast<std::size_t>(it - ts.begin());
  const double dt = ts[k] - ts[k - 1];
  const double w = dt > 0.0 ? (t - ts[k - 1]) / dt : 0.0;
  return vs[k - 1] + w * (vs[k] - vs[k - 1]);
}

}  // namespace

double CompassDeviation::Deviation(double psi_c) const {
  return a_rad + b_rad * std::sin(psi_c) + c_rad * std::cos(psi_c) +
         d_rad * std::sin(2.0 * psi_c) + e_rad * std::cos(2.0 * psi_c);
}

double CompassDeviation::Correct(double psi_c) const { return WrapPi(psi_c - Deviation(psi_c)); }

Eigen::Vector3d ForwardAxis(AxisConvention axes) {
  return axes == AxisConvention::kAndroid ? Eigen::Vector3d::UnitY() : Eigen::Vector3d::UnitX();
}

Eigen::Matrix3d TriadAttitude(const Eigen::Vector3d& acc_body, const Eigen::Vector3d& mag_body) {
  const double g = acc_body.norm();
  if (!(g > 0.0)) return Eigen::Matrix3d::Constant(NAN);
  const Eigen::Vector3d up = acc_body / g;
  const Eigen::Vector3d horizontal = mag_body - mag_body.dot(up) * up;
  // A field within ~0.1 % of vertical has no usable horizontal direction.
  if (!(horizontal.norm() > 1e-3 * mag_body.norm())) return Eigen::Matrix3d::Constant(NAN);
  const Eigen::Vector3d north = horizontal.normalized();
  Eigen::Matrix3d R;
  R.row(0) = north.cross(up).transpose();  // ENU: north x up = east
  R.row(1) = north.transpose();
  R.row(2) = up.transpose();
  return R;
}

double TiltCompensatedHeading(const Eigen::Vector3d& mag_body, const Eigen::Vector3d& acc_body,
                              const Eigen::Vector3d& forward_body) {
  const Eigen::Matrix3d R = TriadAttitude(acc_body, mag_body);
  if (!R.allFinite()) return NAN;
  return std::atan2(R.row(0).dot(forward_body), R.row(1).dot(forward_body));
}

CompassSwingSummary FitCompassSwing(const std::vector<double>& compass_heading_rad,
                                    const std::vector<double>& gyro_heading_rad) {
  MAGMAP_CHECK(compass_heading_rad.size() == gyro_heading_rad.size(),
               "compass and gyro heading series differ in length");
  CompassSwingSummary s;
  s.sectors_total = kSectors;
  std::vector<double> psi_c, diff;
  for (std::size_t i = 0; i < compass_heading_rad.size(); ++i) {
    if (std::isfinite(compass_heading_rad[i]) && std::isfinite(gyro_heading_rad[i])) {
      psi_c.push_back(WrapPi(compass_heading_rad[i]));
      diff.push_back(compass_heading_rad[i] - gyro_heading_rad[i]);
    }
  }
  s.samples = psi_c.size();
  std::vector<int> sector_count(kSectors, 0);
  for (double p : psi_c) ++sector_count[std::min(kSectors - 1, static_cast<int>(Wrap2Pi(p) / (2.0 * kPi / kSectors)))];
  s.sectors_visited = static_cast<int>(std::count_if(sector_count.begin(), sector_count.end(),
                                                     [](int c) { return c > 0; }));
  s.heading_coverage_pct = 100.0 * s.sectors_visited / kSectors;
  if (s.samples < kMinSwingSamples) {
    s.message = fmt::format("only {} heading samples; the swing needs at least {}", s.samples,
                            kMinSwingSamples);
    return s;
  }
  if (s.sectors_visited < kMinSectors) {
    s.message = fmt::format(
        "the device turned through only {} of {} heading sectors; turn it through a full "
        "circle",
        s.sectors_visited, kSectors);
    return s;
  }
  // Unwrap the differences around their circular mean so a least-squares
  // fit sees a continuous target.
  double sx = 0.0, sy = 0.0;
  for (double d : diff) {
    sx += std::cos(d);
    sy += std::sin(d);
  }
  const double centre = std::atan2(sy, sx);
  for (double& d : diff) d = centre + WrapPi(d - centre);

  std::vector<char> use(s.samples, 1);
  Eigen::Matrix<double, 5, 1> coef = Eigen::Matrix<double, 5, 1>::Zero();
  double rms = 0.0;
  for (int pass = 0; pass < 2; ++pass) {
    Eigen::Matrix<double, 5, 5> ata = Eigen::Matrix<double, 5, 5>::Zero();
    Eigen::Matrix<double, 5, 1> atb = Eigen::Matrix<double, 5, 1>::Zero();
    for (std::size_t i = 0; i < s.samples; ++i) {
      if (!use[i]) continue;
      const auto x = Regressors(psi_c[i]);
      ata += x * x.transpose();
      atb += x * diff[i];
    }
    coef = ata.ldlt().solve(atb);
    double ss = 0.0;
    std::size_t n = 0;
    for (std::size_t i = 0; i < s.samples; ++i) {
      if (!use[i]) continue;
      const double r = diff[i] - Regressors(psi_c[i]).dot(coef);
      ss += r * r;
      ++n;
    }
    rms = std::sqrt(ss / std::max<std::size_t>(1, n));
    if (pass == 0) {
      // One pass of 3-sigma rejection: a bump against a door frame or a
      // magnetic disturbance during the swing must not bend the model.
      for (std::size_t i = 0; i < s.samples; ++i) {
        const double r = diff[i] - Regressors(psi_c[i]).dot(coef);
        if (std::fabs(r) > 3.0 * rms) {
          use[i] = 0;
          ++s.outliers;
        }
      }
    }
  }
  s.reference_offset_rad = WrapPi(coef(0));
  s.deviation.a_rad = 0.0;  // not observable against a gyro reference (header)
  s.deviation.b_rad = coef(1);
  s.deviation.c_rad = coef(2);
  s.deviation.d_rad = coef(3);
  s.deviation.e_rad = coef(4);
  s.residual_rms_rad = rms;
  double max_dev = 0.0;
  for (int k = 0; k < 360; ++k)
    max_dev = std::max(max_dev, std::fabs(s.deviation.Deviation(DegToRad(k))));
  s.max_deviation_rad = max_dev;
  s.ok = true;
  s.message = fmt::format("deviation model fitted to {} headings ({} rejected)", s.samples,
                          s.outliers);
  return s;
}

bool FitHorizontalHardIron(const std::vector<Eigen::Vector3d>& mag_uT,
                           const Eigen::Vector3d& up_body, double field_up_uT,
                           Eigen::Vector3d* hard_iron_uT, double* circle_rms_uT) {
  if (mag_uT.size() < 10 || !(up_body.norm() > 0.0)) return false;
  const Eigen::Vector3d up = up_body.normalized();
  // Any orthonormal pair spanning the horizontal plane.
  Eigen::Vector3d e1 = up.unitOrthogonal();
  const Eigen::Vector3d e2 = up.cross(e1);
  Eigen::Vector2d mean2 = Eigen::Vector2d::Zero();
  double mean_up = 0.0;
  for (const auto& m : mag_uT) {
    mean2 += Eigen::Vector2d(m.dot(e1), m.dot(e2));
    mean_up += m.dot(up);
  }
  const double n = static_cast<double>(mag_uT.size());
  mean2 /= n;
  mean_up /= n;
  // Centred coordinates keep the squares comparable to the linear terms.
  Eigen::Matrix3d ata = Eigen::Matrix3d::Zero();
  Eigen::Vector3d atb = Eigen::Vector3d::Zero();
  for (const auto& m : mag_uT) {
    const Eigen::Vector2d p = Eigen::Vector2d(m.dot(e1), m.dot(e2)) - mean2;
    const Eigen::Vector3d row(2.0 * p.x(), 2.0 * p.y(), 1.0);
    ata += row * row.transpose();
    atb += row * p.squaredNorm();
  }
  const Eigen::FullPivLU<Eigen::Matrix3d> lu(ata);
  if (lu.rank() < 3) return false;
  const Eigen::Vector3d x = lu.solve(atb);
  const double r2 = x(2) + x.head<2>().squaredNorm();
  if (!(r2 > 0.0) || !x.allFinite()) return false;
  const Eigen::Vector2d centre = mean2 + x.head<2>();
  double ss = 0.0;
  for (const auto& m : mag_uT) {
    const double r = (Eigen::Vector2d(m.dot(e1), m.dot(e2)) - centre).norm() - std::sqrt(r2);
    ss += r * r;
  }
  if (circle_rms_uT != nullptr) *circle_rms_uT = std::sqrt(ss / n);
  const double h_up = std::isfinite(field_up_uT) ? mean_up - field_up_uT : 0.0;
  *hard_iron_uT = centre.x() * e1 + centre.y() * e2 + h_up * up;
  return true;
}

CompassSwingSummary CalibrateCompassSwing(const SensorLog& log,
                                          const CompassSwingOptions& options) {
  const auto& mag = CalibrationMagStream(log);
  if (mag.empty() || log.gyro_radps.size() < 2 || log.acc_mps2.empty()) {
    throw RuntimeError(
        "the 2-D calibration needs magnetometer, gyroscope and accelerometer samples in the "
        "log");
  }
  // Low-passed specific force: the vertical in the body frame.
  std::vector<double> acc_t;
  std::vector<Eigen::Vector3d> acc_lp;
  acc_t.reserve(log.acc_mps2.size());
  acc_lp.reserve(log.acc_mps2.size());
  Eigen::Vector3d lp = log.acc_mps2.front().v;
  double t_prev = log.acc_mps2.front().t_s;
  for (const auto& a : log.acc_mps2) {
    const double dt = std::max(0.0, a.t_s - t_prev);
    const double w = dt / (options.gravity_tau_s + dt);
    lp += w * (a.v - lp);
    t_prev = a.t_s;
    acc_t.push_back(a.t_s);
    acc_lp.push_back(lp);
  }
  // Gyro heading: psi_dot = -omega . up (a turn counter-clockwise seen from
  // above, positive about up, lowers the clockwise azimuth).
  std::vector<double> gyro_t{log.gyro_radps.front().t_s};
  std::vector<double> gyro_psi{0.0};
  for (std::size_t k = 1; k < log.gyro_radps.size(); ++k) {
    const auto& g0 = log.gyro_radps[k - 1];
    const auto& g1 = log.gyro_radps[k];
    const double dt = g1.t_s - g0.t_s;
    const Eigen::Vector3d up = Interp(acc_t, acc_lp, g1.t_s).normalized();
    const Eigen::Vector3d omega = 0.5 * (g0.v + g1.v) - options.gyro_bias_radps;
    gyro_t.push_back(g1.t_s);
    gyro_psi.push_back(gyro_psi.back() - omega.dot(up) * (dt > 0.0 ? dt : 0.0));
  }
  const Eigen::Vector3d forward = ForwardAxis(log.axes);
  std::vector<double> psi_c, psi_g;
  for (const auto& m : mag) {
    if (m.t_s < gyro_t.front() || m.t_s > gyro_t.back()) continue;
    psi_c.push_back(TiltCompensatedHeading(m.v - options.hard_iron_uT,
                                           Interp(acc_t, acc_lp, m.t_s), forward));
    psi_g.push_back(Interp(gyro_t, gyro_psi, m.t_s));
  }
  return FitCompassSwing(psi_c, psi_g);
}

}  // namespace magmap
