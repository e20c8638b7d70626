// Maps: immutable versions, each with its floors' grids and one typed blob
// per layer and floor (nx * ny values, row-major j * nx + i, f8le or f4le by
// the layer's precision), written in one transaction.
#include <algorithm>
#include <set>

#include <fmt/core.h>

#include "blob_codec.h"
#include "magmap/navcore/errors.h"
#include "site_database_impl.h"
#include "sqlite_util.h"

namespace magmap::store {

using internal::Statement;
using internal::Transaction;

namespace {

std::size_t ElementBytes(const std::string& dtype) { return dtype == internal::kDtypeF4 ? 4 : 8; }

// Reads a map's record inside the caller's transaction; nullopt when absent.
std::optional<MapRecord> ReadMapRecord(sqlite3* db, const std::string& path,
                                       std::int64_t version) {
  Statement m(db, path,
              "SELECT version, created_utc, label, solver_settings_json, statistics_json "
              "FROM maps WHERE version = ?");
  m.Bind(1, version);
  if (!m.Step()) return std::nullopt;
  MapRecord r;
  r.version = m.Int(0);
  r.created_utc = m.Text(1);
  r.label = m.Text(2);
  r.solver_settings_json = m.Text(3);
  r.statistics_json = m.Text(4);

  Statement s(db, path,
              "SELECT survey_id FROM map_surveys WHERE map_version = ? ORDER BY survey_id");
  s.Bind(1, version);
  while (s.Step()) r.survey_ids.push_back(s.Int(0));

  Statement f(db, path,
              "SELECT floor_index, height_m, origin_east_m, origin_north_m, spacing_m, nx, ny "
              "FROM map_floors WHERE map_version = ? ORDER BY floor_index");
  f.Bind(1, version);
  while (f.Step()) {
    FloorMap fm;
    fm.floor_index = static_cast<int>(f.Int(0));
    fm.height_m = f.Real(1);
    fm.grid.origin_east_m = f.Real(2);
    fm.grid.origin_north_m = f.Real(3);
    fm.grid.spacing_m = f.Real(4);
    fm.grid.nx = static_cast<int>(f.Int(5));
    fm.grid.ny = static_cast<int>(f.Int(6));
    r.floors.push_back(fm);
  }

  // length() of a blob is read from the record header, not the blob pages.
  Statement l(db, path,
              "SELECT floor_index, name, unit, dtype, nx, ny, length(data) FROM map_layers "
              "WHERE map_version = ? ORDER BY floor_index, rowid");
  l.Bind(1, version);
  while (l.Step())
    r.layers.push_back(MapLayerInfo{static_cast<int>(l.Int(0)), l.Text(1), l.Text(2),
                                    l.Text(3), static_cast<int>(l.Int(4)),
                                    static_cast<int>(l.Int(5)), l.Int(6)});
  return r;
}

}  // namespace

std::int64_t SiteDatabase::WriteMap(const MapWrite& w, const WriteProgress& progress) {
  sqlite3* db = impl_->db;
  const std::string& path = impl_->path;
  if (w.map.floors.empty()) throw InputError("", 0, "map", "the map has no floor");
  const std::string problem = w.map.Validate();
  if (!problem.empty()) throw InputError("", 0, "map", problem);
  internal::RequireJson(w.solver_settings_json, "solver_settings");
  internal::RequireJson(w.statistics_json, "statistics");
  std::int64_t total_bytes = 0;
  for (const FloorMap& f : w.map.floors)
    for (const MapLayer& l : f.layers)
      total_bytes += static_cast<std::int64_t>(
          l.values.size() * (l.precision == LayerPrecision::kFloat32 ? 4 : 8));

  Transaction t(db, path, Transaction::kWrite);
  for (const FloorMap& f : w.map.floors)
    if (!internal::FloorExists(db, path, f.floor_index))
      throw InputError(path, 0, "map",
                       "the site has no floor " + std::to_string(f.floor_index));
  const std::set<std::int64_t> surveys(w.survey_ids.begin(), w.survey_ids.end());
  for (std::int64_t id : surveys) {
    Statement q(db, path, "SELECT 1 FROM surveys WHERE id = ?");
    q.Bind(1, id);
    if (!q.Step()) throw InputError(path, 0, "map", "no survey with id " + std::to_string(id));
  }

  Statement m(db, path,
              "INSERT INTO maps(created_utc, label, solver_settings_json, statistics_json) "
              "VALUES (?, ?, ?, ?)");
  m.Bind(1, internal::UtcNowIso())
      .Bind(2, w.label)
      .Bind(3, w.solver_settings_json)
      .Bind(4, w.statistics_json)
      .Run();
  const std::int64_t version = sqlite3_last_insert_rowid(db);

  Statement ms(db, path, "INSERT INTO map_surveys(map_version, survey_id) VALUES (?, ?)");
  for (std::int64_t id : surveys) {
    ms.Reset();
    ms.Bind(1, version).Bind(2, id).Run();
  }
  Statement mf(db, path,
               "INSERT INTO map_floors(map_version, floor_index, height_m, origin_east_m, "
               "origin_north_m, spacing_m, nx, ny) VALUES (?, ?, ?, ?, ?, ?, ?, ?)");
  Statement ml(db, path,
               "INSERT INTO map_layers(map_version, floor_index, name, unit, dtype, nx, ny, "
               "data, crc32) VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?)");
  std::int64_t done_bytes = 0;
  if (progress) progress(0, total_bytes);
  for (const FloorMap& f : w.map.floors) {
    mf.Reset();
    mf.Bind(1, version)
        .Bind(2, f.floor_index)
        .Bind(3, f.height_m)
        .Bind(4, f.grid.origin_east_m)
        .Bind(5, f.grid.origin_north_m)
        .Bind(6, f.grid.spacing_m)
        .Bind(7, f.grid.nx)
        .Bind(8, f.grid.ny)
        .Run();
    for (const MapLayer& l : f.layers) {
      // f8le on a little-endian host is the vector's own memory: bind it
      // without a copy. Otherwise encode into a buffer that outlives Run().
      std::vector<unsigned char> buffer;
      const void* bytes = l.values.data();
      std::size_t n = l.values.size() * 8;
      const bool f4 = l.precision == LayerPrecision::kFloat32;
      if (f4 || !internal::HostIsLittleEndian()) {
        buffer = f4 ? internal::EncodeF4(l.values) : internal::EncodeF8(l.values);
        bytes = buffer.data();
        n = buffer.size();
      }
      ml.Reset();
      ml.Bind(1, version)
          .Bind(2, f.floor_index)
          .Bind(3, l.name)
          .Bind(4, l.unit)
          .Bind(5, std::string(f4 ? internal::kDtypeF4 : internal::kDtypeF8))
          .Bind(6, f.grid.nx)
          .Bind(7, f.grid.ny)
          .BindStaticBlob(8, bytes, n)
          .Bind(9, static_cast<std::int64_t>(internal::Crc32(bytes, n)));
      ml.Run();
      done_bytes += static_cast<std::int64_t>(n);
      if (progress) progress(done_bytes, total_bytes);
    }
  }
  t.Commit();
  return version;
}

std::vector<MapRecord> SiteDatabase::ListMaps() const {
  Transaction t(impl_->db, impl_->path, Transaction::kRead);
  std::vector<std::int64_t> versions;
  {
    Statement s(impl_->db, impl_->path, "SELECT version FROM maps ORDER BY version");
    while (s.Step()) versions.push_back(s.Int(0));
  }
  std::vector<MapRecord> out;
  for (std::int64_t v : versions) {
    std::optional<MapRecord> r = ReadMapRecord(impl_->db, impl_->path, v);
    if (r.has_value()) out.push_back(std::move(*r));
  }
  t.Commit();
  return out;
}

MapRecord SiteDatabase::GetMap(std::int64_t version) const {
  Transaction t(impl_->db, impl_->path, Transaction::kRead);
  std::optional<MapRecord> r = ReadMapRecord(impl_->db, impl_->path, version);
  if (!r.has_value())
    throw InputError(impl_->path, 0, "version", "no map version " + std::to_string(version));
  t.Commit();
  return *r;
}

std::optional<std::int64_t> SiteDatabase::LatestMapVersion() const {
  Statement s(impl_->db, impl_->path, "SELECT max(version) FROM maps");
  if (!s.Step() || s.IsNull(0)) return std::nullopt;
  return s.Int(0);
}

SiteMap SiteDatabase::LoadMap(std::int64_t version, const MapLoadOptions& options) const {
  sqlite3* db = impl_->db;
  const std::string& path = impl_->path;
  // One read transaction: the record and every blob come from one snapshot,
  // even while another connection writes or deletes versions.
  Transaction t(db, path, Transaction::kRead);
  std::optional<MapRecord> rec = ReadMapRecord(db, path, version);
  if (!rec.has_value())
    throw InputError(path, 0, "version", "no map version " + std::to_string(version));
  SiteMap map;
  map.origin = GetSite().origin;
  for (const FloorMap& f : rec->floors)
    if (!options.floor_index.has_value() || *options.floor_index == f.floor_index)
      map.floors.push_back(f);
  if (options.floor_index.has_value() && map.floors.empty())
    throw InputError(path, 0, "floor",
                     fmt::format("map version {} has no floor {}", version, *options.floor_index));

  Statement l(db, path,
              "SELECT rowid, floor_index, name, unit, dtype, nx, ny, crc32 FROM map_layers "
              "WHERE map_version = ? ORDER BY floor_index, rowid");
  l.Bind(1, version);
  while (l.Step()) {
    FloorMap* floor = map.FindFloor(static_cast<int>(l.Int(1)));
    if (floor == nullptr) continue;
    const std::string name = l.Text(2);
    if (!options.layers.empty() &&
        std::find(options.layers.begin(), options.layers.end(), name) == options.layers.end())
      continue;
    const std::string what =
        fmt::format("map {} floor {} layer {}", version, floor->floor_index, name);
    const std::string dtype = l.Text(4);
    if (l.Int(5) != floor->grid.nx || l.Int(6) != floor->grid.ny ||
        (dtype != internal::kDtypeF8 && dtype != internal::kDtypeF4))
      throw InputError(path, 0, "",
                       "the database file is corrupt: " + what + " does not match its grid");
    std::optional<std::uint32_t> crc;
    if (!l.IsNull(7)) crc = static_cast<std::uint32_t>(l.Int(7));
    MapLayer layer;
    layer.name = name;
    layer.unit = l.Text(3);
    const std::size_t count = floor->grid.NodeCount();
    if (dtype == internal::kDtypeF8) {
      // Read straight into the layer's memory: one copy from the file.
      layer.values.resize(count);
      internal::ReadBlobInto(db, path, "map_layers", "data", l.Int(0), count * 8, crc, what,
                             layer.values.data());
      internal::F8FromLittleEndianInPlace(&layer.values);
    } else {
      layer.precision = LayerPrecision::kFloat32;
      std::vector<unsigned char> bytes(count * ElementBytes(dtype));
      internal::ReadBlobInto(db, path, "map_layers", "data", l.Int(0), bytes.size(), crc, what,
                             bytes.data());
      layer.values = internal::DecodeF4(bytes.data(), count);
    }
    floor->layers.push_back(std::move(layer));
  }
  t.Commit();
  return map;
}

void SiteDatabase::DeleteMap(std::int64_t version) {
  Transaction t(impl_->db, impl_->path, Transaction::kWrite);
  // The floors, layers and survey links go with it (ON DELETE CASCADE).
  Statement s(impl_->db, impl_->path, "DELETE FROM maps WHERE version = ?");
  s.Bind(1, version).Run();
  if (sqlite3_changes(impl_->db) == 0)
    throw InputError(impl_->path, 0, "version", "no map version " + std::to_string(version));
  t.Commit();
}

}  // namespace magmap::store
