// The GPX 1.1 reader: track points as GNSS fixes or as reference positions.
//
// GPX (www.topografix.com/GPX/1/1) is XML: <gpx> holds tracks <trk>, each
// with segments <trkseg> of points <trkpt lat=".." lon="..">. A point's
// children read here are <ele> (m), <time> (xsd:dateTime, UTC), <sat>,
// <hdop>, <geoidheight> (m, the geoid above the WGS84 ellipsoid, "as defined
// in NMEA GGA") and <name>; <speed> (m/s) and <course> (degrees from true
// north) are taken from the point or from any of its <extensions> (GPX 1.0
// had them in the point; Garmin's TrackPointExtension carries them in
// extensions). Segments and tracks are read one after the other into one
// time-ordered stream; waypoints and routes are counted in skipped_tags.
//
// Height: GPX does not fix the datum of <ele> (most writers use mean sea
// level, many phones the ellipsoid). When the point has <geoidheight> N the
// ellipsoidal height is h = ele + N, as for NMEA GGA; otherwise ele is
// taken as given.
//
// With ReadOptions::gpx_as_reference the points become reference positions
// (ground truth, has_latlon) labelled with their <name>; otherwise GNSS
// fixes. A point without a time cannot be placed on the log's time line: it
// is reported ("missing") and skipped.
//
// The XML is parsed with expat, which is strict (a well-formedness error
// stops it at its line: the points before it are kept, the problem is
// reported) and safe with untrusted files (no external entities are loaded;
// expat >= 2.4 limits entity expansion against "billion laughs").
// Exceptions must not cross expat's C frames, so the handlers queue problems
// and stop the parser in strict mode; the problems reach the sink after
// XML_Parse returns.
#include <expat.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <exception>
#include <string>
#include <string_view>
#include <vector>

#include "magmap/navcore/errors.h"
#include "magmap/navcore/time.h"
#include "log_text.h"
#include "readers.h"

namespace magmap::internal {

namespace lt = logtext;
namespace {

constexpr char kNsSeparator = '\x1f';  // between namespace URI and local name

struct QueuedProblem {
  std::size_t line;
  std::string field, kind, message;
};

// A complete track point, kept until the parse is over.
struct ParsedPoint {
  std::size_t line;
  double unix_s;
  GnssFix fix;  // t_s unset; height already combined
  std::string name;
};

// Parses an xsd:dateTime "YYYY-MM-DDThh:mm:ss[.f][Z|+hh:mm|-hh:mm]" (no zone
// means UTC, as GPX requires) into Unix seconds; false when malformed.
bool ParseIsoDateTime(std::string_view s, double* unix_s) {
  s = lt::Trim(s);
  auto digits = [&](std::size_t pos, std::size_t n, int* out) {
    if (pos + n > s.size()) return false;
    int v = 0;
    for (std::size_t i = pos; i < pos + n; ++i) {
      if (s[i] < '0' || s[i] > '9') return false;
      v = v * 10 + (s[i] - '0');
    }
    *out = v;
    return true;
  };
  CivilDate d;
  int hh = 0, mm = 0, ss = 0;
  if (!digits(0, 4, &d.year) || s.size() < 19 || s[4] != '-' || !digits(5, 2, &d.month) ||
      s[7] != '-' || !digits(8, 2, &d.day) || (s[10] != 'T' && s[10] != 't') ||
      !digits(11, 2, &hh) || s[13] != ':' || !digits(14, 2, &mm) || s[16] != ':' ||
      !digits(17, 2, &ss)) {
    return false;
  }
  const int days_in_month[] = {31, IsLeapYear(d.year) ? 29 : 28, 31, 30, 31, 30,
                               31, 31, 30, 31, 30, 31};
  if (d.month < 1 || d.month > 12 || d.day < 1 || d.day > days_in_month[d.month - 1] ||
      hh > 23 || mm > 59 || ss > 60) {
    return false;
  }
  std::size_t pos = 19;
  double frac = 0.0;
  if (pos < s.size() && s[pos] == '.') {
    double scale = 0.1;
    ++pos;
    const std::size_t first = pos;
    while (pos < s.size() && s[pos] >= '0' && s[pos] <= '9') {
      frac += (s[pos] - '0') * scale;
      scale *= 0.1;
      ++pos;
    }
    if (pos == first) return false;
  }
  int offset_s = 0;
  if (pos < s.size()) {
    if ((s[pos] == 'Z' || s[pos] == 'z') && pos + 1 == s.size()) {
      ++pos;
    } else if ((s[pos] == '+' || s[pos] == '-') && pos + 6 == s.size() && s[pos + 3] == ':') {
      int oh = 0, om = 0;
      if (!digits(pos + 1, 2, &oh) || !digits(pos + 4, 2, &om) || oh > 23 || om > 59) {
        return false;
      }
      offset_s = (s[pos] == '+' ? 1 : -1) * (oh * 3600 + om * 60);
      pos += 6;
    } else {
      return false;
    }
  }
  *unix_s = static_cast<double>(DaysFromCivil(d)) * 86400.0 + hh * 3600.0 + mm * 60.0 + ss +
            frac - offset_s;
  return true;
}

class GpxParser {
 public:
  explicit GpxParser(bool strict) : strict_(strict) {}

  // Parses the whole document. Returns the problems found, in order.
  void Parse(const std::string& text) {
    parser_ = XML_ParserCreateNS(nullptr, kNsSeparator);
    if (parser_ == nullptr) throw RuntimeError("cannot create the XML parser (out of memory)");
    XML_SetUserData(parser_, this);
    XML_SetElementHandler(parser_, &GpxParser::OnStart, &GpxParser::OnEnd);
    XML_SetCharacterDataHandler(parser_, &GpxParser::OnText);
    // Feed in chunks: XML_Parse takes an int length.
    constexpr std::size_t kChunk = 1 << 24;
    std::size_t pos = 0;
    bool ok = true;
    do {
      const std::size_t n = std::min(kChunk, text.size() - pos);
      const bool final_chunk = pos + n == text.size();
      ok = XML_Parse(parser_, text.data() + pos, static_cast<int>(n), final_chunk) ==
           XML_STATUS_OK;
      pos += n;
    } while (ok && pos < text.size());
    if (!ok && XML_GetErrorCode(parser_) != XML_ERROR_ABORTED) {
      const std::size_t line = XML_GetCurrentLineNumber(parser_);
      Queue(line, "xml", "malformed",
            std::string("XML error: ") + XML_ErrorString(XML_GetErrorCode(parser_)) +
                (in_point_ ? " (the track point open here is lost)" : ""));
    }
    XML_ParserFree(parser_);
    parser_ = nullptr;
    if (handler_error_) std::rethrow_exception(handler_error_);
  }

  const std::vector<QueuedProblem>& problems() const { return problems_; }
  const std::vector<ParsedPoint>& points() const { return points_; }
  std::size_t waypoints() const { return waypoints_; }
  std::size_t routes() const { return routes_; }
  // No root element at all (an empty file, or text that is not XML), or a
  // root that is not GPX's.
  bool not_gpx() const { return not_gpx_ || depth_seen_ == 0; }
  const std::string& root_name() const { return root_name_; }

 private:
  // Local name and whether the element is in the GPX namespace (1.1, 1.0 or
  // none).
  static std::string_view Local(const XML_Char* name, bool* in_gpx_ns) {
    const std::string_view full(name);
    const std::size_t sep = full.rfind(kNsSeparator);
    if (sep == std::string_view::npos) {
      *in_gpx_ns = true;
      return full;
    }
    const std::string_view ns = full.substr(0, sep);
    *in_gpx_ns = ns == "http://www.topografix.com/GPX/1/1" ||
                 ns == "http://www.topografix.com/GPX/1/0";
    return full.substr(sep + 1);
  }

  static void XMLCALL OnStart(void* self, const XML_Char* name, const XML_Char** atts) {
    auto* p = static_cast<GpxParser*>(self);
    try {
      p->Start(name, atts);
    } catch (...) {
      p->handler_error_ = std::current_exception();
      XML_StopParser(p->parser_, XML_FALSE);
    }
  }
  static void XMLCALL OnEnd(void* self, const XML_Char* name) {
    auto* p = static_cast<GpxParser*>(self);
    try {
      p->End(name);
    } catch (...) {
      p->handler_error_ = std::current_exception();
      XML_StopParser(p->parser_, XML_FALSE);
    }
  }
  static void XMLCALL OnText(void* self, const XML_Char* s, int len) {
    auto* p = static_cast<GpxParser*>(self);
    constexpr std::size_t kMaxText = 4096;  // a leaf value; more is junk
    try {
      if (p->collect_ && p->text_.size() < kMaxText) p->text_.append(s, static_cast<std::size_t>(len));
    } catch (...) {
      p->handler_error_ = std::current_exception();
      XML_StopParser(p->parser_, XML_FALSE);
    }
  }

  void Queue(std::size_t line, std::string field, std::string kind, std::string message) {
    problems_.push_back({line, std::move(field), std::move(kind), std::move(message)});
    if (strict_ && parser_ != nullptr) XML_StopParser(parser_, XML_FALSE);
  }
  std::size_t Line() const { return XML_GetCurrentLineNumber(parser_); }

  void Start(const XML_Char* name, const XML_Char** atts) {
    bool gpx_ns = false;
    const std::string_view local = Local(name, &gpx_ns);
    ++depth_;
    depth_seen_ = std::max(depth_seen_, depth_);
    collect_ = false;
    if (depth_ == 1) {
      root_name_ = std::string(local);
      if (local != "gpx" || !gpx_ns) {
        not_gpx_ = true;
        XML_StopParser(parser_, XML_FALSE);
      }
      return;
    }
    if (!in_point_) {
      if (gpx_ns && depth_ == 2 && local == "wpt") ++waypoints_;
      if (gpx_ns && depth_ == 2 && local == "rte") ++routes_;
      if (gpx_ns && local == "trkpt" && depth_ == 4) BeginPoint(atts);
      return;
    }
    // Inside a track point: the leaves we read.
    const bool direct_child = depth_ == point_depth_ + 1;
    if ((gpx_ns && direct_child &&
         (local == "ele" || local == "time" || local == "sat" || local == "hdop" ||
          local == "geoidheight" || local == "name")) ||
        local == "speed" || local == "course") {
      collect_ = true;
      text_.clear();
      leaf_line_ = Line();
    }
  }

  void End(const XML_Char* name) {
    bool gpx_ns = false;
    const std::string_view local = Local(name, &gpx_ns);
    if (in_point_ && depth_ == point_depth_) {
      EndPoint();
    } else if (in_point_ && collect_) {
      Leaf(local);
    }
    collect_ = false;
    --depth_;
  }

  void BeginPoint(const XML_Char** atts) {
    in_point_ = true;
    point_depth_ = depth_;
    point_line_ = Line();
    point_bad_ = false;
    have_time_ = false;
    ele_ = geoid_ = NAN;
    fix_ = GnssFix{};
    name_.clear();
    bool have_lat = false, have_lon = false;
    for (int i = 0; atts[i] != nullptr; i += 2) {
      const std::string_view key(atts[i]);
      if (key != "lat" && key != "lon") continue;
      const bool is_lat = key == "lat";
      double v = 0.0;
      const lt::NumberStatus s = lt::ParseNumber(atts[i + 1], &v);
      const double limit = is_lat ? 90.0 : 180.0;
      if (s != lt::NumberStatus::kOk) {
        Bad(point_line_, std::string(key), s == lt::NumberStatus::kNotFinite ? "nan" : "malformed",
            "not a number: " + lt::Quote(atts[i + 1]));
      } else if (std::fabs(v) > limit) {
        Bad(point_line_, std::string(key), "range", "out of range: " + lt::Quote(atts[i + 1]));
      }
      (is_lat ? fix_.lat_deg : fix_.lon_deg) = v;
      (is_lat ? have_lat : have_lon) = true;
    }
    if (!have_lat || !have_lon) {
      Bad(point_line_, have_lat ? "lon" : "lat", "missing", "track point without lat or lon");
    }
  }

  void Bad(std::size_t line, const std::string& field, const char* kind,
           const std::string& message) {
    if (point_bad_) return;  // one report per point: the first fault
    point_bad_ = true;
    Queue(line, field, kind, message);
  }

  void Leaf(std::string_view local) {
    const std::string name(local);
    if (local == "name") {
      name_ = std::string(lt::Trim(text_));
      return;
    }
    if (local == "time") {
      if (!ParseIsoDateTime(text_, &time_unix_s_)) {
        Bad(leaf_line_, "time", "malformed", "not an ISO 8601 UTC time: " + lt::Quote(text_));
      }
      have_time_ = true;
      return;
    }
    if (local == "sat") {
      std::int64_t n = 0;
      if (lt::ParseInteger(text_, &n) != lt::NumberStatus::kOk || n < 0 || n > 255) {
        Bad(leaf_line_, name, "malformed", "not a satellite count: " + lt::Quote(text_));
      }
      fix_.satellites = static_cast<int>(n);
      return;
    }
    double v = 0.0;
    const lt::NumberStatus s = lt::ParseNumber(text_, &v);
    if (s != lt::NumberStatus::kOk) {
      Bad(leaf_line_, name, s == lt::NumberStatus::kNotFinite ? "nan" : "malformed",
          "not a number: " + lt::Quote(text_));
      return;
    }
    if (local == "ele") {
      ele_ = v;
    } else if (local == "geoidheight") {
      geoid_ = v;
    } else if (local == "hdop") {
      if (v < 0.0) Bad(leaf_line_, name, "range", "negative HDOP");
      fix_.hdop = v;
    } else if (local == "speed") {
      if (v < 0.0) Bad(leaf_line_, name, "range", "negative speed");
      fix_.speed_mps = v;
    } else if (local == "course") {
      if (v < 0.0 || v >= 360.0) Bad(leaf_line_, name, "range", "course not in [0, 360)");
      fix_.course_deg = v;
    }
  }

  void EndPoint() {
    in_point_ = false;
    if (point_bad_) return;
    if (!have_time_) {
      Queue(point_line_, "time", "missing", "track point without <time>");
      return;
    }
    fix_.height_m = std::isnan(geoid_) ? ele_ : ele_ + geoid_;
    points_.push_back(ParsedPoint{point_line_, time_unix_s_, fix_, name_});
  }

  bool strict_;
  std::size_t waypoints_ = 0, routes_ = 0;
  XML_Parser parser_ = nullptr;
  std::exception_ptr handler_error_;
  std::vector<QueuedProblem> problems_;
  std::vector<ParsedPoint> points_;
  bool not_gpx_ = false;
  std::string root_name_;

  int depth_ = 0;
  int depth_seen_ = 0;
  bool collect_ = false;
  std::string text_;
  std::size_t leaf_line_ = 0;

  bool in_point_ = false;
  int point_depth_ = 0;
  std::size_t point_line_ = 0;
  bool point_bad_ = false;
  GnssFix fix_;
  double ele_ = NAN, geoid_ = NAN;
  std::string name_;
  bool have_time_ = false;
  double time_unix_s_ = 0.0;
};

}  // namespace

void ReadGpx(const std::string& path, const ReadOptions& options, ProblemSink& sink,
             SensorLog& log) {
  const std::string text = lt::ReadFileBytes(path);
  log.source_path = path;
  log.format = "gpx";
  GpxParser parser(sink.strict());
  parser.Parse(text);
  if (parser.not_gpx()) {
    throw InputError(path, 1, "gpx",
                     parser.root_name().empty()
                         ? std::string("not a GPX file: no XML root element")
                         : "not a GPX file: the root element is '" + parser.root_name() +
                               "', expected 'gpx' in the GPX 1.1 namespace");
  }
  // Points and problems in file order, so that in strict mode the first
  // problem of the file is the one that stops the read. Points go in under
  // the readers' shared time-order policy (log_text.h): one earlier than its
  // predecessor is reported and kept (ValidateLog sorts).
  const std::vector<ParsedPoint>& points = parser.points();
  const std::vector<QueuedProblem>& problems = parser.problems();
  if (!points.empty()) log.start_unix_s = points.front().unix_s;
  std::size_t pi = 0, qi = 0;
  while (pi < points.size() || qi < problems.size()) {
    if (qi < problems.size() && (pi == points.size() || problems[qi].line <= points[pi].line)) {
      const QueuedProblem& q = problems[qi++];
      sink.Report(q.line, q.field, q.kind, q.message);
      continue;
    }
    const ParsedPoint& p = points[pi++];
    const double t_s = p.unix_s - log.start_unix_s;
    if (options.gpx_as_reference) {
      ReferencePoint r;
      r.t_s = t_s;
      r.has_latlon = true;
      r.lat_deg = p.fix.lat_deg;
      r.lon_deg = p.fix.lon_deg;
      r.label = p.name;
      logtext::AppendSample(log.reference, std::move(r), p.line, logtext::kReferenceField, sink);
    } else {
      GnssFix fix = p.fix;
      fix.t_s = t_s;
      logtext::AppendSample(log.gnss, std::move(fix), p.line, logtext::kGnssField, sink);
    }
  }
  if (parser.waypoints() > 0) log.skipped_tags["GPX:wpt"] += parser.waypoints();
  if (parser.routes() > 0) log.skipped_tags["GPX:rte"] += parser.routes();
}

}  // namespace magmap::internal
