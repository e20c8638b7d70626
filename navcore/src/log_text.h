// Private: the text-scanning primitives the log readers share. A reader
// loads the whole file into memory (ReadFileBytes), walks it line by line
// (LineReader: 1-based line numbers, CR-LF tolerated, a last line without a
// newline flagged so that a cut-off file is reported as "truncated"), splits
// each line at its separator (SplitFields) and parses numbers with
// std::from_chars (ParseNumber), which is locale-free and, in g++ 12's
// libstdc++, an exact shortest-path parser several times faster than strtod.
// Nothing here allocates per line; that is what keeps the readers above
// 100 MB/s.
//
// Every reader (CSV, IPIN, ILC 2020, NMEA, GPX, column maps) uses these; the
// names live in internal::logtext, which the readers alias as `lt`.
#pragma once

#include <charconv>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <string>
#include <string_view>
#include <system_error>
#include <utility>
#include <vector>

#include "magmap/navcore/log_io.h"
#include "magmap/navcore/sensor_log.h"

namespace magmap::internal::logtext {

// The whole file as bytes. Throws InputError naming the file when it cannot
// be opened (a wrong path is the user's mistake: exit 2), RuntimeError when
// reading fails part way.
std::string ReadFileBytes(const std::string& path);

// The first `max_bytes` of a file (for format detection); same errors.
std::string ReadFileHead(const std::string& path, std::size_t max_bytes);

// The bytes of a file without copying them: a regular file is mapped
// read-only (its pages come straight from the page cache: no copy, no
// zeroed buffer, which was half of the CSV reader's time), anything else
// (a pipe) is read into memory. Same errors as ReadFileBytes. A file that
// another process truncates while it is being read can fault (SIGBUS) with
// a mapping; logs are not rewritten in place, so the speed is worth it.
class FileView {
 public:
  explicit FileView(const std::string& path);
  ~FileView();
  FileView(const FileView&) = delete;
  FileView& operator=(const FileView&) = delete;
  std::string_view bytes() const { return view_; }

 private:
  void* map_ = nullptr;
  std::size_t map_size_ = 0;
  std::string fallback_;
  std::string_view view_;
};

struct TextLine {
  std::string_view text;      // without the line terminator (and without a trailing CR)
  std::size_t number = 0;     // 1-based
  bool unterminated = false;  // the file ends inside this line (no final newline)
};

class LineReader {
 public:
  explicit LineReader(std::string_view data) : data_(data) {}
  // The next line; false at the end of the data.
  bool Next(TextLine* line) {
    if (pos_ >= data_.size()) return false;
    const char* begin = data_.data() + pos_;
    const std::size_t left = data_.size() - pos_;
    const void* nl = std::memchr(begin, '\n', left);
    std::size_t len;
    if (nl != nullptr) {
      len = static_cast<std::size_t>(static_cast<const char*>(nl) - begin);
      pos_ += len + 1;
      line->unterminated = false;
    } else {
      len = left;
      pos_ = data_.size();
      line->unterminated = true;
    }
    if (len > 0 && begin[len - 1] == '\r') --len;
    line->text = std::string_view(begin, len);
    line->number = ++number_;
    return true;
  }

 private:
  std::string_view data_;
  std::size_t pos_ = 0;
  std::size_t number_ = 0;
};

// Splits `s` at `sep`. Stores up to `max` fields in `out` and returns how
// many fields the line has in all (it may exceed `max`: the caller reports
// the extra ones). An empty line has one empty field.
inline std::size_t SplitFields(std::string_view s, char sep, std::string_view* out,
                               std::size_t max) {
  std::size_t n = 0;
  const char* p = s.data();
  const char* end = p + s.size();
  while (true) {
    const void* hit = std::memchr(p, sep, static_cast<std::size_t>(end - p));
    const char* stop = hit != nullptr ? static_cast<const char*>(hit) : end;
    if (n < max) out[n] = std::string_view(p, static_cast<std::size_t>(stop - p));
    ++n;
    if (hit == nullptr) break;
    p = stop + 1;
  }
  return n;
}

// Trims blanks at both ends: spaces and tabs (hand-edited files), and CR
// and LF (the text of an XML element spans lines; a CRLF file read as LF
// leaves a CR). The one trimming rule of every reader.
inline std::string_view Trim(std::string_view s) {
  auto blank = [](char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\n'; };
  while (!s.empty() && blank(s.front())) s.remove_prefix(1);
  while (!s.empty() && blank(s.back())) s.remove_suffix(1);
  return s;
}

// What a strict parse of one field found. Strict: the whole field (after
// Trim) must be the number, no trailing text; NaN or infinity written in the
// file is told apart from text that is not a number, so a reader reports
// each as its own kind of problem ("nan" / "malformed").
enum class NumberStatus {
  kOk,
  kEmpty,      // nothing there (an absent optional value)
  kMalformed,  // not a number, trailing text, or too small to represent
  kNotFinite,  // "nan", "inf", or too large for a double ("1e999")
};

// Parses a decimal floating-point number (surrounding blanks allowed, one
// optional leading '+' that no other sign may follow) with std::from_chars,
// which is locale-free ("1,5" is not 1.5 under any locale) and, in g++ 12's
// libstdc++, exact and several times faster than strtod.
inline NumberStatus ParseNumber(std::string_view s, double* out) {
  s = Trim(s);
  if (s.empty()) return NumberStatus::kEmpty;
  if (s.front() == '+') {
    s.remove_prefix(1);
    if (s.empty() || s.front() == '-' || s.front() == '+') return NumberStatus::kMalformed;
  }
  const char* end = s.data() + s.size();
  const auto r = std::from_chars(s.data(), end, *out);
  if (r.ec == std::errc::result_out_of_range && r.ptr == end) {
    // Overflow (an infinity in all but name) or underflow (below the
    // smallest denormal): a negative exponent tells them apart.
    const std::size_t e = s.find_first_of("eE");
    const bool underflow = e != std::string_view::npos && e + 1 < s.size() && s[e + 1] == '-';
    return underflow ? NumberStatus::kMalformed : NumberStatus::kNotFinite;
  }
  if (r.ec != std::errc() || r.ptr != end) return NumberStatus::kMalformed;
  if (!std::isfinite(*out)) return NumberStatus::kNotFinite;
  return NumberStatus::kOk;
}

// Parses a decimal integer (surrounding blanks, one optional sign).
inline NumberStatus ParseInteger(std::string_view s, std::int64_t* out) {
  s = Trim(s);
  if (s.empty()) return NumberStatus::kEmpty;
  if (s.front() == '+') {
    s.remove_prefix(1);
    if (s.empty() || s.front() == '-' || s.front() == '+') return NumberStatus::kMalformed;
  }
  const char* end = s.data() + s.size();
  const auto r = std::from_chars(s.data(), end, *out);
  if (r.ec != std::errc() || r.ptr != end) return NumberStatus::kMalformed;
  return NumberStatus::kOk;
}

// Walks the lines of a text buffer like LineReader, for readers that want
// the line alone (NMEA, column maps): LF or CRLF endings, the last line with
// or without an ending, 1-based numbers.
class LineCursor {
 public:
  explicit LineCursor(std::string_view text) : reader_(text) {}
  // Sets *line to the next line without its ending; false at the end.
  bool Next(std::string_view* line) {
    if (!reader_.Next(&current_)) return false;
    *line = current_.text;
    return true;
  }
  std::size_t line_number() const { return current_.number; }
  // Whether the line last returned ends the file without a newline (a file
  // cut off while it was written, when that line is also bad).
  bool unterminated() const { return current_.unterminated; }

 private:
  LineReader reader_;
  TextLine current_;
};

// A short, printable rendering of a field in quotes for a problem message
// (control bytes replaced by '?', more than 40 bytes cut with "..."), so
// binary junk never reaches the terminal.
inline std::string Quote(std::string_view s) {
  constexpr std::size_t kMaxShown = 40;
  std::string out = "'";
  for (std::size_t i = 0; i < s.size() && i < kMaxShown; ++i) {
    const unsigned char c = static_cast<unsigned char>(s[i]);
    out += (c >= 0x20 && c < 0x7f) ? static_cast<char>(c) : '?';
  }
  if (s.size() > kMaxShown) out += "...";
  out += "'";
  return out;
}

// A short, printable excerpt of a field for a problem message.
std::string Excerpt(std::string_view s);

// Splits the first n - 1 fields at `sep` and leaves the rest of the line,
// separators included, in out[n - 1] (a free-text last column). Returns the
// number of fields stored (< n when the line has fewer).
inline std::size_t SplitFieldsRest(std::string_view s, char sep, std::string_view* out,
                                   std::size_t n) {
  std::size_t k = 0;
  while (k + 1 < n) {
    const std::size_t pos = s.find(sep);
    if (pos == std::string_view::npos) break;
    out[k++] = s.substr(0, pos);
    s.remove_prefix(pos + 1);
  }
  out[k++] = s;
  return k;
}

// Reports a bad line: `kind` ("malformed", "nan", ...), except that any
// problem on a last line without a newline is reported as "truncated" (a
// file cut off while it was written).
inline void ReportLine(ProblemSink& sink, const TextLine& line, const std::string& field,
                       const char* kind, const std::string& message) {
  if (line.unterminated) {
    sink.Report(line.number, field, "truncated",
                "the last line is cut short (the file ends without a newline): " + message);
  } else {
    sink.Report(line.number, field, kind, message);
  }
}

// Reports a number that did not parse (status != kOk) in column `column` of
// stream `stream`.
inline void ReportNumber(ProblemSink& sink, const TextLine& line, const char* stream,
                         const char* column, NumberStatus status, std::string_view text) {
  const std::string field = std::string(stream) + "." + column;
  switch (status) {
    case NumberStatus::kNotFinite:
      ReportLine(sink, line, field, "nan", "not a finite number: '" + Excerpt(text) + "'");
      break;
    case NumberStatus::kEmpty:
      ReportLine(sink, line, field, "malformed", "empty value");
      break;
    default:
      ReportLine(sink, line, field, "malformed", "not a number: '" + Excerpt(text) + "'");
      break;
  }
}

// Parses a required number; reports and returns false when it is not one.
inline bool RequireNumber(std::string_view text, const char* stream, const char* column,
                          const TextLine& line, ProblemSink& sink, double* out) {
  const NumberStatus st = ParseNumber(text, out);
  if (st == NumberStatus::kOk) return true;
  ReportNumber(sink, line, stream, column, st, text);
  return false;
}

// Parses an optional number: empty -> NaN and true.
inline bool OptionalNumber(std::string_view text, const char* stream, const char* column,
                           const TextLine& line, ProblemSink& sink, double* out) {
  const NumberStatus st = ParseNumber(text, out);
  if (st == NumberStatus::kOk) return true;
  if (st == NumberStatus::kEmpty) {
    *out = NAN;
    return true;
  }
  ReportNumber(sink, line, stream, column, st, text);
  return false;
}

// Appends a double in the shortest form that reads back bit for bit
// (std::to_chars), as the writers need for exact round trips.
inline void AppendShortest(std::string& out, double v) {
  char buf[32];
  const auto r = std::to_chars(buf, buf + sizeof(buf), v);
  out.append(buf, static_cast<std::size_t>(r.ptr - buf));
}

// Writes `text` to `path` through `path.tmp` and a rename; RuntimeError on
// failure (the temporary is removed).
void WriteFileAtomically(const std::string& path, const std::string& text);

// Stream names used in problem reports and by `magmap log info`.
inline constexpr const char* kAccField = "acc";
inline constexpr const char* kGyroField = "gyro";
inline constexpr const char* kMagField = "mag";
inline constexpr const char* kMagRawField = "mag_raw";
inline constexpr const char* kMagBiasField = "mag_bias";
inline constexpr const char* kPressureField = "pressure";
inline constexpr const char* kGnssField = "gnss";
inline constexpr const char* kReferenceField = "reference";
inline constexpr const char* kOrientationField = "orientation";

// The Android rotation vector (x, y, z) = sin(theta/2) * axis as a unit
// quaternion w,x,y,z with w = sqrt(1 - |v|^2) >= 0 (Android's
// SensorManager.getQuaternionFromVector). A vector slightly longer than 1
// (rounding in the file) gives w = 0 and is renormalised.
inline Eigen::Vector4d QuaternionFromRotationVector(double x, double y, double z) {
  const double s2 = x * x + y * y + z * z;
  if (s2 >= 1.0) {
    const double n = std::sqrt(s2);
    return Eigen::Vector4d(0.0, x / n, y / n, z / n);
  }
  return Eigen::Vector4d(std::sqrt(1.0 - s2), x, y, z);
}

// ---- The readers' shared time-order policy ----------------------------------
//
// Every reader appends through AppendSample(), which checks the new sample
// against the last one of its stream while the line number is still known:
//   t < last.t                    -> "non_monotonic" reported; kept (ValidateLog
//                                    sorts the stream stably);
//   t == last.t, identical values -> "duplicate" reported; not appended (the
//                                    same reading delivered twice carries no
//                                    new information and would count double);
//   t == last.t, different values -> "duplicate_time" reported; kept.
// Values compare bit for bit except that NaN equals NaN (absent fields).

inline bool SameValue(double a, double b) { return a == b || (std::isnan(a) && std::isnan(b)); }

inline bool SameSample(const Vec3Sample& a, const Vec3Sample& b) { return a.v == b.v; }
inline bool SameSample(const PressureSample& a, const PressureSample& b) {
  return SameValue(a.pressure_hPa, b.pressure_hPa) && SameValue(a.temperature_C, b.temperature_C);
}
inline bool SameSample(const GnssFix& a, const GnssFix& b) {
  return SameValue(a.lat_deg, b.lat_deg) && SameValue(a.lon_deg, b.lon_deg) &&
         SameValue(a.height_m, b.height_m) && SameValue(a.h_accuracy_m, b.h_accuracy_m) &&
         SameValue(a.speed_mps, b.speed_mps) && SameValue(a.course_deg, b.course_deg) &&
         a.satellites == b.satellites && SameValue(a.hdop, b.hdop);
}
inline bool SameSample(const ReferencePoint& a, const ReferencePoint& b) {
  return a.has_latlon == b.has_latlon && SameValue(a.lat_deg, b.lat_deg) &&
         SameValue(a.lon_deg, b.lon_deg) && a.has_local == b.has_local &&
         SameValue(a.east_m, b.east_m) && SameValue(a.north_m, b.north_m) &&
         SameValue(a.up_m, b.up_m) && a.floor == b.floor && a.has_floor == b.has_floor &&
         a.label == b.label;
}
inline bool SameSample(const OrientationSample& a, const OrientationSample& b) {
  return a.q_wxyz == b.q_wxyz;
}

// Formats a time for messages ("12.345 s").
std::string FormatTime(double t_s);

// Returns whether the sample was appended (false: a dropped duplicate).
template <typename Sample>
bool AppendSample(std::vector<Sample>& stream, Sample&& s, std::size_t line, const char* field,
                  ProblemSink& sink) {
  if (!stream.empty()) {
    const Sample& last = stream.back();
    if (s.t_s < last.t_s) {
      sink.Report(line, field, "non_monotonic",
                  "time " + FormatTime(s.t_s) + " is earlier than the previous sample's " +
                      FormatTime(last.t_s) + " (the stream is sorted after reading)");
    } else if (s.t_s == last.t_s) {
      if (SameSample(s, last)) {
        sink.Report(line, field, "duplicate",
                    "repeats the previous sample (same time, same values); dropped");
        return false;
      }
      sink.Report(line, field, "duplicate_time",
                  "same time " + FormatTime(s.t_s) +
                      " as the previous sample with different values; both kept");
    }
  }
  stream.push_back(std::move(s));
  return true;
}

// The streams of a SensorLog in a fixed order (the writers' tie order).
enum class Stream {
  kAcc,
  kGyro,
  kMag,
  kMagRaw,
  kMagBias,
  kPressure,
  kGnss,
  kReference,
  kOrientation
};
inline constexpr int kStreamCount = 9;

// Calls fn(stream, index) for every sample of the log, merged by time; ties
// go in Stream order, and each stream keeps its own order whatever its
// times (an unsorted in-memory stream is written as it is). NaN times sort
// last instead of stalling the merge.
template <typename Fn>
void ForEachInTimeOrder(const SensorLog& log, Fn&& fn) {
  const std::size_t size[kStreamCount] = {
      log.acc_mps2.size(),   log.gyro_radps.size(),  log.mag_uT.size(),
      log.mag_raw_uT.size(), log.mag_bias_uT.size(), log.pressure.size(),
      log.gnss.size(),       log.reference.size(),   log.orientation.size()};
  std::size_t next[kStreamCount] = {};
  auto time_of = [&](int k, std::size_t i) -> double {
    switch (static_cast<Stream>(k)) {
      case Stream::kAcc:
        return log.acc_mps2[i].t_s;
      case Stream::kGyro:
        return log.gyro_radps[i].t_s;
      case Stream::kMag:
        return log.mag_uT[i].t_s;
      case Stream::kMagRaw:
        return log.mag_raw_uT[i].t_s;
      case Stream::kMagBias:
        return log.mag_bias_uT[i].t_s;
      case Stream::kPressure:
        return log.pressure[i].t_s;
      case Stream::kGnss:
        return log.gnss[i].t_s;
      case Stream::kReference:
        return log.reference[i].t_s;
      case Stream::kOrientation:
        break;
    }
    return log.orientation[i].t_s;
  };
  double head[kStreamCount] = {};
  for (int k = 0; k < kStreamCount; ++k)
    if (size[k] > 0) head[k] = time_of(k, 0);
  while (true) {
    int best = -1;
    for (int k = 0; k < kStreamCount; ++k) {
      if (next[k] >= size[k]) continue;
      if (best < 0 || head[k] < head[best] || (std::isnan(head[best]) && !std::isnan(head[k])))
        best = k;
    }
    if (best < 0) return;
    fn(static_cast<Stream>(best), next[best]);
    if (++next[best] < size[best]) head[best] = time_of(best, next[best]);
  }
}

}  // namespace magmap::internal::logtext
