// Magnetometer hard/soft-iron calibration with Ceres (model and conventions
// in mag_calibration.h).
#include "magmap/calib/mag_calibration.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <memory>
#include <utility>

#include <ceres/ceres.h>
#include <fmt/core.h>
#include <Eigen/Eigenvalues>
#include <Eigen/SVD>

#include "magmap/calib/ellipsoid_fit.h"
#include "magmap/navcore/errors.h"

namespace magmap {
namespace {

constexpr std::size_t kMinSamples = 10;

// Residual of one sample (uT), r = |W (m - h)| - F (mag_calibration.h).
// Parameter blocks: h (3, uT) and the free entries of W = S^-1:
//   full:     w = [W00, W11, W22, W01, W02, W12]  (6)
//   diagonal: w = [W00, W11, W22]                 (3)
//   offset:   w = [w]  with W = w I               (1)
template <MagModel kModel>
struct MagnitudeResidual {
  MagnitudeResidual(const Eigen::Vector3d& m_uT, double field_uT) : m(m_uT), f(field_uT) {}

  template <typename T>
  bool operator()(const T* h, const T* w, T* r) const {
    const T d0 = T(m.x()) - h[0];
    const T d1 = T(m.y()) - h[1];
    const T d2 = T(m.z()) - h[2];
    T c0, c1, c2;
    if constexpr (kModel == MagModel::kFull) {
      c0 = w[0] * d0 + w[3] * d1 + w[4] * d2;
      c1 = w[3] * d0 + w[1] * d1 + w[5] * d2;
      c2 = w[4] * d0 + w[5] * d1 + w[2] * d2;
    } else if constexpr (kModel == MagModel::kDiagonal) {
      c0 = w[0] * d0;
      c1 = w[1] * d1;
      c2 = w[2] * d2;
    } else {
      c0 = w[0] * d0;
      c1 = w[0] * d1;
      c2 = w[0] * d2;
    }
    // |c| is smooth away from c = 0; a corrected sample at the origin would
    // mean W singular, which the positive start and the data keep away.
    r[0] = ceres::sqrt(c0 * c0 + c1 * c1 + c2 * c2) - T(f);
    return true;
  }

  Eigen::Vector3d m;
  double f;
};

// A weak prior that holds a parameter block near its start: r = lambda (x -
// x0). It only matters along combinations the data do not determine (a
// flat turn leaves h_z and the scale unobservable), where it stops the solver
// from wandering; kPriorObservability sets lambda so that the prior weighs
// like data of that observability (far below min_observability, so it does
// not bias parameters the data determine).
constexpr double kPriorObservability = 1e-3;

struct PriorResidual {
  PriorResidual(std::vector<double> x0_in, double lambda_in)
      : x0(std::move(x0_in)), lambda(lambda_in) {}
  template <typename T>
  bool operator()(T const* const* p, T* r) const {
    for (std::size_t i = 0; i < x0.size(); ++i) r[i] = T(lambda) * (p[0][i] - T(x0[i]));
    return true;
  }
  std::vector<double> x0;
  double lambda;
};

void AddPrior(ceres::Problem& problem, double* x, int size, double lambda) {
  auto* cost = new ceres::DynamicAutoDiffCostFunction<PriorResidual>(
      new PriorResidual(std::vector<double>(x, x + size), lambda));
  cost->AddParameterBlock(size);
  cost->SetNumResiduals(size);
  problem.AddResidualBlock(cost, nullptr, x);
}

int ModelParams(MagModel model) {
  return model == MagModel::kFull ? 6 : model == MagModel::kDiagonal ? 3 : 1;
}

// W (= S^-1) packed as the parameter block of `model`.
std::vector<double> PackW(const Eigen::Matrix3d& w, MagModel model) {
  switch (model) {
    case MagModel::kFull:
      return {w(0, 0), w(1, 1), w(2, 2), w(0, 1), w(0, 2), w(1, 2)};
    case MagModel::kDiagonal:
      return {w(0, 0), w(1, 1), w(2, 2)};
    case MagModel::kOffset:
      break;
  }
  // The isotropic W with the same volume: w = cbrt(det W).
  return {std::cbrt(std::max(w.determinant(), 1e-300))};
}

Eigen::Matrix3d UnpackW(const std::vector<double>& p, MagModel model) {
  Eigen::Matrix3d w = Eigen::Matrix3d::Zero();
  switch (model) {
    case MagModel::kFull:
      w << p[0], p[3], p[4], p[3], p[1], p[5], p[4], p[5], p[2];
      break;
    case MagModel::kDiagonal:
      w.diagonal() << p[0], p[1], p[2];
      break;
    case MagModel::kOffset:
      w = p[0] * Eigen::Matrix3d::Identity();
      break;
  }
  return w;
}

template <MagModel kModel>
void AddResiduals(ceres::Problem& problem, const std::vector<Eigen::Vector3d>& mag, double f,
                  ceres::LossFunction* loss, double* h, double* w) {
  constexpr int kW = kModel == MagModel::kFull ? 6 : kModel == MagModel::kDiagonal ? 3 : 1;
  for (const auto& m : mag) {
    problem.AddResidualBlock(
        new ceres::AutoDiffCostFunction<MagnitudeResidual<kModel>, 1, 3, kW>(
            new MagnitudeResidual<kModel>(m, f)),
        loss, h, w);
  }
}

double GeometricRms(const std::vector<Eigen::Vector3d>& mag, const MagCalibration& cal,
                    double f) {
  double ss = 0.0;
  for (const auto& m : mag) {
    const double r = cal.Correct(m).norm() - f;
    ss += r * r;
  }
  return std::sqrt(ss / static_cast<double>(mag.size()));
}

}  // namespace

const std::vector<Vec3Sample>& CalibrationMagStream(const SensorLog& log) {
  return log.mag_raw_uT.empty() ? log.mag_uT : log.mag_raw_uT;
}

const char* MagModelName(MagModel m) {
  switch (m) {
    case MagModel::kOffset:
      return "offset";
    case MagModel::kDiagonal:
      return "diagonal";
    case MagModel::kFull:
      return "full";
  }
  return "full";
}

bool ParseMagModel(const std::string& text, MagModel* out) {
  for (MagModel m : {MagModel::kOffset, MagModel::kDiagonal, MagModel::kFull}) {
    if (text == MagModelName(m)) {
      *out = m;
      return true;
    }
  }
  return false;
}

Eigen::Vector3d MagCalibration::Correct(const Eigen::Vector3d& mag_raw_uT) const {
  return r_body_mag * soft_iron.ldlt().solve(mag_raw_uT - hard_iron_uT);
}

Eigen::Vector3d MagCalibration::Distort(const Eigen::Vector3d& mag_uT) const {
  return soft_iron * (r_body_mag.transpose() * mag_uT) + hard_iron_uT;
}

double MagnitudeSpreadPct(const std::vector<Eigen::Vector3d>& mag_uT, int block) {
  const std::size_t b = static_cast<std::size_t>(std::max(1, block));
  if (mag_uT.size() < b) return NAN;
  double sum = 0.0, sum2 = 0.0;
  std::size_t blocks = 0;
  for (std::size_t k = 0; k + b <= mag_uT.size(); k += b, ++blocks) {
    double r = 0.0;
    for (std::size_t i = k; i < k + b; ++i) r += mag_uT[i].norm();
    r /= static_cast<double>(b);
    sum += r;
    sum2 += r * r;
  }
  const double n = static_cast<double>(blocks);
  const double mean = sum / n;
  const double var = std::max(0.0, sum2 / n - mean * mean);
  return mean > 0.0 ? 100.0 * std::sqrt(var) / mean : NAN;
}

MagnitudeSpreadSplit SplitMagnitudeSpread(const std::vector<Eigen::Vector3d>& mag_uT) {
  MagnitudeSpreadSplit out;
  out.total_pct = MagnitudeSpreadPct(mag_uT);
  const std::size_t n = mag_uT.size();
  if (n < 4 * static_cast<std::size_t>(kSlowLagLast) || !std::isfinite(out.total_pct)) return out;
  std::vector<double> r(n);
  double mean = 0.0;
  for (std::size_t i = 0; i < n; ++i) mean += (r[i] = mag_uT[i].norm());
  mean /= static_cast<double>(n);
  for (double& x : r) x -= mean;
  auto autocov = [&](std::size_t lag) {
    double s = 0.0;
    for (std::size_t i = 0; i + lag < n; ++i) s += r[i] * r[i + lag];
    return s / static_cast<double>(n - lag);
  };
  const double c0 = autocov(0);
  // C(k) = a + b k^2 fitted over the slow lags, extrapolated to a = C_slow(0)
  // (a smooth process has C(k) ~ C(0) (1 - c k^2) near 0).
  Eigen::Matrix2d ata = Eigen::Matrix2d::Zero();
  Eigen::Vector2d atb = Eigen::Vector2d::Zero();
  for (int k = kSlowLagFirst; k <= kSlowLagLast; ++k) {
    const Eigen::Vector2d row(1.0, static_cast<double>(k * k));
    ata += row * row.transpose();
    atb += row * autocov(static_cast<std::size_t>(k));
  }
  const double slow = std::clamp(ata.ldlt().solve(atb)(0), 0.0, c0);
  out.slow_pct = 100.0 * std::sqrt(slow) / mean;
  out.noise_pct = 100.0 * std::sqrt(c0 - slow) / mean;
  return out;
}

double MagObservability(const std::vector<Eigen::Vector3d>& mag_raw_uT,
                        const MagCalibration& calibration, MagModel model) {
  // Columns: -u (3), then E's free entries (mag_calibration.h).
  const int n_e = ModelParams(model);
  const int n_col = 3 + n_e;
  Eigen::MatrixXd jtj = Eigen::MatrixXd::Zero(n_col, n_col);
  Eigen::VectorXd row(n_col);
  std::size_t n = 0;
  for (const auto& m : mag_raw_uT) {
    const Eigen::Vector3d v = calibration.Correct(m);
    const double norm = v.norm();
    if (!(norm > 0.0)) continue;  // a sample at the centre has no direction
    const Eigen::Vector3d u = v / norm;
    row.head<3>() = -u;
    if (model == MagModel::kOffset) {
      row(3) = 1.0;
    } else {
      row(3) = u.x() * u.x();
      row(4) = u.y() * u.y();
      row(5) = u.z() * u.z();
      if (model == MagModel::kFull) {
        row(6) = 2.0 * u.x() * u.y();
        row(7) = 2.0 * u.x() * u.z();
        row(8) = 2.0 * u.y() * u.z();
      }
    }
    jtj.selfadjointView<Eigen::Lower>().rankUpdate(row);
    ++n;
  }
  if (n == 0) return 0.0;
  jtj = jtj.selfadjointView<Eigen::Lower>();
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(jtj / static_cast<double>(n));
  return std::sqrt(std::max(0.0, eig.eigenvalues().minCoeff()));
}

MagCalibrationSummary CalibrateMagnetometer(const std::vector<Eigen::Vector3d>& mag_raw_uT,
                                            const MagCalibrationOptions& options) {
  const auto t0 = std::chrono::steady_clock::now();
  MagCalibrationSummary s;
  s.samples = mag_raw_uT.size();
  s.requested_model = options.model;
  if (mag_raw_uT.size() < kMinSamples) {
    throw RuntimeError(fmt::format(
        "only {} magnetometer samples; a calibration needs at least {} (record while turning "
        "the device for 30 s)",
        mag_raw_uT.size(), kMinSamples));
  }
  s.raw_magnitude_spread_pct = MagnitudeSpreadPct(mag_raw_uT);
  s.raw_magnitude_spread_block_pct = MagnitudeSpreadPct(mag_raw_uT, kSpreadBlockSamples);
  s.field_given = std::isfinite(options.field_uT) && options.field_uT > 0.0;

  // 1. Algebraic starts, largest model first; the first that is an
  // ellipsoid provides the field scale and the directions for selection.
  EllipsoidFit algebraic[3];
  for (MagModel m : {MagModel::kFull, MagModel::kDiagonal, MagModel::kOffset})
    algebraic[static_cast<int>(m)] = FitEllipsoidAlgebraic(mag_raw_uT, m);
  const EllipsoidFit* start = nullptr;
  for (MagModel m : {MagModel::kFull, MagModel::kDiagonal, MagModel::kOffset}) {
    if (algebraic[static_cast<int>(m)].ok) {
      start = &algebraic[static_cast<int>(m)];
      break;
    }
  }
  if (start == nullptr) {
    s.message = "no ellipsoid fits the samples (they may all be equal or on a line)";
    return s;
  }
  const double f_used = s.field_given ? options.field_uT : start->MeanRadius_uT();
  MagCalibration init;
  init.hard_iron_uT = start->center_uT;
  init.soft_iron = SoftIronFromShape(start->shape_per_uT2, f_used);

  // 2. Model selection by observability. The directions are taken from the
  // sphere fit: a larger model fitted to degenerate data (a flat turn) bends
  // an arbitrary ellipsoid through them and makes the directions look
  // spread, while any sphere centre on the axis of a flat turn keeps them on
  // a cone, which the figure then reports as unobservable.
  const EllipsoidFit& sphere = algebraic[static_cast<int>(MagModel::kOffset)];
  MagCalibration reference = init;
  if (sphere.ok) {
    reference.hard_iron_uT = sphere.center_uT;
    reference.soft_iron = SoftIronFromShape(sphere.shape_per_uT2, f_used);
  }
  for (MagModel m : {MagModel::kOffset, MagModel::kDiagonal, MagModel::kFull})
    s.observability[static_cast<int>(m)] = MagObservability(mag_raw_uT, reference, m);
  MagModel model = options.model;
  if (options.auto_model) {
    while (model != MagModel::kOffset &&
           s.observability[static_cast<int>(model)] < options.min_observability) {
      model = model == MagModel::kFull ? MagModel::kDiagonal : MagModel::kOffset;
    }
  }
  s.model_reduced = model != options.model;
  if (s.model_reduced) {
    s.model_reason = fmt::format(
        "the {} model is not supported by the directions covered (observability {:.3f} < "
        "{:.3f}); fitted the {} model instead",
        MagModelName(options.model), s.observability[static_cast<int>(options.model)],
        options.min_observability, MagModelName(model));
  } else {
    s.model_reason = fmt::format("{} model (observability {:.3f}, needs {:.3f})",
                                 MagModelName(model), s.observability[static_cast<int>(model)],
                                 options.min_observability);
  }

  // 3. Start of the chosen model: its own algebraic fit when it is an
  // ellipsoid, else the larger start projected onto the model.
  const EllipsoidFit& own = algebraic[static_cast<int>(model)];
  Eigen::Vector3d h = own.ok ? own.center_uT : init.hard_iron_uT;
  const Eigen::Matrix3d w0 = own.ok ? SoftIronFromShape(own.shape_per_uT2, f_used).inverse()
                                    : init.soft_iron.inverse();
  std::vector<double> w = PackW(w0, model);
  s.initial_hard_iron_uT = h;
  s.initial_soft_iron = UnpackW(w, model).inverse();

  MagCalibration start_cal;
  start_cal.hard_iron_uT = h;
  start_cal.soft_iron = s.initial_soft_iron;
  double delta = options.huber_delta_uT;
  if (!(delta > 0.0)) delta = std::clamp(3.0 * GeometricRms(mag_raw_uT, start_cal, f_used), 0.05, 5.0);

  // 4. The robust geometric fit.
  ceres::Problem::Options problem_options;
  problem_options.loss_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  ceres::Problem problem(problem_options);
  ceres::HuberLoss loss(delta);
  switch (model) {
    case MagModel::kFull:
      AddResiduals<MagModel::kFull>(problem, mag_raw_uT, f_used, &loss, h.data(), w.data());
      break;
    case MagModel::kDiagonal:
      AddResiduals<MagModel::kDiagonal>(problem, mag_raw_uT, f_used, &loss, h.data(), w.data());
      break;
    case MagModel::kOffset:
      AddResiduals<MagModel::kOffset>(problem, mag_raw_uT, f_used, &loss, h.data(), w.data());
      break;
  }
  // The offset model with the field given is the pure offset, S = I: the
  // isotropic scale would only trade against the field (and, for a flat
  // turn, against h along the turn axis).
  if (model == MagModel::kOffset && s.field_given) {
    w[0] = 1.0;
    problem.SetParameterBlockConstant(w.data());
  }
  // Priors (see PriorResidual): h in uT, W scaled by F (a change dW moves
  // residuals by ~F dW).
  const double sqrt_n = std::sqrt(static_cast<double>(mag_raw_uT.size()));
  AddPrior(problem, h.data(), 3, kPriorObservability * sqrt_n);
  AddPrior(problem, w.data(), ModelParams(model), kPriorObservability * sqrt_n * f_used);

  ceres::Solver::Options solver_options;
  solver_options.linear_solver_type = ceres::DENSE_QR;
  solver_options.max_num_iterations = options.max_iterations;
  solver_options.num_threads = 1;
  solver_options.logging_type = ceres::SILENT;
  solver_options.minimizer_progress_to_stdout = false;
  ceres::Solver::Summary summary;
  ceres::Solve(solver_options, &problem, &summary);
  s.iterations = static_cast<int>(summary.iterations.size());

  const Eigen::Matrix3d w_fit = UnpackW(w, model);
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig_w(w_fit);
  if (!summary.IsSolutionUsable() || !(eig_w.eigenvalues().minCoeff() > 0.0) ||
      !h.allFinite()) {
    s.message = "the magnetometer fit did not converge: " + summary.message;
    return s;
  }
  MagCalibration& cal = s.calibration;
  cal.model = model;
  cal.hard_iron_uT = h;
  cal.soft_iron = w_fit.inverse();
  cal.soft_iron = 0.5 * (cal.soft_iron + cal.soft_iron.transpose());  // exact symmetry
  const double cbrt_det = std::cbrt(cal.soft_iron.determinant());
  s.fitted_field_uT = f_used * cbrt_det;
  if (s.field_given) {
    s.field_uT = f_used;
  } else {
    // Scale is not observable without the field: det S = 1, F estimated.
    cal.soft_iron /= cbrt_det;
    s.field_uT = s.fitted_field_uT;
  }

  // 5. Diagnostics on all samples.
  std::vector<Eigen::Vector3d> corrected;
  corrected.reserve(mag_raw_uT.size());
  for (const auto& m : mag_raw_uT) corrected.push_back(cal.Correct(m));
  double ss = 0.0;
  for (const auto& c : corrected) ss += (c.norm() - s.field_uT) * (c.norm() - s.field_uT);
  s.residual_rms_uT = std::sqrt(ss / static_cast<double>(corrected.size()));
  s.residual_rms_pct = 100.0 * s.residual_rms_uT / s.field_uT;
  s.calibrated_magnitude_spread_pct = MagnitudeSpreadPct(corrected);
  s.calibrated_magnitude_spread_block_pct = MagnitudeSpreadPct(corrected, kSpreadBlockSamples);
  const MagnitudeSpreadSplit split = SplitMagnitudeSpread(corrected);
  s.magnitude_noise_floor_pct = split.noise_pct;
  s.calibrated_spread_above_noise_pct = split.slow_pct;
  s.ok = true;
  s.message = fmt::format("{} model fitted to {} samples in {} iterations", MagModelName(model),
                          s.samples, s.iterations);
  s.solve_time_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return s;
}

}  // namespace magmap
