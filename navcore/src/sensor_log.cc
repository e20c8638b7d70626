#include "magmap/navcore/sensor_log.h"

#include <algorithm>
#include <limits>

namespace magmap {

const char* AxisConventionName(AxisConvention a) {
  switch (a) {
    case AxisConvention::kAndroid: return "android";
    case AxisConvention::kFlu: return "flu";
    case AxisConvention::kFrd: return "frd";
    case AxisConvention::kUnknown: break;
  }
  return "unknown";
}

bool ParseAxisConvention(const std::string& text, AxisConvention* out) {
  for (AxisConvention a : {AxisConvention::kUnknown, AxisConvention::kAndroid,
                           AxisConvention::kFlu, AxisConvention::kFrd}) {
    if (text == AxisConventionName(a)) {
      *out = a;
      return true;
    }
  }
  return false;
}

std::size_t SensorLog::SampleBytes() const {
  return (acc_mps2.size() + gyro_radps.size() + mag_uT.size() + mag_raw_uT.size() +
          mag_bias_uT.size()) * sizeof(Vec3Sample) +
         pressure.size() * sizeof(PressureSample) + gnss.size() * sizeof(GnssFix) +
         reference.size() * sizeof(ReferencePoint) +
         orientation.size() * sizeof(OrientationSample);
}

namespace {
template <typename V>
void Span(const V& v, double* lo, double* hi) {
  if (v.empty()) return;
  *lo = std::min(*lo, v.front().t_s);
  *hi = std::max(*hi, v.back().t_s);
}
}  // namespace

double SensorLog::Duration_s() const {
  double lo = std::numeric_limits<double>::infinity(), hi = -lo;
  Span(acc_mps2, &lo, &hi);
  Span(gyro_radps, &lo, &hi);
  Span(mag_uT, &lo, &hi);
  Span(mag_raw_uT, &lo, &hi);
  Span(pressure, &lo, &hi);
  Span(gnss, &lo, &hi);
  Span(reference, &lo, &hi);
  Span(orientation, &lo, &hi);
  return hi >= lo ? hi - lo : 0.0;
}

bool SensorLog::Empty() const {
  return acc_mps2.empty() && gyro_radps.empty() && mag_uT.empty() && mag_raw_uT.empty() &&
         pressure.empty() && gnss.empty() && reference.empty() && orientation.empty();
}

void SensorLog::ShrinkToFit() {
  acc_mps2.shrink_to_fit();
  gyro_radps.shrink_to_fit();
  mag_uT.shrink_to_fit();
  mag_raw_uT.shrink_to_fit();
  mag_bias_uT.shrink_to_fit();
  pressure.shrink_to_fit();
  gnss.shrink_to_fit();
  reference.shrink_to_fit();
  orientation.shrink_to_fit();
}

}  // namespace magmap
