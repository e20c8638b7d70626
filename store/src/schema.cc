#include "schema.h"

#include "blob_codec.h"
#include "sqlite_util.h"

namespace magmap::store::internal {

// Notes on the choices (docs/ARCHITECTURE.md, "Site database"):
// - maps.version is INTEGER PRIMARY KEY AUTOINCREMENT: SQLite never reuses
//   an AUTOINCREMENT key, so a deleted version's number is never handed out
//   again (versions are never renumbered).
// - A map's floors, layers and survey links are children of maps with
//   ON DELETE CASCADE: a delete removes a version entirely in one statement.
// - Triggers forbid UPDATE of map rows, layers, floors and links and of
//   imported survey streams: the only way to change a map is to write a
//   new version.
// - A map keeps its own grid geometry (map_floors) so that it stays
//   readable exactly as solved even if the site's grid is changed later.
const char* const kSchemaV1Sql = R"sql(
CREATE TABLE site (
  id          INTEGER PRIMARY KEY CHECK (id = 1),
  name        TEXT NOT NULL,
  lat_deg     REAL NOT NULL,
  lon_deg     REAL NOT NULL,
  height_m    REAL NOT NULL,
  date        TEXT NOT NULL,
  notes       TEXT NOT NULL DEFAULT '',
  created_utc TEXT NOT NULL
);
CREATE TABLE floors (
  floor_index INTEGER PRIMARY KEY,
  name        TEXT NOT NULL,
  height_m    REAL NOT NULL
);
CREATE TABLE grids (
  floor_index INTEGER PRIMARY KEY REFERENCES floors(floor_index) ON DELETE CASCADE,
  east0_m     REAL NOT NULL,
  north0_m    REAL NOT NULL,
  east1_m     REAL NOT NULL,
  north1_m    REAL NOT NULL,
  spacing_m   REAL NOT NULL CHECK (spacing_m > 0),
  nx          INTEGER NOT NULL CHECK (nx >= 1),
  ny          INTEGER NOT NULL CHECK (ny >= 1)
);
CREATE TABLE devices (
  id           INTEGER PRIMARY KEY AUTOINCREMENT,
  name         TEXT NOT NULL UNIQUE,
  model        TEXT NOT NULL DEFAULT '',
  profile_json TEXT NOT NULL DEFAULT '{}',
  created_utc  TEXT NOT NULL
);
CREATE TABLE surveys (
  id             INTEGER PRIMARY KEY AUTOINCREMENT,
  name           TEXT NOT NULL,
  device_id      INTEGER REFERENCES devices(id) ON DELETE RESTRICT,
  floor_index    INTEGER REFERENCES floors(floor_index) ON DELETE RESTRICT,
  imported_utc   TEXT NOT NULL,
  source_path    TEXT NOT NULL DEFAULT '',
  format         TEXT NOT NULL DEFAULT '',
  device_text    TEXT NOT NULL DEFAULT '',
  axes           TEXT NOT NULL DEFAULT 'unknown',
  start_unix_s   REAL,
  mag_calibrated INTEGER NOT NULL DEFAULT 0,
  duration_s     REAL NOT NULL DEFAULT 0,
  notes          TEXT NOT NULL DEFAULT '',
  meta_json      TEXT NOT NULL DEFAULT '{}'
);
CREATE TABLE survey_streams (
  survey_id INTEGER NOT NULL REFERENCES surveys(id) ON DELETE CASCADE,
  stream    TEXT NOT NULL,
  dtype     TEXT NOT NULL,
  rows      INTEGER NOT NULL CHECK (rows >= 0),
  columns   TEXT NOT NULL,
  data      BLOB NOT NULL,
  PRIMARY KEY (survey_id, stream)
);
CREATE TABLE maps (
  version              INTEGER PRIMARY KEY AUTOINCREMENT,
  created_utc          TEXT NOT NULL,
  label                TEXT NOT NULL DEFAULT '',
  solver_settings_json TEXT NOT NULL DEFAULT '{}',
  statistics_json      TEXT NOT NULL DEFAULT '{}'
);
CREATE TABLE map_surveys (
  map_version INTEGER NOT NULL REFERENCES maps(version) ON DELETE CASCADE,
  survey_id   INTEGER NOT NULL REFERENCES surveys(id) ON DELETE RESTRICT,
  PRIMARY KEY (map_version, survey_id)
);
CREATE INDEX map_surveys_by_survey ON map_surveys(survey_id);
CREATE TABLE map_floors (
  map_version    INTEGER NOT NULL REFERENCES maps(version) ON DELETE CASCADE,
  floor_index    INTEGER NOT NULL REFERENCES floors(floor_index) ON DELETE RESTRICT,
  height_m       REAL NOT NULL,
  origin_east_m  REAL NOT NULL,
  origin_north_m REAL NOT NULL,
  spacing_m      REAL NOT NULL CHECK (spacing_m > 0),
  nx             INTEGER NOT NULL CHECK (nx >= 1),
  ny             INTEGER NOT NULL CHECK (ny >= 1),
  PRIMARY KEY (map_version, floor_index)
);
CREATE TABLE map_layers (
  map_version INTEGER NOT NULL,
  floor_index INTEGER NOT NULL,
  name        TEXT NOT NULL,
  unit        TEXT NOT NULL,
  dtype       TEXT NOT NULL CHECK (dtype IN ('f8le', 'f4le')),
  nx          INTEGER NOT NULL,
  ny          INTEGER NOT NULL,
  data        BLOB NOT NULL,
  PRIMARY KEY (map_version, floor_index, name),
  FOREIGN KEY (map_version, floor_index)
    REFERENCES map_floors(map_version, floor_index) ON DELETE CASCADE
);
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
)sql";

namespace {

// Version 2: a CRC-32 per blob. PRAGMA integrity_check verifies SQLite's
// b-trees but not the bytes of a blob; a flipped bit inside a layer would
// read back as a wrong field value without any error. The checksum lets
// every read verify its blob. Existing rows get their checksum computed;
// the immutability triggers are lifted for that one UPDATE and restored.
const char* const kMigrationV2Sql = R"sql(
ALTER TABLE map_layers ADD COLUMN crc32 INTEGER;
ALTER TABLE survey_streams ADD COLUMN crc32 INTEGER;
DROP TRIGGER map_layers_immutable;
DROP TRIGGER survey_streams_immutable;
UPDATE map_layers SET crc32 = magmap_crc32(data);
UPDATE survey_streams SET crc32 = magmap_crc32(data);
CREATE TRIGGER map_layers_immutable BEFORE UPDATE ON map_layers
  BEGIN SELECT RAISE(ABORT, 'map versions are immutable; write a new version'); END;
CREATE TRIGGER survey_streams_immutable BEFORE UPDATE ON survey_streams
  BEGIN SELECT RAISE(ABORT, 'imported survey samples are immutable'); END;
)sql";

void Crc32Function(sqlite3_context* ctx, int argc, sqlite3_value** argv) {
  if (argc != 1 || sqlite3_value_type(argv[0]) == SQLITE_NULL) {
    sqlite3_result_null(ctx);
    return;
  }
  const void* p = sqlite3_value_blob(argv[0]);
  const int n = sqlite3_value_bytes(argv[0]);
  sqlite3_result_int64(ctx, Crc32(p, static_cast<std::size_t>(n)));
}

}  // namespace

const std::vector<Migration>& Migrations() {
  static const std::vector<Migration> m = {
      {2, "CRC-32 checksum per survey stream and map layer blob", kMigrationV2Sql},
  };
  return m;
}

void RegisterFunctions(sqlite3* db, const std::string& path) {
  const int rc = sqlite3_create_function_v2(db, "magmap_crc32", 1,
                                            SQLITE_UTF8 | SQLITE_DETERMINISTIC, nullptr,
                                            Crc32Function, nullptr, nullptr, nullptr);
  if (rc != SQLITE_OK) ThrowSqlite(db, rc, path, "registering magmap_crc32");
}

}  // namespace magmap::store::internal
