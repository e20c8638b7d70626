// The connection behind a SiteDatabase and the helpers its parts (site,
// surveys, maps) share: JSON checks, blob reading with checksum checks.
#pragma once

#include <sqlite3.h>

#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "magmap/store/site_database.h"

namespace magmap::store {

struct SiteDatabase::Impl {
  sqlite3* db = nullptr;
  std::string path;
  OpenOptions options;
  int schema_version = 0;
  int opened_schema_version = 0;

  Impl() = default;
  Impl(const Impl&) = delete;
  Impl& operator=(const Impl&) = delete;
  ~Impl() {
    if (db != nullptr) sqlite3_close_v2(db);
  }
};

namespace internal {

// InputError naming `field` unless `text` is valid JSON.
void RequireJson(const std::string& text, const std::string& field);

// Reads the blob in `column` of `table` at `rowid` into `out_bytes`, which
// must hold `expected_bytes`. InputError "corrupt" when the blob's size is
// not `expected_bytes` or its CRC-32 is not `crc` (when given). `what` names
// the blob in messages ("map 3 floor 0 layer F_E_uT").
void ReadBlobInto(sqlite3* db, const std::string& path, const char* table, const char* column,
                  std::int64_t rowid, std::size_t expected_bytes,
                  const std::optional<std::uint32_t>& crc, const std::string& what,
                  void* out_bytes);
// The size of a blob in bytes.
std::size_t BlobBytes(sqlite3* db, const std::string& path, const char* table,
                      const char* column, std::int64_t rowid);

// Whether a floor with this index exists.
bool FloorExists(sqlite3* db, const std::string& path, int floor_index);

}  // namespace internal
}  // namespace magmap::store
