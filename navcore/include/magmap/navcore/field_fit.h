// The device's residual horizontal field error, learnt online from the
// magnetometer itself (the navigator's "field fit", docs/navigation.md).
// A horizontal error vector e fixed to the device - the hard iron the
// calibration left or that drifted since, and the tilt error of an
// accelerometer bias or misalignment (tilt delta puts Z delta of the
// vertical field Z into the levelled horizontal field, ~0.4 uT per 0.5
// degree at mid latitudes) - adds to the horizontal field H in the device's
// level frame. With theta the field's azimuth from the device's forward
// axis (clockwise) and u(theta) = (sin theta, cos theta) in (right, forward)
// coordinates, to first order in |e| / H:
//   |h|     = H + e . u(theta)                       (magnitude)
//   theta_m = theta + e . u'(theta) / H,  u' = (cos theta, -sin theta)
// so the compass azimuth (beta - theta_m) errs by -e . u'(theta) / H: a
// heading-dependent error that no constant compass bias absorbs and that,
// over a closed loop, accumulates into a drift along one direction
// (about |e| / 2H of the distance walked). The magnitude sees the same e:
// as the walker turns through the headings,
//   |h| - H_expected = c + e_y cos theta + e_x sin theta
// gives e without any heading reference (the classic "swing" calibration
// of a compass, done while walking; e.g. Caruso, "Applications of magnetic
// sensors for low cost compass systems", IEEE PLANS 2000, Sec. on
// hard-iron compensation). c is the offset of the local horizontal
// magnitude from the expectation (the model's error, the regional anomaly).
//
// Both drift: the magnetometer's offset with temperature and time, c along
// the route. A small Kalman filter tracks x = [c, e_y, e_x] (uT) as random
// walks (q_c, q_e per sqrt(s); Groves, 2nd ed., Sec. 3.4, a random-walk
// state model) from one scalar measurement per block of `block_s` seconds
// of the windows the compass gate accepted:
//   z = mean(|h| - H_expected) = H x + v,   H = mean(1, cos theta, sin theta),
//   var(v) = sigma_b^2 n_all / n,
// the block long enough that the gait's own step-periodic tilt and yaw
// swing average out of it (per step they are correlated with each other
// and would be learnt as e). sigma_b is the noise of a block whose n_all
// samples all teach; samples taken in a turn do not (the caller says which,
// see AddSample), and a block left with n of them averages less of the
// street's and the gait's disturbance: its variance grows by n_all / n.
// The estimate's own uncertainty goes with the correction
// (CorrectionVar): before the walker has turned through enough headings e
// is known only along the few seen, and the compass that uses it is worth
// that much less.
#pragma once

#include <Eigen/Core>

namespace magmap {

class HorizontalFieldFit {
 public:
  struct Options {
    double block_s = 10.0;
    double offset_drift_uT_sqrt_s = 0.003;  // q_c
    double error_drift_uT_sqrt_s = 0.015;   // q_e
    double block_sigma_uT = 0.2;            // sigma_b
    double prior_offset_sigma_uT = 2.0;     // c at the start
    double prior_error_sigma_uT = 1.0;      // e at the start (~5 % of H)
    double max_rel = 0.05;
  };
  explicit HorizontalFieldFit(const Options& o);

  // One sample of the current window: residual magnitude |h| - H_expected
  // (uT) and theta (rad). `teaches` false for a sample the caller leaves
  // out of the fit (in a turn): it still counts toward the block's length,
  // so the block's variance grows by n_all / n.
  void AddSample(double residual_uT, double theta_rad, bool teaches);
  // Ends the window at t_s: adds it to the block when accepted; a rejected
  // window ends the block unused (a disturbance must not be learnt). A
  // block of block_s seconds is one measurement of the filter.
  void EndWindow(double t_s, bool accepted);
  // Compass correction (rad) to add at field azimuth theta (rad from the
  // forward axis) with horizontal field H (uT); 0 before the first block.
  double Correction(double theta_rad, double H_uT) const;
  // Variance (rad^2) of Correction(theta, H) from the fit's own
  // uncertainty, J P J^T with J = (0, -sin theta, cos theta) / H; 0 before
  // the first block (no correction applied, nothing to add). Unclamped:
  // where Correction's max_rel bound scales the correction down, this
  // overstates its variance (the safe side).
  double CorrectionVar(double theta_rad, double H_uT) const;

  bool usable() const { return usable_; }
  int updates() const { return updates_; }
  // x = [c, e_y (forward), e_x (right)] (uT) and its covariance (uT^2).
  const Eigen::Vector3d& x() const { return x_; }
  const Eigen::Matrix3d& P() const { return P_; }

 private:
  void ResetBlock();
  void Update(double t_s);

  Options o_;
  Eigen::Vector3d x_ = Eigen::Vector3d::Zero();
  Eigen::Matrix3d P_;
  Eigen::Vector3d win_h_ = Eigen::Vector3d::Zero(), block_h_ = Eigen::Vector3d::Zero();
  double win_r_ = 0.0, block_r_ = 0.0;
  long win_all_ = 0, block_all_ = 0;  // samples, taught or not
  double block_t0_ = -1.0, last_t_ = -1.0;
  bool usable_ = false;
  int updates_ = 0;
};

}  // namespace magmap
