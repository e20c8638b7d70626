// When to use a compass measurement: the gate between the magnetometer and
// the heading filter (the "control" half, kept apart from the update math
// in pdr_ekf.h, as PX4 keeps mag_control apart from mag_fusion).
//
// Over a window (one step, or one second while standing) the navigator
// collects, per magnetometer sample, the compass azimuth minus the
// gyro-integrated azimuth, c_i = wrap(psi_compass_i - psi_gyro_i). An
// undisturbed compass gives a constant c (the gyro cannot be bent by
// steel); a disturbed one makes c wander as the walker moves through the
// disturbance. The gate rejects a window when
//   - the field magnitude or inclination is far from what the reference
//     (the map, or the global model) expects there          -> kField
//   - c spreads within the window                             -> kSpread
//   - c moved since the last accepted window faster than the gyro bias
//     could explain                                           -> kChange
//   - the innovation fails the filter's chi^2 test            -> kInnovation
// and has a recovery path: when the compass has been rejected for
// `recovery_s` while it stays steady (no spread, no change), it is fused
// with an inflated variance, so rejection never lasts forever.
#pragma once

namespace magmap {

enum class CompassDecision { kFuse, kRecover, kField, kSpread, kChange, kInnovation, kNone };
const char* CompassDecisionName(CompassDecision d);  // "fused", "recovered", "rejected_field", ...
inline bool IsFused(CompassDecision d) {
  return d == CompassDecision::kFuse || d == CompassDecision::kRecover;
}

struct CompassGateOptions {
  double magnitude_tol_frac = 0.10;     // | |m| - F_exp | / F_exp
  double inclination_tol_rad = 0.10;    // ~6 degrees
  double spread_max_rad = 0.07;         // circular std of c in a window (~4 degrees)
  double change_max_rad = 0.06;         // |c - c_last_accepted| allowed (~3.4 degrees) ...
  double change_rate_rad_per_s = 0.002; // ... plus this much per second since then
  double recovery_s = 60.0;            // longer than a walk past a steel wall
  double recovery_var_factor = 4.0;
};

struct CompassWindowStats {
  int n = 0;
  double offset_rad = 0.0;      // circular mean of c
  double spread_rad = 0.0;      // circular standard deviation of c
  double magnitude_uT = 0.0;    // mean |m|
  double inclination_rad = 0.0; // mean inclination of m
  double expected_magnitude_uT = 0.0;
  double expected_inclination_rad = 0.0;
  double expected_magnitude_sigma_uT = 0.0;
};

class CompassGate {
 public:
  explicit CompassGate(const CompassGateOptions& options = {}) : options_(options) {}

  // Decides on a window at time t_s; innovation_ok says whether the
  // filter's chi^2 test passed. Remembers accepted windows.
  CompassDecision Decide(double t_s, const CompassWindowStats& w, bool innovation_ok);

  const CompassGateOptions& options() const { return options_; }

 private:
  CompassGateOptions options_;
  bool have_accepted_ = false;
  double last_offset_rad_ = 0.0;
  double last_accept_t_ = 0.0;
  double reject_since_t_ = -1.0;  // start of the current run of rejections
  double last_steady_offset_rad_ = 0.0;
};

}  // namespace magmap
