#include "magmap/navcore/step_length.h"

#include <algorithm>
#include <cmath>

namespace magmap {

double StepLengthModel::Length(const StepEvent& step) const {
  double l = 0.0;
  if (kind == StepLengthModelKind::kWeinberg) {
    l = weinberg_k * std::pow(std::max(0.0, step.acc_max_mps2 - step.acc_min_mps2), 0.25);
  } else {
    l = a_m + b_m_per_hz * step.frequency_hz + c_m_per_var * step.acc_variance;
  }
  return std::clamp(l, min_length_m, max_length_m);
}

const char* StepLengthModelName(StepLengthModelKind k) {
  return k == StepLengthModelKind::kWeinberg ? "weinberg" : "linear";
}

bool ParseStepLengthModel(const std::string& text, StepLengthModelKind* out) {
  if (text == "linear") *out = StepLengthModelKind::kLinear;
  else if (text == "weinberg") *out = StepLengthModelKind::kWeinberg;
  else return false;
  return true;
}

}  // namespace magmap
