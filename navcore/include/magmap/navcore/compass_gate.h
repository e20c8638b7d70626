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
// Indoors the expectation itself can be wrong everywhere: a building's
// steel lowers |F| from the model's 48 uT to 31 uT over whole floors, and
// a gate against the model alone rejects every window. The adaptive field
// test compares a window that fails the model test with a running local
// estimate instead (exponential means of |m| and of the inclination over
// `local_field_tau_s`, and the running spread of |m|): once the local
// field has been seen for `local_min_time_s` and is stable (relative std
// below `local_max_rel_std`), a window within `local_magnitude_tol_frac`
// and `local_inclination_tol_rad` of it passes the field test. A
// disturbance that comes and goes (a steel column, a car) still departs
// from the local estimate and is rejected; the spread, change and
// innovation tests apply as always.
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
  // Adaptive field test (see above); false: the expectation alone.
  bool adaptive_field = true;
  double local_field_tau_s = 20.0;
  double local_min_time_s = 10.0;
  double local_max_rel_std = 0.04;
  double local_magnitude_tol_frac = 0.05;
  double local_inclination_tol_rad = 0.06;  // ~3.4 degrees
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
  // filter's chi^2 test passed. Remembers accepted windows. With
  // `change_test` false the kChange test is skipped: where the site map
  // supplies the local deviation, c moving with position is what the map
  // already removed, and what the map does not explain is left to the
  // innovation test, whose variance holds the map's uncertainty and the
  // position uncertainty across the deviation gradient.
  CompassDecision Decide(double t_s, const CompassWindowStats& w, bool innovation_ok,
                         bool change_test = true);

  const CompassGateOptions& options() const { return options_; }
  // The running local field (uT, rad) and whether it is trusted now.
  double local_magnitude_uT() const { return local_mag_uT_; }
  double local_inclination_rad() const { return local_incl_rad_; }
  bool local_field_trusted() const;

 private:
  void UpdateLocalField(double t_s, const CompassWindowStats& w);

  CompassGateOptions options_;
  bool have_accepted_ = false;
  double last_offset_rad_ = 0.0;
  double last_accept_t_ = 0.0;
  double reject_since_t_ = -1.0;  // start of the current run of rejections
  double last_steady_offset_rad_ = 0.0;
  // Running local field.
  double local_t0_ = -1.0, local_last_t_ = -1.0;
  double local_mag_uT_ = 0.0, local_incl_rad_ = 0.0, local_mag_var_ = 0.0;
  double local_reject_since_t_ = -1.0;
};

}  // namespace magmap
