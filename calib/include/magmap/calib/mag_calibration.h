// Magnetometer hard- and soft-iron calibration of one device.
//
// Convention (the same everywhere in magmap):
//   mag_raw = S * mag_true + h + noise
//   mag     = S^-1 * (mag_raw - h)                      (the corrected field)
// mag_true is the field in the body frame (uT), h the hard iron (uT, body
// frame, fixed to the device), S the soft iron together with the axis gains
// (3x3, symmetric positive definite, dimensionless). A rotation between the
// magnetometer and the other sensors (the orthogonal factor of a general S)
// cannot be seen from field magnitudes alone; aligning it needs the gyro
// (Kok and Schoen 2016; mag_alignment.h, a second stage after this fit). When
// that alignment was made, MagCalibration::r_body_mag carries it and the
// corrected field is expressed in the gyro's axes:
//   mag_body = R_body_mag S^-1 (mag_raw - h)
// (R_body_mag = I, the default, when no alignment was made).
//
// Estimation: while the device is turned through many orientations in a
// steady field of magnitude F, every corrected sample has |mag| = F. The
// residual of sample i (uT) is
//   r_i = |W (m_i - h)| - F,      W = S^-1 (symmetric, 6 parameters),
// minimised with Ceres under a Huber loss, starting from the algebraic
// ellipsoid fit (ellipsoid_fit.h). W rather than S is the parameter block
// because the residual needs S^-1; S = W^-1 is symmetric positive definite
// exactly when W is. The field magnitude F is held fixed during the solve:
//   - given (the WMM total intensity at the site): S is absolute, it holds
//     the axis gains relative to the model field;
//   - not given: F is set to the algebraic fit's mean radius, and after the
//     solve S is normalised to det S = 1 with F re-estimated as
//     F * cbrt(det S) (the scale of S and F cannot be told apart).
// Smaller models: diagonal (W = diag, axis gains without cross-coupling) and
// offset (hard iron only: S = I when the field is given, else S = s I, a
// sphere of free radius). With model selection on (the
// default), the largest model the data support is used: the observability
// of a model is the smallest singular value of its normalised residual
// Jacobian per sample (see MagObservability) and must reach
// MagCalibrationOptions::min_observability.
#pragma once

#include <cmath>
#include <cstddef>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "magmap/navcore/sensor_log.h"

namespace magmap {

// The magnetometer stream a calibration uses: the raw (uncalibrated) stream
// when the log has one, else the primary stream (which may already carry the
// device's own calibration: SensorLog::mag_calibrated).
const std::vector<Vec3Sample>& CalibrationMagStream(const SensorLog& log);

enum class MagModel {
  kOffset,    // h only (S = I with the field given; S = s I, det-normalised, without)
  kDiagonal,  // h and axis gains (S diagonal)
  kFull,      // h and symmetric S (soft iron with cross-coupling)
};
const char* MagModelName(MagModel m);  // "offset", "diagonal", "full"
// Parses "offset", "diagonal", "full"; false for other text.
bool ParseMagModel(const std::string& text, MagModel* out);

struct MagCalibration {
  Eigen::Vector3d hard_iron_uT = Eigen::Vector3d::Zero();      // h, body frame
  Eigen::Matrix3d soft_iron = Eigen::Matrix3d::Identity();     // S, symmetric positive definite
  MagModel model = MagModel::kFull;
  // Magnetometer axes to the gyro (body) frame (mag_alignment.h); identity
  // unless `aligned`.
  Eigen::Matrix3d r_body_mag = Eigen::Matrix3d::Identity();
  bool aligned = false;

  // mag = R_body_mag S^-1 (mag_raw - h), body frame, uT.
  Eigen::Vector3d Correct(const Eigen::Vector3d& mag_raw_uT) const;
  // The inverse: mag_raw = S R_body_mag^T mag + h.
  Eigen::Vector3d Distort(const Eigen::Vector3d& mag_uT) const;
};

struct MagCalibrationOptions {
  // With auto_model the largest model the data support, up to `model`, is
  // chosen; without it `model` is fitted as asked.
  bool auto_model = true;
  MagModel model = MagModel::kFull;
  // Field magnitude at the site (uT), e.g. the WMM total intensity. NaN:
  // unknown; S is then normalised to det S = 1 and F estimated.
  double field_uT = NAN;
  // Huber loss scale (uT). 0: 3 x the RMS of the algebraic fit's geometric
  // residuals, clamped to [0.05, 5] uT, so that noise sits in the quadratic
  // part and only outliers are down-weighted.
  double huber_delta_uT = 0.0;
  // Smallest observability (dimensionless, see MagObservability) a model
  // needs to be chosen automatically. A uniform sphere of directions gives
  // about 0.13 for the full model, 0.24 for the diagonal one and 0.58 for
  // the offset; a flat turn about one axis gives ~0 for all three.
  double min_observability = 0.03;
  int max_iterations = 100;
};

struct MagCalibrationSummary {
  bool ok = false;
  std::string message;            // one line: what was fitted, or why nothing was
  MagCalibration calibration;
  MagModel requested_model = MagModel::kFull;
  bool model_reduced = false;     // auto selection chose a smaller model than requested
  std::string model_reason;       // why this model (observability figures), for the user
  // Observability of the three models (index MagModel), see MagObservability.
  double observability[3] = {0.0, 0.0, 0.0};

  bool field_given = false;       // the field magnitude was given (WMM)
  double field_uT = NAN;          // F the calibration maps to
  // The field magnitude the data imply for det S = 1: F_used * cbrt(det S).
  // With the WMM field given, its ratio to the WMM value is the gain error
  // and local disturbance together; without it, it equals field_uT.
  double fitted_field_uT = NAN;

  std::size_t samples = 0;
  double residual_rms_uT = NAN;   // RMS of |mag| - F after calibration (all samples)
  double residual_rms_pct = NAN;  // the same in % of F
  // Spread (standard deviation / mean, %) of the field magnitude before
  // (raw samples) and after calibration.
  double raw_magnitude_spread_pct = NAN;
  double calibrated_magnitude_spread_pct = NAN;
  // The same on means of kSpreadBlockSamples consecutive samples: the
  // per-sample figure is bounded below by sensor noise (0.7 uT, 1.5 %, on a
  // Nexus 5), the block means show the calibration's own error.
  double raw_magnitude_spread_block_pct = NAN;
  double calibrated_magnitude_spread_block_pct = NAN;
  // The calibrated per-sample spread split into sensor noise and the slow
  // part a better calibration could still remove (SplitMagnitudeSpread).
  double magnitude_noise_floor_pct = NAN;
  double calibrated_spread_above_noise_pct = NAN;

  Eigen::Vector3d initial_hard_iron_uT = Eigen::Vector3d::Zero();  // algebraic start
  Eigen::Matrix3d initial_soft_iron = Eigen::Matrix3d::Identity();
  int iterations = 0;
  double solve_time_s = 0.0;
};

// Calibrates from raw samples (body frame, uT). Needs at least 10 samples;
// fewer throw RuntimeError (the message says how many there were). A fit
// that does not converge comes back with ok = false and a message. The
// quality gates (calibration_gates.h) judge the result.
MagCalibrationSummary CalibrateMagnetometer(const std::vector<Eigen::Vector3d>& mag_raw_uT,
                                            const MagCalibrationOptions& options = {});

// Observability of `model` for these samples around a calibration: the
// smallest singular value of the dimensionless residual Jacobian divided by
// sqrt(N). The parameters are perturbed in the corrected frame,
//   W' = (I + E) W,   h' = h + F S d,     (E symmetric, d a 3-vector),
// so with the corrected directions u_i = W (m_i - h) / |W (m_i - h)| the
// relative residual r_i / F changes by u^T E u - u^T d:
//   d(r/F)/d d_j = -u_j,  d(r/F)/dE_jj = u_j^2,  d(r/F)/dE_jk = 2 u_j u_k,
// with E = e I for the offset model and E diagonal for the diagonal one.
// The figure measures how well the directions the device visited separate
// the parameters (0: some combination is not determined at all).
double MagObservability(const std::vector<Eigen::Vector3d>& mag_raw_uT,
                        const MagCalibration& calibration, MagModel model);

// Field magnitude spread (standard deviation / mean, %) of samples; with
// block > 1, of the means of |mag| over blocks of that many consecutive
// samples (a trailing partial block is left out).
double MagnitudeSpreadPct(const std::vector<Eigen::Vector3d>& mag_uT, int block = 1);
inline constexpr int kSpreadBlockSamples = 10;

// The per-sample magnitude spread split into a fast part (sensor noise)
// and a slow part (what varies with orientation: a calibration error, or a
// field that is not uniform where the device moved), all in % of the mean
// |mag|, from the autocovariance C(k) of |mag_i| over consecutive samples:
//   slow^2  = a of the least-squares fit C(k) = a + b k^2 over the lags
//             k = kSlowLagFirst .. kSlowLagLast (clamped to [0, C(0)]): the
//             slow part's own C(0), as a smooth process has C(k) ~ C(0) (1 -
//             c k^2) near k = 0
//   noise^2 = C(0) - slow^2
// Sensor noise decorrelates within a few samples (a Nexus 5's |mag| has
// autocorrelation 0.56, 0.18, 0.07 at lags 1-3, the sensor's own filter, and
// ~0 beyond), while an error that depends on orientation stays correlated
// over the 10-30 samples a dance takes to turn a few degrees. An exact
// calibration leaves spread = noise (the noise component along the field
// adds to |mag| one for one), so the per-sample spread cannot go below the
// noise part; the slow part is what a better calibration could remove.
// Samples must be in time order at a steady rate; fewer than 4 kSlowLagLast
// give NaN parts.
struct MagnitudeSpreadSplit {
  double total_pct = NAN;  // = MagnitudeSpreadPct(mag)
  double noise_pct = NAN;
  double slow_pct = NAN;
};
inline constexpr int kSlowLagFirst = 5;
inline constexpr int kSlowLagLast = 15;
MagnitudeSpreadSplit SplitMagnitudeSpread(const std::vector<Eigen::Vector3d>& mag_uT);

}  // namespace magmap
