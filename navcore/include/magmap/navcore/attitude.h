// Device attitude from the gyroscope with tilt from the accelerometer.
//
// A quaternion complementary filter (Mahony et al., "Nonlinear
// complementary filters on the special orthogonal group", IEEE TAC 2008,
// Eq. 32 with its integral term): the gyro is integrated,
//   q <- q (x) exp(0.5 (omega_body - b + k_p e) dt),   b <- b - k_i e dt,
// and the tilt is pulled toward the accelerometer with the error
//   e = (a_body / |a_body|) x (R_enu_body^T z_up),
// so e has no component about the vertical: yaw is the gyro's alone
// ("gyro-referenced yaw": it starts at zero and drifts with the gyro bias;
// the heading filter turns it into an azimuth).
//
// The integral term b estimates the gyro bias about the horizontal axes
// (e is horizontal, so b only learns the components perpendicular to the
// vertical; the heading filter estimates the vertical one). Without it a
// horizontal bias b_h holds the tilt off by about b_h (1/k_p + tau_g):
// 1 deg/s, a phone gyro after some minutes, tilts the level frame by 3
// degrees, which tilt compensation turns into up to 6 degrees of compass
// error that changes with the heading (no constant compass bias absorbs
// it). The loop (tilt error, bias error) is a second-order system with
// omega_n = sqrt(k_i) and damping k_p / (2 sqrt(k_i)); the defaults give
// a slow pole near k_i / k_p (~50 s), slow enough to average the gait.
//
// The accelerometer enters through a low-passed specific force g_body
// (time constant `gravity_tau_s`) that is rotated with the gyro between
// samples, g_body <- exp(-[omega]x dt) g_body + alpha (a_body - g_body),
// not through each sample's direction. Walking accelerations average out
// linearly in g_body; taking the direction sample by sample would rectify
// them: the antero-posterior acceleration is correlated with the vertical
// one over a step, so the mean of a_ap / (g + a_v) is not zero and the tilt
// would come out biased by about E[a_ap a_v] / g^2 (a degree for ordinary
// gaits, two degrees of compass heading at mid latitudes). Because g_body
// turns with the gyro, turns do not delay it. The correction is gated off
// while | |g_body| - g | exceeds a threshold (a sustained acceleration).
// The first accelerometer sample sets the initial tilt.
//
// Standing still gives the horizontal gyro bias directly: the integral
// term above learns it only with its slow pole (~50 s), and meanwhile a
// bias b_h holds the tilt off by b_h (1/k_p + tau_g). The simulated
// campus walker's 0.45 deg/s (x axis) tilted the level frame by 1-2
// degrees for the first minute, 3-5 degrees of compass error walking
// east, which the heading filter learnt as a compass bias and carried into
// the next building. So the filter also watches for stillness in blocks
// of `still_window_s`: a block is still when the gyro's norm stays under
// `still_gyro_max_radps` and the accelerometer norm's standard deviation
// under `still_acc_std_mps2` (QuietWindow, quiet_window.h: the test the
// navigator's still windows use too, with their own keys), and its mean
// specific force points within `still_tilt_change_max_rad` of the
// previous block's (a slow pitch at 1.5 deg/s passes the first two tests
// and was learnt as a 0.75 deg/s bias, 2 degrees of tilt, before this
// one). Over a run
// of consecutive still blocks the mean gyro rate is the bias (plus the
// earth's rate, 0.004 deg/s); its part perpendicular to the vertical
// replaces the integral term's estimate. The vertical part is left to the
// heading filter, as before, so the gyro-referenced yaw is unchanged.
//
// It is off by default (still_window_s = 0): on the benches it does not
// win overall. Measured at 278bb3d, with it on in the navigator (the Map
// matching bench's "still blocks" rows): campus tour matched mean 1.25 ->
// 1.06 m and heading RMS 1.88 -> 1.73 deg, demo DR 0.537 -> 0.491 m; but
// campus mapped-floor matched 0.405 -> 0.528 m, demo matched 0.455 ->
// 0.467 m, and (a one-off run with the default flipped) the demo route
// without a map, seed 1, 0.62 -> 3.07 m (dr-loop's worst closure 0.142 ->
// 0.144 %, residential max 7.27 -> 7.32 m). What remains of the tilt error
// is then the accelerometer's bias (the simulator's 0.05 m/s^2 per axis,
// 0.3 degrees; 0.4 on that demo seed), which the slow integral estimate
// had partly offset there by chance; the 1-2 degrees of compass error it
// makes taught the heading filter a wrong gyro bias while the building's
// disturbance rejected the compass (its heading ran 19 degrees off).
// An accelerometer bias from the device calibration would be the next step.
//
// Any device orientation works (waist unit, phone held in front, upright):
// the filter has no preferred body axis.
#pragma once

#include <cstddef>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "magmap/navcore/quiet_window.h"
#include "magmap/navcore/sensor_log.h"

namespace magmap {

struct AttitudeOptions {
  double tilt_gain_per_s = 0.5;       // k_p (1/s): time constant ~ 1/k_p of the tilt correction
  double gravity_tau_s = 1.0;         // low-pass of the specific force (several steps)
  double gate_acc_mps2 = 1.0;         // skip the correction when | |g_body| - g | exceeds this
  double gravity_mps2 = 9.80665;
  double init_window_s = 0.5;         // accelerometer averaging for the initial tilt
  // Initial alignment: a larger gain for the first seconds, so a start
  // while walking (the first sample is not gravity) converges quickly.
  double initial_gain_per_s = 4.0;
  double initial_period_s = 2.0;
  // Integral gain k_i (1/s^2) of the horizontal gyro-bias estimate; 0 turns
  // it off. It does not run during the initial alignment.
  double bias_gain_per_s2 = 0.01;
  double max_gyro_bias_radps = 0.1;   // |b| bound: beyond any MEMS gyro's bias
  // Still blocks that set the horizontal gyro bias (see above); a
  // still_window_s of 0 (the default) turns them off, 1 s is the tested value.
  double still_window_s = 0.0;
  double still_gyro_max_radps = 0.03;
  double still_acc_std_mps2 = 0.15;
  double still_tilt_change_max_rad = 0.0017453292519943296;  // 0.1 deg between blocks
};

class AttitudeEstimator {
 public:
  explicit AttitudeEstimator(const AttitudeOptions& options = {});

  // Sets the attitude from a specific force alone (tilt; yaw zero: the body
  // x axis projected on the horizontal points to the frame's north, or the
  // y axis when x is vertical).
  void InitializeFromAccel(const Eigen::Vector3d& acc_body_mps2);
  bool initialized() const { return initialized_; }
  // Seconds integrated since the initialisation.
  double time_since_init_s() const { return time_since_init_s_; }
  // Whether the initial alignment is over (tilt trustworthy for a compass).
  bool aligned() const { return initialized_ && time_since_init_s_ >= options_.initial_period_s; }

  // Propagates with the body angular rate over dt, applying the tilt
  // correction from the latest accelerometer sample.
  void Update(const Eigen::Vector3d& gyro_body_radps, const Eigen::Vector3d& acc_body_mps2,
              double dt_s);

  // The rotation from body to the (gyro-yaw) level frame: v_lvl = R v_body,
  // z up. Its x/y axes are east/north up to the unknown yaw.
  const Eigen::Quaterniond& q_lvl_body() const { return q_lvl_body_; }
  Eigen::Matrix3d R_lvl_body() const { return q_lvl_body_.toRotationMatrix(); }

  // Tilt only: R_lvl_body with its yaw removed (roll and pitch).
  Eigen::Matrix3d TiltOnly() const;
  // The horizontal gyro-bias estimate (body frame, rad/s): the integral
  // term's, or a still run's mean rate; its components are perpendicular
  // to the vertical the filter has seen.
  const Eigen::Vector3d& gyro_bias_body_radps() const { return bias_body_radps_; }
  // Seconds of the latest run of still blocks (0 while moving).
  double still_run_s() const { return run_.s; }

 private:
  // Accumulates the current still block; at its end decides on it and
  // sets the horizontal bias from the run (see the file comment).
  void ObserveStillness(const Eigen::Vector3d& gyro_body_radps, const Eigen::Vector3d& acc_body_mps2,
                        double dt_s);

  AttitudeOptions options_;
  Eigen::Quaterniond q_lvl_body_ = Eigen::Quaterniond::Identity();
  Eigen::Vector3d g_body_ = Eigen::Vector3d::Zero();  // low-passed specific force
  Eigen::Vector3d bias_body_radps_ = Eigen::Vector3d::Zero();
  bool initialized_ = false;
  double time_since_init_s_ = 0.0;
  // The current still block (raw gyro and specific-force sums, the quiet
  // test's statistics), the run of still blocks, and the previous quiet
  // block's mean specific-force direction.
  struct StillBlock {
    double s = 0.0;
    int n = 0;
    Eigen::Vector3d gyro_sum = Eigen::Vector3d::Zero(), acc_sum = Eigen::Vector3d::Zero();
    QuietWindow quiet;
  };
  struct StillRun {
    double s = 0.0;
    int n = 0;
    Eigen::Vector3d gyro_sum = Eigen::Vector3d::Zero();
  };
  StillBlock block_;
  StillRun run_;
  Eigen::Vector3d prev_block_dir_ = Eigen::Vector3d::UnitZ();
  bool have_prev_block_dir_ = false;
};

// An AttitudeEstimator run over a recorded log, one gyro sample at a time,
// each with the latest accelerometer sample at or before it: initialised
// from the accelerometer at the first gyro sample, no propagation over a
// repeated time stamp or a gap of `max_gap_s` or more (a gap's rotation is
// unknown; the tilt correction recovers from it). The offline users of the
// attitude (the survey track, the reference trajectory's dead reckoning)
// share it; `acc` must outlive it.
class LogAttitudeReplay {
 public:
  LogAttitudeReplay(const std::vector<Vec3Sample>& acc, const AttitudeOptions& options,
                    double max_gap_s = 0.5)
      : acc_(acc), estimator_(options), max_gap_s_(max_gap_s) {}

  // The next gyro sample (time order).
  void Advance(const Vec3Sample& gyro);
  const AttitudeEstimator& estimator() const { return estimator_; }

 private:
  const std::vector<Vec3Sample>& acc_;
  AttitudeEstimator estimator_;
  double max_gap_s_;
  std::size_t ia_ = 0;
  double prev_t_s_ = 0.0;
};

// Azimuth (rad, clockwise from the frame's y/north axis) of a body axis
// after rotation into a level frame: atan2(v_x, v_y) of R * axis. When the
// axis is within ~25 degrees of vertical its horizontal projection is
// ill-defined; `fallback_axis_body` (e.g. the screen normal of an upright
// phone) is used instead, signed so that the two agree in between.
double AxisAzimuth(const Eigen::Matrix3d& R_lvl_body, const Eigen::Vector3d& axis_body,
                   const Eigen::Vector3d& fallback_axis_body);

}  // namespace magmap
