#include "magmap/navcore/compass_gate.h"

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

CompassDecision CompassGate::Decide(double t_s, const CompassWindowStats& w, bool innovation_ok) {
  if (w.n == 0) return CompassDecision::kNone;
  CompassDecision d = CompassDecision::kFuse;
  const double mag_tol = options_.magnitude_tol_frac * w.expected_magnitude_uT +
                         2.0 * w.expected_magnitude_sigma_uT;
  const bool field_ok =
      w.expected_magnitude_uT <= 0.0 ||
      (std::abs(w.magnitude_uT - w.expected_magnitude_uT) <= mag_tol &&
       std::abs(w.inclination_rad - w.expected_inclination_rad) <= options_.inclination_tol_rad);
  const bool steady = w.spread_rad <= options_.spread_max_rad;
  bool unchanged = true;
  if (have_accepted_) {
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
