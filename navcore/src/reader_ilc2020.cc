// Indoor Location Competition 2020 (Microsoft / XYZ10) path traces: the
// tab-separated `TYPE_*` format of the competition's site surveys.
//
// A trace has "#\tkey:value" header lines (startTime and endTime in Unix
// ms, Brand/Model, the sensor chips) and data lines
//     <unix_ms> TAB TYPE_<kind> TAB <values...>
// Times: t_s = (unix_ms - startTime) / 1000, computed in integer
// milliseconds so the seconds are exact to the file's resolution;
// start_unix_s = startTime / 1000 (the first data line's time when the
// header is missing).
//
// Streams: TYPE_ACCELEROMETER -> acc (m/s^2), TYPE_GYROSCOPE -> gyro
// (rad/s), TYPE_MAGNETIC_FIELD -> mag (uT, Android-calibrated:
// mag_calibrated), TYPE_MAGNETIC_FIELD_UNCALIBRATED -> mag_raw (x y z) and
// mag_bias (bx by bz, Android's hard-iron estimate), TYPE_ROTATION_VECTOR ->
// orientation (x y z -> quaternion), TYPE_WAYPOINT -> reference (x, y in
// metres on the floor map, as local east/north: the map is north-up as far
// as the data set's README could infer). When a trace has only the
// uncalibrated magnetometer, the raw values are also the primary mag stream
// (mag_calibrated false). Other types (WiFi, beacons, the uncalibrated
// accelerometer and gyroscope, undocumented extras) are counted in
// skipped_tags.
//
// The competition's README warns that some lines lack their newline and run
// into the next line. Such a line shows up as a field holding the last value
// glued to the next line's 13-digit time, followed by that line's TYPE_: the
// reader splits it back into its two lines, keeps both, and reports
// "missing_newline".
#include <cmath>
#include <cstdint>
#include <string>
#include <string_view>

#include "log_text.h"
#include "magmap/navcore/errors.h"
#include "readers.h"

namespace magmap::internal {

namespace {

namespace lt = logtext;

constexpr std::size_t kMaxFields = 16;
// Unix milliseconds have 13 digits from 2001-09-09 to 2286-11-20.
constexpr std::size_t kUnixMsDigits = 13;

class IlcReader {
 public:
  IlcReader(ProblemSink& sink, SensorLog& log) : sink_(sink), log_(log) {}

  void Run(std::string_view data) {
    lt::LineReader lines(data);
    lt::TextLine line;
    while (lines.Next(&line)) {
      if (line.text.empty()) continue;
      if (line.text[0] == '#') {
        Header(line.text.substr(1));
        continue;
      }
      Data(line, line.text);
    }
    Finish();
  }

 private:
  void Header(std::string_view l) {
    std::string_view f[kMaxFields];
    const std::size_t n = std::min(lt::SplitFields(l, '\t', f, kMaxFields), kMaxFields);
    for (std::size_t i = 0; i < n; ++i) {
      const std::string_view kv = lt::Trim(f[i]);
      const std::size_t colon = kv.find(':');
      if (colon == std::string_view::npos) continue;
      const std::string_view key = kv.substr(0, colon), value = kv.substr(colon + 1);
      if (key == "startTime") {
        std::int64_t ms;
        // A startTime after the first data line would move times already read.
        if (lt::ParseInteger(value, &ms) == lt::NumberStatus::kOk && !have_start_) start_ms_ = ms;
      } else if (key == "Brand") {
        brand_ = std::string(value);
      } else if (key == "Model") {
        model_ = std::string(value);
      }
    }
  }

  // Splits a line that ran into the next one. Returns true when it did
  // (and has handled both parts).
  bool SplitGlued(const lt::TextLine& line, std::string_view text) {
    const std::size_t type = text.find("\tTYPE_", 1);
    if (type == std::string_view::npos) return false;
    const std::size_t second = text.find("\tTYPE_", type + 1);
    if (second == std::string_view::npos) return false;
    // text[.. second) ends with "<value><13-digit time>".
    const std::size_t field_start = text.rfind('\t', second - 1);
    if (field_start == std::string_view::npos || second - field_start - 1 < kUnixMsDigits)
      return false;
    const std::size_t split = second - kUnixMsDigits;
    for (std::size_t i = split; i < second; ++i)
      if (text[i] < '0' || text[i] > '9') return false;
    lt::ReportLine(sink_, line, "line", "missing_newline",
                   "two records on one line (a missing newline); both read");
    Data(line, text.substr(0, split));
    Data(line, text.substr(split));
    return true;
  }

  void Data(const lt::TextLine& line, std::string_view text) {
    std::string_view f[kMaxFields];
    const std::size_t n = lt::SplitFields(text, '\t', f, kMaxFields);
    if (n < 2) {
      lt::ReportLine(sink_, line, "type", "malformed",
                     "not an ILC 2020 line (time TAB TYPE_...): '" + lt::Excerpt(text) + "'");
      return;
    }
    std::int64_t ms;
    if (lt::ParseInteger(f[0], &ms) != lt::NumberStatus::kOk) {
      lt::ReportLine(sink_, line, "time", "malformed",
                     "not a Unix time in ms: '" + lt::Excerpt(f[0]) + "'");
      return;
    }
    const std::string_view type = f[1];
    if (type.size() < 6 || type.compare(0, 5, "TYPE_") != 0) {
      lt::ReportLine(sink_, line, "type", "malformed",
                     "not a TYPE_ name: '" + lt::Excerpt(type) + "'");
      return;
    }
    const std::string_view kind = type.substr(5);
    const std::size_t values = n - 2;
    if (kind == "ACCELEROMETER") return Vec3(line, text, f, n, ms, "acc", log_.acc_mps2);
    if (kind == "GYROSCOPE") return Vec3(line, text, f, n, ms, "gyro", log_.gyro_radps);
    if (kind == "MAGNETIC_FIELD") {
      has_calibrated_mag_ = true;
      return Vec3(line, text, f, n, ms, "mag", log_.mag_uT);
    }
    if (kind == "MAGNETIC_FIELD_UNCALIBRATED") return Uncalibrated(line, text, f, n, ms);
    if (kind == "ROTATION_VECTOR") return Rotation(line, text, f, n, ms);
    if (kind == "WAYPOINT") return Waypoint(line, text, f, values, ms);
    ++log_.skipped_tags[std::string(type)];
  }

  double Time(std::int64_t ms) {
    if (!have_start_) {
      if (start_ms_ < 0) start_ms_ = ms;  // no startTime header: the first line
      have_start_ = true;
    }
    return static_cast<double>(ms - start_ms_) / 1000.0;
  }

  // The values x y z [accuracy] (or more for the uncalibrated types).
  bool Values(const lt::TextLine& line, std::string_view text, std::size_t n, const char* stream,
              std::size_t lo, std::size_t hi) {
    const std::size_t values = n - 2;
    if (values >= lo && values <= hi) return true;
    if (values > hi && SplitGlued(line, text)) return false;
    lt::ReportLine(sink_, line, stream, "malformed",
                   "expected " + std::to_string(lo) + " to " + std::to_string(hi) +
                       " values, found " + std::to_string(values));
    return false;
  }

  void Vec3(const lt::TextLine& line, std::string_view text, std::string_view* f, std::size_t n,
            std::int64_t ms, const char* field, std::vector<Vec3Sample>& stream) {
    if (!Values(line, text, n, field, 3, 4)) return;
    Vec3Sample s;
    if (!lt::RequireNumber(f[2], field, "x", line, sink_, &s.v.x()) ||
        !lt::RequireNumber(f[3], field, "y", line, sink_, &s.v.y()) ||
        !lt::RequireNumber(f[4], field, "z", line, sink_, &s.v.z()))
      return;
    // The accuracy is an integer 0..3; a glued line shows up as a long one.
    if (n == 6 && f[5].size() > kUnixMsDigits && SplitGlued(line, text)) return;
    s.t_s = Time(ms);
    lt::AppendSample(stream, std::move(s), line.number, field, sink_);
  }

  void Uncalibrated(const lt::TextLine& line, std::string_view text, std::string_view* f,
                    std::size_t n, std::int64_t ms) {
    if (!Values(line, text, n, lt::kMagRawField, 6, 7)) return;
    Vec3Sample raw, bias;
    if (!lt::RequireNumber(f[2], lt::kMagRawField, "x", line, sink_, &raw.v.x()) ||
        !lt::RequireNumber(f[3], lt::kMagRawField, "y", line, sink_, &raw.v.y()) ||
        !lt::RequireNumber(f[4], lt::kMagRawField, "z", line, sink_, &raw.v.z()) ||
        !lt::RequireNumber(f[5], lt::kMagBiasField, "x", line, sink_, &bias.v.x()) ||
        !lt::RequireNumber(f[6], lt::kMagBiasField, "y", line, sink_, &bias.v.y()) ||
        !lt::RequireNumber(f[7], lt::kMagBiasField, "z", line, sink_, &bias.v.z()))
      return;
    if (n == 9 && f[8].size() > kUnixMsDigits && SplitGlued(line, text)) return;
    raw.t_s = bias.t_s = Time(ms);
    lt::AppendSample(log_.mag_raw_uT, std::move(raw), line.number, lt::kMagRawField, sink_);
    lt::AppendSample(log_.mag_bias_uT, std::move(bias), line.number, lt::kMagBiasField, sink_);
  }

  void Rotation(const lt::TextLine& line, std::string_view text, std::string_view* f, std::size_t n,
                std::int64_t ms) {
    // x y z accuracy; some Android versions add the scalar part w.
    if (!Values(line, text, n, lt::kOrientationField, 3, 5)) return;
    double x, y, z;
    if (!lt::RequireNumber(f[2], lt::kOrientationField, "x", line, sink_, &x) ||
        !lt::RequireNumber(f[3], lt::kOrientationField, "y", line, sink_, &y) ||
        !lt::RequireNumber(f[4], lt::kOrientationField, "z", line, sink_, &z))
      return;
    if (n >= 6 && f[n - 1].size() > kUnixMsDigits && SplitGlued(line, text)) return;
    constexpr double kMaxRotationVectorNorm = 1.001;  // sin(theta/2) * axis, plus rounding
    if (x * x + y * y + z * z > kMaxRotationVectorNorm * kMaxRotationVectorNorm) {
      lt::ReportLine(sink_, line, lt::kOrientationField, "malformed",
                     "rotation vector longer than 1 (not sin(theta/2) * axis)");
      return;
    }
    OrientationSample o;
    o.t_s = Time(ms);
    o.q_wxyz = lt::QuaternionFromRotationVector(x, y, z);
    lt::AppendSample(log_.orientation, std::move(o), line.number, lt::kOrientationField, sink_);
  }

  void Waypoint(const lt::TextLine& line, std::string_view text, std::string_view* f,
                std::size_t values, std::int64_t ms) {
    if (values != 2) {
      if (values > 2 && SplitGlued(line, text)) return;
      lt::ReportLine(sink_, line, lt::kReferenceField, "malformed",
                     "expected 2 values (x y) for TYPE_WAYPOINT, found " + std::to_string(values));
      return;
    }
    ReferencePoint r;
    if (!lt::RequireNumber(f[2], "reference", "x", line, sink_, &r.east_m) ||
        !lt::RequireNumber(f[3], "reference", "y", line, sink_, &r.north_m))
      return;
    r.has_local = true;
    r.t_s = Time(ms);
    lt::AppendSample(log_.reference, std::move(r), line.number, lt::kReferenceField, sink_);
  }

  void Finish() {
    if (start_ms_ >= 0) log_.start_unix_s = static_cast<double>(start_ms_) / 1000.0;
    log_.axes = AxisConvention::kAndroid;
    log_.device = brand_;
    if (!model_.empty()) log_.device += (log_.device.empty() ? "" : " ") + model_;
    log_.mag_calibrated = has_calibrated_mag_;
    if (!has_calibrated_mag_ && log_.mag_uT.empty()) log_.mag_uT = log_.mag_raw_uT;
  }

  ProblemSink& sink_;
  SensorLog& log_;
  std::int64_t start_ms_ = -1;
  bool have_start_ = false;
  bool has_calibrated_mag_ = false;
  std::string brand_, model_;
};

}  // namespace

void ReadIlc2020(const std::string& path, const ReadOptions&, ProblemSink& sink, SensorLog& log) {
  const logtext::FileView file(path);
  log.format = LogFormatName(LogFormat::kIlc2020);
  IlcReader reader(sink, log);
  reader.Run(file.bytes());
}

}  // namespace magmap::internal
