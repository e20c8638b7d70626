// The pedestrian dead-reckoning extended Kalman filter: the math only
// (prediction, measurement updates, the RTS smoother). When to use a
// measurement (gating, recovery) lives in navigator.cc / compass_gate.h.
//
// State x (kSize = 6):
//   kEast, kNorth  position in the site's ENU frame (m)
//   kAzimuth       psi: gyro-referenced device azimuth (rad, clockwise from
//                  true north); it carries the hip swing like the gyro does
//   kGyroBias      b_g: bias of the vertical angular rate (rad/s)
//   kStepScale     s: multiplies the step-length model (1 = model right)
//   kCompassBias   b_c: compass azimuth minus psi that is not magnetic
//                  deviation the map knows (mounting offset, residual
//                  deviation, device calibration error) (rad)
//   kGnssEast, kGnssNorth
//                  e: the time-correlated part of the GNSS position error
//                  (m), a first-order Gauss-Markov process (Groves,
//                  "Principles of GNSS, Inertial, and Multisensor Integrated
//                  Navigation Systems", 2nd ed., Sec. 9.4 and 14.2.7: state
//                  augmentation for correlated measurement noise)
//
// Gyro propagation over an interval T with integrated vertical rate dpsi:
//   psi <- psi + dpsi - b_g T,   F(psi, b_g) = -T,
//   e <- phi e,   phi = exp(-T / tau_gnss),
//   Q: psi += q_arw T, b_g += q_bias T, s += q_scale T, b_c += q_cb T,
//      e += sigma_e^2 (1 - phi^2) (the stationary variance stays sigma_e^2).
// Step (length L from the model, walking azimuth a = psi + w, where w is
// the swing correction, mounting offset and motion-direction offset):
//   E <- E + s L sin a,  N <- N + s L cos a
//   F: dE/dpsi = s L cos a, dN/dpsi = -s L sin a, dE/ds = L sin a, dN/ds = L cos a
//   Q: along-track sigma_L^2, cross-track (s L sigma_a)^2.
// Updates (Joseph form): position (H = [I2 0]), GNSS position
// z = p + e + w (H = [I2 0 0 0 0 I2], w the white part of the receiver's
// error), azimuth-type measurements z = psi + c (+ b_c for the compass),
// with the innovation wrapped. Treating the correlated GNSS error as white
// would let a minute of drifting fixes calibrate the step scale and the
// compass bias to that drift.
//
// Every prediction and update is recorded when recording is on, so the
// Rauch-Tung-Striebel smoother (Rauch, Tung, Striebel, AIAA J. 1965;
// Sarkka, "Bayesian Filtering and Smoothing", Sec. 8.2 for the extended
// form) can run backward over the epochs.
#pragma once

#include <vector>

#include <Eigen/Core>

namespace magmap {

struct PdrEkf {
  enum Slot {
    kEast = 0,
    kNorth = 1,
    kAzimuth = 2,
    kGyroBias = 3,
    kStepScale = 4,
    kCompassBias = 5,
    kGnssEast = 6,
    kGnssNorth = 7
  };
  static constexpr int kSize = 8;
  static constexpr double kMinStepScale = 0.5;
  static constexpr double kMaxStepScale = 1.6;
  static constexpr double kMaxGyroBias_radps = 0.1;  // ~6 deg/s: beyond any MEMS gyro's bias
  using Vector = Eigen::Matrix<double, kSize, 1>;
  using Matrix = Eigen::Matrix<double, kSize, kSize>;
};

struct PdrNoise {
  double gyro_arw_rad_sqrt_s = 0.0035;    // angle random walk of the vertical rate
  // Bias random walk of the vertical rate: 1e-4 rad/s/sqrt(s) is 0.34
  // deg/s in an hour, the drift of a phone's MEMS gyro as the phone warms
  // in a hand or a pocket (zero-rate offsets of consumer parts move by of
  // order 0.01-0.05 deg/s per kelvin) and the simulated phone's (tools/sim,
  // DefaultDevice). A fifth of it (2e-5) made the filter's bias lag the
  // drift by 0.05-0.2 deg/s in dead reckoning (dr-loop closure, worst of
  // seeds 1-3, with today's field fit and its optional standing rule on:
  // 0.225 % at 2e-5, 0.111 % at 1e-4; the default, rule off: 0.141 %).
  double gyro_bias_rw_rad_s_sqrt_s = 1e-4;
  double step_scale_rw_per_sqrt_s = 2e-4;
  double compass_bias_rw_rad_sqrt_s = 5e-4;
  double step_length_sigma_frac = 0.05;   // along-track, fraction of L
  double step_azimuth_sigma_rad = 0.03;   // cross-track per step
  // Correlated GNSS error: stationary sigma per axis (m; the navigator sets
  // it from the receiver's accuracy) and correlation time (s).
  double gnss_error_sigma_m = 3.0;
  double gnss_error_tau_s = 60.0;
};

// Result of one measurement update (PX4-style aid-source status).
struct UpdateStatus {
  double innovation = 0.0;        // (first component for 2-D)
  double innovation_var = 0.0;
  double test_ratio = 0.0;        // Mahalanobis distance^2 / gate
  bool fused = false;
};

class PdrFilter {
 public:
  using Vector = PdrEkf::Vector;
  using Matrix = PdrEkf::Matrix;

  PdrFilter() = default;
  void Initialize(double t_s, const Vector& x, const Matrix& P);
  bool initialized() const { return initialized_; }

  // Gyro propagation over [t, t_s]: integrated vertical rate dpsi (rad).
  void PropagateGyro(double t_s, double dpsi_rad, const PdrNoise& noise);
  // A step of model length L at walking azimuth psi + w_rad.
  void PropagateStep(double length_m, double w_rad, const PdrNoise& noise);
  // Process noise on the compass bias alone (rad^2): its walk over a turn
  // (NavigatorOptions::compass_bias_turn_uncalibrated_rad_sqrt_rad).
  void AddCompassBiasNoise(double variance_rad2);
  // Position measurement (ENU m) with covariance; gate = chi^2 threshold
  // (2 dof). force = fuse even when the gate rejects (recovery).
  UpdateStatus UpdatePosition(const Eigen::Vector2d& z_en_m, const Eigen::Matrix2d& R,
                              double gate, bool force = false);
  // GNSS position z = p + e + w: R is the covariance of the white part w
  // alone (the correlated part is the state e).
  UpdateStatus UpdateGnssPosition(const Eigen::Vector2d& z_en_m, const Eigen::Matrix2d& R,
                                  double gate, bool force = false);
  // Azimuth-type measurement z = psi + offset_rad [+ b_c if with_compass_bias].
  UpdateStatus UpdateAzimuth(double z_rad, double offset_rad, double var_rad2,
                             bool with_compass_bias, double gate, bool force = false);
  // Linear scalar measurement z = H x (e.g. a GNSS speed, H on the step
  // scale); gate = chi^2 threshold (1 dof).
  UpdateStatus UpdateLinear(const Vector& H, double z, double var, double gate);
  // Direct scalar measurement of one state slot (e.g. a zero-rate update of
  // the gyro bias when the device is still).
  UpdateStatus UpdateSlot(int slot, double z, double var, double gate);
  // Innovation statistics of an azimuth measurement without fusing it.
  UpdateStatus TestAzimuth(double z_rad, double offset_rad, double var_rad2,
                           bool with_compass_bias, double gate) const;
  // Inflates the azimuth variance (recovery when the heading is lost).
  void InflateAzimuth(double var_rad2);
  // Sets one state to a value with a fresh variance and no correlation
  // (the first azimuth from the compass or from GNSS).
  void ResetSlot(int slot, double value, double var);

  const Vector& x() const { return x_; }
  const Matrix& P() const { return P_; }
  double t_s() const { return t_; }

  // Recording for the smoother: call MarkEpoch() after the updates of an
  // epoch to store the filtered state; predictions between epochs are
  // composed into one transition.
  void set_recording(bool on) { recording_ = on; }
  void MarkEpoch();
  struct Epoch {
    double t_s;
    Vector x_pred, x_filt;
    Matrix P_pred, P_filt;
    Matrix F;  // transition from the previous epoch's filtered state
  };
  const std::vector<Epoch>& epochs() const { return epochs_; }

  // Runs the RTS smoother over the recorded epochs; returns smoothed
  // states and covariances aligned with epochs().
  void Smooth(std::vector<Vector>* xs, std::vector<Matrix>* Ps) const;

 private:
  void Predict(const Matrix& F, const Matrix& Q);
  // State constraints by projection (Simon, "Kalman filtering with state
  // constraints: a survey", IET CTA 2010, Sec. 2.4): a step scale outside
  // [kMinStepScale, kMaxStepScale] or a gyro bias beyond kMaxGyroBias is
  // not a walker or a gyro; clamp it after each update.
  void Constrain();
  UpdateStatus UpdateScalar(const Vector& H, double innovation, double var, double gate,
                            bool force);
  UpdateStatus Update2(const Eigen::Matrix<double, 2, PdrEkf::kSize>& H, const Eigen::Vector2d& nu,
                       const Eigen::Matrix2d& R, double gate, bool force);

  bool initialized_ = false;
  double t_ = 0.0;
  Vector x_ = Vector::Zero();
  Matrix P_ = Matrix::Identity();
  bool recording_ = false;
  std::vector<Epoch> epochs_;
  Matrix F_since_epoch_ = Matrix::Identity();
  Vector x_pred_epoch_ = Vector::Zero();
  Matrix P_pred_epoch_ = Matrix::Identity();
  bool predicted_since_epoch_ = false;
};

}  // namespace magmap
