#include "sqlite_util.h"

#include <chrono>
#include <cmath>
#include <ctime>

#include <fmt/core.h>

#include "magmap/navcore/errors.h"

namespace magmap::store::internal {

void ThrowSqlite(sqlite3* db, int rc, const std::string& path, const std::string& context) {
  const std::string detail = db != nullptr ? sqlite3_errmsg(db) : sqlite3_errstr(rc);
  const std::string what = context.empty() ? detail : context + ": " + detail;
  switch (rc & 0xff) {
    case SQLITE_NOTADB:
      throw InputError(path, 0, "", "not a SQLite database (" + what + ")");
    case SQLITE_CORRUPT:
      throw InputError(path, 0, "",
                       "the database file is corrupt (" + what + "); restore it from a backup");
    case SQLITE_CONSTRAINT:
    case SQLITE_MISMATCH:
    case SQLITE_TOOBIG:
      throw InputError(path, 0, "", what);
    case SQLITE_BUSY:
    case SQLITE_LOCKED:
      throw RuntimeError(path + ": the database is locked by another connection (" + what +
                         "); try again when the other writer has finished");
    case SQLITE_FULL:
      throw RuntimeError(path + ": disk full or database size limit reached (" + what +
                         "); nothing was written");
    default:
      throw RuntimeError(path + ": " + what);
  }
}

Statement::Statement(sqlite3* db, const std::string& path, const char* sql)
    : db_(db), path_(path), sql_(sql) {
  const int rc = sqlite3_prepare_v2(db_, sql, -1, &stmt_, nullptr);
  if (rc != SQLITE_OK) ThrowSqlite(db_, rc, path_, "");
}

Statement::~Statement() { sqlite3_finalize(stmt_); }

Statement& Statement::Bind(int i, std::int64_t v) {
  const int rc = sqlite3_bind_int64(stmt_, i, v);
  if (rc != SQLITE_OK) ThrowSqlite(db_, rc, path_, "bind");
  return *this;
}

Statement& Statement::Bind(int i, double v) {
  const int rc = std::isnan(v) ? sqlite3_bind_null(stmt_, i) : sqlite3_bind_double(stmt_, i, v);
  if (rc != SQLITE_OK) ThrowSqlite(db_, rc, path_, "bind");
  return *this;
}

Statement& Statement::Bind(int i, const std::string& v) {
  const int rc = sqlite3_bind_text64(stmt_, i, v.data(), v.size(), SQLITE_TRANSIENT, SQLITE_UTF8);
  if (rc != SQLITE_OK) ThrowSqlite(db_, rc, path_, "bind");
  return *this;
}

Statement& Statement::BindNull(int i) {
  const int rc = sqlite3_bind_null(stmt_, i);
  if (rc != SQLITE_OK) ThrowSqlite(db_, rc, path_, "bind");
  return *this;
}

Statement& Statement::BindStaticBlob(int i, const void* data, std::size_t bytes) {
  // sqlite3_bind_blob64 with a null pointer binds NULL; an empty blob is
  // bound as a zero-length blob instead so NOT NULL columns accept it.
  const int rc = bytes == 0 ? sqlite3_bind_zeroblob(stmt_, i, 0)
                            : sqlite3_bind_blob64(stmt_, i, data, bytes, SQLITE_STATIC);
  if (rc != SQLITE_OK) ThrowSqlite(db_, rc, path_, "bind");
  return *this;
}

bool Statement::Step() {
  const int rc = sqlite3_step(stmt_);
  if (rc == SQLITE_ROW) return true;
  if (rc == SQLITE_DONE) return false;
  ThrowSqlite(db_, rc, path_, "");
}

void Statement::Run() {
  while (Step()) {
  }
}

void Statement::Reset() {
  sqlite3_reset(stmt_);
  sqlite3_clear_bindings(stmt_);
}

std::int64_t Statement::Int(int col) const { return sqlite3_column_int64(stmt_, col); }

double Statement::Real(int col) const {
  return IsNull(col) ? NAN : sqlite3_column_double(stmt_, col);
}

bool Statement::IsNull(int col) const { return sqlite3_column_type(stmt_, col) == SQLITE_NULL; }

std::string Statement::Text(int col) const {
  const unsigned char* t = sqlite3_column_text(stmt_, col);
  const int n = sqlite3_column_bytes(stmt_, col);
  return t == nullptr ? std::string() : std::string(reinterpret_cast<const char*>(t), n);
}

void Exec(sqlite3* db, const std::string& path, const char* sql) {
  char* err = nullptr;
  const int rc = sqlite3_exec(db, sql, nullptr, nullptr, &err);
  if (rc != SQLITE_OK) {
    sqlite3_free(err);
    ThrowSqlite(db, rc, path, "");
  }
}

std::int64_t QueryInt(sqlite3* db, const std::string& path, const char* sql) {
  Statement s(db, path, sql);
  if (!s.Step()) throw RuntimeError(path + ": no result for '" + std::string(sql) + "'");
  return s.Int(0);
}

Transaction::Transaction(sqlite3* db, const std::string& path, Kind kind)
    : db_(db), path_(path) {
  Exec(db_, path_, kind == kWrite ? "BEGIN IMMEDIATE" : "BEGIN DEFERRED");
  open_ = true;
}

Transaction::~Transaction() {
  // SQLite may already have rolled back by itself (SQLITE_FULL, SQLITE_IOERR,
  // SQLITE_NOMEM); ROLLBACK then fails harmlessly, so check first.
  if (open_ && sqlite3_get_autocommit(db_) == 0)
    sqlite3_exec(db_, "ROLLBACK", nullptr, nullptr, nullptr);
}

void Transaction::Commit() {
  Exec(db_, path_, "COMMIT");
  open_ = false;
}

std::string UtcNowIso() {
  const auto now = std::chrono::system_clock::now();
  const auto ms =
      std::chrono::duration_cast<std::chrono::milliseconds>(now.time_since_epoch()).count();
  const std::time_t secs = static_cast<std::time_t>(ms / 1000);
  std::tm tm{};
  gmtime_r(&secs, &tm);
  return fmt::format("{:04d}-{:02d}-{:02d}T{:02d}:{:02d}:{:02d}.{:03d}Z", tm.tm_year + 1900,
                     tm.tm_mon + 1, tm.tm_mday, tm.tm_hour, tm.tm_min, tm.tm_sec,
                     static_cast<int>(ms % 1000));
}

}  // namespace magmap::store::internal
