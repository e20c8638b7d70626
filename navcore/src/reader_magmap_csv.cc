// The project's own sensor-log CSV ("magmap-log v1", docs/formats.md): its
// reader and its writer, which together round-trip a SensorLog exactly.
//
// Layout: a first line "# magmap-log v1"; "# key: value" metadata lines
// (start_unix_s, start_utc, device, axes, mag_calibrated); "# layout S: ..."
// lines that restate each sensor's columns; one header line
// "sensor,t_s,c1,...,c8"; then one row per sample whose first column names
// the sensor (acc, gyro, mag, mag_raw, mag_bias, pressure, gnss, ref,
// orient) and fixes the meaning of the columns after t_s. The writer merges
// the streams in time order and writes every number in its shortest form
// that reads back bit for bit (std::to_chars); an absent optional value is an
// empty field. The reader is a hand-written single pass over the file in
// memory (std::from_chars, no allocation per row).
#include <array>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <string>
#include <string_view>

#include "log_text.h"
#include "magmap/navcore/errors.h"
#include "magmap/navcore/time.h"
#include "readers.h"

namespace magmap::internal {

namespace {

namespace lt = logtext;

constexpr std::string_view kMagic = "# magmap-log v1";
constexpr std::string_view kMagicPrefix = "# magmap-log v";
constexpr std::string_view kHeader = "sensor,t_s,c1,c2,c3,c4,c5,c6,c7,c8";

// Row names and their columns (after the sensor name). The writer prints
// these as "# layout NAME: COLUMNS" lines; the reader checks such lines.
struct Layout {
  const char* row;
  const char* columns;
};
constexpr std::array<Layout, 9> kLayouts = {{
    {"acc", "t_s,x_mps2,y_mps2,z_mps2"},
    {"gyro", "t_s,x_radps,y_radps,z_radps"},
    {"mag", "t_s,x_uT,y_uT,z_uT"},
    {"mag_raw", "t_s,x_uT,y_uT,z_uT"},
    {"mag_bias", "t_s,x_uT,y_uT,z_uT"},
    {"pressure", "t_s,pressure_hPa,temperature_C"},
    {"gnss", "t_s,lat_deg,lon_deg,height_m,h_accuracy_m,speed_mps,course_deg,satellites,hdop"},
    {"ref", "t_s,lat_deg,lon_deg,east_m,north_m,up_m,floor,label"},
    {"orient", "t_s,qw,qx,qy,qz"},
}};

// ---- UTC text ----------------------------------------------------------------

std::string FormatUtc(double unix_s) {
  const double day_s = 86400.0;
  const double days = std::floor(unix_s / day_s);
  double sod = unix_s - days * day_s;
  long micro = std::lround(sod * 1e6);
  long d = static_cast<long>(days);
  if (micro >= 86400L * 1000000L) {
    micro -= 86400L * 1000000L;
    ++d;
  }
  const CivilDate date = CivilFromDays(d);
  const long s = micro / 1000000L;
  char buf[64];
  std::snprintf(buf, sizeof(buf), "%04d-%02d-%02dT%02ld:%02ld:%02ld.%06ldZ", date.year, date.month,
                date.day, s / 3600, (s / 60) % 60, s % 60, micro % 1000000L);
  return buf;
}

// Parses "YYYY-MM-DDTHH:MM:SS[.fff]Z" into Unix seconds; false when malformed.
bool ParseUtc(std::string_view text, double* unix_s) {
  text = lt::Trim(text);
  if (text.size() < 20 || text.back() != 'Z' || text[10] != 'T') return false;
  try {
    const CivilDate date = ParseIsoDate(std::string(text.substr(0, 10)));
    std::int64_t hh, mm;
    if (text[13] != ':' || text[16] != ':') return false;
    if (lt::ParseInteger(text.substr(11, 2), &hh) != lt::NumberStatus::kOk ||
        lt::ParseInteger(text.substr(14, 2), &mm) != lt::NumberStatus::kOk)
      return false;
    double ss;
    if (lt::ParseNumber(text.substr(17, text.size() - 18), &ss) != lt::NumberStatus::kOk)
      return false;
    if (hh < 0 || hh > 23 || mm < 0 || mm > 59 || ss < 0.0 || ss >= 61.0) return false;
    *unix_s = static_cast<double>(DaysFromCivil(date)) * 86400.0 +
              static_cast<double>(hh * 3600 + mm * 60) + ss;
    return true;
  } catch (const InputError&) {
    return false;
  }
}

// ---- reading -----------------------------------------------------------------

constexpr std::size_t kMaxFields = 12;

class CsvReader {
 public:
  CsvReader(const std::string& path, ProblemSink& sink, SensorLog& log)
      : path_(path), sink_(sink), log_(log) {}

  void Run(std::string_view data) {
    Reserve(data);
    lt::LineReader lines(data);
    lt::TextLine line;
    if (!lines.Next(&line) || !StartsWith(line.text, kMagicPrefix)) {
      throw InputError(path_, 1, "header",
                       "not a magmap log: the first line must be '" + std::string(kMagic) + "'");
    }
    if (lt::Trim(line.text) != kMagic) {
      throw InputError(
          path_, 1, "header",
          "unsupported magmap-log version '" + lt::Excerpt(line.text) + "' (this reader knows v1)");
    }
    while (lines.Next(&line)) {
      const std::string_view l = line.text;
      if (l.empty()) continue;
      if (l[0] == '#') {
        Comment(line);
        continue;
      }
      Row(line);
    }
    if (std::isnan(log_.start_unix_s) && !std::isnan(start_utc_s_))
      log_.start_unix_s = start_utc_s_;
  }

 private:
  // Counts the rows of each 3-axis stream in a quick first pass and
  // reserves them: growing by doubling and shrinking afterwards cost more
  // (two copies of every sample, and a peak of up to 2x the final size).
  void Reserve(std::string_view data) {
    std::size_t acc = 0, gyro = 0, mag = 0;
    lt::LineReader lines(data);
    lt::TextLine line;
    while (lines.Next(&line)) {
      const std::string_view l = line.text;
      if (l.size() < 4) continue;
      if (l[0] == 'a' && l.compare(0, 4, "acc,") == 0)
        ++acc;
      else if (l[0] == 'g' && l.compare(0, 4, "gyro") == 0)
        ++gyro;
      else if (l[0] == 'm' && l.compare(0, 4, "mag,") == 0)
        ++mag;
    }
    log_.acc_mps2.reserve(acc);
    log_.gyro_radps.reserve(gyro);
    log_.mag_uT.reserve(mag);
  }

  static bool StartsWith(std::string_view s, std::string_view p) {
    return s.size() >= p.size() && s.compare(0, p.size(), p) == 0;
  }

  void Comment(const lt::TextLine& line) {
    std::string_view l = line.text.substr(1);
    if (!l.empty() && l[0] == ' ') l.remove_prefix(1);
    const std::size_t colon = l.find(':');
    if (colon == std::string_view::npos) return;  // a plain comment
    const std::string_view key = l.substr(0, colon);
    std::string_view value = l.substr(colon + 1);
    if (!value.empty() && value[0] == ' ') value.remove_prefix(1);
    if (key == "start_unix_s") {
      double v;
      const lt::NumberStatus st = lt::ParseNumber(value, &v);
      if (st == lt::NumberStatus::kOk) {
        log_.start_unix_s = v;
      } else if (st != lt::NumberStatus::kEmpty && lt::Trim(value) != "unknown") {
        lt::ReportLine(sink_, line, "start_unix_s", "malformed",
                       "not a Unix time: '" + lt::Excerpt(value) + "'");
      }
    } else if (key == "start_utc") {
      if (!ParseUtc(value, &start_utc_s_) && lt::Trim(value) != "unknown") {
        lt::ReportLine(sink_, line, "start_utc", "malformed",
                       "not a UTC time YYYY-MM-DDTHH:MM:SS.sssZ: '" + lt::Excerpt(value) + "'");
      }
    } else if (key == "device") {
      log_.device = std::string(value);
    } else if (key == "axes") {
      if (!ParseAxisConvention(std::string(lt::Trim(value)), &log_.axes)) {
        lt::ReportLine(
            sink_, line, "axes", "malformed",
            "unknown axis convention '" + lt::Excerpt(value) + "' (android, flu, frd, unknown)");
      }
    } else if (key == "mag_calibrated") {
      const std::string_view v = lt::Trim(value);
      if (v == "true" || v == "1") {
        log_.mag_calibrated = true;
      } else if (v == "false" || v == "0") {
        log_.mag_calibrated = false;
      } else {
        lt::ReportLine(sink_, line, "mag_calibrated", "malformed",
                       "expected true or false, found '" + lt::Excerpt(v) + "'");
      }
    } else if (StartsWith(key, "layout ")) {
      const std::string_view row = key.substr(7);
      for (const Layout& layout : kLayouts) {
        if (row == layout.row && lt::Trim(value) != layout.columns) {
          throw InputError(path_, line.number, std::string(row),
                           "column layout '" + std::string(lt::Trim(value)) +
                               "' differs from magmap-log v1 ('" + layout.columns + "')");
        }
      }
    }
    // Other keys: written by a newer writer or a person; ignored.
  }

  void Row(const lt::TextLine& line) {
    std::string_view f[kMaxFields];
    const std::string_view l = line.text;
    const std::size_t comma = l.find(',');
    const std::string_view name = l.substr(0, comma);
    switch (name.size()) {
      case 3:
        if (name == "acc") return Vec3(line, "acc", lt::kAccField, log_.acc_mps2, f);
        if (name == "mag") return Vec3(line, "mag", lt::kMagField, log_.mag_uT, f);
        if (name == "ref") return Reference(line, f);
        break;
      case 4:
        if (name == "gyro") return Vec3(line, "gyro", lt::kGyroField, log_.gyro_radps, f);
        if (name == "gnss") return Gnss(line, f);
        break;
      case 6:
        if (name == "orient") return Orientation(line, f);
        if (name == "sensor") return;  // the header line
        break;
      case 7:
        if (name == "mag_raw") return Vec3(line, "mag_raw", lt::kMagRawField, log_.mag_raw_uT, f);
        break;
      case 8:
        if (name == "mag_bias")
          return Vec3(line, "mag_bias", lt::kMagBiasField, log_.mag_bias_uT, f);
        if (name == "pressure") return Pressure(line, f);
        break;
      default:
        break;
    }
    // A row kind this reader does not know: from a newer writer (kept
    // count of), or garbage (reported).
    bool identifier = !name.empty() && comma != std::string_view::npos;
    for (char c : name)
      identifier = identifier && ((c >= 'a' && c <= 'z') || c == '_' || (c >= '0' && c <= '9'));
    if (identifier) {
      ++log_.skipped_tags[std::string(name)];
    } else {
      lt::ReportLine(sink_, line, "sensor", "malformed",
                     "not a magmap-log row: '" + lt::Excerpt(l) + "'");
    }
  }

  bool Count(const lt::TextLine& line, const char* row, std::size_t n, std::size_t expected) {
    if (n == expected) return true;
    lt::ReportLine(sink_, line, row, "malformed",
                   "expected " + std::to_string(expected) + " fields in a " + row + " row, found " +
                       std::to_string(n));
    return false;
  }

  void Vec3(const lt::TextLine& line, const char* row, const char* field,
            std::vector<Vec3Sample>& stream, std::string_view* f) {
    const std::size_t n = lt::SplitFields(line.text, ',', f, kMaxFields);
    if (!Count(line, row, n, 5)) return;
    Vec3Sample s;
    if (!lt::RequireNumber(f[1], row, "t_s", line, sink_, &s.t_s) ||
        !lt::RequireNumber(f[2], row, "x", line, sink_, &s.v.x()) ||
        !lt::RequireNumber(f[3], row, "y", line, sink_, &s.v.y()) ||
        !lt::RequireNumber(f[4], row, "z", line, sink_, &s.v.z()))
      return;
    lt::AppendSample(stream, std::move(s), line.number, field, sink_);
  }

  void Pressure(const lt::TextLine& line, std::string_view* f) {
    const std::size_t n = lt::SplitFields(line.text, ',', f, kMaxFields);
    if (n != 3 && !Count(line, "pressure", n, 4)) return;
    PressureSample s;
    if (!lt::RequireNumber(f[1], "pressure", "t_s", line, sink_, &s.t_s) ||
        !lt::RequireNumber(f[2], "pressure", "pressure_hPa", line, sink_, &s.pressure_hPa))
      return;
    if (n == 4 &&
        !lt::OptionalNumber(f[3], "pressure", "temperature_C", line, sink_, &s.temperature_C))
      return;
    lt::AppendSample(log_.pressure, std::move(s), line.number, lt::kPressureField, sink_);
  }

  bool OptionalInt(std::string_view text, const char* row, const char* column,
                   const lt::TextLine& line, int* out, bool* present) {
    std::int64_t v = 0;
    const lt::NumberStatus st = lt::ParseInteger(text, &v);
    *present = st == lt::NumberStatus::kOk;
    if (st == lt::NumberStatus::kEmpty) return true;
    if (st != lt::NumberStatus::kOk || v < -1000000 || v > 1000000) {
      lt::ReportLine(sink_, line, std::string(row) + "." + column, "malformed",
                     "not an integer: '" + lt::Excerpt(text) + "'");
      return false;
    }
    *out = static_cast<int>(v);
    return true;
  }

  void Gnss(const lt::TextLine& line, std::string_view* f) {
    const std::size_t n = lt::SplitFields(line.text, ',', f, kMaxFields);
    if (!Count(line, "gnss", n, 10)) return;
    GnssFix g;
    bool has_sats = false;
    if (!lt::RequireNumber(f[1], "gnss", "t_s", line, sink_, &g.t_s) ||
        !lt::RequireNumber(f[2], "gnss", "lat_deg", line, sink_, &g.lat_deg) ||
        !lt::RequireNumber(f[3], "gnss", "lon_deg", line, sink_, &g.lon_deg) ||
        !lt::OptionalNumber(f[4], "gnss", "height_m", line, sink_, &g.height_m) ||
        !lt::OptionalNumber(f[5], "gnss", "h_accuracy_m", line, sink_, &g.h_accuracy_m) ||
        !lt::OptionalNumber(f[6], "gnss", "speed_mps", line, sink_, &g.speed_mps) ||
        !lt::OptionalNumber(f[7], "gnss", "course_deg", line, sink_, &g.course_deg) ||
        !OptionalInt(f[8], "gnss", "satellites", line, &g.satellites, &has_sats) ||
        !lt::OptionalNumber(f[9], "gnss", "hdop", line, sink_, &g.hdop))
      return;
    if (!has_sats) g.satellites = -1;
    if (!CheckLatLon(line, "gnss", g.lat_deg, g.lon_deg)) return;
    lt::AppendSample(log_.gnss, std::move(g), line.number, lt::kGnssField, sink_);
  }

  bool CheckLatLon(const lt::TextLine& line, const char* row, double lat, double lon) {
    if (lat >= -90.0 && lat <= 90.0 && lon >= -180.0 && lon <= 360.0) return true;
    lt::ReportLine(sink_, line, std::string(row) + ".lat_deg", "malformed",
                   "latitude/longitude out of range");
    return false;
  }

  void Reference(const lt::TextLine& line, std::string_view* f) {
    const std::size_t n = lt::SplitFieldsRest(line.text, ',', f, 9);
    if (!Count(line, "ref", n, 9)) return;
    ReferencePoint r;
    double lat, lon, east, north;
    if (!lt::RequireNumber(f[1], "ref", "t_s", line, sink_, &r.t_s) ||
        !lt::OptionalNumber(f[2], "ref", "lat_deg", line, sink_, &lat) ||
        !lt::OptionalNumber(f[3], "ref", "lon_deg", line, sink_, &lon) ||
        !lt::OptionalNumber(f[4], "ref", "east_m", line, sink_, &east) ||
        !lt::OptionalNumber(f[5], "ref", "north_m", line, sink_, &north) ||
        !lt::OptionalNumber(f[6], "ref", "up_m", line, sink_, &r.up_m) ||
        !OptionalInt(f[7], "ref", "floor", line, &r.floor, &r.has_floor))
      return;
    if (std::isnan(lat) != std::isnan(lon) || std::isnan(east) != std::isnan(north)) {
      lt::ReportLine(sink_, line, "ref", "malformed",
                     "lat_deg/lon_deg and east_m/north_m come in pairs (both or neither)");
      return;
    }
    r.has_latlon = !std::isnan(lat);
    r.has_local = !std::isnan(east);
    if (r.has_latlon) {
      if (!CheckLatLon(line, "ref", lat, lon)) return;
      r.lat_deg = lat;
      r.lon_deg = lon;
    }
    if (r.has_local) {
      r.east_m = east;
      r.north_m = north;
    }
    if (!r.has_floor) r.floor = 0;
    if (!Label(f[8], &r.label)) {
      lt::ReportLine(sink_, line, "ref.label", "malformed", "unterminated quoted label");
      return;
    }
    lt::AppendSample(log_.reference, std::move(r), line.number, lt::kReferenceField, sink_);
  }

  // A label as written by the writer: raw, or "quoted" with "" for a quote.
  static bool Label(std::string_view text, std::string* out) {
    if (text.empty() || text.front() != '"') {
      *out = std::string(text);
      return true;
    }
    if (text.size() < 2 || text.back() != '"') return false;
    text = text.substr(1, text.size() - 2);
    out->clear();
    for (std::size_t i = 0; i < text.size(); ++i) {
      if (text[i] == '"') {
        if (i + 1 >= text.size() || text[i + 1] != '"') return false;
        ++i;
      }
      out->push_back(text[i]);
    }
    return true;
  }

  void Orientation(const lt::TextLine& line, std::string_view* f) {
    const std::size_t n = lt::SplitFields(line.text, ',', f, kMaxFields);
    if (!Count(line, "orient", n, 6)) return;
    OrientationSample o;
    if (!lt::RequireNumber(f[1], "orient", "t_s", line, sink_, &o.t_s) ||
        !lt::RequireNumber(f[2], "orient", "qw", line, sink_, &o.q_wxyz[0]) ||
        !lt::RequireNumber(f[3], "orient", "qx", line, sink_, &o.q_wxyz[1]) ||
        !lt::RequireNumber(f[4], "orient", "qy", line, sink_, &o.q_wxyz[2]) ||
        !lt::RequireNumber(f[5], "orient", "qz", line, sink_, &o.q_wxyz[3]))
      return;
    lt::AppendSample(log_.orientation, std::move(o), line.number, lt::kOrientationField, sink_);
  }

  const std::string& path_;
  ProblemSink& sink_;
  SensorLog& log_;
  double start_utc_s_ = NAN;
};

// ---- writing -----------------------------------------------------------------

void AppendOptional(std::string& out, double v) {
  if (!std::isnan(v)) lt::AppendShortest(out, v);
}

void AppendVec3(std::string& out, const char* row, const Vec3Sample& s) {
  out += row;
  out += ',';
  lt::AppendShortest(out, s.t_s);
  for (int k = 0; k < 3; ++k) {
    out += ',';
    lt::AppendShortest(out, s.v[k]);
  }
  out += '\n';
}

void AppendLabel(std::string& out, const std::string& label) {
  std::string clean = label;
  for (char& c : clean)
    if (c == '\n' || c == '\r') c = ' ';  // one row per line
  const bool quote = clean.find_first_of(",\"") != std::string::npos ||
                     (!clean.empty() && (clean.front() == ' ' || clean.back() == ' '));
  if (!quote) {
    out += clean;
    return;
  }
  out += '"';
  for (char c : clean) {
    if (c == '"') out += '"';
    out += c;
  }
  out += '"';
}

std::string OneLine(const std::string& s) {
  std::string out = s;
  for (char& c : out)
    if (c == '\n' || c == '\r') c = ' ';
  return out;
}

}  // namespace

void ReadMagmapCsv(const std::string& path, const ReadOptions&, ProblemSink& sink, SensorLog& log) {
  const logtext::FileView file(path);
  log.format = LogFormatName(LogFormat::kMagmapCsv);
  CsvReader reader(path, sink, log);
  reader.Run(file.bytes());
}

}  // namespace magmap::internal

namespace magmap {

LogWriteSummary WriteMagmapCsv(const SensorLog& log, const std::string& path) {
  namespace lt = internal::logtext;
  LogWriteSummary summary;
  std::string out;
  // ~48 bytes per 3-axis row at full double precision.
  out.reserve(256 + 56 * (log.acc_mps2.size() + log.gyro_radps.size() + log.mag_uT.size() +
                          log.mag_raw_uT.size() + log.mag_bias_uT.size()));
  out += internal::kMagic;
  out += '\n';
  out += "# start_unix_s: ";
  if (std::isnan(log.start_unix_s)) {
    out += "unknown\n# start_utc: unknown\n";
  } else {
    lt::AppendShortest(out, log.start_unix_s);
    out += "\n# start_utc: " + internal::FormatUtc(log.start_unix_s) + "\n";
  }
  out += "# device: " + internal::OneLine(log.device) + "\n";
  out += std::string("# axes: ") + AxisConventionName(log.axes) + "\n";
  out += std::string("# mag_calibrated: ") + (log.mag_calibrated ? "true" : "false") + "\n";
  for (const internal::Layout& layout : internal::kLayouts)
    out += std::string("# layout ") + layout.row + ": " + layout.columns + "\n";
  out += internal::kHeader;
  out += '\n';

  using lt::Stream;
  lt::ForEachInTimeOrder(log, [&](Stream stream, std::size_t i) {
    ++summary.rows;
    switch (stream) {
      case Stream::kAcc:
        internal::AppendVec3(out, "acc", log.acc_mps2[i]);
        break;
      case Stream::kGyro:
        internal::AppendVec3(out, "gyro", log.gyro_radps[i]);
        break;
      case Stream::kMag:
        internal::AppendVec3(out, "mag", log.mag_uT[i]);
        break;
      case Stream::kMagRaw:
        internal::AppendVec3(out, "mag_raw", log.mag_raw_uT[i]);
        break;
      case Stream::kMagBias:
        internal::AppendVec3(out, "mag_bias", log.mag_bias_uT[i]);
        break;
      case Stream::kPressure: {
        const PressureSample& p = log.pressure[i];
        out += "pressure,";
        lt::AppendShortest(out, p.t_s);
        out += ',';
        lt::AppendShortest(out, p.pressure_hPa);
        out += ',';
        internal::AppendOptional(out, p.temperature_C);
        out += '\n';
        break;
      }
      case Stream::kGnss: {
        const GnssFix& g = log.gnss[i];
        out += "gnss,";
        lt::AppendShortest(out, g.t_s);
        for (double v :
             {g.lat_deg, g.lon_deg, g.height_m, g.h_accuracy_m, g.speed_mps, g.course_deg}) {
          out += ',';
          internal::AppendOptional(out, v);
        }
        out += ',';
        if (g.satellites >= 0) out += std::to_string(g.satellites);
        out += ',';
        internal::AppendOptional(out, g.hdop);
        out += '\n';
        break;
      }
      case Stream::kReference: {
        const ReferencePoint& r = log.reference[i];
        out += "ref,";
        lt::AppendShortest(out, r.t_s);
        out += ',';
        if (r.has_latlon) internal::AppendOptional(out, r.lat_deg);
        out += ',';
        if (r.has_latlon) internal::AppendOptional(out, r.lon_deg);
        out += ',';
        if (r.has_local) internal::AppendOptional(out, r.east_m);
        out += ',';
        if (r.has_local) internal::AppendOptional(out, r.north_m);
        out += ',';
        internal::AppendOptional(out, r.up_m);
        out += ',';
        if (r.has_floor) out += std::to_string(r.floor);
        out += ',';
        internal::AppendLabel(out, r.label);
        out += '\n';
        break;
      }
      case Stream::kOrientation: {
        const OrientationSample& o = log.orientation[i];
        out += "orient,";
        lt::AppendShortest(out, o.t_s);
        for (int k = 0; k < 4; ++k) {
          out += ',';
          lt::AppendShortest(out, o.q_wxyz[k]);
        }
        out += '\n';
        break;
      }
    }
  });
  lt::WriteFileAtomically(path, out);
  return summary;
}

}  // namespace magmap
