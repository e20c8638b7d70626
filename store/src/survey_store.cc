// Surveys: a SensorLog stored as one row of metadata and one typed blob per
// non-empty stream (never a row per sample).
//
// Stream blobs are f8le tables, row-major, one row per sample, with these
// columns (the `columns` field of each stream row repeats them):
//   acc_mps2, gyro_radps, mag_uT, mag_raw_uT, mag_bias_uT: t_s,x,y,z
//   pressure:    t_s,pressure_hPa,temperature_C
//   gnss:        t_s,lat_deg,lon_deg,height_m,h_accuracy_m,speed_mps,
//                course_deg,satellites,hdop
//   reference:   t_s,flags,lat_deg,lon_deg,east_m,north_m,up_m,floor
//                (flags: bit 0 has_latlon, bit 1 has_local, bit 2 has_floor)
//   orientation: t_s,w,x,y,z
// plus reference_label (utf8z, one string per reference row) when any
// reference point has a label. Doubles are copied bit for bit, so NaN
// markers and every value round-trip exactly; integers (satellites, floor,
// flags) are exact in a double.
#include <algorithm>
#include <cstring>
#include <string_view>
#include <type_traits>

#include <fmt/core.h>
#include <nlohmann/json.hpp>

#include "blob_codec.h"
#include "magmap/navcore/errors.h"
#include "site_database_impl.h"
#include "sqlite_util.h"

namespace magmap::store {

using internal::Statement;
using internal::Transaction;

namespace {

constexpr const char* kReferenceLabel = "reference_label";

int ColumnCount(const std::string& columns) {
  return static_cast<int>(std::count(columns.begin(), columns.end(), ',')) + 1;
}

// The row coding of each sample type: its columns (the header comment's
// table) and the two directions between a sample and its row of doubles.
// One place per type, so the writer and the reader cannot drift apart.
template <typename T>
struct RowCodec;

template <>
struct RowCodec<Vec3Sample> {
  static constexpr const char* kColumns = "t_s,x,y,z";
  static void Encode(const Vec3Sample& s, double* r) {
    r[0] = s.t_s;
    for (int k = 0; k < 3; ++k) r[1 + k] = s.v[k];
  }
  static void Decode(const double* r, Vec3Sample* s) {
    s->t_s = r[0];
    s->v = Eigen::Vector3d(r[1], r[2], r[3]);
  }
};

template <>
struct RowCodec<PressureSample> {
  static constexpr const char* kColumns = "t_s,pressure_hPa,temperature_C";
  static void Encode(const PressureSample& s, double* r) {
    r[0] = s.t_s;
    r[1] = s.pressure_hPa;
    r[2] = s.temperature_C;
  }
  static void Decode(const double* r, PressureSample* p) {
    p->t_s = r[0];
    p->pressure_hPa = r[1];
    p->temperature_C = r[2];
  }
};

template <>
struct RowCodec<GnssFix> {
  static constexpr const char* kColumns =
      "t_s,lat_deg,lon_deg,height_m,h_accuracy_m,speed_mps,course_deg,satellites,hdop";
  static void Encode(const GnssFix& s, double* r) {
    r[0] = s.t_s;
    r[1] = s.lat_deg;
    r[2] = s.lon_deg;
    r[3] = s.height_m;
    r[4] = s.h_accuracy_m;
    r[5] = s.speed_mps;
    r[6] = s.course_deg;
    r[7] = s.satellites;
    r[8] = s.hdop;
  }
  static void Decode(const double* r, GnssFix* g) {
    g->t_s = r[0];
    g->lat_deg = r[1];
    g->lon_deg = r[2];
    g->height_m = r[3];
    g->h_accuracy_m = r[4];
    g->speed_mps = r[5];
    g->course_deg = r[6];
    g->satellites = static_cast<int>(r[7]);
    g->hdop = r[8];
  }
};

template <>
struct RowCodec<ReferencePoint> {
  static constexpr const char* kColumns = "t_s,flags,lat_deg,lon_deg,east_m,north_m,up_m,floor";
  static void Encode(const ReferencePoint& s, double* r) {
    r[0] = s.t_s;
    r[1] = (s.has_latlon ? 1 : 0) | (s.has_local ? 2 : 0) | (s.has_floor ? 4 : 0);
    r[2] = s.lat_deg;
    r[3] = s.lon_deg;
    r[4] = s.east_m;
    r[5] = s.north_m;
    r[6] = s.up_m;
    r[7] = s.floor;
  }
  static void Decode(const double* r, ReferencePoint* p) {
    const int flags = static_cast<int>(r[1]);
    p->t_s = r[0];
    p->has_latlon = (flags & 1) != 0;
    p->has_local = (flags & 2) != 0;
    p->has_floor = (flags & 4) != 0;
    p->lat_deg = r[2];
    p->lon_deg = r[3];
    p->east_m = r[4];
    p->north_m = r[5];
    p->up_m = r[6];
    p->floor = static_cast<int>(r[7]);
  }
};

template <>
struct RowCodec<OrientationSample> {
  static constexpr const char* kColumns = "t_s,w,x,y,z";
  static void Encode(const OrientationSample& s, double* r) {
    r[0] = s.t_s;
    for (int k = 0; k < 4; ++k) r[1 + k] = s.q_wxyz[k];
  }
  static void Decode(const double* r, OrientationSample* o) {
    o->t_s = r[0];
    o->q_wxyz = Eigen::Vector4d(r[1], r[2], r[3], r[4]);
  }
};

// The stored streams of a log, in storage order: fn(name, stream vector)
// for each (Log is SensorLog or const SensorLog). The one list of names.
template <typename Log, typename Fn>
void ForEachStream(Log& log, Fn&& fn) {
  fn("acc_mps2", log.acc_mps2);
  fn("gyro_radps", log.gyro_radps);
  fn("mag_uT", log.mag_uT);
  fn("mag_raw_uT", log.mag_raw_uT);
  fn("mag_bias_uT", log.mag_bias_uT);
  fn("pressure", log.pressure);
  fn("gnss", log.gnss);
  fn("reference", log.reference);
  fn("orientation", log.orientation);
}

// One encoded stream ready to insert.
struct EncodedStream {
  std::string name;
  std::string dtype;
  std::int64_t rows = 0;
  std::string columns;
  std::vector<unsigned char> bytes;
};

template <typename T>
EncodedStream EncodeRows(const std::string& name, const std::vector<T>& v) {
  const int cols = ColumnCount(RowCodec<T>::kColumns);
  std::vector<double> table(v.size() * static_cast<std::size_t>(cols));
  for (std::size_t i = 0; i < v.size(); ++i) RowCodec<T>::Encode(v[i], &table[i * cols]);
  return EncodedStream{name, internal::kDtypeF8, static_cast<std::int64_t>(v.size()),
                       RowCodec<T>::kColumns, internal::EncodeF8(table)};
}

std::vector<EncodedStream> EncodeLog(const SensorLog& log) {
  std::vector<EncodedStream> out;
  ForEachStream(log, [&](const char* name, const auto& stream) {
    if (!stream.empty()) out.push_back(EncodeRows(name, stream));
    if (std::string_view(name) != "reference") return;
    // The labels follow the reference points as their own utf8z stream.
    const bool any_label = std::any_of(log.reference.begin(), log.reference.end(),
                                       [](const ReferencePoint& p) { return !p.label.empty(); });
    if (!any_label) return;
    std::vector<std::string> labels;
    for (const ReferencePoint& p : log.reference) labels.push_back(p.label);
    out.push_back(EncodedStream{kReferenceLabel, internal::kDtypeUtf8z,
                                static_cast<std::int64_t>(labels.size()), "label",
                                internal::EncodeUtf8z(labels)});
  });
  return out;
}

nlohmann::json MetaJson(const SensorLog& log) {
  nlohmann::json problems = nlohmann::json::array();
  for (const LogProblem& p : log.problems)
    problems.push_back({{"file", p.file},
                        {"line", p.line},
                        {"field", p.field},
                        {"kind", p.kind},
                        {"message", p.message},
                        {"count", p.count}});
  nlohmann::json skipped = nlohmann::json::object();
  for (const auto& [tag, count] : log.skipped_tags) skipped[tag] = count;
  return {{"problems", problems}, {"skipped_tags", skipped}};
}

// A decoded f8 table and a reader of its rows.
struct Table {
  std::vector<double> values;
  int cols = 0;
  std::size_t rows = 0;
  const double* Row(std::size_t i) const { return values.data() + i * cols; }
};

template <typename T>
void DecodeRows(const Table& t, std::vector<T>* out) {
  out->resize(t.rows);
  for (std::size_t i = 0; i < t.rows; ++i) RowCodec<T>::Decode(t.Row(i), &(*out)[i]);
}

// The columns a stored stream must have; nullptr for a stream this magmap
// does not know.
const char* ExpectedColumns(const std::string& stream) {
  const char* columns = nullptr;
  const SensorLog none;
  ForEachStream(none, [&](const char* name, const auto& v) {
    using T = typename std::decay_t<decltype(v)>::value_type;
    if (stream == name) columns = RowCodec<T>::kColumns;
  });
  return columns;
}

SurveyRecord ReadSurveyRow(Statement& s) {
  SurveyRecord r;
  r.id = s.Int(0);
  r.name = s.Text(1);
  if (!s.IsNull(2)) r.device_id = s.Int(2);
  if (!s.IsNull(3)) r.floor_index = static_cast<int>(s.Int(3));
  r.imported_utc = s.Text(4);
  r.source_path = s.Text(5);
  r.format = s.Text(6);
  r.device = s.Text(7);
  r.start_unix_s = s.Real(8);
  r.duration_s = s.Real(9);
  r.notes = s.Text(10);
  return r;
}

constexpr const char* kSurveyColumns =
    "id, name, device_id, floor_index, imported_utc, source_path, format, device_text, "
    "start_unix_s, duration_s, notes, axes, mag_calibrated, meta_json";

void AddStreamCounts(sqlite3* db, const std::string& path, SurveyRecord* r) {
  Statement s(db, path,
              "SELECT stream, rows, length(data) FROM survey_streams WHERE survey_id = ?");
  s.Bind(1, r->id);
  while (s.Step()) {
    if (s.Text(0) != kReferenceLabel) r->stream_rows[s.Text(0)] = s.Int(1);
    r->stored_bytes += s.Int(2);
  }
}

}  // namespace

std::int64_t SiteDatabase::ImportSurvey(const SensorLog& log, const SurveyImportOptions& options) {
  sqlite3* db = impl_->db;
  const std::string& path = impl_->path;
  // Encode before taking the write lock: the lock is held only for the I/O.
  const std::vector<EncodedStream> streams = EncodeLog(log);
  const std::string meta = MetaJson(log).dump();
  std::string name = options.name;
  if (name.empty()) {
    const std::size_t slash = log.source_path.find_last_of('/');
    name = slash == std::string::npos ? log.source_path : log.source_path.substr(slash + 1);
    if (name.empty()) name = "survey";
  }

  Transaction t(db, path, Transaction::kWrite);
  if (options.device_id.has_value()) {
    Statement q(db, path, "SELECT 1 FROM devices WHERE id = ?");
    q.Bind(1, *options.device_id);
    if (!q.Step())
      throw InputError(path, 0, "device",
                       "no device with id " + std::to_string(*options.device_id));
  }
  if (options.floor_index.has_value() && !internal::FloorExists(db, path, *options.floor_index))
    throw InputError(path, 0, "floor",
                     "the site has no floor " + std::to_string(*options.floor_index));
  Statement ins(db, path,
                "INSERT INTO surveys(name, device_id, floor_index, imported_utc, source_path, "
                "format, device_text, axes, start_unix_s, mag_calibrated, duration_s, notes, "
                "meta_json) VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)");
  ins.Bind(1, name);
  if (options.device_id.has_value()) ins.Bind(2, *options.device_id); else ins.BindNull(2);
  if (options.floor_index.has_value()) ins.Bind(3, *options.floor_index); else ins.BindNull(3);
  ins.Bind(4, internal::UtcNowIso())
      .Bind(5, log.source_path)
      .Bind(6, log.format)
      .Bind(7, log.device)
      .Bind(8, std::string(AxisConventionName(log.axes)))
      .Bind(9, log.start_unix_s)
      .Bind(10, log.mag_calibrated ? 1 : 0)
      .Bind(11, log.Duration_s())
      .Bind(12, options.notes)
      .Bind(13, meta)
      .Run();
  const std::int64_t id = sqlite3_last_insert_rowid(db);
  Statement st(db, path,
               "INSERT INTO survey_streams(survey_id, stream, dtype, rows, columns, data, crc32) "
               "VALUES (?, ?, ?, ?, ?, ?, ?)");
  for (const EncodedStream& e : streams) {
    st.Reset();
    st.Bind(1, id)
        .Bind(2, e.name)
        .Bind(3, e.dtype)
        .Bind(4, e.rows)
        .Bind(5, e.columns)
        .BindStaticBlob(6, e.bytes.data(), e.bytes.size())
        .Bind(7, static_cast<std::int64_t>(internal::Crc32(e.bytes.data(), e.bytes.size())));
    st.Run();
  }
  t.Commit();
  return id;
}

SurveyRecord SiteDatabase::GetSurvey(std::int64_t id) const {
  Transaction t(impl_->db, impl_->path, Transaction::kRead);
  Statement s(impl_->db, impl_->path,
              fmt::format("SELECT {} FROM surveys WHERE id = ?", kSurveyColumns).c_str());
  s.Bind(1, id);
  if (!s.Step())
    throw InputError(impl_->path, 0, "survey", "no survey with id " + std::to_string(id));
  SurveyRecord r = ReadSurveyRow(s);
  AddStreamCounts(impl_->db, impl_->path, &r);
  t.Commit();
  return r;
}

std::vector<SurveyRecord> SiteDatabase::ListSurveys() const {
  Transaction t(impl_->db, impl_->path, Transaction::kRead);
  Statement s(impl_->db, impl_->path,
              fmt::format("SELECT {} FROM surveys ORDER BY id", kSurveyColumns).c_str());
  std::vector<SurveyRecord> out;
  while (s.Step()) out.push_back(ReadSurveyRow(s));
  for (SurveyRecord& r : out) AddStreamCounts(impl_->db, impl_->path, &r);
  t.Commit();
  return out;
}

SensorLog SiteDatabase::LoadSurvey(std::int64_t id) const {
  sqlite3* db = impl_->db;
  const std::string& path = impl_->path;
  Transaction t(db, path, Transaction::kRead);
  Statement s(db, path,
              fmt::format("SELECT {} FROM surveys WHERE id = ?", kSurveyColumns).c_str());
  s.Bind(1, id);
  if (!s.Step()) throw InputError(path, 0, "survey", "no survey with id " + std::to_string(id));
  SensorLog log;
  log.source_path = s.Text(5);
  log.format = s.Text(6);
  log.device = s.Text(7);
  log.start_unix_s = s.Real(8);
  if (!ParseAxisConvention(s.Text(11), &log.axes)) log.axes = AxisConvention::kUnknown;
  log.mag_calibrated = s.Int(12) != 0;
  const std::string corrupt = "the database file is corrupt: survey " + std::to_string(id);
  try {
    const nlohmann::json meta = nlohmann::json::parse(s.Text(13));
    for (const auto& p : meta.at("problems"))
      log.problems.push_back(LogProblem{p.at("file").get<std::string>(),
                                        p.at("line").get<std::size_t>(),
                                        p.at("field").get<std::string>(),
                                        p.at("kind").get<std::string>(),
                                        p.at("message").get<std::string>(),
                                        p.at("count").get<std::size_t>()});
    for (const auto& [tag, count] : meta.at("skipped_tags").items())
      log.skipped_tags[tag] = count.get<std::size_t>();
  } catch (const nlohmann::json::exception& e) {
    throw InputError(path, 0, "", corrupt + " has unreadable metadata (" + e.what() + ")");
  }

  Statement q(db, path,
              "SELECT rowid, stream, dtype, rows, columns, crc32 FROM survey_streams "
              "WHERE survey_id = ?");
  q.Bind(1, id);
  std::vector<std::string> labels;
  while (q.Step()) {
    const std::int64_t rowid = q.Int(0);
    const std::string stream = q.Text(1);
    const std::string dtype = q.Text(2);
    const std::int64_t rows = q.Int(3);
    const std::string columns = q.Text(4);
    std::optional<std::uint32_t> crc;
    if (!q.IsNull(5)) crc = static_cast<std::uint32_t>(q.Int(5));
    const std::string what = "survey " + std::to_string(id) + " stream " + stream;
    if (stream == kReferenceLabel && dtype == internal::kDtypeUtf8z) {
      std::vector<unsigned char> bytes(
          internal::BlobBytes(db, path, "survey_streams", "data", rowid));
      internal::ReadBlobInto(db, path, "survey_streams", "data", rowid, bytes.size(), crc, what,
                             bytes.data());
      if (!internal::DecodeUtf8z(bytes.data(), bytes.size(), &labels) ||
          static_cast<std::int64_t>(labels.size()) != rows)
        throw InputError(path, 0, "", corrupt + " has unreadable reference labels");
      continue;
    }
    const char* expected = ExpectedColumns(stream);
    if (expected == nullptr || columns != expected || dtype != internal::kDtypeF8 || rows < 0)
      throw InputError(path, 0, "",
                       corrupt + " has a stream '" + stream + "' (" + dtype + ", " + columns +
                           ") this magmap does not know");
    Table tab;
    tab.cols = ColumnCount(columns);
    tab.rows = static_cast<std::size_t>(rows);
    tab.values.resize(tab.rows * tab.cols);
    internal::ReadBlobInto(db, path, "survey_streams", "data", rowid, tab.values.size() * 8, crc,
                           what, tab.values.data());
    internal::F8FromLittleEndianInPlace(&tab.values);
    ForEachStream(log, [&](const char* name, auto& v) {
      if (stream == name) DecodeRows(tab, &v);
    });
  }
  if (!labels.empty()) {
    if (labels.size() != log.reference.size())
      throw InputError(path, 0, "", corrupt + ": reference labels do not match the points");
    for (std::size_t i = 0; i < labels.size(); ++i) log.reference[i].label = labels[i];
  }
  t.Commit();
  return log;
}

void SiteDatabase::DeleteSurvey(std::int64_t id) {
  Transaction t(impl_->db, impl_->path, Transaction::kWrite);
  {
    Statement q(impl_->db, impl_->path,
                "SELECT group_concat(map_version) FROM map_surveys WHERE survey_id = ?");
    q.Bind(1, id);
    if (q.Step() && !q.IsNull(0))
      throw InputError(impl_->path, 0, "survey",
                       "survey " + std::to_string(id) + " is used by map version(s) " +
                           q.Text(0) + "; delete those maps first");
  }
  Statement s(impl_->db, impl_->path, "DELETE FROM surveys WHERE id = ?");
  s.Bind(1, id).Run();
  if (sqlite3_changes(impl_->db) == 0)
    throw InputError(impl_->path, 0, "survey", "no survey with id " + std::to_string(id));
  t.Commit();
}

}  // namespace magmap::store
