// Step-length model fits (see step_length_calibration.h).
#include "magmap/calib/step_length_calibration.h"

#include <algorithm>
#include <cmath>

#include <Eigen/Dense>
#include <fmt/core.h>

#include "magmap/navcore/geodesy.h"

namespace magmap {
namespace {

constexpr std::size_t kMinSteps = 10;

double WeinbergFeature(const StepEvent& s) {
  return std::pow(std::max(0.0, s.acc_max_mps2 - s.acc_min_mps2), 0.25);
}

double MeanFrequency(const std::vector<StepEvent>& steps) {
  double sum = 0.0;
  for (const auto& s : steps) sum += s.frequency_hz;
  return steps.empty() ? NAN : sum / static_cast<double>(steps.size());
}

StepLengthCalibrationSummary TooFew(std::size_t n) {
  StepLengthCalibrationSummary s;
  s.steps = n;
  s.message = fmt::format(
      "only {} steps detected; walk at least 30 steps at your normal pace for the step model",
      n);
  return s;
}

}  // namespace

StepLengthCalibrationSummary FitStepLengthToDistance(const std::vector<StepEvent>& steps,
                                                     double distance_m) {
  if (steps.size() < kMinSteps) return TooFew(steps.size());
  StepLengthCalibrationSummary s;
  s.source = "distance";
  s.steps = steps.size();
  s.distance_m = distance_m;
  s.mean_frequency_hz = MeanFrequency(steps);
  double sum_w = 0.0, sum_prior = 0.0;
  const StepLengthModel prior;
  for (const auto& e : steps) {
    sum_w += WeinbergFeature(e);
    sum_prior += prior.a_m + prior.b_m_per_hz * e.frequency_hz;
  }
  s.weinberg.kind = StepLengthModelKind::kWeinberg;
  s.weinberg.weinberg_k = distance_m / sum_w;
  const double scale = distance_m / sum_prior;
  s.linear.kind = StepLengthModelKind::kLinear;
  s.linear.a_m = scale * prior.a_m;
  s.linear.b_m_per_hz = scale * prior.b_m_per_hz;
  s.slope_observed = false;
  s.ok = std::isfinite(s.weinberg.weinberg_k) && std::isfinite(scale);
  s.message = fmt::format(
      "{} steps over {:.1f} m (mean {:.2f} m); the linear slope keeps the prior shape (one "
      "distance cannot separate a and b)",
      s.steps, distance_m, distance_m / static_cast<double>(s.steps));
  return s;
}

StepLengthCalibrationSummary FitStepLengthToWindows(const std::vector<StepEvent>& steps,
                                                    const std::vector<DistanceWindow>& windows,
                                                    bool fit_variance_term) {
  if (steps.size() < kMinSteps) return TooFew(steps.size());
  StepLengthCalibrationSummary s;
  s.source = "gnss";
  s.steps = steps.size();
  s.windows = windows.size();
  s.mean_frequency_hz = MeanFrequency(steps);
  const int n_par = fit_variance_term ? 3 : 2;
  if (windows.size() < static_cast<std::size_t>(n_par) + 1) {
    s.message = fmt::format(
        "only {} GNSS windows with good fixes; walk outdoors for at least a minute with a "
        "clear sky",
        windows.size());
    return s;
  }
  // Rows: sum over the window of [1, f, var] times (a, b, c) = d_w; and
  // sum of the Weinberg feature times K = d_w.
  Eigen::MatrixXd a(windows.size(), n_par);
  Eigen::VectorXd d(windows.size()), w(windows.size());
  double total = 0.0;
  for (std::size_t i = 0; i < windows.size(); ++i) {
    a.row(i).setZero();
    w(i) = 0.0;
    for (std::size_t k = windows[i].first_step; k < windows[i].end_step; ++k) {
      a(i, 0) += 1.0;
      a(i, 1) += steps[k].frequency_hz;
      if (fit_variance_term) a(i, 2) += steps[k].acc_variance;
      w(i) += WeinbergFeature(steps[k]);
    }
    d(i) = windows[i].distance_m;
    total += d(i);
  }
  s.distance_m = total;
  // Column scaling keeps the normal equations well conditioned (counts ~20,
  // frequency sums ~40, variances anything).
  const Eigen::VectorXd col_scale = a.colwise().norm().cwiseMax(1e-12).cwiseInverse();
  const Eigen::VectorXd x =
      (a * col_scale.asDiagonal()).colPivHouseholderQr().solve(d).cwiseProduct(col_scale);
  s.linear.kind = StepLengthModelKind::kLinear;
  s.linear.a_m = x(0);
  s.linear.b_m_per_hz = x(1);
  s.linear.c_m_per_var = fit_variance_term ? x(2) : 0.0;
  s.slope_observed = true;
  s.linear_rms_m = std::sqrt((a * x - d).squaredNorm() / static_cast<double>(windows.size()));
  s.weinberg.kind = StepLengthModelKind::kWeinberg;
  s.weinberg.weinberg_k = w.dot(d) / w.squaredNorm();
  s.weinberg_rms_m =
      std::sqrt((w * s.weinberg.weinberg_k - d).squaredNorm() / static_cast<double>(windows.size()));
  s.ok = x.allFinite() && std::isfinite(s.weinberg.weinberg_k);
  s.message = fmt::format("{} steps in {} GNSS windows over {:.1f} m", s.steps, s.windows, total);
  return s;
}

StepLengthCalibrationSummary CalibrateStepLength(const SensorLog& log,
                                                 const StepLengthCalibrationOptions& options) {
  std::vector<double> t, norm;
  t.reserve(log.acc_mps2.size());
  norm.reserve(log.acc_mps2.size());
  for (const auto& a : log.acc_mps2) {
    t.push_back(a.t_s);
    norm.push_back(a.v.norm());
  }
  const std::vector<StepEvent> steps = StepDetector::DetectAll(t, norm, options.detector);
  if (std::isfinite(options.distance_m)) return FitStepLengthToDistance(steps, options.distance_m);

  std::vector<const GnssFix*> fixes;
  for (const auto& f : log.gnss) {
    if (!std::isfinite(f.h_accuracy_m) || f.h_accuracy_m <= options.max_gnss_accuracy_m)
      fixes.push_back(&f);
  }
  if (fixes.size() < 2) {
    StepLengthCalibrationSummary s;
    s.steps = steps.size();
    s.message =
        "no walk distance: give --distance-m with the length of the walk, or record GNSS "
        "outdoors";
    return s;
  }
  const LocalEnu enu(fixes.front()->lat_deg, fixes.front()->lon_deg, 0.0);
  std::vector<double> ft;
  std::vector<Eigen::Vector3d> fp;
  for (const GnssFix* f : fixes) {
    ft.push_back(f->t_s);
    Eigen::Vector3d p = enu.ToEnu(f->lat_deg, f->lon_deg, 0.0);
    p.z() = 0.0;  // horizontal distance: GNSS height is too noisy
    fp.push_back(p);
  }
  auto position_at = [&](double tq) {
    const auto it = std::upper_bound(ft.begin(), ft.end(), tq);
    const std::size_t k = std::clamp<std::size_t>(static_cast<std::size_t>(it - ft.begin()), 1,
                                                  ft.size() - 1);
    const double span = ft[k] - ft[k - 1];
    const double wk = span > 0.0 ? std::clamp((tq - ft[k - 1]) / span, 0.0, 1.0) : 0.0;
    return Eigen::Vector3d(fp[k - 1] + wk * (fp[k] - fp[k - 1]));
  };
  std::vector<DistanceWindow> windows;
  std::size_t k = 0;
  for (double t0 = ft.front(); t0 + options.gnss_window_s <= ft.back();
       t0 += options.gnss_window_s) {
    const double t1 = t0 + options.gnss_window_s;
    while (k < steps.size() && steps[k].t_s < t0) ++k;
    std::size_t e = k;
    while (e < steps.size() && steps[e].t_s < t1) ++e;
    // Steps are counted at their peaks; a window holds the steps whose
    // peaks fall in it, so the boundary error is at most one step per end.
    if (e > k) windows.push_back({k, e, (position_at(t1) - position_at(t0)).norm()});
    k = e;
  }
  return FitStepLengthToWindows(steps, windows, options.fit_variance_term);
}

}  // namespace magmap
