// IPIN competition / GetSensorData logfiles (LOPSI, CAR-CSIC; the format of
// the IPIN indoor-localisation competitions' smartphone tracks): reader and
// writer.
//
// A logfile is text, one reading per line, `;`-separated, the first field a
// 4-letter tag; `%` lines are a free-text header (phone, format description).
// Every reading carries the AppTimestamp (s, set by the app on arrival,
// common to all sensors, ~0 at the log start); sensors add a
// SensorTimestamp (s since boot, set by the sensor, whose differences are
// the true sampling intervals).
//
// Time base: t_s = SensorTimestamp - D, with
//     D = max_i (SensorTimestamp_i - AppTimestamp_i)
// over the samples of the inertial, pressure and AHRS streams. The arrival
// time is App_i = Sensor_i - D0 + latency_i with latency >= 0, so D is the
// clock offset D0 less the smallest latency seen: t_s keeps the sensor's
// accurate sampling intervals (AppTimestamp is delivered in bursts: 3 ms
// apart for samples taken 20 ms apart at the start of the real files) and
// lives on the AppTimestamp's time base, where the POSI reference points
// are (their Timestamp is an AppTimestamp). One D serves all streams when
// their offsets agree within kClockTolerance_s (one boot clock, as in every
// real file here: within 5 ms), else each stream gets its own. Samples whose
// offset is more than kClockTolerance_s from the stream's median are left
// out of D (a corrupted timestamp must not shift every other sample) and
// reported ("clock"). t_s may start slightly below 0 (by the smallest
// latency).
//
// Absolute time: a GNSS line's SensorTimestamp is the fix's Unix time, so
// start_unix_s (the Unix time of AppTimestamp 0) is max_i (fix_i - App_i),
// by the same latency argument, and a fix's t_s = fix - start_unix_s.
// Without GNSS, the header's "Date of creation" (whole seconds, and minutes
// away from the first sample in the real files) is the fallback. GetSensorData
// repeats a fix on several lines (same fix time and values, the satellite
// count aside); the repeats are counted in skipped_tags as "GNSS repeated fix", not kept as
// samples.
//
// Streams: ACCE -> acc (m/s^2), GYRO -> gyro (rad/s), MAGN -> mag (uT,
// Android's calibrated TYPE_MAGNETIC_FIELD: mag_calibrated), PRES ->
// pressure (mbar = hPa), AHRS -> orientation (its rotation vector x, y, z ->
// quaternion; the Euler angles are not used), GNSS -> gnss (lat, lon,
// altitude as height, bearing as course, accuracy, speed, satellites in
// use), POSI -> reference (lat, lon, floor; the counter as label). Other
// tags (WIFI, BLE4, LIGH, SOUN, PROX, ...) are counted in skipped_tags.
// The MAGN header line's stray ';' ("Mag_X(uT);;Mag_Y(uT)") does not
// matter: the reader follows the data lines, never the header.
//
// The writer produces the same layout with AppTimestamp = SensorTimestamp =
// t_s, so reading it back gives D = 0 and the same times; "% magmap KEY:
// VALUE" header lines carry what GetSensorData has no place for
// (start_unix_s, axes, mag_calibrated).
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <string>
#include <string_view>
#include <vector>

#include "log_text.h"
#include "magmap/navcore/errors.h"
#include "magmap/navcore/time.h"
#include "readers.h"

namespace magmap::internal {

namespace {

namespace lt = logtext;

// Offsets (SensorTimestamp - AppTimestamp) within this of each other belong
// to one clock. Delivery latency on phones is tens of ms; a second is far
// beyond it and far below the hours between boot and a recording.
constexpr double kClockTolerance_s = 1.0;
// A GNSS SensorTimestamp below this is not a Unix time (2001-09-09), e.g.
// a file written without an absolute start.
constexpr double kMinUnixTime_s = 1e9;
// Fix times more than this from the median offset are stale or corrupt and
// do not define start_unix_s.
constexpr double kGnssOffsetTolerance_s = 10.0;
constexpr std::size_t kMaxFields = 16;
// Resolution of the re-based sensor times (see Rebase) and of GNSS times:
// a double holds a Unix time of ~1.7e9 s to 0.24 us, so fix - start is
// rounded to 1 us (fix times are whole ms on Android).
// Given as ticks per second, so that round(t * ticks) / ticks is the
// double nearest to the decimal (both operands exact, the quotient
// correctly rounded).
constexpr double kRebasedTicksPerSecond = 1e9;
constexpr double kGnssTicksPerSecond = 1e6;

double RoundTo(double t_s, double ticks_per_s) {
  return std::round(t_s * ticks_per_s) / ticks_per_s;
}

double MedianOf(std::vector<double> x) {
  const auto mid = x.begin() + static_cast<std::ptrdiff_t>(x.size() / 2);
  std::nth_element(x.begin(), mid, x.end());
  return *mid;
}

// A stream being read: samples with t_s = SensorTimestamp for now, and the
// AppTimestamp of each (for the offset).
template <typename Sample>
struct PendingStream {
  std::vector<Sample>* samples;
  const char* field;
  std::vector<double> app_s;
};

// Offset D of one stream, robust to corrupted timestamps; NaN when empty.
template <typename Sample>
double StreamOffset(const PendingStream<Sample>& s, std::size_t* outliers) {
  *outliers = 0;
  if (s.samples->empty()) return NAN;
  std::vector<double> d(s.samples->size());
  for (std::size_t i = 0; i < d.size(); ++i) d[i] = (*s.samples)[i].t_s - s.app_s[i];
  const double median = MedianOf(d);
  double best = -INFINITY;
  for (double x : d) {
    if (std::abs(x - median) > kClockTolerance_s) {
      ++*outliers;
      continue;
    }
    best = std::max(best, x);
  }
  return best;
}

// Same position, height, course, accuracy and speed: the satellite count may
// change between two deliveries of one fix.
bool SameFix(const GnssFix& a, const GnssFix& b) {
  GnssFix b_with_a_count = b;
  b_with_a_count.satellites = a.satellites;
  return logtext::SameSample(a, b_with_a_count);
}

struct RawGnss {
  double app_s = NAN;
  double fix_s = NAN;  // the SensorTimestamp as written
  GnssFix fix;
};

// "Wed Jun 14 10:00:58 GMT+02:00 2023" -> Unix seconds; false when it is not that.
bool ParseCreationDate(std::string_view text, double* unix_s) {
  static const char* kMonths[12] = {"Jan", "Feb", "Mar", "Apr", "May", "Jun",
                                    "Jul", "Aug", "Sep", "Oct", "Nov", "Dec"};
  std::string_view tok[8];
  std::size_t n = 0;
  while (n < 8) {
    text = lt::Trim(text);
    if (text.empty()) break;
    const std::size_t sp = text.find_first_of(" \t");
    tok[n++] = text.substr(0, sp);
    if (sp == std::string_view::npos) break;
    text.remove_prefix(sp);
  }
  if (n != 6) return false;
  int month = 0;
  for (int m = 0; m < 12; ++m)
    if (tok[1] == kMonths[m]) month = m + 1;
  std::int64_t day, year, hh, mm, ss;
  const std::string_view hms = tok[3];
  if (month == 0 || hms.size() != 8 || hms[2] != ':' || hms[5] != ':') return false;
  if (lt::ParseInteger(tok[2], &day) != lt::NumberStatus::kOk ||
      lt::ParseInteger(tok[5], &year) != lt::NumberStatus::kOk ||
      lt::ParseInteger(hms.substr(0, 2), &hh) != lt::NumberStatus::kOk ||
      lt::ParseInteger(hms.substr(3, 2), &mm) != lt::NumberStatus::kOk ||
      lt::ParseInteger(hms.substr(6, 2), &ss) != lt::NumberStatus::kOk)
    return false;
  if (day < 1 || day > 31 || year < 1970 || year > 9999) return false;
  // Zone "GMT+02:00" / "GMT-05:30" / "GMT" / "UTC".
  std::int64_t offset_s = 0;
  const std::string_view zone = tok[4];
  if (zone.size() == 9 && (zone.substr(0, 3) == "GMT" || zone.substr(0, 3) == "UTC") &&
      (zone[3] == '+' || zone[3] == '-') && zone[6] == ':') {
    std::int64_t zh, zm;
    if (lt::ParseInteger(zone.substr(4, 2), &zh) != lt::NumberStatus::kOk ||
        lt::ParseInteger(zone.substr(7, 2), &zm) != lt::NumberStatus::kOk)
      return false;
    offset_s = (zh * 3600 + zm * 60) * (zone[3] == '-' ? -1 : 1);
  } else if (zone != "GMT" && zone != "UTC") {
    return false;
  }
  const long days = DaysFromCivil(CivilDate{static_cast<int>(year), month, static_cast<int>(day)});
  *unix_s = static_cast<double>(days) * 86400.0 + static_cast<double>(hh * 3600 + mm * 60 + ss) -
            static_cast<double>(offset_s);
  return true;
}

bool IsTagChar(char c) { return (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9'); }

class IpinReader {
 public:
  IpinReader(ProblemSink& sink, SensorLog& log) : sink_(sink), log_(log) {
    acc_ = {&log.acc_mps2, lt::kAccField, {}};
    gyro_ = {&log.gyro_radps, lt::kGyroField, {}};
    mag_ = {&log.mag_uT, lt::kMagField, {}};
    pressure_ = {&log.pressure, lt::kPressureField, {}};
    orientation_ = {&log.orientation, lt::kOrientationField, {}};
  }

  void Run(std::string_view data) {
    Reserve(data);
    lt::LineReader lines(data);
    lt::TextLine line;
    while (lines.Next(&line)) {
      const std::string_view l = line.text;
      if (l.empty()) continue;
      if (l[0] == '%') {
        Header(l.substr(1));
        continue;
      }
      Data(line);
    }
    Finish();
  }

 private:
  // Counts the lines of the sampled streams in a quick first pass and
  // reserves them (cheaper than growing by doubling and shrinking after).
  void Reserve(std::string_view data) {
    std::size_t acc = 0, gyro = 0, mag = 0, pres = 0, ahrs = 0;
    lt::LineReader lines(data);
    lt::TextLine line;
    while (lines.Next(&line)) {
      const std::string_view l = line.text;
      if (l.size() < 5 || l[4] != ';') continue;
      const std::string_view tag = l.substr(0, 4);
      if (tag == "ACCE")
        ++acc;
      else if (tag == "GYRO")
        ++gyro;
      else if (tag == "MAGN")
        ++mag;
      else if (tag == "PRES")
        ++pres;
      else if (tag == "AHRS")
        ++ahrs;
    }
    log_.acc_mps2.reserve(acc);
    acc_.app_s.reserve(acc);
    log_.gyro_radps.reserve(gyro);
    gyro_.app_s.reserve(gyro);
    log_.mag_uT.reserve(mag);
    mag_.app_s.reserve(mag);
    log_.pressure.reserve(pres);
    pressure_.app_s.reserve(pres);
    log_.orientation.reserve(ahrs);
    orientation_.app_s.reserve(ahrs);
  }

  void Header(std::string_view l) {
    l = lt::Trim(l);
    auto value_of = [&](std::string_view key, std::string_view* value) {
      if (l.size() < key.size() || l.compare(0, key.size(), key) != 0) return false;
      *value = lt::Trim(l.substr(key.size()));
      return true;
    };
    std::string_view v;
    if (value_of("Manufacturer:", &v)) {
      manufacturer_ = std::string(v);
    } else if (value_of("Model:", &v)) {
      model_ = std::string(v);
    } else if (value_of("Date of creation:", &v)) {
      double t;
      if (ParseCreationDate(v, &t)) creation_unix_s_ = t;
    } else if (value_of("magmap start_unix_s:", &v)) {
      double t;
      if (lt::ParseNumber(v, &t) == lt::NumberStatus::kOk) header_start_unix_s_ = t;
    } else if (value_of("magmap axes:", &v)) {
      AxisConvention a;
      if (ParseAxisConvention(std::string(v), &a)) axes_ = a;
    } else if (value_of("magmap mag_calibrated:", &v)) {
      mag_calibrated_ = v == "true";
    } else if (value_of("magmap device:", &v)) {
      device_ = std::string(v);
    }
  }

  // Splits and drops the empty fields that trailing ';' leave.
  std::size_t Split(std::string_view l, std::string_view* f) {
    std::size_t n = lt::SplitFields(l, ';', f, kMaxFields);
    while (n > 1 && n <= kMaxFields && lt::Trim(f[n - 1]).empty()) --n;
    return n;
  }

  bool Count(const lt::TextLine& line, const char* tag, std::size_t values, std::size_t lo,
             std::size_t hi) {
    if (values >= lo && values <= hi) return true;
    const std::string expected =
        lo == hi ? std::to_string(lo) : std::to_string(lo) + " to " + std::to_string(hi);
    lt::ReportLine(
        sink_, line, tag, "malformed",
        "expected " + expected + " fields after " + tag + ", found " + std::to_string(values));
    return false;
  }

  void Data(const lt::TextLine& line) {
    const std::string_view l = line.text;
    if (l.size() < 5 || l[4] != ';' || !IsTagChar(l[0]) || !IsTagChar(l[1]) || !IsTagChar(l[2]) ||
        !IsTagChar(l[3])) {
      lt::ReportLine(sink_, line, "tag", "malformed",
                     "not a GetSensorData line (TAG;...): '" + lt::Excerpt(l) + "'");
      return;
    }
    const std::string_view tag = l.substr(0, 4);
    if (tag == "ACCE") return Vec3(line, "ACCE", acc_);
    if (tag == "GYRO") return Vec3(line, "GYRO", gyro_);
    if (tag == "MAGN") return Vec3(line, "MAGN", mag_);
    if (tag == "PRES") return Pressure(line);
    if (tag == "AHRS") return Ahrs(line);
    if (tag == "GNSS") return Gnss(line);
    if (tag == "POSI") return Posi(line);
    ++log_.skipped_tags[std::string(tag)];
  }

  void Vec3(const lt::TextLine& line, const char* tag, PendingStream<Vec3Sample>& stream) {
    std::string_view f[kMaxFields];
    const std::size_t n = Split(line.text, f);
    if (!Count(line, tag, n - 1, 5, 6)) return;
    double app;
    Vec3Sample s;
    if (!lt::RequireNumber(f[1], tag, "AppTimestamp", line, sink_, &app) ||
        !lt::RequireNumber(f[2], tag, "SensorTimestamp", line, sink_, &s.t_s) ||
        !lt::RequireNumber(f[3], tag, "x", line, sink_, &s.v.x()) ||
        !lt::RequireNumber(f[4], tag, "y", line, sink_, &s.v.y()) ||
        !lt::RequireNumber(f[5], tag, "z", line, sink_, &s.v.z()))
      return;
    if (lt::AppendSample(*stream.samples, std::move(s), line.number, stream.field, sink_))
      stream.app_s.push_back(app);
  }

  void Pressure(const lt::TextLine& line) {
    std::string_view f[kMaxFields];
    const std::size_t n = Split(line.text, f);
    if (!Count(line, "PRES", n - 1, 3, 4)) return;
    double app;
    PressureSample s;
    if (!lt::RequireNumber(f[1], "PRES", "AppTimestamp", line, sink_, &app) ||
        !lt::RequireNumber(f[2], "PRES", "SensorTimestamp", line, sink_, &s.t_s) ||
        !lt::RequireNumber(f[3], "PRES", "pressure", line, sink_, &s.pressure_hPa))
      return;
    if (lt::AppendSample(log_.pressure, std::move(s), line.number, lt::kPressureField, sink_))
      pressure_.app_s.push_back(app);
  }

  void Ahrs(const lt::TextLine& line) {
    std::string_view f[kMaxFields];
    const std::size_t n = Split(line.text, f);
    if (!Count(line, "AHRS", n - 1, 8, 9)) return;
    double app, angle, x, y, z;
    OrientationSample s;
    if (!lt::RequireNumber(f[1], "AHRS", "AppTimestamp", line, sink_, &app) ||
        !lt::RequireNumber(f[2], "AHRS", "SensorTimestamp", line, sink_, &s.t_s) ||
        !lt::RequireNumber(f[3], "AHRS", "PitchX", line, sink_, &angle) ||
        !lt::RequireNumber(f[4], "AHRS", "RollY", line, sink_, &angle) ||
        !lt::RequireNumber(f[5], "AHRS", "YawZ", line, sink_, &angle) ||
        !lt::RequireNumber(f[6], "AHRS", "Quat(2)", line, sink_, &x) ||
        !lt::RequireNumber(f[7], "AHRS", "Quat(3)", line, sink_, &y) ||
        !lt::RequireNumber(f[8], "AHRS", "Quat(4)", line, sink_, &z))
      return;
    // A rotation vector is sin(theta/2) * axis: at most 1 in norm; a bit
    // more is rounding in the file, much more is not a rotation vector.
    constexpr double kMaxRotationVectorNorm = 1.001;
    if (x * x + y * y + z * z > kMaxRotationVectorNorm * kMaxRotationVectorNorm) {
      lt::ReportLine(sink_, line, "AHRS.Quat", "malformed",
                     "rotation vector longer than 1 (not sin(theta/2) * axis)");
      return;
    }
    s.q_wxyz = lt::QuaternionFromRotationVector(x, y, z);
    if (lt::AppendSample(log_.orientation, std::move(s), line.number, lt::kOrientationField, sink_))
      orientation_.app_s.push_back(app);
  }

  void Gnss(const lt::TextLine& line) {
    std::string_view f[kMaxFields];
    const std::size_t n = Split(line.text, f);
    if (!Count(line, "GNSS", n - 1, 8, 10)) return;
    RawGnss g;
    GnssFix& fix = g.fix;
    double sats_in_view = NAN, sats_in_use = NAN;
    if (!lt::RequireNumber(f[1], "GNSS", "AppTimestamp", line, sink_, &g.app_s) ||
        !lt::RequireNumber(f[2], "GNSS", "SensorTimestamp", line, sink_, &g.fix_s) ||
        !lt::RequireNumber(f[3], "GNSS", "Latit", line, sink_, &fix.lat_deg) ||
        !lt::RequireNumber(f[4], "GNSS", "Long", line, sink_, &fix.lon_deg) ||
        !lt::OptionalNumber(f[5], "GNSS", "Altitude", line, sink_, &fix.height_m) ||
        !lt::OptionalNumber(f[6], "GNSS", "Bearing", line, sink_, &fix.course_deg) ||
        !lt::OptionalNumber(f[7], "GNSS", "Accuracy", line, sink_, &fix.h_accuracy_m) ||
        !lt::OptionalNumber(f[8], "GNSS", "Speed", line, sink_, &fix.speed_mps) ||
        (n > 9 && !lt::OptionalNumber(f[9], "GNSS", "SatInView", line, sink_, &sats_in_view)) ||
        (n > 10 && !lt::OptionalNumber(f[10], "GNSS", "SatInUse", line, sink_, &sats_in_use)))
      return;
    if (fix.lat_deg < -90.0 || fix.lat_deg > 90.0 || fix.lon_deg < -180.0 || fix.lon_deg > 360.0) {
      lt::ReportLine(sink_, line, "GNSS.Latit", "malformed", "latitude/longitude out of range");
      return;
    }
    if (sats_in_use >= 0.0 && sats_in_use < 1000.0) fix.satellites = static_cast<int>(sats_in_use);
    // The same fix delivered again (GetSensorData logs each fix on several
    // lines, sometimes with an updated satellite count): not a new sample.
    if (!gnss_.empty() && g.fix_s == gnss_.back().fix_s && SameFix(fix, gnss_.back().fix)) {
      ++log_.skipped_tags["GNSS repeated fix"];
      return;
    }
    fix.t_s = g.fix_s;  // for the order check; re-based in Finish()
    if (!log_.gnss.empty() && fix.t_s < log_.gnss.back().t_s) {
      lt::ReportLine(sink_, line, lt::kGnssField, "non_monotonic",
                     "fix time earlier than the previous fix's");
    }
    log_.gnss.push_back(fix);
    gnss_.push_back(g);
  }

  void Posi(const lt::TextLine& line) {
    std::string_view f[kMaxFields];
    const std::size_t n = Split(line.text, f);
    if (!Count(line, "POSI", n - 1, 4, 6)) return;
    ReferencePoint r;
    double floor = NAN;
    if (!lt::RequireNumber(f[1], "POSI", "Timestamp", line, sink_, &r.t_s) ||
        !lt::RequireNumber(f[3], "POSI", "Latitude", line, sink_, &r.lat_deg) ||
        !lt::RequireNumber(f[4], "POSI", "Longitude", line, sink_, &r.lon_deg) ||
        (n > 5 && !lt::OptionalNumber(f[5], "POSI", "floor", line, sink_, &floor)))
      return;
    if (r.lat_deg < -90.0 || r.lat_deg > 90.0 || r.lon_deg < -180.0 || r.lon_deg > 360.0) {
      lt::ReportLine(sink_, line, "POSI.Latitude", "malformed", "latitude/longitude out of range");
      return;
    }
    r.has_latlon = true;
    if (!std::isnan(floor)) {
      if (floor != std::round(floor) || std::abs(floor) > 1000.0) {
        lt::ReportLine(sink_, line, "POSI.floor", "malformed",
                       "floor is not an integer: '" + lt::Excerpt(f[5]) + "'");
        return;
      }
      r.floor = static_cast<int>(floor);
      r.has_floor = true;
    }
    r.label = std::string(lt::Trim(f[2]));
    lt::AppendSample(log_.reference, std::move(r), line.number, lt::kReferenceField, sink_);
  }

  // t_s = SensorTimestamp - offset, rounded to 1 ns: the
  // subtraction of two ~1e5 s numbers leaves ~1e-11 s of binary noise
  // (0.0279 would print as 0.027899999999135616); rounding to 1 ns removes
  // it and keeps every digit a SensorTimestamp is written with.
  template <typename Sample>
  void Rebase(PendingStream<Sample>& s, double offset) {
    for (Sample& x : *s.samples) x.t_s = RoundTo(x.t_s - offset, kRebasedTicksPerSecond);
  }

  void Finish() {
    // Clock offsets per stream, then one for all when they agree.
    double offsets[5];
    std::size_t outliers[5];
    offsets[0] = StreamOffset(acc_, &outliers[0]);
    offsets[1] = StreamOffset(gyro_, &outliers[1]);
    offsets[2] = StreamOffset(mag_, &outliers[2]);
    offsets[3] = StreamOffset(pressure_, &outliers[3]);
    offsets[4] = StreamOffset(orientation_, &outliers[4]);
    const char* fields[5] = {acc_.field, gyro_.field, mag_.field, pressure_.field,
                             orientation_.field};
    double lo = INFINITY, hi = -INFINITY;
    for (double d : offsets) {
      if (std::isnan(d)) continue;
      lo = std::min(lo, d);
      hi = std::max(hi, d);
    }
    const bool common = hi - lo <= kClockTolerance_s;
    for (int k = 0; k < 5; ++k) {
      if (outliers[k] > 0) {
        sink_.Report(0, fields[k], "clock",
                     std::to_string(outliers[k]) +
                         " samples whose SensorTimestamp is more than 1 s off the stream's "
                         "clock (corrupt timestamps?)",
                     outliers[k]);
      }
      if (std::isnan(offsets[k])) continue;
      const double d = common ? hi : offsets[k];
      switch (k) {
        case 0:
          Rebase(acc_, d);
          break;
        case 1:
          Rebase(gyro_, d);
          break;
        case 2:
          Rebase(mag_, d);
          break;
        case 3:
          Rebase(pressure_, d);
          break;
        default:
          Rebase(orientation_, d);
          break;
      }
    }

    // Absolute start and GNSS times.
    double start = header_start_unix_s_;
    std::vector<double> gnss_offsets;
    for (const RawGnss& g : gnss_)
      if (g.fix_s >= kMinUnixTime_s) gnss_offsets.push_back(g.fix_s - g.app_s);
    if (std::isnan(start) && !gnss_offsets.empty()) {
      const double median = MedianOf(gnss_offsets);
      double best = -INFINITY;
      for (double x : gnss_offsets)
        if (std::abs(x - median) <= kGnssOffsetTolerance_s) best = std::max(best, x);
      start = best;
    }
    if (std::isnan(start)) start = creation_unix_s_;
    log_.start_unix_s = start;
    for (std::size_t i = 0; i < gnss_.size(); ++i) {
      const RawGnss& g = gnss_[i];
      log_.gnss[i].t_s = (g.fix_s >= kMinUnixTime_s && !std::isnan(start))
                             ? RoundTo(g.fix_s - start, kGnssTicksPerSecond)
                             : g.app_s;
    }

    log_.axes = axes_;
    log_.mag_calibrated = mag_calibrated_;
    if (!device_.empty()) {
      log_.device = device_;
    } else {
      log_.device = manufacturer_;
      if (!model_.empty()) log_.device += (log_.device.empty() ? "" : " ") + model_;
    }
  }

  ProblemSink& sink_;
  SensorLog& log_;
  PendingStream<Vec3Sample> acc_, gyro_, mag_;
  PendingStream<PressureSample> pressure_;
  PendingStream<OrientationSample> orientation_;
  std::vector<RawGnss> gnss_;
  std::string manufacturer_, model_, device_;
  double creation_unix_s_ = NAN;
  double header_start_unix_s_ = NAN;
  AxisConvention axes_ = AxisConvention::kAndroid;
  bool mag_calibrated_ = true;
};

// ---- writing -----------------------------------------------------------------

// Android's orientation angles as GetSensorData writes them (checked against
// the real files: PitchX = asin(R21), RollY = atan2(-R20, R22),
// YawZ = atan2(-R01, R11), R = R_world_body of the rotation vector), degrees.
void EulerDegrees(const Eigen::Vector4d& q, double* pitch, double* roll, double* yaw) {
  const double w = q[0], x = q[1], y = q[2], z = q[3];
  const double r01 = 2.0 * (x * y - w * z), r11 = 1.0 - 2.0 * (x * x + z * z);
  const double r20 = 2.0 * (x * z - w * y), r21 = 2.0 * (y * z + w * x);
  const double r22 = 1.0 - 2.0 * (x * x + y * y);
  constexpr double kDeg = 180.0 / 3.14159265358979323846;
  *pitch = std::asin(std::clamp(r21, -1.0, 1.0)) * kDeg;
  *roll = std::atan2(-r20, r22) * kDeg;
  *yaw = std::atan2(-r01, r11) * kDeg;
}

void AppendField(std::string& out, double v) {
  out += ';';
  if (!std::isnan(v)) lt::AppendShortest(out, v);
}

void AppendTimes(std::string& out, const char* tag, double app_s, double sensor_s) {
  out += tag;
  AppendField(out, app_s);
  AppendField(out, sensor_s);
}

}  // namespace

void ReadIpin(const std::string& path, const ReadOptions&, ProblemSink& sink, SensorLog& log) {
  const logtext::FileView file(path);
  log.format = LogFormatName(LogFormat::kIpin);
  IpinReader reader(sink, log);
  reader.Run(file.bytes());
}

}  // namespace magmap::internal

namespace magmap {

LogWriteSummary WriteIpinLog(const SensorLog& log, const std::string& path) {
  namespace lt = internal::logtext;
  LogWriteSummary summary;
  std::string out;
  out.reserve(256 + 64 * (log.acc_mps2.size() + log.gyro_radps.size() + log.mag_uT.size()));
  std::string manufacturer = log.device, model;
  const std::size_t sp = log.device.find(' ');
  if (sp != std::string::npos) {
    manufacturer = log.device.substr(0, sp);
    model = log.device.substr(sp + 1);
  }
  for (char& c : manufacturer)
    if (c == '\n' || c == '\r') c = ' ';
  for (char& c : model)
    if (c == '\n' || c == '\r') c = ' ';
  out += "% LogFile written by magmap in the 'GetSensorData' layout (v2.21).\n";
  out += "% AppTimestamp and SensorTimestamp are both magmap's t_s (s from the log start).\n";
  out += "%\n% Phone used for this logfile:\n";
  out += "% Manufacturer: " + manufacturer + "\n";
  out += "% Model: " + model + "\n";
  out += "% magmap device: " + manufacturer + (model.empty() ? "" : " " + model) + "\n";
  out += "% magmap start_unix_s: ";
  if (!std::isnan(log.start_unix_s)) lt::AppendShortest(out, log.start_unix_s);
  out += "\n";
  out += std::string("% magmap axes: ") + AxisConventionName(log.axes) + "\n";
  out += std::string("% magmap mag_calibrated: ") + (log.mag_calibrated ? "true" : "false") + "\n";
  out +=
      "%\n% LogFile Data format:\n"
      "% Accelerometer data: 'ACCE;AppTimestamp(s);SensorTimestamp(s);Acc_X(m/s^2);"
      "Acc_Y(m/s^2);Acc_Z(m/s^2);Accuracy(integer)'\n"
      "% Gyroscope data: 'GYRO;AppTimestamp(s);SensorTimestamp(s);Gyr_X(rad/s);"
      "Gyr_Y(rad/s);Gyr_Z(rad/s);Accuracy(integer)'\n"
      "% Magnetometer data: 'MAGN;AppTimestamp(s);SensorTimestamp(s);Mag_X(uT);"
      "Mag_Y(uT);Mag_Z(uT);Accuracy(integer)'\n"
      "% Pressure data: 'PRES;AppTimestamp(s);SensorTimestamp(s);Pres(mbar);"
      "Accuracy(integer)'\n"
      "% Orientation data: 'AHRS;AppTimestamp(s);SensorTimestamp(s);PitchX(deg);"
      "RollY(deg);YawZ(deg);Quat(2);Quat(3);Quat(4);Accuracy(int)'\n"
      "% GNSS/GPS data: 'GNSS;AppTimestamp(s);SensorTimeStamp(s);Latit(deg);Long(deg);"
      "Altitude(m);Bearing(deg);Accuracy(m);Speed(m/s);SatInView;SatInUse'\n"
      "% POSI Reference: 'POSI;Timestamp(s);Counter;Latitude(degrees);"
      "Longitude(degrees);floor ID;Building ID'\n"
      "%\n";
  const bool unix_known = !std::isnan(log.start_unix_s);
  std::size_t posi_counter = 0;
  using lt::Stream;
  lt::ForEachInTimeOrder(log, [&](Stream stream, std::size_t i) {
    auto vec3 = [&](const char* tag, const Vec3Sample& s) {
      internal::AppendTimes(out, tag, s.t_s, s.t_s);
      for (int k = 0; k < 3; ++k) internal::AppendField(out, s.v[k]);
      out += ";3\n";
      ++summary.rows;
    };
    switch (stream) {
      case Stream::kAcc:
        vec3("ACCE", log.acc_mps2[i]);
        break;
      case Stream::kGyro:
        vec3("GYRO", log.gyro_radps[i]);
        break;
      case Stream::kMag:
        vec3("MAGN", log.mag_uT[i]);
        break;
      case Stream::kMagRaw:
        ++summary.not_written["mag_raw"];
        break;
      case Stream::kMagBias:
        ++summary.not_written["mag_bias"];
        break;
      case Stream::kPressure: {
        const PressureSample& p = log.pressure[i];
        internal::AppendTimes(out, "PRES", p.t_s, p.t_s);
        internal::AppendField(out, p.pressure_hPa);
        out += ";3\n";
        ++summary.rows;
        break;
      }
      case Stream::kGnss: {
        const GnssFix& g = log.gnss[i];
        internal::AppendTimes(out, "GNSS", g.t_s, unix_known ? log.start_unix_s + g.t_s : g.t_s);
        for (double v :
             {g.lat_deg, g.lon_deg, g.height_m, g.course_deg, g.h_accuracy_m, g.speed_mps})
          internal::AppendField(out, v);
        out += ';';  // satellites in view: unknown
        out += ';';
        if (g.satellites >= 0) out += std::to_string(g.satellites);
        out += '\n';
        ++summary.rows;
        break;
      }
      case Stream::kReference: {
        const ReferencePoint& r = log.reference[i];
        ++posi_counter;
        if (!r.has_latlon) {
          ++summary.not_written["reference without lat/lon"];
          break;
        }
        out += "POSI";
        internal::AppendField(out, r.t_s);
        out += ';';
        std::int64_t counter;
        if (lt::ParseInteger(r.label, &counter) == lt::NumberStatus::kOk)
          out += r.label;
        else
          out += std::to_string(posi_counter);
        internal::AppendField(out, r.lat_deg);
        internal::AppendField(out, r.lon_deg);
        out += ';';
        out += std::to_string(r.has_floor ? r.floor : 0);
        out += ";0\n";
        ++summary.rows;
        break;
      }
      case Stream::kOrientation: {
        const OrientationSample& o = log.orientation[i];
        // One rotation, two quaternions: the file keeps the vector part of
        // the one with w >= 0.
        const Eigen::Vector4d q = o.q_wxyz[0] < 0.0 ? Eigen::Vector4d(-o.q_wxyz) : o.q_wxyz;
        double pitch, roll, yaw;
        internal::EulerDegrees(q, &pitch, &roll, &yaw);
        internal::AppendTimes(out, "AHRS", o.t_s, o.t_s);
        for (double v : {pitch, roll, yaw, q[1], q[2], q[3]}) internal::AppendField(out, v);
        out += ";3\n";
        ++summary.rows;
        break;
      }
    }
  });
  lt::WriteFileAtomically(path, out);
  return summary;
}

}  // namespace magmap
