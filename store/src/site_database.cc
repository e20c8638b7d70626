// Opening, creating and migrating a site database; the site, its floors and
// grids, devices, and the consistency check. Surveys and maps are in
// survey_store.cc and map_store.cc.
#include "magmap/store/site_database.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstring>
#include <set>

#include <fmt/core.h>
#include <nlohmann/json.hpp>

#include "blob_codec.h"
#include "magmap/navcore/errors.h"
#include "schema.h"
#include "site_database_impl.h"
#include "sqlite_util.h"

namespace magmap::store {

using internal::Exec;
using internal::QueryInt;
using internal::Statement;
using internal::ThrowSqlite;
using internal::Transaction;

namespace internal {

void RequireJson(const std::string& text, const std::string& field) {
  if (!nlohmann::json::accept(text))
    throw InputError("", 0, field, "not valid JSON text");
}

void ReadBlobInto(sqlite3* db, const std::string& path, const char* table, const char* column,
                  std::int64_t rowid, std::size_t expected_bytes,
                  const std::optional<std::uint32_t>& crc, const std::string& what,
                  void* out_bytes) {
  sqlite3_blob* blob = nullptr;
  int rc = sqlite3_blob_open(db, "main", table, column, rowid, 0, &blob);
  if (rc != SQLITE_OK) {
    sqlite3_blob_close(blob);
    ThrowSqlite(db, rc, path, "reading " + what);
  }
  const std::size_t n = static_cast<std::size_t>(sqlite3_blob_bytes(blob));
  if (n != expected_bytes) {
    sqlite3_blob_close(blob);
    throw InputError(path, 0, "",
                     fmt::format("the database file is corrupt: {} has {} bytes, expected {}",
                                 what, n, expected_bytes));
  }
  // sqlite3_blob_read takes an int count: read in chunks below 2 GiB.
  constexpr std::size_t kChunk = std::size_t{1} << 30;
  for (std::size_t off = 0; off < n && rc == SQLITE_OK; off += kChunk) {
    const std::size_t len = std::min(kChunk, n - off);
    rc = sqlite3_blob_read(blob, static_cast<unsigned char*>(out_bytes) + off,
                           static_cast<int>(len), static_cast<int>(off));
  }
  sqlite3_blob_close(blob);
  if (rc != SQLITE_OK) ThrowSqlite(db, rc, path, "reading " + what);
  if (crc.has_value() && Crc32(out_bytes, n) != *crc)
    throw InputError(path, 0, "",
                     "the database file is corrupt: checksum mismatch in " + what +
                         "; restore it from a backup");
}

std::size_t BlobBytes(sqlite3* db, const std::string& path, const char* table,
                      const char* column, std::int64_t rowid) {
  sqlite3_blob* blob = nullptr;
  const int rc = sqlite3_blob_open(db, "main", table, column, rowid, 0, &blob);
  if (rc != SQLITE_OK) {
    sqlite3_blob_close(blob);
    ThrowSqlite(db, rc, path, "reading a blob");
  }
  const std::size_t n = static_cast<std::size_t>(sqlite3_blob_bytes(blob));
  sqlite3_blob_close(blob);
  return n;
}

bool FloorExists(sqlite3* db, const std::string& path, int floor_index) {
  Statement s(db, path, "SELECT 1 FROM floors WHERE floor_index = ?");
  s.Bind(1, floor_index);
  return s.Step();
}

}  // namespace internal

namespace {

// Page size of new files. Layers are blobs of megabytes stored as overflow
// page chains; 64 KiB pages cut the chain length (and the per-page work) 16x
// against the default 4 KiB. Measured on the development VM with nine 8 MB
// blobs in one WAL transaction (synchronous=FULL): write + commit 0.94 s at
// 4 KiB, 0.28 s at 64 KiB; read 0.14 s against 0.02 s. The site's small
// rows do not mind the larger pages.
constexpr int kPageSize_bytes = 65536;
// The WAL is truncated back to this size after a checkpoint, so one large
// map write does not leave a file of the map's size beside the database.
constexpr std::int64_t kJournalSizeLimit_bytes = 64 << 20;

bool FileExists(const std::string& path, struct stat* st) {
  return ::stat(path.c_str(), st) == 0;
}

std::unique_ptr<SiteDatabase::Impl> OpenConnection(const std::string& path, int flags,
                                                   const OpenOptions& options) {
  auto impl = std::make_unique<SiteDatabase::Impl>();
  impl->path = path;
  impl->options = options;
  const int rc = sqlite3_open_v2(path.c_str(), &impl->db, flags | SQLITE_OPEN_NOMUTEX, nullptr);
  if (rc != SQLITE_OK) {
    const std::string msg = impl->db != nullptr ? sqlite3_errmsg(impl->db) : sqlite3_errstr(rc);
    throw RuntimeError(path + ": cannot open the database (" + msg + ")");
  }
  sqlite3_extended_result_codes(impl->db, 1);
  // The busy handler first: even reading the header can meet a writer's
  // WAL recovery.
  sqlite3_busy_timeout(impl->db, std::max(0, options.busy_timeout_ms));
  internal::RegisterFunctions(impl->db, path);
  return impl;
}

// Connection settings that do not write to the file.
void ConfigureConnection(SiteDatabase::Impl* impl) {
  sqlite3* db = impl->db;
  const std::string& path = impl->path;
  Exec(db, path, "PRAGMA foreign_keys = ON");
  // FULL: a commit fsyncs the WAL, so a map reported written survives a
  // power loss, not only a killed process.
  Exec(db, path, "PRAGMA synchronous = FULL");
  Exec(db, path, fmt::format("PRAGMA journal_size_limit = {}", kJournalSizeLimit_bytes).c_str());
  if (impl->options.max_page_count > 0)
    Exec(db, path,
         fmt::format("PRAGMA max_page_count = {}", impl->options.max_page_count).c_str());
}

// Reads the signature; InputError unless the file is a magmap database
// whose schema this code can read. Reads only.
int CheckSignature(SiteDatabase::Impl* impl) {
  sqlite3* db = impl->db;
  const std::string& path = impl->path;
  const std::int64_t app_id = QueryInt(db, path, "PRAGMA application_id");
  const std::int64_t version = QueryInt(db, path, "PRAGMA user_version");
  if (app_id != kApplicationId) {
    throw InputError(path, 0, "",
                     fmt::format("not a magmap site database (SQLite application_id {:#x}, "
                                 "expected {:#x})",
                                 static_cast<std::uint32_t>(app_id),
                                 static_cast<std::uint32_t>(kApplicationId)));
  }
  if (version > kSchemaVersion) {
    throw InputError(path, 0, "",
                     fmt::format("the database has schema version {}, newer than this magmap "
                                 "(schema {}); use a newer magmap",
                                 version, kSchemaVersion));
  }
  if (version < 1)
    throw InputError(path, 0, "",
                     "the database file is corrupt: magmap signature without a schema version");
  return static_cast<int>(version);
}

// Runs the migrations after `from` inside the caller's write transaction.
void ApplyMigrations(sqlite3* db, const std::string& path, int from) {
  for (const internal::Migration& m : internal::Migrations()) {
    if (m.to_version <= from) continue;
    Exec(db, path, m.sql);
    Exec(db, path, fmt::format("PRAGMA user_version = {}", m.to_version).c_str());
  }
}

void Migrate(SiteDatabase::Impl* impl) {
  Transaction t(impl->db, impl->path, Transaction::kWrite);
  // Re-read under the write lock: another process may have migrated first.
  const int version = CheckSignature(impl);
  ApplyMigrations(impl->db, impl->path, version);
  t.Commit();
}

void ValidateSite(const SiteInfo& site) {
  if (site.name.empty()) throw InputError("", 0, "name", "the site needs a name");
  if (!std::isfinite(site.origin.lat_deg) || std::abs(site.origin.lat_deg) > 90.0)
    throw InputError("", 0, "lat", "latitude must be within [-90, 90] degrees");
  if (!std::isfinite(site.origin.lon_deg) || site.origin.lon_deg < -180.0 ||
      site.origin.lon_deg > 360.0)
    throw InputError("", 0, "lon", "longitude must be within [-180, 360] degrees");
  if (!std::isfinite(site.origin.height_m))
    throw InputError("", 0, "height", "height must be a finite number of metres");
  // Round-trip the date through the parser: rejects 2026-02-30.
  ParseIsoDate(FormatIsoDate(site.date), "date");
}

GridSpec ValidateFloor(const FloorSpec& f) {
  if (!std::isfinite(f.height_m))
    throw InputError("", 0, "floor-height", "floor height must be a finite number of metres");
  return GridSpec::FromExtent(f.extent.east0_m, f.extent.north0_m, f.extent.east1_m,
                              f.extent.north1_m, f.spacing_m, "extent");
}

void InsertFloor(sqlite3* db, const std::string& path, const FloorSpec& f, const GridSpec& g) {
  Statement fl(db, path, "INSERT INTO floors(floor_index, name, height_m) VALUES (?, ?, ?)");
  fl.Bind(1, f.index)
      .Bind(2, f.name.empty() ? "floor " + std::to_string(f.index) : f.name)
      .Bind(3, f.height_m)
      .Run();
  Statement gr(db, path,
               "INSERT INTO grids(floor_index, east0_m, north0_m, east1_m, north1_m, spacing_m, "
               "nx, ny) VALUES (?, ?, ?, ?, ?, ?, ?, ?)");
  gr.Bind(1, f.index)
      .Bind(2, f.extent.east0_m)
      .Bind(3, f.extent.north0_m)
      .Bind(4, f.extent.east1_m)
      .Bind(5, f.extent.north1_m)
      .Bind(6, g.spacing_m)
      .Bind(7, g.nx)
      .Bind(8, g.ny)
      .Run();
}

void RemoveFileSet(const std::string& path) {
  for (const char* suffix : {"", "-wal", "-shm", "-journal"})
    ::unlink((path + suffix).c_str());
}

}  // namespace

SiteDatabase::SiteDatabase(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
SiteDatabase::~SiteDatabase() = default;
SiteDatabase::SiteDatabase(SiteDatabase&&) noexcept = default;
SiteDatabase& SiteDatabase::operator=(SiteDatabase&&) noexcept = default;

SiteDatabase SiteDatabase::Create(const std::string& path, const SiteInfo& site,
                                  const std::vector<FloorSpec>& floors,
                                  const OpenOptions& options) {
  ValidateSite(site);
  if (floors.empty()) throw InputError("", 0, "floors", "a site needs at least one floor");
  std::vector<GridSpec> grids;
  std::set<int> indices;
  for (const FloorSpec& f : floors) {
    if (!indices.insert(f.index).second)
      throw InputError("", 0, "floors", "floor index " + std::to_string(f.index) + " twice");
    grids.push_back(ValidateFloor(f));
  }
  if (options.read_only) throw InputError("", 0, "", "cannot create a database read-only");

  // O_EXCL makes "refuse to overwrite" atomic: of two concurrent creators
  // one fails here, and the file we clean up on failure is ours.
  const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_EXCL, 0644);
  if (fd < 0) {
    if (errno == EEXIST)
      throw InputError(path, 0, "", "the file already exists; refusing to overwrite it");
    throw RuntimeError(path + ": cannot create the database (" + std::strerror(errno) + ")");
  }
  ::close(fd);
  try {
    auto impl = OpenConnection(path, SQLITE_OPEN_READWRITE, options);
    sqlite3* db = impl->db;
    // page_size and journal_mode apply to an empty file, before any table.
    Exec(db, path, fmt::format("PRAGMA page_size = {}", kPageSize_bytes).c_str());
    Exec(db, path, "PRAGMA journal_mode = WAL");
    ConfigureConnection(impl.get());
    {
      Transaction t(db, path, Transaction::kWrite);
      Exec(db, path, internal::kSchemaV1Sql);
      Exec(db, path, fmt::format("PRAGMA application_id = {}", kApplicationId).c_str());
      Exec(db, path, "PRAGMA user_version = 1");
      ApplyMigrations(db, path, 1);
      Statement s(db, path,
                  "INSERT INTO site(id, name, lat_deg, lon_deg, height_m, date, notes, "
                  "created_utc) VALUES (1, ?, ?, ?, ?, ?, ?, ?)");
      s.Bind(1, site.name)
          .Bind(2, site.origin.lat_deg)
          .Bind(3, site.origin.lon_deg)
          .Bind(4, site.origin.height_m)
          .Bind(5, FormatIsoDate(site.date))
          .Bind(6, site.notes)
          .Bind(7, internal::UtcNowIso())
          .Run();
      for (std::size_t k = 0; k < floors.size(); ++k) InsertFloor(db, path, floors[k], grids[k]);
      t.Commit();
    }
    impl->schema_version = kSchemaVersion;
    impl->opened_schema_version = kSchemaVersion;
    return SiteDatabase(std::move(impl));
  } catch (...) {
    RemoveFileSet(path);
    throw;
  }
}

SiteDatabase SiteDatabase::Open(const std::string& path, const OpenOptions& options) {
  struct stat st {};
  if (!FileExists(path, &st))
    throw InputError(path, 0, "",
                     "no such site database (create one with 'magmap site create')");
  if (!S_ISREG(st.st_mode)) throw InputError(path, 0, "", "not a regular file");
  const int flags = options.read_only ? SQLITE_OPEN_READONLY : SQLITE_OPEN_READWRITE;
  auto impl = OpenConnection(path, flags, options);
  // Nothing below writes before the signature is checked, so a file that
  // is not ours is left exactly as it was.
  const int version = CheckSignature(impl.get());
  impl->opened_schema_version = version;
  ConfigureConnection(impl.get());
  if (version < kSchemaVersion) {
    if (options.read_only)
      throw InputError(path, 0, "",
                       fmt::format("the database has the older schema version {}; open it "
                                   "writable once to upgrade it to {}",
                                   version, kSchemaVersion));
    Migrate(impl.get());
  }
  if (!options.read_only) {
    // A magmap file is always WAL; this is a no-op unless someone changed it.
    Statement jm(impl->db, path, "PRAGMA journal_mode");
    if (jm.Step() && jm.Text(0) != "wal") Exec(impl->db, path, "PRAGMA journal_mode = WAL");
  }
  impl->schema_version = kSchemaVersion;
  // Touch the site row: a file whose schema pages are damaged fails here,
  // at open, rather than on first use.
  SiteDatabase db(std::move(impl));
  db.GetSite();
  return db;
}

const std::string& SiteDatabase::path() const { return impl_->path; }
int SiteDatabase::schema_version() const { return impl_->schema_version; }
int SiteDatabase::opened_schema_version() const { return impl_->opened_schema_version; }

SiteInfo SiteDatabase::GetSite() const {
  Statement s(impl_->db, impl_->path,
              "SELECT name, lat_deg, lon_deg, height_m, date, notes, created_utc FROM site "
              "WHERE id = 1");
  if (!s.Step())
    throw InputError(impl_->path, 0, "", "the database file is corrupt: it has no site row");
  SiteInfo site;
  site.name = s.Text(0);
  site.origin = GeodeticPoint{s.Real(1), s.Real(2), s.Real(3)};
  site.date = ParseIsoDate(s.Text(4), "site.date");
  site.notes = s.Text(5);
  site.created_utc = s.Text(6);
  return site;
}

std::vector<FloorInfo> SiteDatabase::ListFloors() const {
  Statement s(impl_->db, impl_->path,
              "SELECT f.floor_index, f.name, f.height_m, g.east0_m, g.north0_m, g.east1_m, "
              "g.north1_m, g.spacing_m, g.nx, g.ny FROM floors f JOIN grids g USING "
              "(floor_index) ORDER BY f.floor_index");
  std::vector<FloorInfo> out;
  while (s.Step()) {
    FloorInfo f;
    f.index = static_cast<int>(s.Int(0));
    f.name = s.Text(1);
    f.height_m = s.Real(2);
    f.extent = Extent{s.Real(3), s.Real(4), s.Real(5), s.Real(6)};
    f.grid.origin_east_m = f.extent.east0_m;
    f.grid.origin_north_m = f.extent.north0_m;
    f.grid.spacing_m = s.Real(7);
    f.grid.nx = static_cast<int>(s.Int(8));
    f.grid.ny = static_cast<int>(s.Int(9));
    out.push_back(f);
  }
  return out;
}

FloorInfo SiteDatabase::GetFloor(int index) const {
  for (const FloorInfo& f : ListFloors())
    if (f.index == index) return f;
  throw InputError(impl_->path, 0, "floor", "the site has no floor " + std::to_string(index));
}

void SiteDatabase::AddFloor(const FloorSpec& floor) {
  const GridSpec g = ValidateFloor(floor);
  Transaction t(impl_->db, impl_->path, Transaction::kWrite);
  if (internal::FloorExists(impl_->db, impl_->path, floor.index))
    throw InputError(impl_->path, 0, "floor",
                     "the site already has a floor " + std::to_string(floor.index));
  InsertFloor(impl_->db, impl_->path, floor, g);
  t.Commit();
}

std::int64_t SiteDatabase::AddDevice(const DeviceInfo& device) {
  if (device.name.empty()) throw InputError("", 0, "name", "a device needs a name");
  internal::RequireJson(device.profile_json, "profile");
  Transaction t(impl_->db, impl_->path, Transaction::kWrite);
  {
    Statement q(impl_->db, impl_->path, "SELECT 1 FROM devices WHERE name = ?");
    q.Bind(1, device.name);
    if (q.Step())
      throw InputError(impl_->path, 0, "name", "a device named '" + device.name + "' exists");
  }
  Statement s(impl_->db, impl_->path,
              "INSERT INTO devices(name, model, profile_json, created_utc) VALUES (?, ?, ?, ?)");
  s.Bind(1, device.name)
      .Bind(2, device.model)
      .Bind(3, device.profile_json)
      .Bind(4, internal::UtcNowIso())
      .Run();
  const std::int64_t id = sqlite3_last_insert_rowid(impl_->db);
  t.Commit();
  return id;
}

void SiteDatabase::UpdateDeviceProfile(std::int64_t id, const std::string& profile_json) {
  internal::RequireJson(profile_json, "profile");
  Transaction t(impl_->db, impl_->path, Transaction::kWrite);
  Statement s(impl_->db, impl_->path, "UPDATE devices SET profile_json = ? WHERE id = ?");
  s.Bind(1, profile_json).Bind(2, id).Run();
  if (sqlite3_changes(impl_->db) == 0)
    throw InputError(impl_->path, 0, "device", "no device with id " + std::to_string(id));
  t.Commit();
}

std::vector<DeviceRecord> SiteDatabase::ListDevices() const {
  Statement s(impl_->db, impl_->path,
              "SELECT id, name, model, profile_json, created_utc FROM devices ORDER BY id");
  std::vector<DeviceRecord> out;
  while (s.Step())
    out.push_back(DeviceRecord{s.Int(0), s.Text(1), s.Text(2), s.Text(3), s.Text(4)});
  return out;
}

DeviceRecord SiteDatabase::GetDevice(std::int64_t id) const {
  for (const DeviceRecord& d : ListDevices())
    if (d.id == id) return d;
  throw InputError(impl_->path, 0, "device", "no device with id " + std::to_string(id));
}

std::vector<std::string> SiteDatabase::Check() const {
  std::vector<std::string> problems;
  sqlite3* db = impl_->db;
  const std::string& path = impl_->path;
  try {
    Statement s(db, path, "PRAGMA integrity_check");
    while (s.Step()) {
      const std::string row = s.Text(0);
      if (row != "ok") problems.push_back(row);
    }
    Statement fk(db, path, "PRAGMA foreign_key_check");
    while (fk.Step())
      problems.push_back("foreign key violation in table " + fk.Text(0) + " row " +
                         std::to_string(fk.Int(1)));
  } catch (const std::exception& e) {
    problems.push_back(e.what());
    return problems;
  }
  // Every blob against its size and checksum.
  const auto check_blobs = [&](const char* sql, const char* table, auto describe) {
    try {
      Transaction t(db, path, Transaction::kRead);
      Statement s(db, path, sql);
      std::vector<unsigned char> buf;
      while (s.Step()) {
        const std::int64_t rowid = s.Int(0);
        const std::string what = describe(s);
        try {
          const std::size_t expected = static_cast<std::size_t>(s.Int(1));
          buf.resize(expected);
          std::optional<std::uint32_t> crc;
          if (!s.IsNull(2)) crc = static_cast<std::uint32_t>(s.Int(2));
          internal::ReadBlobInto(db, path, table, "data", rowid, expected, crc, what, buf.data());
        } catch (const std::exception& e) {
          problems.push_back(e.what());
        }
      }
    } catch (const std::exception& e) {
      problems.push_back(e.what());
    }
  };
  check_blobs(
      "SELECT rowid, nx * ny * (CASE dtype WHEN 'f4le' THEN 4 ELSE 8 END), crc32, map_version, "
      "floor_index, name FROM map_layers",
      "map_layers", [](const Statement& s) {
        return fmt::format("map {} floor {} layer {}", s.Int(3), s.Int(4), s.Text(5));
      });
  // utf8z streams have no fixed size: compare with the blob's own length.
  check_blobs(
      "SELECT rowid, CASE dtype WHEN 'f8le' THEN rows * (length(columns) - "
      "length(replace(columns, ',', '')) + 1) * 8 ELSE length(data) END, crc32, survey_id, "
      "stream FROM survey_streams",
      "survey_streams", [](const Statement& s) {
        return fmt::format("survey {} stream {}", s.Int(3), s.Text(4));
      });
  return problems;
}

}  // namespace magmap::store
