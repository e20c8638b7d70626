// The site database schema: the version-1 tables and the forward
// migrations that bring any older file up to the current version.
//
// PRAGMA user_version holds the schema version, PRAGMA application_id the
// magmap signature. A new database is created by writing schema 1 and then
// running every migration, so a fresh file and an upgraded old one take
// the same path and end with the same schema. Migrations run in one write
// transaction: a failed or interrupted upgrade leaves the old version.
#pragma once

#include <sqlite3.h>

#include <string>
#include <vector>

namespace magmap::store::internal {

// Schema 1 as magmap 0.1 wrote it. Never edit: files written with it exist;
// change the schema with a migration instead.
extern const char* const kSchemaV1Sql;

struct Migration {
  int to_version;       // user_version after it ran
  const char* summary;  // one line for the log / docs
  const char* sql;      // statements run inside the upgrade transaction
};
// In order of to_version: 2, 3, ...
const std::vector<Migration>& Migrations();

// Registers the SQL functions the schema and migrations use on a
// connection: magmap_crc32(blob) -> CRC-32 of the bytes (blob_codec.h).
void RegisterFunctions(sqlite3* db, const std::string& path);

}  // namespace magmap::store::internal
