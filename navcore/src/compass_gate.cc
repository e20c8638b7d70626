#include "magmap/navcore/compass_gate.h"

#include <algorithm>
#include <cmath>

#include "magmap/navcore/frames.h"

namespace magmap {

const char* CompassDecisionName(CompassDecision d) {
  switch (d) {
    case CompassDecision::kFuse: return "fused";
    case CompassDecision::kRecover: return "recovered";
    case CompassDecision::kField: return "rejected_field";
    case CompassDecision::kSpread: return "rejected_spread";
    case CompassDecision::kChange: return "rejected_change";
    case CompassDecision::kInnovation: return "rejected_innovation";
    case CompassDecision::kNone: break;
  }
  return "none";
}

bool CompassGate::local_field_trusted() const {
  return options_.adaptive_field && local_t0_ >= 0.0 &&
         local_last_t_ - local_t0_ >= options_.local_min_time_s && local_mag_uT_ > 0.0 &&
         std::sqrt(local_mag_var_) <= options_.local_max_rel_std * local_mag_uT_;
}

void CompassGate::UpdateLocalField(double t_s, const CompassWindowStats& w) {
  // Exponential means with the window's time step (alpha = dt / (tau + dt));
  // the variance is the exponentially weighted one (West, "Updating mean and
  // variance estimates: an improved method", CACM 1979).
  if (local_t0_ < 0.0) {
    local_t0_ = local_last_t_ = t_s;
    local_mag_uT_ = w.magnitude_uT;
    local_incl_rad_ = w.inclination_rad;
    local_mag_var_ = 0.0;
    return;
  }
  const double dt = std::max(0.0, t_s - local_last_t_);
  local_last_t_ = t_s;
  const double alpha = dt / (options_.local_field_tau_s + dt);
  const double dm = w.magnitude_uT - local_mag_uT_;
  local_mag_uT_ += alpha * dm;
  local_mag_var_ = (1.0 - alpha) * (local_mag_var_ + alpha * dm * dm);
  local_incl_rad_ += alpha * (w.inclination_rad - local_incl_rad_);
}

CompassDecision CompassGate::Decide(double t_s, const CompassWindowStats& w, bool innovation_ok,
                                    bool change_test) {
  if (w.n == 0) return CompassDecision::kNone;
  CompassDecision d = CompassDecision::kFuse;
  const double mag_tol = options_.magnitude_tol_frac * w.expected_magnitude_uT +
                         2.0 * w.expected_magnitude_sigma_uT;
  bool field_ok =
      w.expected_magnitude_uT <= 0.0 ||
      (std::abs(w.magnitude_uT - w.expected_magnitude_uT) <= mag_tol &&
       std::abs(w.inclination_rad - w.expected_inclination_rad) <= options_.inclination_tol_rad);
  // The adaptive test judges the window against the local field as it was
  // before this window (a disturbance must not vouch for itself).
  // A window the trusted local field rejects stays out of it (a column
  // must not widen the spread that vouches for the field); rejections that
  // last longer than tau mean the local field itself changed (another
  // hall, another floor): it is learnt afresh.
  bool fold_in = true;
  if (!field_ok && local_field_trusted()) {
    field_ok = std::abs(w.magnitude_uT - local_mag_uT_) <=
                   options_.local_magnitude_tol_frac * local_mag_uT_ &&
               std::abs(w.inclination_rad - local_incl_rad_) <= options_.local_inclination_tol_rad;
    if (field_ok) {
      local_reject_since_t_ = -1.0;
    } else {
      if (local_reject_since_t_ < 0.0) local_reject_since_t_ = t_s;
      fold_in = false;
      if (t_s - local_reject_since_t_ > options_.local_field_tau_s) {
        local_t0_ = -1.0;
        local_reject_since_t_ = -1.0;
        fold_in = true;
      }
    }
  }
  if (fold_in) UpdateLocalField(t_s, w);
  const bool steady = w.spread_rad <= options_.spread_max_rad;
  bool unchanged = true;
  if (have_accepted_ && change_test) {
    const double allowed =
        options_.change_max_rad + options_.change_rate_rad_per_s * (t_s - last_accept_t_);
    unchanged = std::abs(WrapPi(w.offset_rad - last_offset_rad_)) <= allowed;
  }
  if (!field_ok) d = CompassDecision::kField;
  else if (!steady) d = CompassDecision::kSpread;
  else if (!unchanged) d = CompassDecision::kChange;
  else if (!innovation_ok) d = CompassDecision::kInnovation;

  if (d == CompassDecision::kFuse) {
    have_accepted_ = true;
    last_offset_rad_ = w.offset_rad;
    last_accept_t_ = t_s;
    reject_since_t_ = -1.0;
    return d;
  }
  // Recovery: steady compass (no spread) whose offset has stopped moving,
  // rejected for long enough -> trust it again, with inflated variance.
  if (reject_since_t_ < 0.0) {
    reject_since_t_ = t_s;
    last_steady_offset_rad_ = w.offset_rad;
  }
  const bool stays = steady && std::abs(WrapPi(w.offset_rad - last_steady_offset_rad_)) <=
                                   options_.change_max_rad;
  last_steady_offset_rad_ = w.offset_rad;
  if (!stays) {
    reject_since_t_ = t_s;  // restart the clock: the compass is still moving
    return d;
  }
  if (t_s - reject_since_t_ >= options_.recovery_s) {
    have_accepted_ = true;
    last_offset_rad_ = w.offset_rad;
    last_accept_t_ = t_s;
    reject_since_t_ = -1.0;
    return CompassDecision::kRecover;
  }
  return d;
}

}  // namespace magmap
