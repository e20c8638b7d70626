// The site database schema: what a new file looks like (signature, journal,
// tables, triggers) and the forward migration of a file written by schema
// version 1, built here with raw SQL as magmap 0.1 wrote it.
#include <sqlite3.h>

#include <cstring>

#include <gtest/gtest.h>

#include "magmap/navcore/errors.h"
#include "store/store_test_util.h"

namespace magmap::test {
namespace {

using store::OpenOptions;
using store::SiteDatabase;

// Runs SQL on a raw connection; fails the test on error.
void RawExec(sqlite3* db, const std::string& sql) {
  char* err = nullptr;
  const int rc = sqlite3_exec(db, sql.c_str(), nullptr, nullptr, &err);
  ASSERT_EQ(rc, SQLITE_OK) << (err ? err : "") << "\n" << sql;
}

std::int64_t RawInt(sqlite3* db, const std::string& sql) {
  sqlite3_stmt* s = nullptr;
  EXPECT_EQ(sqlite3_prepare_v2(db, sql.c_str(), -1, &s, nullptr), SQLITE_OK) << sql;
  std::int64_t v = -1;
  if (sqlite3_step(s) == SQLITE_ROW) v = sqlite3_column_int64(s, 0);
  sqlite3_finalize(s);
  return v;
}

std::string RawText(sqlite3* db, const std::string& sql) {
  sqlite3_stmt* s = nullptr;
  EXPECT_EQ(sqlite3_prepare_v2(db, sql.c_str(), -1, &s, nullptr), SQLITE_OK) << sql;
  std::string v;
  if (sqlite3_step(s) == SQLITE_ROW && sqlite3_column_text(s, 0) != nullptr)
    v = reinterpret_cast<const char*>(sqlite3_column_text(s, 0));
  sqlite3_finalize(s);
  return v;
}

// Schema version 1 exactly as magmap 0.1 wrote it (store/src/schema.cc,
// kSchemaV1Sql), frozen here: a change to the shipped v1 text that would
// break real old files shows up as a failing migration test.
constexpr const char* kFrozenV1 = R"sql(
PRAGMA page_size = 65536;
PRAGMA journal_mode = WAL;
BEGIN;
CREATE TABLE site (id INTEGER PRIMARY KEY CHECK (id = 1), name TEXT NOT NULL,
  lat_deg REAL NOT NULL, lon_deg REAL NOT NULL, height_m REAL NOT NULL, date TEXT NOT NULL,
  notes TEXT NOT NULL DEFAULT '', created_utc TEXT NOT NULL);
CREATE TABLE floors (floor_index INTEGER PRIMARY KEY, name TEXT NOT NULL, height_m REAL NOT NULL);
CREATE TABLE grids (floor_index INTEGER PRIMARY KEY REFERENCES floors(floor_index) ON DELETE CASCADE,
  east0_m REAL NOT NULL, north0_m REAL NOT NULL, east1_m REAL NOT NULL, north1_m REAL NOT NULL,
  spacing_m REAL NOT NULL CHECK (spacing_m > 0), nx INTEGER NOT NULL CHECK (nx >= 1),
  ny INTEGER NOT NULL CHECK (ny >= 1));
CREATE TABLE devices (id INTEGER PRIMARY KEY AUTOINCREMENT, name TEXT NOT NULL UNIQUE,
  model TEXT NOT NULL DEFAULT '', profile_json TEXT NOT NULL DEFAULT '{}', created_utc TEXT NOT NULL);
CREATE TABLE surveys (id INTEGER PRIMARY KEY AUTOINCREMENT, name TEXT NOT NULL,
  device_id INTEGER REFERENCES devices(id) ON DELETE RESTRICT,
  floor_index INTEGER REFERENCES floors(floor_index) ON DELETE RESTRICT,
  imported_utc TEXT NOT NULL, source_path TEXT NOT NULL DEFAULT '', format TEXT NOT NULL DEFAULT '',
  device_text TEXT NOT NULL DEFAULT '', axes TEXT NOT NULL DEFAULT 'unknown', start_unix_s REAL,
  mag_calibrated INTEGER NOT NULL DEFAULT 0, duration_s REAL NOT NULL DEFAULT 0,
  notes TEXT NOT NULL DEFAULT '', meta_json TEXT NOT NULL DEFAULT '{}');
CREATE TABLE survey_streams (survey_id INTEGER NOT NULL REFERENCES surveys(id) ON DELETE CASCADE,
  stream TEXT NOT NULL, dtype TEXT NOT NULL, rows INTEGER NOT NULL CHECK (rows >= 0),
  columns TEXT NOT NULL, data BLOB NOT NULL, PRIMARY KEY (survey_id, stream));
CREATE TABLE maps (version INTEGER PRIMARY KEY AUTOINCREMENT, created_utc TEXT NOT NULL,
  label TEXT NOT NULL DEFAULT '', solver_settings_json TEXT NOT NULL DEFAULT '{}',
  statistics_json TEXT NOT NULL DEFAULT '{}');
CREATE TABLE map_surveys (map_version INTEGER NOT NULL REFERENCES maps(version) ON DELETE CASCADE,
  survey_id INTEGER NOT NULL REFERENCES surveys(id) ON DELETE RESTRICT,
  PRIMARY KEY (map_version, survey_id));
CREATE INDEX map_surveys_by_survey ON map_surveys(survey_id);
CREATE TABLE map_floors (map_version INTEGER NOT NULL REFERENCES maps(version) ON DELETE CASCADE,
  floor_index INTEGER NOT NULL REFERENCES floors(floor_index) ON DELETE RESTRICT,
  height_m REAL NOT NULL, origin_east_m REAL NOT NULL, origin_north_m REAL NOT NULL,
  spacing_m REAL NOT NULL CHECK (spacing_m > 0), nx INTEGER NOT NULL CHECK (nx >= 1),
  ny INTEGER NOT NULL CHECK (ny >= 1), PRIMARY KEY (map_version, floor_index));
CREATE TABLE map_layers (map_version INTEGER NOT NULL, floor_index INTEGER NOT NULL,
  name TEXT NOT NULL, unit TEXT NOT NULL, dtype TEXT NOT NULL CHECK (dtype IN ('f8le', 'f4le')),
  nx INTEGER NOT NULL, ny INTEGER NOT NULL, data BLOB NOT NULL,
  PRIMARY KEY (map_version, floor_index, name),
  FOREIGN KEY (map_version, floor_index) REFERENCES map_floors(map_version, floor_index) ON DELETE CASCADE);
CREATE TRIGGER maps_immutable BEFORE UPDATE ON maps
  BEGIN SELECT RAISE(ABORT, 'map versions are immutable; write a new version'); END;
CREATE TRIGGER map_surveys_immutable BEFORE UPDATE ON map_surveys
  BEGIN SELECT RAISE(ABORT, 'map versions are immutable; write a new version'); END;
CREATE TRIGGER map_floors_immutable BEFORE UPDATE ON map_floors
  BEGIN SELECT RAISE(ABORT, 'map versions are immutable; write a new version'); END;
CREATE TRIGGER map_layers_immutable BEFORE UPDATE ON map_layers
  BEGIN SELECT RAISE(ABORT, 'map versions are immutable; write a new version'); END;
CREATE TRIGGER survey_streams_immutable BEFORE UPDATE ON survey_streams
  BEGIN SELECT RAISE(ABORT, 'imported survey samples are immutable'); END;
PRAGMA application_id = 1296518480;
PRAGMA user_version = 1;
INSERT INTO site VALUES (1, 'old site', 46.5, 6.5, 380.0, '2025-06-01', 'v1 notes',
  '2025-06-01T10:00:00.000Z');
INSERT INTO floors VALUES (0, 'ground', 0.0);
INSERT INTO grids VALUES (0, 0.0, 0.0, 3.0, 2.0, 1.0, 4, 3);
INSERT INTO devices(name, model, profile_json, created_utc)
  VALUES ('unit A', 'Xsens', '{"hard_iron_uT":[1,2,3]}', '2025-06-01T10:00:00.000Z');
INSERT INTO maps(created_utc, label) VALUES ('2025-06-02T10:00:00.000Z', 'old map');
INSERT INTO map_floors VALUES (1, 0, 0.0, 0.0, 0.0, 1.0, 4, 3);
COMMIT;
)sql";

// Builds a v1 file with one map: a 4 x 3 F_E layer holding 0.5 * k.
void WriteV1File(const std::string& path) {
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open(path.c_str(), &db), SQLITE_OK);
  RawExec(db, kFrozenV1);
  std::vector<double> values(12);
  for (int k = 0; k < 12; ++k) values[k] = 0.5 * k;
  sqlite3_stmt* s = nullptr;
  ASSERT_EQ(sqlite3_prepare_v2(db,
                               "INSERT INTO map_layers VALUES (1, 0, 'F_E_uT', 'uT', 'f8le', 4, "
                               "3, ?)",
                               -1, &s, nullptr),
            SQLITE_OK);
  sqlite3_bind_blob(s, 1, values.data(), static_cast<int>(values.size() * 8), SQLITE_STATIC);
  ASSERT_EQ(sqlite3_step(s), SQLITE_DONE);
  sqlite3_finalize(s);
  sqlite3_close(db);
}

TEST(StoreSchemaTest, NewFileHasTheSignatureWalAndTheCurrentSchema) {
  ScratchDir dir;
  const std::string path = dir.File("site.db");
  {
    SiteDatabase db = CreateTestDb(path);
    EXPECT_EQ(db.schema_version(), store::kSchemaVersion);
    EXPECT_EQ(db.opened_schema_version(), store::kSchemaVersion);
  }
  sqlite3* raw = nullptr;
  ASSERT_EQ(sqlite3_open_v2(path.c_str(), &raw, SQLITE_OPEN_READONLY, nullptr), SQLITE_OK);
  EXPECT_EQ(RawInt(raw, "PRAGMA application_id"), store::kApplicationId);
  EXPECT_EQ(RawInt(raw, "PRAGMA user_version"), store::kSchemaVersion);
  EXPECT_EQ(RawText(raw, "PRAGMA journal_mode"), "wal");
  EXPECT_EQ(RawInt(raw, "PRAGMA page_size"), 65536);
  for (const char* table : {"site", "floors", "grids", "devices", "surveys", "survey_streams",
                            "maps", "map_surveys", "map_floors", "map_layers"})
    EXPECT_EQ(RawInt(raw, std::string("SELECT count(*) FROM sqlite_master WHERE type = 'table' "
                                      "AND name = '") + table + "'"),
              1)
        << table;
  EXPECT_EQ(RawInt(raw, "SELECT count(*) FROM sqlite_master WHERE type = 'trigger'"), 5);
  // Schema 2's checksum columns.
  EXPECT_EQ(RawInt(raw, "SELECT count(*) FROM pragma_table_info('map_layers') WHERE name = "
                        "'crc32'"),
            1);
  sqlite3_close(raw);
  SiteDatabase db = SiteDatabase::Open(path);
  EXPECT_TRUE(db.Check().empty());
}

TEST(StoreSchemaTest, ReferencesToMissingSurveysOrFloorsAreRefused) {
  ScratchDir dir;
  SiteDatabase db = CreateTestDb(dir.File("site.db"));
  // A map solved from a survey the site does not have, a survey on a floor
  // it does not have: InputError, nothing written.
  store::MapWrite w;
  w.map = SeedMap(1, TestGrid(5, 4), 1);
  w.survey_ids = {42};
  EXPECT_THROW(db.WriteMap(w), InputError);
  EXPECT_FALSE(db.LatestMapVersion().has_value());
  store::SurveyImportOptions o;
  o.floor_index = 7;
  EXPECT_THROW(db.ImportSurvey(SyntheticLog(10), o), InputError);
  EXPECT_TRUE(db.ListSurveys().empty());
}

TEST(StoreSchemaTest, UpgradesAVersion1FileKeepingItsData) {
  ScratchDir dir;
  const std::string path = dir.File("old.db");
  WriteV1File(path);
  {
    SiteDatabase db = SiteDatabase::Open(path);
    EXPECT_EQ(db.opened_schema_version(), 1);
    EXPECT_EQ(db.schema_version(), 2);
    const store::SiteInfo site = db.GetSite();
    EXPECT_EQ(site.name, "old site");
    EXPECT_EQ(site.notes, "v1 notes");
    EXPECT_EQ(FormatIsoDate(site.date), "2025-06-01");
    ASSERT_EQ(db.ListDevices().size(), 1u);
    EXPECT_EQ(db.ListDevices()[0].profile_json, "{\"hard_iron_uT\":[1,2,3]}");
    const SiteMap m = db.LoadMap(1);
    ASSERT_EQ(m.floors.size(), 1u);
    const MapLayer* fe = m.floors[0].FindLayer(layer::kFieldEast);
    ASSERT_NE(fe, nullptr);
    for (int k = 0; k < 12; ++k) EXPECT_EQ(fe->values[k], 0.5 * k);
    // The migration computed the old layer's checksum.
    EXPECT_TRUE(db.Check().empty());
    // New writes work on the upgraded file.
    store::MapWrite w;
    w.map = SeedMap(2, m.floors[0].grid, 2);
    EXPECT_EQ(db.WriteMap(w), 2);
  }
  sqlite3* raw = nullptr;
  ASSERT_EQ(sqlite3_open(path.c_str(), &raw), SQLITE_OK);
  EXPECT_EQ(RawInt(raw, "PRAGMA user_version"), 2);
  EXPECT_GT(RawInt(raw, "SELECT crc32 FROM map_layers WHERE map_version = 1"), 0);
  // The triggers were restored after the migration's UPDATE.
  EXPECT_NE(sqlite3_exec(raw, "UPDATE map_layers SET unit = 'nT'", nullptr, nullptr, nullptr),
            SQLITE_OK);
  EXPECT_NE(std::string(sqlite3_errmsg(raw)).find("immutable"), std::string::npos);
  sqlite3_close(raw);
  // A second open has nothing to migrate.
  EXPECT_EQ(SiteDatabase::Open(path).opened_schema_version(), 2);
}

TEST(StoreSchemaTest, ReadOnlyOpenDoesNotMigrate) {
  ScratchDir dir;
  const std::string path = dir.File("old.db");
  WriteV1File(path);
  OpenOptions ro;
  ro.read_only = true;
  try {
    SiteDatabase::Open(path, ro);
    FAIL() << "opened an old schema read-only";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("older schema version 1"), std::string::npos)
        << e.what();
  }
  sqlite3* raw = nullptr;
  ASSERT_EQ(sqlite3_open(path.c_str(), &raw), SQLITE_OK);
  EXPECT_EQ(RawInt(raw, "PRAGMA user_version"), 1);
  sqlite3_close(raw);
}

TEST(StoreSchemaTest, AMigrationThatFailsLeavesTheOldVersion) {
  ScratchDir dir;
  const std::string path = dir.File("old.db");
  WriteV1File(path);
  // A 1 MB layer (in 17 pages of 64 KiB) makes the migration rewrite pages;
  // capping the file at its current size makes that fail as a full disk.
  {
    sqlite3* raw = nullptr;
    ASSERT_EQ(sqlite3_open(path.c_str(), &raw), SQLITE_OK);
    RawExec(raw, "INSERT INTO maps(created_utc) VALUES ('2025-06-03T00:00:00Z');"
                 "INSERT INTO map_floors VALUES (2, 0, 0.0, 0.0, 0.0, 1.0, 4, 3);"
                 "INSERT INTO map_layers VALUES (2, 0, 'big', '', 'f8le', 4, 3, "
                 "zeroblob(1000000))");
    sqlite3_close(raw);
  }
  sqlite3* raw = nullptr;
  ASSERT_EQ(sqlite3_open(path.c_str(), &raw), SQLITE_OK);
  const std::int64_t pages = RawInt(raw, "PRAGMA page_count");
  sqlite3_close(raw);
  OpenOptions capped;
  capped.max_page_count = pages;
  EXPECT_THROW(SiteDatabase::Open(path, capped), RuntimeError);
  ASSERT_EQ(sqlite3_open(path.c_str(), &raw), SQLITE_OK);
  EXPECT_EQ(RawInt(raw, "PRAGMA user_version"), 1);
  EXPECT_EQ(RawInt(raw, "SELECT count(*) FROM pragma_table_info('map_layers') WHERE name = "
                        "'crc32'"),
            0);
  EXPECT_EQ(RawText(raw, "PRAGMA integrity_check"), "ok");
  sqlite3_close(raw);
  // Without the cap the same file upgrades.
  EXPECT_EQ(SiteDatabase::Open(path).opened_schema_version(), 1);
}

}  // namespace
}  // namespace magmap::test
