// ValidateLog(): the checks every log goes through after its reader, and the
// stream statistics (timing, norms) that the checks and `magmap log info`
// share.
//
// Policy (docs/formats.md, "Validation"):
//   - Samples with a NaN or infinite value or time are removed ("nan"). The
//     readers already reject such lines with their line number; this catches
//     logs built in memory (the simulator, tests).
//   - Samples with a time more than 1e7 s from their stream's median, or
//     an IMU or magnetometer value no sensor gives, are removed ("range";
//     InRange).
//   - Time order: a stream that is not sorted is stably sorted
//     ("non_monotonic"); after sorting, a sample identical to its
//     predecessor (same time, same values) is dropped ("duplicate"), one with
//     the same time and different values is kept ("duplicate_time"). When the
//     reader already reported a kind for a stream (with line numbers), the
//     validation does not report it again.
//   - Gaps: intervals longer than gap_factor x the stream's median interval
//     ("gap"), for the sampled streams (IMU, pressure, orientation); GNSS
//     fixes and reference points are sparse by nature.
//   - Saturation: an axis whose extreme value |v| = max is held for
//     kMinSaturatedRun or more consecutive samples, with that extreme at
//     least kSaturationOverMedian x the axis' median |v| (a pinned sensor
//     output, not a device at rest) ("saturated").
//   - Units, from robust medians (the earth field is 25-65 uT; gravity
//     9.81 m/s^2): the magnetometer in nT or gauss, the accelerometer in g,
//     the gyroscope in deg/s, the barometer in Pa or kPa ("unit").
// All of these are reported through the ProblemSink (so --strict stops at
// the first); nothing else drops a sample that has a finite, in-range time
// and values and differs from its neighbour.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <string>
#include <vector>

#include "log_text.h"
#include "magmap/navcore/log_io.h"

namespace magmap {

namespace {

using internal::logtext::FormatTime;
using internal::logtext::kAccField;
using internal::logtext::kGnssField;
using internal::logtext::kGyroField;
using internal::logtext::kMagBiasField;
using internal::logtext::kMagField;
using internal::logtext::kMagRawField;
using internal::logtext::kOrientationField;
using internal::logtext::kPressureField;
using internal::logtext::kReferenceField;
using internal::logtext::SameSample;

// Run of identical values at the extreme that counts as saturation, and how
// far above the axis' typical magnitude that extreme must be. At 50 Hz,
// 5 samples are 0.1 s of a sensor output that does not move at all at the
// end of its range; a device at rest repeats its values too, but then the
// extreme is its typical value (ratio ~1), hence the second condition.
constexpr std::size_t kMinSaturatedRun = 5;
constexpr double kSaturationOverMedian = 1.5;
// Fewer samples than this give no meaningful median period or unit check.
constexpr std::size_t kMinSamplesForStatistics = 10;

// Magnetometer: the geomagnetic field is 25-65 uT at the surface (WMM);
// indoors, disturbances and a raw sensor's hard iron (hundreds of uT on
// phones, e.g. the ILC 2020 OPPO: ~350 uT raw) widen that. Phone
// magnetometer ranges end near 4900 uT (AKM AK09911), so a median above
// kMagNanoTeslaMin_uT can only be nT; a median between kMagGaussMin and
// kMagGaussMax "uT" is the earth field in gauss (0.25-0.65 G).
constexpr double kMagNanoTeslaMin_uT = 5000.0;
constexpr double kMagGaussMin = 0.1;
constexpr double kMagGaussMax = 5.0;
// Accelerometer: the median |a| of a hand-held or worn device is gravity,
// 9.81 m/s^2; in g it is ~1.
constexpr double kAccGravityMin_mps2 = 4.0;
constexpr double kAccGravityMax_mps2 = 20.0;
constexpr double kAccInGMin = 0.5;
constexpr double kAccInGMax = 2.0;
// Gyroscope: MEMS gyroscopes end at 2000 deg/s = 34.9 rad/s; a 99th
// percentile above this is deg/s.
constexpr double kGyroDegPerSecondMin = 40.0;
// Barometer: surface pressure is 300-1100 hPa (Everest to the Dead Sea).
constexpr double kPressureMin_hPa = 300.0;
constexpr double kPressureMax_hPa = 1100.0;

std::string Fmt(const char* format, double v) {
  char buf[64];
  std::snprintf(buf, sizeof(buf), format, v);
  return buf;
}

bool AlreadyReported(const std::vector<LogProblem>& problems, const char* kind, const char* field) {
  for (const LogProblem& p : problems)
    if (p.kind == kind && p.field == field) return true;
  return false;
}

bool Finite(const Vec3Sample& s) { return std::isfinite(s.t_s) && s.v.allFinite(); }
bool Finite(const PressureSample& s) {
  // The temperature is optional (NaN absent) but never infinite.
  return std::isfinite(s.t_s) && std::isfinite(s.pressure_hPa) && !std::isinf(s.temperature_C);
}
bool Finite(const GnssFix& s) {
  return std::isfinite(s.t_s) && std::isfinite(s.lat_deg) && std::isfinite(s.lon_deg) &&
         !std::isinf(s.height_m) && !std::isinf(s.h_accuracy_m) && !std::isinf(s.speed_mps) &&
         !std::isinf(s.course_deg) && !std::isinf(s.hdop);
}
bool Finite(const ReferencePoint& s) {
  if (!std::isfinite(s.t_s)) return false;
  if (s.has_latlon && !(std::isfinite(s.lat_deg) && std::isfinite(s.lon_deg))) return false;
  if (s.has_local && !(std::isfinite(s.east_m) && std::isfinite(s.north_m))) return false;
  return !std::isinf(s.up_m);
}
bool Finite(const OrientationSample& s) { return std::isfinite(s.t_s) && s.q_wxyz.allFinite(); }

// Beyond these a sample is no reading (a typo, a corrupted field): a time
// 1e9 s away from the rest had hung the time-window loops downstream, a
// gyro of 1e308 rad/s had turned the trajectory into NaN. The time is
// judged against the stream's median time, so a stream stamped in absolute
// seconds (a column map's `time_origin: zero`) keeps its samples. The value
// limits leave room for every unit the `unit` check reports (nT, deg/s,
// mm/s^2: 1 g is 9807 mm/s^2).
constexpr double kMaxTimeFromMedian_s = 1e7;  // 116 days
template <typename Sample>
bool InRange(const Sample& s, double, double t_median_s) {
  return std::fabs(s.t_s - t_median_s) <= kMaxTimeFromMedian_s;
}
bool InRange(const Vec3Sample& s, double max_abs_value, double t_median_s) {
  return std::fabs(s.t_s - t_median_s) <= kMaxTimeFromMedian_s &&
         s.v.cwiseAbs().maxCoeff() <= max_abs_value;
}

// The order and duplicate checks of one stream (see the policy above).
template <typename Sample>
void CheckStream(std::vector<Sample>& v, const char* field, SensorLog& log, ProblemSink& sink,
                 double max_abs_value = std::numeric_limits<double>::infinity()) {
  // 1. Non-finite samples (the readers reject them, so usually none: look
  // before moving anything).
  const bool all_finite =
      std::all_of(v.begin(), v.end(), [](const Sample& s) { return Finite(s); });
  if (!all_finite) {
    const auto finite_end =
        std::stable_partition(v.begin(), v.end(), [](const Sample& s) { return Finite(s); });
    const std::size_t non_finite = static_cast<std::size_t>(v.end() - finite_end);
    v.erase(finite_end, v.end());
    sink.Report(0, field, "nan",
                std::to_string(non_finite) + " samples with NaN or infinite values removed",
                non_finite);
  }
  // 1b. Times or values no sensor gives (see InRange).
  double t_median_s = 0.0;
  if (!v.empty()) {
    std::vector<double> t(v.size());
    for (std::size_t i = 0; i < v.size(); ++i) t[i] = v[i].t_s;
    const auto mid = t.begin() + static_cast<std::ptrdiff_t>(t.size() / 2);
    std::nth_element(t.begin(), mid, t.end());
    t_median_s = *mid;
  }
  const auto in_range = [&](const Sample& x) { return InRange(x, max_abs_value, t_median_s); };
  if (!std::all_of(v.begin(), v.end(), in_range)) {
    const auto kept_end = std::stable_partition(v.begin(), v.end(), in_range);
    const std::size_t bad = static_cast<std::size_t>(v.end() - kept_end);
    v.erase(kept_end, v.end());
    const std::string what = std::isfinite(max_abs_value)
                                 ? " or a value beyond " + Fmt("%g", max_abs_value)
                                 : std::string();
    sink.Report(0, field, "range",
                std::to_string(bad) + " samples with a time more than 1e7 s from the stream's median" +
                    what + " removed",
                bad);
  }
  // 2. Order.
  std::size_t inversions = 0;
  for (std::size_t i = 1; i < v.size(); ++i)
    if (v[i].t_s < v[i - 1].t_s) ++inversions;
  if (inversions > 0) {
    if (!AlreadyReported(log.problems, "non_monotonic", field)) {
      sink.Report(0, field, "non_monotonic",
                  std::to_string(inversions) +
                      " samples earlier than their predecessor; the stream was sorted",
                  inversions);
    }
    std::stable_sort(v.begin(), v.end(),
                     [](const Sample& a, const Sample& b) { return a.t_s < b.t_s; });
  }
  // 3. Duplicates (adjacent after sorting).
  std::size_t dropped = 0, same_time = 0;
  std::size_t out = 0;
  bool any_equal_times = false;
  for (std::size_t i = 1; i < v.size() && !any_equal_times; ++i)
    any_equal_times = v[i].t_s == v[i - 1].t_s;
  if (!any_equal_times) return;
  for (std::size_t i = 0; i < v.size(); ++i) {
    if (out > 0 && v[i].t_s == v[out - 1].t_s) {
      if (SameSample(v[i], v[out - 1])) {
        ++dropped;
        continue;
      }
      ++same_time;
    }
    if (out != i) v[out] = std::move(v[i]);
    ++out;
  }
  v.resize(out);
  if (dropped > 0 && !AlreadyReported(log.problems, "duplicate", field)) {
    sink.Report(0, field, "duplicate",
                std::to_string(dropped) +
                    " samples repeat their predecessor (same time, same values); dropped",
                dropped);
  }
  if (same_time > 0 && !AlreadyReported(log.problems, "duplicate_time", field)) {
    sink.Report(
        0, field, "duplicate_time",
        std::to_string(same_time) + " samples share their time with a different sample; all kept",
        same_time);
  }
}

template <typename Sample>
void CheckGaps(const std::vector<Sample>& v, const char* field, const ReadOptions& options,
               ProblemSink& sink) {
  if (v.size() < kMinSamplesForStatistics) return;
  const StreamTiming t = ComputeStreamTiming(StreamTimes(v), options.gap_factor);
  if (t.gaps == 0) return;
  sink.Report(0, field, "gap",
              std::to_string(t.gaps) + " gaps longer than " + Fmt("%g", options.gap_factor) +
                  " x the median period " + Fmt("%.4g", t.median_period_s) + " s; the longest " +
                  Fmt("%.3f", t.longest_gap_s) +
                  " s, the first at t = " + FormatTime(t.first_gap_t_s),
              t.gaps);
}

double Median(std::vector<double> x) {
  if (x.empty()) return NAN;
  const auto mid = x.begin() + static_cast<std::ptrdiff_t>(x.size() / 2);
  std::nth_element(x.begin(), mid, x.end());
  return *mid;
}

double Quantile(std::vector<double> x, double q) {
  if (x.empty()) return NAN;
  const auto k = x.begin() + static_cast<std::ptrdiff_t>(q * static_cast<double>(x.size() - 1));
  std::nth_element(x.begin(), k, x.end());
  return *k;
}

void CheckSaturation(const std::vector<Vec3Sample>& v, const char* field, const char* unit,
                     ProblemSink& sink) {
  if (v.size() < kMinSamplesForStatistics) return;
  static const char* kAxis[3] = {"x", "y", "z"};
  for (int k = 0; k < 3; ++k) {
    double max_abs = 0.0;
    for (const Vec3Sample& s : v) max_abs = std::max(max_abs, std::abs(s.v[k]));
    if (max_abs == 0.0) continue;
    std::size_t pinned = 0;
    double first_t = NAN;
    for (std::size_t i = 0; i < v.size();) {
      if (std::abs(v[i].v[k]) != max_abs) {
        ++i;
        continue;
      }
      std::size_t j = i + 1;
      while (j < v.size() && v[j].v[k] == v[i].v[k]) ++j;
      if (j - i >= kMinSaturatedRun) {
        pinned += j - i;
        if (std::isnan(first_t)) first_t = v[i].t_s;
      }
      i = j;
    }
    if (pinned == 0) continue;
    // Only now the median (the common case, no pinned run, skips it).
    std::vector<double> mags;
    mags.reserve(v.size());
    for (const Vec3Sample& s : v) mags.push_back(std::abs(s.v[k]));
    if (max_abs < kSaturationOverMedian * Median(std::move(mags))) continue;
    sink.Report(0, field, "saturated",
                std::to_string(pinned) + " samples of axis " + kAxis[k] + " pinned at +/-" +
                    Fmt("%.6g", max_abs) + " " + unit +
                    " (the sensor's range?), the first at t = " + FormatTime(first_t),
                pinned);
  }
}

std::vector<double> Norms(const std::vector<Vec3Sample>& v) {
  std::vector<double> n;
  n.reserve(v.size());
  for (const Vec3Sample& s : v) n.push_back(s.v.norm());
  return n;
}

void CheckMagUnit(const std::vector<Vec3Sample>& v, const char* field, ProblemSink& sink) {
  if (v.size() < kMinSamplesForStatistics) return;
  const double m = Median(Norms(v));
  const std::string median = "median field magnitude " + Fmt("%.4g", m) + " uT";
  if (m >= kMagNanoTeslaMin_uT) {
    sink.Report(0, field, "unit",
                median + " looks like nT; the earth field is 25-65 uT (divide by 1000)", v.size());
  } else if (m >= kMagGaussMin && m <= kMagGaussMax) {
    sink.Report(0, field, "unit",
                median +
                    " looks like gauss; the earth field is 25-65 uT = 0.25-0.65 G "
                    "(multiply by 100)",
                v.size());
  } else if (m < kMagGaussMin) {
    sink.Report(0, field, "unit",
                median + " is far below the earth field of 25-65 uT (tesla or mT?)", v.size());
  }
}

void CheckAccUnit(const std::vector<Vec3Sample>& v, ProblemSink& sink) {
  if (v.size() < kMinSamplesForStatistics) return;
  const double m = Median(Norms(v));
  if (m >= kAccGravityMin_mps2 && m <= kAccGravityMax_mps2) return;
  const std::string median = "median |acc| " + Fmt("%.4g", m) + " m/s^2";
  if (m >= kAccInGMin && m <= kAccInGMax) {
    sink.Report(0, kAccField, "unit",
                median +
                    " looks like g; gravity is 9.81 m/s^2 (multiply by 9.80665), "
                    "unless gravity was removed",
                v.size());
  } else {
    sink.Report(0, kAccField, "unit",
                median + " is far from gravity (9.81 m/s^2): wrong unit, or gravity removed?",
                v.size());
  }
}

void CheckGyroUnit(const std::vector<Vec3Sample>& v, ProblemSink& sink) {
  if (v.size() < kMinSamplesForStatistics) return;
  const double p99 = Quantile(Norms(v), 0.99);
  if (p99 > kGyroDegPerSecondMin) {
    sink.Report(0, kGyroField, "unit",
                "99th percentile |gyro| " + Fmt("%.4g", p99) +
                    " rad/s is beyond any MEMS gyroscope's range (34.9 rad/s = 2000 deg/s): "
                    "looks like deg/s (multiply by pi/180)",
                v.size());
  }
}

void CheckPressureUnit(const std::vector<PressureSample>& v, ProblemSink& sink) {
  if (v.size() < kMinSamplesForStatistics) return;
  std::vector<double> p;
  p.reserve(v.size());
  for (const PressureSample& s : v) p.push_back(s.pressure_hPa);
  const double m = Median(std::move(p));
  if (m >= kPressureMin_hPa && m <= kPressureMax_hPa) return;
  std::string hint = "wrong unit?";
  if (m >= 100.0 * kPressureMin_hPa && m <= 100.0 * kPressureMax_hPa) hint = "looks like Pa";
  if (m >= 0.1 * kPressureMin_hPa && m <= 0.1 * kPressureMax_hPa) hint = "looks like kPa";
  sink.Report(0, kPressureField, "unit",
              "median pressure " + Fmt("%.6g", m) +
                  " hPa is outside the surface range 300-1100 hPa: " + hint,
              v.size());
}

}  // namespace

StreamTiming ComputeStreamTiming(const std::vector<double>& t_s, double gap_factor) {
  StreamTiming out;
  out.count = t_s.size();
  if (t_s.empty()) return out;
  out.first_t_s = t_s.front();
  out.last_t_s = t_s.back();
  out.duration_s = out.last_t_s - out.first_t_s;
  if (t_s.size() < 2) return out;
  if (out.duration_s > 0.0) out.rate_hz = static_cast<double>(t_s.size() - 1) / out.duration_s;
  std::vector<double> dt;
  dt.reserve(t_s.size() - 1);
  for (std::size_t i = 1; i < t_s.size(); ++i) {
    const double d = t_s[i] - t_s[i - 1];
    if (d > 0.0) dt.push_back(d);
  }
  if (dt.empty()) return out;
  out.median_period_s = Median(dt);
  const double limit = gap_factor * out.median_period_s;
  for (std::size_t i = 1; i < t_s.size(); ++i) {
    const double d = t_s[i] - t_s[i - 1];
    if (d > limit) {
      if (out.gaps == 0) out.first_gap_t_s = t_s[i - 1];
      ++out.gaps;
      out.longest_gap_s = std::max(out.longest_gap_s, d);
    }
  }
  return out;
}

NormStats ComputeNormStats(const std::vector<Vec3Sample>& samples) {
  NormStats s;
  if (samples.empty()) return s;
  std::vector<double> n = Norms(samples);
  s.min = *std::min_element(n.begin(), n.end());
  s.max = *std::max_element(n.begin(), n.end());
  s.median = Median(std::move(n));
  return s;
}

void ValidateLog(SensorLog& log, ProblemSink& sink, const ReadOptions& options) {
  // Value limits: 1e6 m/s^2 (1e5 g), 1e4 rad/s, 1e7 uT (10 T).
  CheckStream(log.acc_mps2, kAccField, log, sink, 1e6);
  CheckStream(log.gyro_radps, kGyroField, log, sink, 1e4);
  CheckStream(log.mag_uT, kMagField, log, sink, 1e7);
  CheckStream(log.mag_raw_uT, kMagRawField, log, sink, 1e7);
  CheckStream(log.mag_bias_uT, kMagBiasField, log, sink, 1e7);
  CheckStream(log.pressure, kPressureField, log, sink);
  CheckStream(log.gnss, kGnssField, log, sink);
  CheckStream(log.reference, kReferenceField, log, sink);
  CheckStream(log.orientation, kOrientationField, log, sink);

  CheckGaps(log.acc_mps2, kAccField, options, sink);
  CheckGaps(log.gyro_radps, kGyroField, options, sink);
  CheckGaps(log.mag_uT, kMagField, options, sink);
  CheckGaps(log.mag_raw_uT, kMagRawField, options, sink);
  CheckGaps(log.pressure, kPressureField, options, sink);
  CheckGaps(log.orientation, kOrientationField, options, sink);

  CheckSaturation(log.acc_mps2, kAccField, "m/s^2", sink);
  CheckSaturation(log.gyro_radps, kGyroField, "rad/s", sink);
  CheckSaturation(log.mag_uT, kMagField, "uT", sink);
  CheckSaturation(log.mag_raw_uT, kMagRawField, "uT", sink);

  CheckMagUnit(log.mag_uT, kMagField, sink);
  CheckMagUnit(log.mag_raw_uT, kMagRawField, sink);
  CheckAccUnit(log.acc_mps2, sink);
  CheckGyroUnit(log.gyro_radps, sink);
  CheckPressureUnit(log.pressure, sink);
}

}  // namespace magmap
