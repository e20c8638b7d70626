// The NMEA 0183 reader: GNSS fixes from GGA and RMC sentences.
//
// A sentence is `$TTSSS,f1,f2,...*hh`: TT the talker (GP, GN, GL, GA, BD,
// ...), SSS the sentence type, hh the checksum, the XOR of every byte between
// '$' and '*' written as two hex digits (NMEA 0183 v4.10, section 5.2.1).
// Every sentence must carry a correct checksum: a sentence without one or
// with a wrong one is reported and skipped, because a bit error in a
// coordinate is otherwise invisible.
//
//   GGA: time, lat, N/S, lon, E/W, quality, satellites, HDOP, altitude, M,
//        geoid separation, M[, age of DGPS, station]
//   RMC: time, status A/V, lat, N/S, lon, E/W, speed (knots), course (deg
//        true), date ddmmyy[, magnetic variation, E/W, mode, nav status]
//
// Latitude is ddmm.mmmm and longitude dddmm.mmmm (degrees then decimal
// minutes). GGA's altitude is above mean sea level and its geoid separation N
// is the height of the geoid above the WGS84 ellipsoid, so the ellipsoidal
// height is h = H_msl + N (NMEA 0183 GGA field definitions); when the receiver
// leaves N empty the ellipsoidal height is unknown and height_m stays NaN.
//
// Sentences of one epoch (the same UTC time of day) merge into one GnssFix:
// GGA gives satellites, HDOP and height, RMC speed, course and the date. The
// date of any RMC fixes the absolute time of every fix (start_unix_s); the
// time of day wraps at midnight, which is detected as a jump back of more than
// half a day. GGA with quality 0 and RMC with status V carry no fix and are
// counted in skipped_tags, as are the sentence types that are not read (GSV,
// GSA, VTG, proprietary $P...).
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstdint>
#include <string_view>
#include <vector>

#include "magmap/navcore/errors.h"
#include "magmap/navcore/time.h"
#include "log_text.h"
#include "readers.h"

namespace magmap::internal {

namespace lt = logtext;
namespace {

constexpr double kKnotToMps = 1852.0 / 3600.0;  // international knot, exact
constexpr double kSecondsPerDay = 86400.0;
// A time of day that goes back by more than this is the next day.
constexpr double kMidnightWrapThreshold_s = 43200.0;
constexpr std::size_t kMaxFields = 32;  // longer sentences are malformed (spec: 82 chars)

int HexDigit(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  return -1;
}

// The epoch being assembled from its sentences (its day counted from the
// first epoch's; the absolute day is known once an RMC date is seen).
struct PendingFix {
  GnssFix fix;
  std::size_t line = 0;   // of the epoch's first sentence
  double sod_s = 0.0;     // UTC seconds of day
  long day_offset = 0;    // days after the first epoch's day
  bool has_gga = false;
  bool has_rmc = false;
};

class NmeaParser {
 public:
  NmeaParser(ProblemSink& sink, SensorLog& log) : sink_(sink), log_(log) {}

  void Line(std::size_t line_no, bool unterminated, std::string_view line) {
    line = lt::Trim(line);
    if (line.empty()) return;
    line_ = line_no;
    unterminated_ = unterminated;
    if (line.front() != '$') {
      Report("sentence", "malformed",
                   "not an NMEA sentence (no leading '$'): " + lt::Quote(line));
      return;
    }
    const std::size_t star = line.rfind('*');
    if (star == std::string_view::npos) {
      Report("checksum", "checksum",
                   "sentence has no checksum (truncated?): " + lt::Quote(line));
      return;
    }
    const std::string_view body = line.substr(1, star - 1);
    const std::string_view sum_text = line.substr(star + 1);
    if (sum_text.size() != 2 || HexDigit(sum_text[0]) < 0 || HexDigit(sum_text[1]) < 0) {
      Report("checksum", "checksum",
                   "checksum is not two hex digits: " + lt::Quote(sum_text));
      return;
    }
    unsigned computed = 0;
    for (char c : body) computed ^= static_cast<unsigned char>(c);
    const unsigned given = static_cast<unsigned>(HexDigit(sum_text[0]) * 16 + HexDigit(sum_text[1]));
    if (computed != given) {
      char buf[64];
      std::snprintf(buf, sizeof buf, "checksum mismatch: sentence says %02X, computed %02X",
                    given, computed);
      Report("checksum", "checksum", buf);
      return;
    }
    // Split the fields.
    n_ = 0;
    std::size_t start = 0;
    while (true) {
      const std::size_t comma = body.find(',', start);
      if (n_ == kMaxFields) {
        Report("sentence", "malformed", "too many fields");
        return;
      }
      f_[n_++] = body.substr(start, comma == std::string_view::npos ? std::string_view::npos
                                                                    : comma - start);
      if (comma == std::string_view::npos) break;
      start = comma + 1;
    }
    const std::string_view address = f_[0];
    if (address.size() >= 1 && address.front() == 'P') {
      Skipped(address.substr(0, std::min<std::size_t>(address.size(), 4)));
      return;
    }
    if (address.size() != 5) {
      Report("address", "malformed", "bad sentence address " + lt::Quote(address));
      return;
    }
    const std::string_view type = address.substr(2);
    if (type == "GGA") {
      Gga();
    } else if (type == "RMC") {
      Rmc();
    } else {
      Skipped(type);
    }
  }

  // Counts a sentence type that is not read. The last few types are kept
  // in a small list so that a stream of GSV/GSA costs no string or map
  // operation per line; Finish() adds them to skipped_tags.
  void Skipped(std::string_view type) {
    for (auto& [name, count] : skipped_) {
      if (name == type) {
        ++count;
        return;
      }
    }
    skipped_.emplace_back(std::string(type), 1);
  }

  // Flushes the last epoch and sets the absolute time.
  void Finish() {
    for (const auto& [name, count] : skipped_) log_.skipped_tags["NMEA:" + name] += count;
    Flush();
    if (have_first_ && have_date_) {
      log_.start_unix_s = static_cast<double>(base_day_) * kSecondsPerDay + first_sod_s_;
    }
  }

 private:
  // A problem on the current line; on a last line without a newline it is
  // reported as "truncated" (a file cut off while it was written).
  void Report(const std::string& field, const char* kind, const std::string& message) {
    if (unterminated_) {
      sink_.Report(line_, field, "truncated", "the last line is cut short: " + message);
    } else {
      sink_.Report(line_, field, kind, message);
    }
  }

  std::string FieldName(const char* type, const char* name) const {
    return std::string(type) + "." + name;
  }

  // Reads a number field; empty -> NaN when allowed. Returns false (after a
  // report) when the field is bad.
  bool Number(std::size_t i, const char* type, const char* name, bool allow_empty,
              double* out) {
    const lt::NumberStatus s = lt::ParseNumber(f_[i], out);
    if (s == lt::NumberStatus::kOk) return true;
    if (s == lt::NumberStatus::kEmpty && allow_empty) {
      *out = NAN;
      return true;
    }
    if (s == lt::NumberStatus::kEmpty) {
      Report(FieldName(type, name), "missing", "the field is empty");
    } else if (s == lt::NumberStatus::kNotFinite) {
      Report(FieldName(type, name), "nan", "NaN or infinite value " + lt::Quote(f_[i]));
    } else {
      Report(FieldName(type, name), "malformed", "not a number: " + lt::Quote(f_[i]));
    }
    return false;
  }

  // hhmmss[.sss] -> seconds of day.
  bool TimeOfDay(std::size_t i, const char* type, double* sod_s) {
    const std::string_view t = f_[i];
    double v = 0.0;
    bool ok = t.size() >= 6 && lt::ParseNumber(t, &v) == lt::NumberStatus::kOk && v >= 0.0;
    if (ok) {
      for (std::size_t k = 0; k < 6; ++k) ok = ok && t[k] >= '0' && t[k] <= '9';
    }
    if (ok) {
      const int hh = (t[0] - '0') * 10 + (t[1] - '0');
      const int mm = (t[2] - '0') * 10 + (t[3] - '0');
      double ss = 0.0;
      lt::ParseNumber(t.substr(4), &ss);
      ok = hh < 24 && mm < 60 && ss < 61.0;  // 60.x is a leap second
      *sod_s = hh * 3600.0 + mm * 60.0 + ss;
    }
    if (!ok) {
      Report(FieldName(type, "time"), t.empty() ? "missing" : "malformed",
                   "time of day is not hhmmss.ss: " + lt::Quote(t));
    }
    return ok;
  }

  // ddmm.mmm,N or dddmm.mmm,E -> signed degrees.
  bool Coordinate(std::size_t value_i, std::size_t hemi_i, const char* type, bool latitude,
                  double* deg) {
    const char* name = latitude ? "lat" : "lon";
    const std::string_view v = f_[value_i];
    const std::string_view h = f_[hemi_i];
    const std::size_t dot = v.find('.');
    const std::size_t int_digits = dot == std::string_view::npos ? v.size() : dot;
    const std::size_t deg_digits = latitude ? 2 : 3;
    double value = 0.0;
    const lt::NumberStatus s = lt::ParseNumber(v, &value);
    if (s == lt::NumberStatus::kEmpty) {
      Report(FieldName(type, name), "missing", "the field is empty");
      return false;
    }
    if (s != lt::NumberStatus::kOk || int_digits != deg_digits + 2 || value < 0.0) {
      Report(FieldName(type, name), s == lt::NumberStatus::kNotFinite ? "nan" : "malformed",
                   std::string("not a ") + (latitude ? "ddmm.mmmm" : "dddmm.mmmm") +
                       " coordinate: " + lt::Quote(v));
      return false;
    }
    const double whole_deg = std::floor(value / 100.0);
    const double minutes = value - whole_deg * 100.0;
    const double limit = latitude ? 90.0 : 180.0;
    *deg = whole_deg + minutes / 60.0;
    if (minutes >= 60.0 || *deg > limit) {
      Report(FieldName(type, name), "range",
                   "coordinate out of range: " + lt::Quote(v));
      return false;
    }
    const char pos = latitude ? 'N' : 'E', neg = latitude ? 'S' : 'W';
    if (h.size() != 1 || (h[0] != pos && h[0] != neg)) {
      Report(FieldName(type, latitude ? "ns" : "ew"), "malformed",
                   std::string("hemisphere must be ") + pos + " or " + neg + ": " + lt::Quote(h));
      return false;
    }
    if (h[0] == neg) *deg = -*deg;
    return true;
  }

  bool CheckCount(const char* type, std::size_t min_fields) {
    if (n_ >= min_fields) return true;
    Report(type, "truncated",
                 std::string(type) + " has " + std::to_string(n_ - 1) + " fields, expected " +
                     std::to_string(min_fields - 1) + " or more");
    return false;
  }

  void Gga() {
    // GGA up to the geoid separation's unit; age and station are optional.
    if (!CheckCount("GGA", 13)) return;
    double sod = 0.0;
    if (!TimeOfDay(1, "GGA", &sod)) return;
    std::int64_t quality = 0;
    if (lt::ParseInteger(f_[6], &quality) != lt::NumberStatus::kOk || quality < 0 || quality > 9) {
      Report("GGA.quality", "malformed", "fix quality is not 0..9: " + lt::Quote(f_[6]));
      return;
    }
    if (quality == 0) {
      Skipped("GGA no fix");
      return;
    }
    double lat = 0.0, lon = 0.0, hdop = NAN, alt = NAN, sep = NAN;
    if (!Coordinate(2, 3, "GGA", true, &lat) || !Coordinate(4, 5, "GGA", false, &lon)) return;
    std::int64_t sats = -1;
    const lt::NumberStatus ss = lt::ParseInteger(f_[7], &sats);
    if (ss == lt::NumberStatus::kEmpty) {
      sats = -1;
    } else if (ss != lt::NumberStatus::kOk || sats < 0 || sats > 255) {
      Report("GGA.satellites", "malformed", "not a satellite count: " + lt::Quote(f_[7]));
      return;
    }
    if (!Number(8, "GGA", "hdop", true, &hdop) || !Number(9, "GGA", "altitude", true, &alt) ||
        !Number(11, "GGA", "geoid_separation", true, &sep)) {
      return;
    }
    if ((!f_[9].empty() && f_[10] != "M") || (!f_[11].empty() && f_[12] != "M")) {
      Report("GGA.unit", "unit", "altitude unit is not M (metres)");
      return;
    }
    PendingFix* p = Epoch(sod, nullptr);
    p->has_gga = true;
    if (!p->has_rmc) {
      p->fix.lat_deg = lat;
      p->fix.lon_deg = lon;
    }
    p->fix.satellites = static_cast<int>(sats);
    p->fix.hdop = hdop;
    p->fix.height_m = alt + sep;  // ellipsoidal: H_msl + N; NaN when either is missing
  }

  void Rmc() {
    if (!CheckCount("RMC", 10)) return;
    double sod = 0.0;
    if (!TimeOfDay(1, "RMC", &sod)) return;
    if (f_[2] == "V") {
      Skipped("RMC no fix");
      return;
    }
    if (f_[2] != "A") {
      Report("RMC.status", "malformed", "status is not A or V: " + lt::Quote(f_[2]));
      return;
    }
    double lat = 0.0, lon = 0.0, speed_kn = NAN, course = NAN;
    if (!Coordinate(3, 4, "RMC", true, &lat) || !Coordinate(5, 6, "RMC", false, &lon)) return;
    if (!Number(7, "RMC", "speed", true, &speed_kn) || !Number(8, "RMC", "course", true, &course)) {
      return;
    }
    if (course < 0.0 || course >= 360.0) {
      Report("RMC.course", "range", "course is not in [0, 360): " + lt::Quote(f_[8]));
      return;
    }
    if (speed_kn < 0.0) {
      Report("RMC.speed", "range", "negative speed: " + lt::Quote(f_[7]));
      return;
    }
    // Date ddmmyy; two-digit years 80..99 are 1980..1999 (GPS began in 1980).
    const std::string_view d = f_[9];
    bool date_ok = d.size() == 6;
    for (char c : d) date_ok = date_ok && c >= '0' && c <= '9';
    CivilDate date;
    if (date_ok) {
      date.day = (d[0] - '0') * 10 + (d[1] - '0');
      date.month = (d[2] - '0') * 10 + (d[3] - '0');
      const int yy = (d[4] - '0') * 10 + (d[5] - '0');
      date.year = yy >= 80 ? 1900 + yy : 2000 + yy;
      const int days_in_month[] = {31, IsLeapYear(date.year) ? 29 : 28, 31, 30, 31, 30,
                                   31, 31, 30, 31, 30, 31};
      date_ok = date.month >= 1 && date.month <= 12 && date.day >= 1 &&
                date.day <= days_in_month[date.month - 1];
    }
    if (!date_ok) {
      Report("RMC.date", d.empty() ? "missing" : "malformed",
                   "date is not ddmmyy: " + lt::Quote(d));
      return;
    }
    const long day = DaysFromCivil(date);
    PendingFix* p = Epoch(sod, &day);
    if (!have_date_) {
      base_day_ = day - p->day_offset;
      have_date_ = true;
    }
    p->has_rmc = true;
    if (!p->has_gga) {
      p->fix.lat_deg = lat;
      p->fix.lon_deg = lon;
    }
    p->fix.speed_mps = speed_kn * kKnotToMps;
    p->fix.course_deg = course;
  }

  // The epoch a sentence at time of day `sod` belongs to: the pending one if
  // it is at the same time, else a new one (also when the time goes back:
  // Finish() reports that with the line). `rmc_day` (days since 1970) is the sentence's date
  // when it has one: once a date is known it says which day this is, which
  // also covers pauses longer than a day; otherwise a time of day that jumps
  // back by more than half a day is the next day.
  PendingFix* Epoch(double sod, const long* rmc_day) {
    constexpr double kSameEpoch_s = 1e-4;  // times are written to 1 ms at most
    long day_offset = day_offset_;
    if (rmc_day != nullptr && have_date_) {
      day_offset = *rmc_day - base_day_;
    } else if (have_last_ && sod < last_sod_ - kMidnightWrapThreshold_s) {
      day_offset = day_offset_ + 1;
    }
    const double t = static_cast<double>(day_offset) * kSecondsPerDay + sod;
    if (have_last_) {
      const double last_t = static_cast<double>(day_offset_) * kSecondsPerDay + last_sod_;
      if (std::fabs(t - last_t) < kSameEpoch_s && current_ != nullptr) return current_;
    }
    Flush();
    staging_ = PendingFix{};
    staging_.sod_s = sod;
    staging_.line = line_;
    staging_.day_offset = day_offset;
    current_ = &staging_;
    day_offset_ = day_offset;
    last_sod_ = sod;
    have_last_ = true;
    return current_;
  }

  // Appends the finished epoch: t_s counts from the first epoch (day 0).
  // The fixes go in under the readers' shared time-order policy
  // (log_text.h): one earlier than its predecessor is reported with its line
  // and kept (ValidateLog sorts).
  void Flush() {
    if (current_ == nullptr) return;
    if (!have_first_) {
      first_sod_s_ = current_->sod_s;
      have_first_ = true;
    }
    GnssFix fix = current_->fix;
    fix.t_s = static_cast<double>(current_->day_offset) * kSecondsPerDay + current_->sod_s -
              first_sod_s_;
    logtext::AppendSample(log_.gnss, std::move(fix), current_->line, logtext::kGnssField, sink_);
    current_ = nullptr;
  }

  ProblemSink& sink_;
  SensorLog& log_;
  std::size_t line_ = 0;
  bool unterminated_ = false;
  std::array<std::string_view, kMaxFields> f_{};
  std::size_t n_ = 0;

  std::vector<std::pair<std::string, std::size_t>> skipped_;
  bool have_first_ = false;
  double first_sod_s_ = 0.0;  // time of day of the first epoch
  PendingFix staging_;
  PendingFix* current_ = nullptr;
  double last_sod_ = 0.0;  // time of day of the latest epoch
  long day_offset_ = 0;    // its day, counted from the first epoch's day
  bool have_last_ = false;
  bool have_date_ = false;
  long base_day_ = 0;      // days since 1970 of the first epoch (once a date is seen)
};

}  // namespace

void ReadNmea(const std::string& path, const ReadOptions& /*options*/, ProblemSink& sink,
              SensorLog& log) {
  const std::string text = lt::ReadFileBytes(path);
  log.source_path = path;
  log.format = "nmea";
  NmeaParser parser(sink, log);
  lt::LineCursor cursor(text);
  std::string_view line;
  while (cursor.Next(&line)) parser.Line(cursor.line_number(), cursor.unterminated(), line);
  parser.Finish();
}

}  // namespace magmap::internal
