// The generic delimited-text reader: any lab's CSV or whitespace table, read
// through a YAML column map that says which column holds what, in which unit.
//
// A column map (schema in docs/formats.md, "Column maps"; the shipped ones
// in maps/columns/) lists one or more tables. A table is one file, or several
// files whose rows line up one to one and whose columns are read side by side
// (Aalto's k-time.csv, k-loc.csv, k-mag.csv). Each table has a time (a column
// in s, ms, us or ns, or a constant rate for files without time stamps) and
// the streams it holds: acc, gyro, mag, mag_raw, mag_bias, pressure,
// orientation, reference. File names are relative to the data path or to the
// map, with placeholders {key} (captured by `key_pattern` from the data file
// name), {stem} and {dir}, so one map serves every recording of a data set.
//
// Units are converted on reading to the SensorLog units:
//   acc   g -> m/s^2 with standard gravity g0 = 9.80665 m/s^2 (CGPM 1901);
//   gyro  deg/s -> rad/s (x pi/180);
//   mag   nT -> uT (x 1e-3), gauss -> uT (x 100), mG -> uT (x 0.1);
//   pressure Pa, kPa, mbar -> hPa; reference mm, cm -> m.
//
// Contract (log_io.h): a bad cell (not a number, NaN/Inf, a short row) is
// reported with its file, line and column and only the samples that need it
// are skipped; the other streams of the row are kept. Time order follows
// the readers' shared policy (log_text.h AppendSample: a sample earlier than
// its predecessor is reported and kept, an exact repeat dropped). Cells
// equal to one of the map's `missing` tokens (e.g. `nan` where a tracker
// lost the target) mean "no sample here": they are counted in skipped_tags,
// not reported. An error in the map itself
// (unknown key, unit typo, a column the file does not have) is an InputError
// naming the map or data file, line and key: nothing sensible can be read.
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <initializer_list>
#include <memory>
#include <optional>
#include <set>
#include <string>
#include <string_view>
#include <vector>

#include "magmap/navcore/errors.h"
#include "log_text.h"
#include "readers.h"

namespace magmap::internal {

namespace lt = logtext;
namespace {

namespace fs = std::filesystem;

constexpr double kStandardGravity_mps2 = 9.80665;
constexpr double kDegToRad = M_PI / 180.0;
// A quaternion column set whose norm is this far from 1 is not a rotation.
constexpr double kUnitQuaternionTol = 0.05;

enum class Stream { kAcc, kGyro, kMag, kMagRaw, kMagBias, kPressure, kOrientation, kReference };

const char* StreamName(Stream s) {
  switch (s) {
    case Stream::kAcc: return "acc";
    case Stream::kGyro: return "gyro";
    case Stream::kMag: return "mag";
    case Stream::kMagRaw: return "mag_raw";
    case Stream::kMagBias: return "mag_bias";
    case Stream::kPressure: return "pressure";
    case Stream::kOrientation: return "orientation";
    case Stream::kReference: return "reference";
  }
  return "?";
}

// A column named in the map: by 0-based index into the table's row (files
// joined side by side), or by header name.
struct ColumnRef {
  int index = -1;
  std::string name;  // non-empty: look up in the header
  std::size_t map_line = 0;
};

struct StreamSpec {
  Stream kind = Stream::kAcc;
  std::vector<ColumnRef> columns;
  std::optional<ColumnRef> temperature;  // pressure only
  double scale = 1.0;                    // file unit -> SensorLog unit
  bool calibrated = false;               // mag only
  bool sample_and_hold = false;
  bool xyzw = false;                     // orientation column order
  bool latlon = false;                   // reference frame
  std::vector<int> resolved;             // column indices after header lookup
  int resolved_temperature = -1;
  std::vector<int> cells;                // resolved, then the temperature if any
};

struct TimeSpec {
  std::optional<ColumnRef> column;  // absent: time from the row index and rate_hz
  double rate_hz = 0.0;
  long double scale_to_s = 1.0L;
  double offset_s = 0.0;
  std::string offset_file;
  double offset_sign = 1.0;
  int resolved = -1;
};

enum class FileBase { kData, kMap };

struct TableSpec {
  std::vector<std::string> files;  // empty: the data file itself
  FileBase base = FileBase::kData;
  bool optional = false;
  char delimiter = ',';  // 0: runs of blanks
  bool header = false;
  int skip_lines = 0;
  std::string comment = "#";
  std::vector<std::string> missing;
  TimeSpec time;
  std::vector<StreamSpec> streams;
  std::size_t map_line = 0;
};

enum class TimeOrigin { kFirst, kZero, kUnix };

struct StartTimeSpec {
  bool present = false;
  std::optional<double> value;
  std::string properties_file, key;
  std::string file_name_pattern;
  long double scale_to_s = 1.0L;
  bool at_first_sample = false;
  std::size_t map_line = 0;
};

struct ColumnMap {
  std::string path;
  std::string name, device;
  AxisConvention axes = AxisConvention::kUnknown;
  TimeOrigin origin = TimeOrigin::kFirst;
  std::string key_pattern;
  StartTimeSpec start;
  std::vector<TableSpec> tables;
};

// ---- file-name patterns ----------------------------------------------------

// A file-name pattern: literal text, `*` for any run of characters, and one
// capture `{NAME}` (one or more characters), matched against the whole name;
// both wildcards take as much as they can, leftmost first. For example
// "{key}-*.csv" gives key "1" for "1-mag.csv", and "*_{time}.csv" gives
// "1506421989895" for "user1_hand_1506421989895.csv". (A glob rather than
// std::regex: libstdc++'s regex recurses per character and can exhaust the
// stack on a hostile pattern.)
constexpr int kMaxPatternWildcards = 4;  // bounds the backtracking

bool GlobMatch(std::string_view pat, std::string_view name, std::string_view capture,
               std::string* captured) {
  if (pat.empty()) return name.empty();
  if (pat.substr(0, capture.size()) == capture) {
    const std::string_view rest = pat.substr(capture.size());
    for (std::size_t n = name.size(); n >= 1; --n) {
      if (GlobMatch(rest, name.substr(n), capture, captured)) {
        *captured = std::string(name.substr(0, n));
        return true;
      }
    }
    return false;
  }
  if (pat.front() == '*') {
    for (std::size_t n = name.size() + 1; n-- > 0;) {
      if (GlobMatch(pat.substr(1), name.substr(n), capture, captured)) return true;
    }
    return false;
  }
  return !name.empty() && name.front() == pat.front() &&
         GlobMatch(pat.substr(1), name.substr(1), capture, captured);
}

// Whether `pat` is a valid pattern with exactly one `capture`; *why when not.
bool CheckGlob(const std::string& pat, const std::string& capture, std::string* why) {
  std::size_t count = 0, wildcards = 0;
  for (std::size_t pos = pat.find(capture); pos != std::string::npos;
       pos = pat.find(capture, pos + 1)) {
    ++count;
  }
  for (char c : pat) wildcards += c == '*' ? 1 : 0;
  if (count != 1) {
    *why = "the pattern needs exactly one " + capture + " (e.g. '" + capture + "-*.csv')";
    return false;
  }
  if (wildcards + count > static_cast<std::size_t>(kMaxPatternWildcards)) {
    *why = "at most " + std::to_string(kMaxPatternWildcards - 1) + " '*' in a pattern";
    return false;
  }
  return true;
}

// ---- the map ---------------------------------------------------------------

class MapLoader {
 public:
  explicit MapLoader(std::string path) : path_(std::move(path)) {}

  ColumnMap Load() {
    YAML::Node root;
    try {
      root = YAML::LoadFile(path_);
    } catch (const YAML::BadFile&) {
      throw InputError(path_, 0, "", "cannot open the column map");
    } catch (const YAML::Exception& e) {
      throw InputError(path_, e.mark.is_null() ? 0 : e.mark.line + 1, "", e.msg);
    }
    try {
      return Parse(root);
    } catch (const YAML::Exception& e) {
      throw InputError(path_, e.mark.is_null() ? 0 : e.mark.line + 1, "", e.msg);
    }
  }

 private:
  [[noreturn]] void Fail(const YAML::Node& at, const std::string& field,
                         const std::string& message) const {
    const YAML::Mark m = at.Mark();
    throw InputError(path_, m.is_null() ? 0 : m.line + 1, field, message);
  }

  void CheckKeys(const YAML::Node& node, const std::string& where,
                 std::initializer_list<const char*> allowed) const {
    if (!node.IsMap()) Fail(node, where, "expected a mapping of keys");
    for (const auto& kv : node) {
      const std::string key = kv.first.as<std::string>();
      bool ok = false;
      for (const char* a : allowed) ok = ok || key == a;
      if (!ok) {
        std::string list;
        for (const char* a : allowed) list += std::string(list.empty() ? "" : ", ") + a;
        Fail(kv.first, where.empty() ? key : where + "." + key,
             "unknown key '" + key + "' (known: " + list + ")");
      }
    }
  }

  std::string Str(const YAML::Node& n, const std::string& field) const {
    if (!n.IsScalar()) Fail(n, field, "expected a text value");
    return n.as<std::string>();
  }
  double Num(const YAML::Node& n, const std::string& field) const {
    double v = 0.0;
    if (!n.IsScalar() || !YAML::convert<double>::decode(n, v) || !std::isfinite(v)) {
      Fail(n, field, "expected a finite number");
    }
    return v;
  }
  int Int(const YAML::Node& n, const std::string& field) const {
    int v = 0;
    if (!n.IsScalar() || !YAML::convert<int>::decode(n, v)) Fail(n, field, "expected an integer");
    return v;
  }
  bool Bool(const YAML::Node& n, const std::string& field) const {
    bool v = false;
    if (!n.IsScalar() || !YAML::convert<bool>::decode(n, v)) {
      Fail(n, field, "expected true or false");
    }
    return v;
  }

  ColumnRef Column(const YAML::Node& n, const std::string& field) const {
    ColumnRef c;
    c.map_line = n.Mark().is_null() ? 0 : n.Mark().line + 1;
    if (!n.IsScalar()) Fail(n, field, "a column is a 0-based index or a header name");
    int index = 0;
    if (YAML::convert<int>::decode(n, index) && n.Tag() != "!") {
      if (index < 0) Fail(n, field, "a column index counts from 0");
      c.index = index;
    } else {
      c.name = n.as<std::string>();
      if (c.name.empty()) Fail(n, field, "empty column name");
    }
    return c;
  }

  // Text -> seconds per unit for times.
  long double TimeUnit(const YAML::Node& n, const std::string& field) const {
    const std::string u = Str(n, field);
    if (u == "s") return 1.0L;
    if (u == "ms") return 1e-3L;
    if (u == "us" || u == "\xC2\xB5s") return 1e-6L;
    if (u == "ns") return 1e-9L;
    Fail(n, field, "unknown time unit '" + u + "' (known: s, ms, us, ns)");
  }

  double StreamUnit(Stream kind, const YAML::Node& n, const std::string& field) const {
    const std::string u = Str(n, field);
    switch (kind) {
      case Stream::kAcc:
        if (u == "m/s^2" || u == "m/s2" || u == "mps2" || u == "m/s\xC2\xB2") return 1.0;
        if (u == "g") return kStandardGravity_mps2;
        Fail(n, field, "unknown acceleration unit '" + u + "' (known: g, m/s^2)");
      case Stream::kGyro:
        if (u == "rad/s" || u == "radps") return 1.0;
        if (u == "deg/s" || u == "degps" || u == "dps") return kDegToRad;
        Fail(n, field, "unknown angular-rate unit '" + u + "' (known: deg/s, rad/s)");
      case Stream::kMag:
      case Stream::kMagRaw:
      case Stream::kMagBias:
        if (u == "uT" || u == "\xC2\xB5T" || u == "\xCE\xBCT") return 1.0;
        if (u == "nT") return 1e-3;
        if (u == "gauss" || u == "G" || u == "Gs") return 100.0;
        if (u == "mG" || u == "mgauss") return 0.1;
        Fail(n, field, "unknown magnetic-field unit '" + u + "' (known: uT, nT, gauss, mG)");
      case Stream::kPressure:
        if (u == "hPa" || u == "mbar") return 1.0;
        if (u == "Pa") return 0.01;
        if (u == "kPa") return 10.0;
        Fail(n, field, "unknown pressure unit '" + u + "' (known: hPa, mbar, Pa, kPa)");
      case Stream::kReference:
        if (u == "m") return 1.0;
        if (u == "cm") return 0.01;
        if (u == "mm") return 0.001;
        if (u == "deg") return 1.0;
        Fail(n, field, "unknown position unit '" + u + "' (known: m, cm, mm; deg for latlon)");
      case Stream::kOrientation:
        break;
    }
    Fail(n, field, "this stream has no unit");
  }

  StreamSpec ParseStream(Stream kind, const YAML::Node& n, const std::string& where) const {
    StreamSpec s;
    s.kind = kind;
    std::size_t want = 3;
    switch (kind) {
      case Stream::kMag:
        CheckKeys(n, where, {"columns", "unit", "calibrated", "sample_and_hold"});
        break;
      case Stream::kPressure:
        CheckKeys(n, where, {"column", "unit", "temperature_column", "sample_and_hold"});
        want = 1;
        break;
      case Stream::kOrientation:
        CheckKeys(n, where, {"columns", "order", "sample_and_hold"});
        want = 4;
        break;
      case Stream::kReference:
        CheckKeys(n, where, {"columns", "unit", "frame"});
        want = 0;  // 2 or 3
        break;
      default:
        CheckKeys(n, where, {"columns", "unit", "sample_and_hold"});
    }
    if (kind == Stream::kPressure) {
      if (!n["column"]) Fail(n, where + ".column", "missing key 'column'");
      s.columns.push_back(Column(n["column"], where + ".column"));
      if (n["temperature_column"]) {
        s.temperature = Column(n["temperature_column"], where + ".temperature_column");
      }
    } else {
      const YAML::Node cols = n["columns"];
      if (!cols) Fail(n, where + ".columns", "missing key 'columns'");
      if (!cols.IsSequence()) Fail(cols, where + ".columns", "expected a list of columns");
      for (const auto& c : cols) s.columns.push_back(Column(c, where + ".columns"));
      const bool count_ok = want == 0 ? (s.columns.size() == 2 || s.columns.size() == 3)
                                      : s.columns.size() == want;
      if (!count_ok) {
        Fail(cols, where + ".columns",
             want == 0 ? "reference needs 2 or 3 columns (x y [z], or lat lon)"
                       : "needs exactly " + std::to_string(want) + " columns");
      }
    }
    if (kind == Stream::kOrientation) {
      const std::string order = n["order"] ? Str(n["order"], where + ".order") : "wxyz";
      if (order != "wxyz" && order != "xyzw") {
        Fail(n["order"], where + ".order", "order is wxyz or xyzw, not '" + order + "'");
      }
      s.xyzw = order == "xyzw";
    } else if (kind == Stream::kReference) {
      const std::string frame = n["frame"] ? Str(n["frame"], where + ".frame") : "local";
      if (frame != "local" && frame != "latlon") {
        Fail(n["frame"], where + ".frame", "frame is local or latlon, not '" + frame + "'");
      }
      s.latlon = frame == "latlon";
      if (s.latlon && s.columns.size() != 2) {
        Fail(n["columns"], where + ".columns", "latlon reference needs 2 columns (lat lon)");
      }
      if (n["unit"]) {
        s.scale = StreamUnit(kind, n["unit"], where + ".unit");
        const bool deg = Str(n["unit"], where + ".unit") == "deg";
        if (deg != s.latlon) {
          Fail(n["unit"], where + ".unit", "unit deg goes with frame latlon, m/cm/mm with local");
        }
      }
    } else {
      if (!n["unit"]) Fail(n, where + ".unit", "missing key 'unit'");
      s.scale = StreamUnit(kind, n["unit"], where + ".unit");
    }
    if (n["calibrated"]) s.calibrated = Bool(n["calibrated"], where + ".calibrated");
    if (n["sample_and_hold"]) {
      s.sample_and_hold = Bool(n["sample_and_hold"], where + ".sample_and_hold");
    }
    return s;
  }

  TableSpec ParseTable(const YAML::Node& t, const std::string& where) const {
    CheckKeys(t, where,
              {"file", "files", "base", "optional", "delimiter", "header", "skip_lines", "comment",
               "missing", "time", "acc", "gyro", "mag", "mag_raw", "mag_bias", "pressure",
               "orientation", "reference"});
    TableSpec table;
    table.map_line = t.Mark().is_null() ? 0 : t.Mark().line + 1;
    if (t["file"] && t["files"]) Fail(t, where, "give 'file' or 'files', not both");
    if (t["file"]) table.files.push_back(Str(t["file"], where + ".file"));
    if (t["files"]) {
      if (!t["files"].IsSequence() || t["files"].size() == 0) {
        Fail(t["files"], where + ".files", "expected a non-empty list of file names");
      }
      for (const auto& f : t["files"]) table.files.push_back(Str(f, where + ".files"));
    }
    if (t["base"]) {
      const std::string b = Str(t["base"], where + ".base");
      if (b != "data" && b != "map") Fail(t["base"], where + ".base", "base is data or map");
      table.base = b == "map" ? FileBase::kMap : FileBase::kData;
    }
    if (t["optional"]) table.optional = Bool(t["optional"], where + ".optional");
    if (t["delimiter"]) {
      const std::string d = Str(t["delimiter"], where + ".delimiter");
      if (d == "whitespace") {
        table.delimiter = 0;
      } else if (d == "\\t" || d == "tab") {
        table.delimiter = '\t';
      } else if (d.size() == 1 && d[0] != '"' && d[0] != '\n' && d[0] != '\r') {
        table.delimiter = d[0];
      } else {
        Fail(t["delimiter"], where + ".delimiter",
             "delimiter is one character (',', ';', '|', tab) or 'whitespace', not '" + d + "'");
      }
    }
    if (t["header"]) table.header = Bool(t["header"], where + ".header");
    if (t["skip_lines"]) {
      table.skip_lines = Int(t["skip_lines"], where + ".skip_lines");
      if (table.skip_lines < 0) Fail(t["skip_lines"], where + ".skip_lines", "must be >= 0");
    }
    if (t["comment"]) table.comment = Str(t["comment"], where + ".comment");
    if (t["missing"]) {
      if (!t["missing"].IsSequence()) Fail(t["missing"], where + ".missing", "expected a list");
      for (const auto& m : t["missing"]) table.missing.push_back(Str(m, where + ".missing"));
    }
    const YAML::Node tm = t["time"];
    if (!tm) Fail(t, where + ".time", "missing key 'time' (a column and unit, or rate_hz)");
    CheckKeys(tm, where + ".time", {"column", "unit", "rate_hz", "offset_s", "offset_file",
                                    "offset_sign"});
    if (tm["column"]) {
      table.time.column = Column(tm["column"], where + ".time.column");
      if (!tm["unit"]) Fail(tm, where + ".time.unit", "missing key 'unit' (s, ms, us or ns)");
      table.time.scale_to_s = TimeUnit(tm["unit"], where + ".time.unit");
      if (tm["rate_hz"]) Fail(tm["rate_hz"], where + ".time", "give column or rate_hz, not both");
    } else if (tm["rate_hz"]) {
      table.time.rate_hz = Num(tm["rate_hz"], where + ".time.rate_hz");
      if (!(table.time.rate_hz > 0.0)) Fail(tm["rate_hz"], where + ".time.rate_hz", "must be > 0");
    } else {
      Fail(tm, where + ".time", "give a time column (with its unit) or rate_hz");
    }
    if (tm["offset_s"]) table.time.offset_s = Num(tm["offset_s"], where + ".time.offset_s");
    if (tm["offset_file"]) table.time.offset_file = Str(tm["offset_file"], where + ".time.offset_file");
    if (tm["offset_sign"]) {
      table.time.offset_sign = Num(tm["offset_sign"], where + ".time.offset_sign");
      if (table.time.offset_sign != 1.0 && table.time.offset_sign != -1.0) {
        Fail(tm["offset_sign"], where + ".time.offset_sign", "offset_sign is 1 or -1");
      }
    }
    const std::pair<const char*, Stream> kinds[] = {
        {"acc", Stream::kAcc},         {"gyro", Stream::kGyro},
        {"mag", Stream::kMag},         {"mag_raw", Stream::kMagRaw},
        {"mag_bias", Stream::kMagBias}, {"pressure", Stream::kPressure},
        {"orientation", Stream::kOrientation}, {"reference", Stream::kReference}};
    for (const auto& [key, kind] : kinds) {
      if (t[key]) table.streams.push_back(ParseStream(kind, t[key], where + "." + key));
    }
    if (table.streams.empty()) {
      Fail(t, where, "the table names no stream (acc, gyro, mag, mag_raw, mag_bias, pressure, "
                     "orientation, reference)");
    }
    return table;
  }

  ColumnMap Parse(const YAML::Node& root) {
    if (!root.IsMap()) Fail(root, "", "a column map is a YAML mapping");
    CheckKeys(root, "", {"magmap_column_map", "name", "description", "device", "axes",
                         "time_origin", "start_time", "key_pattern", "tables"});
    ColumnMap map;
    map.path = path_;
    if (!root["magmap_column_map"]) {
      Fail(root, "magmap_column_map", "missing key 'magmap_column_map: 1' (the schema version)");
    }
    if (Int(root["magmap_column_map"], "magmap_column_map") != 1) {
      Fail(root["magmap_column_map"], "magmap_column_map", "only schema version 1 is known");
    }
    if (root["name"]) map.name = Str(root["name"], "name");
    if (root["device"]) map.device = Str(root["device"], "device");
    if (root["axes"]) {
      const std::string a = Str(root["axes"], "axes");
      if (!ParseAxisConvention(a, &map.axes)) {
        Fail(root["axes"], "axes", "unknown axis convention '" + a +
                                       "' (known: android, flu, frd, unknown)");
      }
    }
    if (root["time_origin"]) {
      const std::string o = Str(root["time_origin"], "time_origin");
      if (o == "first") {
        map.origin = TimeOrigin::kFirst;
      } else if (o == "zero") {
        map.origin = TimeOrigin::kZero;
      } else if (o == "unix") {
        map.origin = TimeOrigin::kUnix;
      } else {
        Fail(root["time_origin"], "time_origin", "time_origin is first, zero or unix, not '" + o + "'");
      }
    }
    if (root["key_pattern"]) {
      map.key_pattern = Str(root["key_pattern"], "key_pattern");
      std::string why;
      if (!CheckGlob(map.key_pattern, "{key}", &why)) Fail(root["key_pattern"], "key_pattern", why);
    }
    if (const YAML::Node st = root["start_time"]) {
      CheckKeys(st, "start_time", {"value", "properties", "key", "file_name_pattern", "unit", "at"});
      map.start.present = true;
      map.start.map_line = st.Mark().is_null() ? 0 : st.Mark().line + 1;
      int sources = 0;
      if (st["value"]) {
        map.start.value = Num(st["value"], "start_time.value");
        ++sources;
      }
      if (st["properties"]) {
        map.start.properties_file = Str(st["properties"], "start_time.properties");
        if (!st["key"]) Fail(st, "start_time.key", "properties needs a key");
        map.start.key = Str(st["key"], "start_time.key");
        ++sources;
      }
      if (st["file_name_pattern"]) {
        map.start.file_name_pattern = Str(st["file_name_pattern"], "start_time.file_name_pattern");
        std::string why;
        if (!CheckGlob(map.start.file_name_pattern, "{time}", &why)) {
          Fail(st["file_name_pattern"], "start_time.file_name_pattern", why);
        }
        ++sources;
      }
      if (sources != 1) {
        Fail(st, "start_time", "give exactly one of value, properties, file_name_pattern");
      }
      if (st["unit"]) map.start.scale_to_s = TimeUnit(st["unit"], "start_time.unit");
      if (st["at"]) {
        const std::string at = Str(st["at"], "start_time.at");
        if (at != "time_zero" && at != "first_sample") {
          Fail(st["at"], "start_time.at", "at is time_zero or first_sample");
        }
        map.start.at_first_sample = at == "first_sample";
      }
    }
    const YAML::Node tables = root["tables"];
    if (!tables || !tables.IsSequence() || tables.size() == 0) {
      Fail(tables ? tables : root, "tables", "missing or empty list 'tables'");
    }
    std::set<Stream> seen;
    for (std::size_t i = 0; i < tables.size(); ++i) {
      const std::string where = "tables[" + std::to_string(i) + "]";
      TableSpec t = ParseTable(tables[i], where);
      for (const StreamSpec& s : t.streams) {
        if (!seen.insert(s.kind).second) {
          Fail(tables[i], where + "." + StreamName(s.kind),
               std::string("stream '") + StreamName(s.kind) + "' is given by two tables");
        }
      }
      map.tables.push_back(std::move(t));
    }
    return map;
  }

  std::string path_;
};

// ---- reading the tables ----------------------------------------------------

// Splits `line` at `delim` (0: runs of blanks) into `out`. A field wholly in
// double quotes loses them ("" inside stands for one quote, kept as is).
void SplitFields(std::string_view line, char delim, std::vector<std::string_view>* out) {
  out->clear();
  if (delim == 0) {
    std::size_t i = 0;
    while (i < line.size()) {
      while (i < line.size() && (line[i] == ' ' || line[i] == '\t')) ++i;
      if (i >= line.size()) break;
      const std::size_t start = i;
      while (i < line.size() && line[i] != ' ' && line[i] != '\t') ++i;
      out->push_back(line.substr(start, i - start));
    }
    return;
  }
  std::size_t start = 0;
  while (true) {
    if (start < line.size() && line[start] == '"') {
      // Quoted field: up to the closing quote that is not doubled.
      std::size_t i = start + 1;
      while (i < line.size()) {
        if (line[i] == '"') {
          if (i + 1 < line.size() && line[i + 1] == '"') {
            i += 2;
            continue;
          }
          break;
        }
        ++i;
      }
      out->push_back(line.substr(start + 1, i > start + 1 ? i - start - 1 : 0));
      const std::size_t next = line.find(delim, i);
      if (next == std::string_view::npos) return;
      start = next + 1;
      continue;
    }
    const void* p = std::memchr(line.data() + start, delim, line.size() - start);
    if (p == nullptr) {
      out->push_back(line.substr(start));
      return;
    }
    const std::size_t pos = static_cast<std::size_t>(static_cast<const char*>(p) - line.data());
    out->push_back(line.substr(start, pos - start));
    start = pos + 1;
  }
}

struct LoadedFile {
  std::string path;
  std::string text;
  std::vector<std::string> header;  // names, when the table has a header
  std::size_t header_line = 0;
  std::size_t column_begin = 0;     // first column of this file in the joined row
  std::size_t column_count = 0;     // from the header or the first data row
};

// One table with its files in memory.
struct LoadedTable {
  const TableSpec* spec = nullptr;
  std::vector<LoadedFile> files;
  double offset_s = 0.0;
  // The file that joined column `col` is in: the one whose range holds it;
  // columns past the known ones belong to the last file.
  std::size_t FileOf(int col) const {
    for (std::size_t i = 0; i + 1 < files.size(); ++i) {
      if (static_cast<std::size_t>(col) < files[i].column_begin + files[i].column_count) return i;
    }
    return files.size() - 1;
  }
};

// Walks the data rows of a table: each file's next data line, in step.
class RowCursor {
 public:
  explicit RowCursor(const LoadedTable& t) : table_(t) {
    for (const LoadedFile& f : t.files) {
      cursors_.emplace_back(f.text);
      // Skip the leading lines and the header.
      std::string_view line;
      for (int i = 0; i < t.spec->skip_lines && cursors_.back().Next(&line); ++i) {
      }
      if (t.spec->header) NextContentLine(cursors_.size() - 1, &line);
    }
    line_numbers_.resize(t.files.size());
    unterminated_.resize(t.files.size());
    fields_.resize(t.files.size());
  }

  // Next row; false at the end of the table. *ended_early is the index of a
  // file that ran out while others still had rows (-1 when all ended).
  bool Next(int* ended_early) {
    *ended_early = -1;
    std::size_t ended = 0;
    std::string_view line;
    for (std::size_t i = 0; i < cursors_.size(); ++i) {
      if (!NextContentLine(i, &line)) {
        ++ended;
        if (*ended_early < 0) *ended_early = static_cast<int>(i);
        continue;
      }
      line_numbers_[i] = cursors_[i].line_number();
      unterminated_[i] = cursors_[i].unterminated();
      SplitFields(line, table_.spec->delimiter, &fields_[i]);
    }
    if (ended == cursors_.size()) *ended_early = -1;
    return ended == 0;
  }

  // The cell of joined column `col` in the current row; false when the row
  // is too short to have it.
  bool Cell(int col, std::string_view* out) const {
    const std::size_t fi = table_.FileOf(col);
    const std::size_t k = static_cast<std::size_t>(col) - table_.files[fi].column_begin;
    if (k >= fields_[fi].size()) return false;
    *out = fields_[fi][k];
    return true;
  }
  std::size_t line(std::size_t file) const { return line_numbers_[file]; }
  // Whether the current line of `file` is the file's last and has no newline.
  bool unterminated(std::size_t file) const { return unterminated_[file]; }
  std::size_t lines_read(std::size_t file) const { return cursors_[file].line_number(); }

 private:
  bool NextContentLine(std::size_t i, std::string_view* line) {
    const std::string& comment = table_.spec->comment;
    while (cursors_[i].Next(line)) {
      const std::string_view t = lt::Trim(*line);
      if (t.empty()) continue;
      if (!comment.empty() && t.substr(0, comment.size()) == comment) continue;
      return true;
    }
    return false;
  }

  const LoadedTable& table_;
  std::vector<lt::LineCursor> cursors_;
  std::vector<std::size_t> line_numbers_;
  std::vector<char> unterminated_;
  std::vector<std::vector<std::string_view>> fields_;
};

// Placeholders for file names: {key}, {stem}, {dir}.
struct NameContext {
  fs::path data_dir;  // directory the data path is in (or is)
  fs::path map_dir;
  std::string stem, dir, key;
  bool has_key = false;
  std::string data_path;
  std::string key_error;
};

std::string Substitute(const std::string& pattern, const NameContext& ctx,
                       const std::string& map_path, std::size_t map_line) {
  std::string out;
  for (std::size_t i = 0; i < pattern.size(); ++i) {
    if (pattern[i] != '{') {
      out += pattern[i];
      continue;
    }
    const std::size_t close = pattern.find('}', i);
    if (close == std::string::npos) {
      throw InputError(map_path, map_line, "file", "unclosed '{' in '" + pattern + "'");
    }
    const std::string name = pattern.substr(i + 1, close - i - 1);
    if (name == "stem") {
      out += ctx.stem;
    } else if (name == "dir") {
      out += ctx.dir;
    } else if (name == "key") {
      if (!ctx.has_key) throw InputError(ctx.data_path, 0, "file name", ctx.key_error);
      out += ctx.key;
    } else {
      throw InputError(map_path, map_line, "file",
                       "unknown placeholder {" + name + "} (known: {key}, {stem}, {dir})");
    }
    i = close;
  }
  return out;
}

class ColumnsReader {
 public:
  ColumnsReader(const std::string& path, const ColumnMap& map, ProblemSink& sink, SensorLog& log)
      : path_(path), map_(map), sink_(sink), log_(log) {}

  void Read() {
    MakeContext();
    log_.source_path = path_;
    log_.format = "columns";
    log_.axes = map_.axes;
    if (!map_.device.empty()) log_.device = Substitute(map_.device, ctx_, map_.path, 0);
    for (const TableSpec& t : map_.tables) {
      if (auto loaded = Load(t)) tables_.push_back(std::move(*loaded));
    }
    if (tables_.empty()) {
      throw InputError(path_, 0, "", "none of the column map's tables has its files here");
    }
    // The time origin: the earliest first time over the tables.
    origin_s_ = 0.0L;
    if (map_.origin != TimeOrigin::kZero) {
      bool any = false;
      for (const LoadedTable& t : tables_) {
        long double first = 0.0L;
        if (FirstTime(t, &first) && (!any || first < origin_s_)) {
          origin_s_ = first;
          any = true;
        }
      }
    }
    for (const LoadedTable& t : tables_) ReadTable(t);
    StartTime();
    if (log_.mag_uT.empty() && !log_.mag_raw_uT.empty()) {
      // Consumers read mag_uT; with only a raw stream, it is the primary one.
      log_.mag_uT = log_.mag_raw_uT;
      log_.mag_calibrated = false;
    }
  }

 private:
  // The name of a folder, also when it is given as "." or with a trailing
  // slash.
  static std::string FolderName(const fs::path& dir) {
    std::error_code ec;
    fs::path abs = fs::absolute(dir, ec).lexically_normal();
    if (abs.filename().empty()) abs = abs.parent_path();
    return abs.filename().string();
  }

  void MakeContext() {
    std::error_code ec;
    const fs::path p(path_);
    ctx_.data_path = path_;
    if (fs::is_directory(p, ec)) {
      ctx_.data_dir = p;
      ctx_.stem = FolderName(p);
    } else {
      if (!fs::exists(p, ec)) throw InputError(path_, 0, "", "cannot open the file");
      ctx_.data_dir = p.has_parent_path() ? p.parent_path() : fs::path(".");
      ctx_.stem = p.stem().string();
    }
    ctx_.dir = FolderName(ctx_.data_dir);
    const fs::path mp(map_.path);
    ctx_.map_dir = mp.has_parent_path() ? mp.parent_path() : fs::path(".");
    if (!map_.key_pattern.empty()) {
      const std::string name = fs::is_directory(p, ec) ? ctx_.stem : p.filename().string();
      if (GlobMatch(map_.key_pattern, name, "{key}", &ctx_.key)) {
        ctx_.has_key = true;
      } else {
        ctx_.key_error = "the file name '" + name + "' does not match the column map's key_pattern '" +
                         map_.key_pattern + "'";
      }
    } else {
      ctx_.key_error = "the column map uses {key} but has no key_pattern";
    }
  }

  std::optional<LoadedTable> Load(const TableSpec& spec) {
    LoadedTable t;
    t.spec = &spec;
    std::vector<std::string> paths;
    if (spec.files.empty()) {
      std::error_code ec;
      if (fs::is_directory(path_, ec)) {
        throw InputError(map_.path, spec.map_line, "file",
                         "the table names no file, and the data path is a directory");
      }
      paths.push_back(path_);
    } else {
      const fs::path base = spec.base == FileBase::kMap ? ctx_.map_dir : ctx_.data_dir;
      for (const std::string& f : spec.files) {
        paths.push_back((base / Substitute(f, ctx_, map_.path, spec.map_line)).lexically_normal().string());
      }
    }
    if (spec.optional) {
      std::error_code ec;
      for (const std::string& p : paths) {
        if (!fs::exists(p, ec)) return std::nullopt;
      }
    }
    std::size_t column = 0;
    std::vector<std::string_view> fields;
    for (const std::string& p : paths) {
      LoadedFile f;
      f.path = p;
      f.text = lt::ReadFileBytes(p);
      // The header, or the first data row, gives the file's column count.
      lt::LineCursor cur(f.text);
      std::string_view line;
      for (int i = 0; i < spec.skip_lines && cur.Next(&line); ++i) {
      }
      bool found = false;
      while (cur.Next(&line)) {
        const std::string_view tl = lt::Trim(line);
        if (tl.empty() || (!spec.comment.empty() && tl.substr(0, spec.comment.size()) == spec.comment)) {
          continue;
        }
        found = true;
        break;
      }
      if (found) {
        SplitFields(line, spec.delimiter, &fields);
        f.column_count = fields.size();
        if (spec.header) {
          f.header_line = cur.line_number();
          for (std::string_view h : fields) f.header.emplace_back(lt::Trim(h));
        }
      } else if (spec.header) {
        throw InputError(p, 0, "header", "the file has no header line");
      }
      f.column_begin = column;
      column += f.column_count;
      t.files.push_back(std::move(f));
    }
    // Resolve the columns.
    t.offset_s = spec.time.offset_s;
    if (!spec.time.offset_file.empty()) {
      const fs::path base = spec.base == FileBase::kMap ? ctx_.map_dir : ctx_.data_dir;
      const std::string op =
          (base / Substitute(spec.time.offset_file, ctx_, map_.path, spec.map_line)).lexically_normal().string();
      const std::string text = lt::ReadFileBytes(op);
      double v = 0.0;
      if (lt::ParseNumber(text, &v) != lt::NumberStatus::kOk) {
        throw InputError(op, 1, "offset", "expected one number (the time offset in s)");
      }
      t.offset_s += spec.time.offset_sign * v;
    }
    return t;
  }

  int Resolve(const LoadedTable& t, const ColumnRef& c) const {
    if (c.name.empty()) return c.index;
    for (const LoadedFile& f : t.files) {
      for (std::size_t k = 0; k < f.header.size(); ++k) {
        if (f.header[k] == c.name) return static_cast<int>(f.column_begin + k);
      }
    }
    if (!t.spec->header) {
      throw InputError(map_.path, c.map_line, c.name,
                       "a column named by its header needs 'header: true' in the table");
    }
    std::string have;
    for (const LoadedFile& f : t.files) {
      for (const std::string& h : f.header) have += (have.empty() ? "'" : ", '") + h + "'";
    }
    throw InputError(t.files.front().path, t.files.front().header_line, c.name,
                     "column '" + c.name + "' is not in the header (it has " + have + ")");
  }

  // The time of the table's first row that has a valid one (seconds, before
  // the origin is taken off).
  bool FirstTime(const LoadedTable& t, long double* first) const {
    const TimeSpec& ts = t.spec->time;
    if (!ts.column) {
      *first = t.offset_s;
      return true;
    }
    const int col = Resolve(t, *ts.column);
    RowCursor rows(t);
    int ended = -1;
    std::string_view cell;
    while (rows.Next(&ended)) {
      if (!rows.Cell(col, &cell)) continue;
      long double v = 0.0L;
      if (ParseTime(cell, &v)) {
        *first = v * ts.scale_to_s + t.offset_s;
        return true;
      }
    }
    return false;
  }

  // Integer times (ns since boot, Unix ms) are read exactly; the long double
  // keeps 64 bits of mantissa, so Unix nanoseconds survive the subtraction
  // of the origin.
  static bool ParseTime(std::string_view cell, long double* out) {
    std::int64_t i = 0;
    if (lt::ParseInteger(cell, &i) == lt::NumberStatus::kOk) {
      *out = static_cast<long double>(i);
      return true;
    }
    double d = 0.0;
    if (lt::ParseNumber(cell, &d) == lt::NumberStatus::kOk) {
      *out = d;
      return true;
    }
    return false;
  }

  bool IsMissing(const TableSpec& spec, std::string_view cell) const {
    cell = lt::Trim(cell);
    for (const std::string& m : spec.missing) {
      if (cell == m) return true;
    }
    return false;
  }

  ProblemSink& SinkFor(const std::string& file) {
    if (file == sink_.file()) return sink_;
    for (auto& [name, s] : sinks_) {
      if (name == file) return *s;
    }
    sinks_.emplace_back(file, std::make_unique<ProblemSink>(sink_.ForFile(file)));
    return *sinks_.back().second;
  }

  void ReadTable(const LoadedTable& t) {
    const TableSpec& spec = *t.spec;
    std::vector<StreamSpec> streams = spec.streams;
    std::vector<int> needed;    // every column a row must have, ascending
    std::vector<int> optional;  // columns a row may lack (a trailing temperature)
    for (StreamSpec& s : streams) {
      s.resolved.clear();
      for (const ColumnRef& c : s.columns) s.resolved.push_back(Resolve(t, c));
      if (s.temperature) s.resolved_temperature = Resolve(t, *s.temperature);
      s.cells = s.resolved;
      if (s.resolved_temperature >= 0) s.cells.push_back(s.resolved_temperature);
      if (s.kind == Stream::kMag) log_.mag_calibrated = s.calibrated;
      needed.insert(needed.end(), s.resolved.begin(), s.resolved.end());
      if (s.resolved_temperature >= 0) optional.push_back(s.resolved_temperature);
    }
    const int time_col = spec.time.column ? Resolve(t, *spec.time.column) : -1;
    if (time_col >= 0) needed.push_back(time_col);
    std::sort(needed.begin(), needed.end());
    needed.erase(std::unique(needed.begin(), needed.end()), needed.end());
    std::vector<ProblemSink*> sinks;
    for (const LoadedFile& f : t.files) sinks.push_back(&SinkFor(f.path));
    int last_col = needed.back();
    for (int c : optional) last_col = std::max(last_col, c);
    std::vector<std::string> names(static_cast<std::size_t>(last_col) + 1);
    std::vector<int> all = needed;
    all.insert(all.end(), optional.begin(), optional.end());
    for (int c : all) {
      const LoadedFile& f = t.files[t.FileOf(c)];
      const std::size_t k = static_cast<std::size_t>(c) - f.column_begin;
      names[c] = k < f.header.size() ? f.header[k] : "column " + std::to_string(c);
    }
    const std::string time_name = time_col >= 0 ? names[time_col] : "time";
    // Reserve each stream for one sample per line of the table's first file
    // (an upper bound; usually exact), so the vectors neither regrow while
    // reading nor get copied by ShrinkToFit afterwards.
    const std::string& first_text = t.files.front().text;
    std::size_t lines = static_cast<std::size_t>(
        std::count(first_text.begin(), first_text.end(), '\n'));
    if (!first_text.empty() && first_text.back() != '\n') ++lines;
    const std::size_t not_data = static_cast<std::size_t>(spec.skip_lines) + (spec.header ? 1 : 0);
    lines = lines > not_data ? lines - not_data : 0;
    for (const StreamSpec& s : streams) Reserve(s.kind, lines);

    RowContext row{t, {}, names, sinks, nullptr, time_col};
    row.cells.resize(names.size());
    // Previous values of sample-and-hold streams, per stream.
    std::vector<std::vector<double>> held(streams.size());
    std::vector<double> values;
    RowCursor rows(t);
    row.rows = &rows;
    int ended_early = -1;
    std::size_t row_index = 0;
    while (rows.Next(&ended_early)) {
      const std::size_t this_row = row_index++;
      // The row must have every column the map reads.
      int first_short = -1;
      for (int c : needed) {
        if (!rows.Cell(c, &row.cells[c])) {
          first_short = c;
          break;
        }
      }
      if (first_short >= 0) {
        row.Report(first_short, "truncated",
                   "the row has no " + names[first_short] + " (short or truncated line)");
        continue;
      }
      for (int c : optional) {
        if (!rows.Cell(c, &row.cells[c])) row.cells[c] = std::string_view();
      }
      // Time.
      double t_s = 0.0;
      if (time_col >= 0) {
        long double v = 0.0L;
        const std::string_view cell = row.cells[time_col];
        if (!ParseTime(cell, &v)) {
          double d = 0.0;
          const lt::NumberStatus st = lt::ParseNumber(cell, &d);
          row.Report(time_col,
                     st == lt::NumberStatus::kEmpty       ? "missing"
                     : st == lt::NumberStatus::kNotFinite ? "nan"
                                                      : "malformed",
                     st == lt::NumberStatus::kEmpty ? "the time is empty"
                                                : "time is not a number: " + lt::Quote(cell));
          continue;
        }
        t_s = static_cast<double>(v * spec.time.scale_to_s + t.offset_s - origin_s_);
      } else {
        t_s = static_cast<double>(static_cast<long double>(this_row) / spec.time.rate_hz +
                                  t.offset_s - origin_s_);
      }
      for (std::size_t si = 0; si < streams.size(); ++si) {
        ReadSample(streams[si], row, t_s, &held[si], &values);
      }
    }
    if (ended_early >= 0) {
      // One file of a joined table ended before the others: the rows of the
      // others after that point have no partner. Say where.
      const std::size_t fi = static_cast<std::size_t>(ended_early);
      sinks[fi]->Report(rows.lines_read(fi), "rows", "truncated",
                        "this file has fewer rows than the other files of its table; the rows "
                        "after it are not read");
    }
  }

  // One row being read: its cells (by joined column), their names, and
  // where to report a bad one (the file holding the column, and its line).
  struct RowContext {
    const LoadedTable& table;
    std::vector<std::string_view> cells;
    const std::vector<std::string>& names;
    const std::vector<ProblemSink*>& sinks;
    const RowCursor* rows;
    void Report(int col, const char* kind, const std::string& message) const {
      const std::size_t fi = table.FileOf(col);
      if (rows->unterminated(fi)) {
        sinks[fi]->Report(rows->line(fi), names[col], "truncated",
                          "the last line is cut short (no newline at the end): " + message);
      } else {
        sinks[fi]->Report(rows->line(fi), names[col], kind, message);
      }
    }
    // Where a sample of this row is appended from (for the time-order
    // reports of AppendSample): the sink and line of the time's file.
    ProblemSink& SampleSink(int time_col) const { return *sinks[table.FileOf(std::max(time_col, 0))]; }
    std::size_t SampleLine(int time_col) const { return rows->line(table.FileOf(std::max(time_col, 0))); }
    int time_col = -1;
  };

  void ReadSample(const StreamSpec& s, const RowContext& row, double t_s,
                  std::vector<double>* held, std::vector<double>* values) {
    const TableSpec& spec = *row.table.spec;
    const std::vector<std::string_view>& f = row.cells;
    const std::vector<int>& cols = s.cells;
    values->clear();
    for (std::size_t k = 0; k < cols.size(); ++k) {
      const int c = cols[k];
      double v = 0.0;
      const lt::NumberStatus st = lt::ParseNumber(f[c], &v);
      if (st == lt::NumberStatus::kOk) {
        values->push_back(v);
        continue;
      }
      // Not a number. Absent when every cell of the sample is empty or a
      // declared missing token; an optional temperature may be absent alone.
      const bool is_temperature = s.resolved_temperature >= 0 && k + 1 == cols.size();
      const bool absent_cell = st == lt::NumberStatus::kEmpty || IsMissing(spec, f[c]);
      if (is_temperature && absent_cell) {
        values->push_back(NAN);
        continue;
      }
      std::size_t empty = 0, missing = 0;
      for (int cc : s.resolved) {
        const std::string_view cell = lt::Trim(f[cc]);
        if (cell.empty()) {
          ++empty;
        } else if (IsMissing(spec, cell)) {
          ++missing;
        }
      }
      if (empty + missing == s.resolved.size()) {
        if (missing > 0) ++log_.skipped_tags[std::string(StreamName(s.kind)) + ":missing"];
        return;
      }
      if (absent_cell) {
        row.Report(c, "missing",
                   std::string(StreamName(s.kind)) + " sample with a missing component");
      } else if (st == lt::NumberStatus::kNotFinite) {
        row.Report(c, "nan", "NaN or infinite value " + lt::Quote(f[c]));
      } else {
        row.Report(c, "malformed", "not a number: " + lt::Quote(f[c]));
      }
      return;
    }
    if (s.sample_and_hold) {
      if (*held == *values) {
        ++log_.skipped_tags[std::string(StreamName(s.kind)) + ":held"];
        return;
      }
      *held = *values;
    }
    const std::vector<double>& v = *values;
    switch (s.kind) {
      case Stream::kAcc:
      case Stream::kGyro:
      case Stream::kMag:
      case Stream::kMagRaw:
      case Stream::kMagBias: {
        Vec3Sample out;
        out.t_s = t_s;
        out.v = Eigen::Vector3d(v[0], v[1], v[2]) * s.scale;
        auto& dest = s.kind == Stream::kAcc      ? log_.acc_mps2
                     : s.kind == Stream::kGyro   ? log_.gyro_radps
                     : s.kind == Stream::kMag    ? log_.mag_uT
                     : s.kind == Stream::kMagRaw ? log_.mag_raw_uT
                                                 : log_.mag_bias_uT;
        Append(dest, std::move(out), s, row);
        break;
      }
      case Stream::kPressure: {
        PressureSample p;
        p.t_s = t_s;
        p.pressure_hPa = v[0] * s.scale;
        p.temperature_C = v.size() > 1 ? v[1] : NAN;
        Append(log_.pressure, std::move(p), s, row);
        break;
      }
      case Stream::kOrientation: {
        Eigen::Vector4d q = s.xyzw ? Eigen::Vector4d(v[3], v[0], v[1], v[2])
                                   : Eigen::Vector4d(v[0], v[1], v[2], v[3]);
        const double norm = q.norm();
        if (std::fabs(norm - 1.0) > kUnitQuaternionTol) {
          row.Report(s.resolved[0], "range",
                     "orientation is not a unit quaternion (norm " + std::to_string(norm) + ")");
          return;
        }
        Append(log_.orientation, OrientationSample{t_s, q / norm}, s, row);
        break;
      }
      case Stream::kReference: {
        ReferencePoint r;
        r.t_s = t_s;
        if (s.latlon) {
          r.has_latlon = true;
          r.lat_deg = v[0];
          r.lon_deg = v[1];
          if (std::fabs(r.lat_deg) > 90.0 || std::fabs(r.lon_deg) > 180.0) {
            row.Report(s.resolved[0], "range", "latitude/longitude out of range");
            return;
          }
        } else {
          r.has_local = true;
          r.east_m = v[0] * s.scale;
          r.north_m = v[1] * s.scale;
          if (v.size() > 2) r.up_m = v[2] * s.scale;
        }
        Append(log_.reference, std::move(r), s, row);
        break;
      }
    }
  }

  void Reserve(Stream kind, std::size_t n) {
    switch (kind) {
      case Stream::kAcc: log_.acc_mps2.reserve(n); break;
      case Stream::kGyro: log_.gyro_radps.reserve(n); break;
      case Stream::kMag: log_.mag_uT.reserve(n); break;
      case Stream::kMagRaw: log_.mag_raw_uT.reserve(n); break;
      case Stream::kMagBias: log_.mag_bias_uT.reserve(n); break;
      case Stream::kPressure: log_.pressure.reserve(n); break;
      case Stream::kOrientation: log_.orientation.reserve(n); break;
      case Stream::kReference: log_.reference.reserve(n); break;
    }
  }

  // Appends under the readers' shared time-order policy (log_text.h): a
  // sample earlier than its predecessor is reported and kept (ValidateLog
  // sorts), an exact repeat is reported and dropped.
  template <typename Sample>
  static void Append(std::vector<Sample>& stream, Sample&& sample, const StreamSpec& s,
                     const RowContext& row) {
    logtext::AppendSample(stream, std::move(sample), row.SampleLine(row.time_col),
                          StreamName(s.kind), row.SampleSink(row.time_col));
  }

  void StartTime() {
    const StartTimeSpec& st = map_.start;
    if (map_.origin == TimeOrigin::kUnix) {
      log_.start_unix_s = static_cast<double>(origin_s_);
      return;
    }
    if (!st.present) return;
    long double value = 0.0L;
    if (st.value) {
      value = *st.value;
    } else if (!st.properties_file.empty()) {
      const std::string p =
          (ctx_.data_dir / Substitute(st.properties_file, ctx_, map_.path, st.map_line)).lexically_normal().string();
      const std::string text = lt::ReadFileBytes(p);
      lt::LineCursor cur(text);
      std::string_view line;
      bool found = false;
      while (cur.Next(&line)) {
        const std::size_t eq = line.find('=');
        if (eq == std::string_view::npos || lt::Trim(line.substr(0, eq)) != st.key) continue;
        if (!ParseTime(line.substr(eq + 1), &value)) {
          throw InputError(p, cur.line_number(), st.key, "not a number: " + lt::Quote(line.substr(eq + 1)));
        }
        found = true;
        break;
      }
      if (!found) throw InputError(p, 0, st.key, "no line '" + st.key + " = ...' in the file");
    } else {
      const std::string name = fs::path(path_).filename().string();
      std::string text;
      if (!GlobMatch(st.file_name_pattern, name, "{time}", &text) || !ParseTime(text, &value)) {
        throw InputError(path_, 0, "file name",
                         "the file name does not give the start time (start_time.file_name_pattern '" +
                             st.file_name_pattern + "')");
      }
    }
    value *= st.scale_to_s;
    // The log's t = 0 is at the origin; `value` is the Unix time of either
    // the file's time zero or the first sample (which is the origin).
    log_.start_unix_s = static_cast<double>(st.at_first_sample ? value : value + origin_s_);
  }

  const std::string& path_;
  const ColumnMap& map_;
  ProblemSink& sink_;
  SensorLog& log_;
  NameContext ctx_;
  std::vector<LoadedTable> tables_;
  long double origin_s_ = 0.0L;
  std::vector<std::pair<std::string, std::unique_ptr<ProblemSink>>> sinks_;
};

}  // namespace

void ReadColumns(const std::string& path, const ReadOptions& options, ProblemSink& sink,
                 SensorLog& log) {
  if (options.column_map_path.empty()) {
    throw InputError(path, 0, "column map",
                     "the columns format needs a column map (a YAML file; see docs/formats.md)");
  }
  const ColumnMap map = MapLoader(options.column_map_path).Load();
  ColumnsReader(path, map, sink, log).Read();
}

}  // namespace magmap::internal
