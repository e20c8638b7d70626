// Thin RAII over the SQLite C API for the site database: a connection, a
// prepared statement, a transaction, and the one place where SQLite result
// codes become magmap errors.
//
// Error mapping (SQLite primary result codes, https://sqlite.org/rescode.html):
//   SQLITE_NOTADB, SQLITE_CORRUPT, SQLITE_CONSTRAINT, SQLITE_MISMATCH,
//   SQLITE_TOOBIG                -> InputError (the file or the request is bad)
//   SQLITE_BUSY, SQLITE_LOCKED   -> RuntimeError "locked by another connection"
//   SQLITE_FULL                  -> RuntimeError "disk full / size limit"
//   everything else (IOERR, READONLY, NOMEM, CANTOPEN, ...) -> RuntimeError
// Every message starts with the database path.
#pragma once

#include <sqlite3.h>

#include <cstdint>
#include <string>

namespace magmap::store::internal {

// Throws the magmap error for result code `rc` (not SQLITE_OK/ROW/DONE).
[[noreturn]] void ThrowSqlite(sqlite3* db, int rc, const std::string& path,
                              const std::string& context);

// A prepared statement; steps, binds and reads columns with errors mapped.
class Statement {
 public:
  Statement(sqlite3* db, const std::string& path, const char* sql);
  ~Statement();
  Statement(const Statement&) = delete;
  Statement& operator=(const Statement&) = delete;

  // Binds by 1-based index. Text and blobs are copied unless noted.
  Statement& Bind(int i, std::int64_t v);
  Statement& Bind(int i, int v) { return Bind(i, static_cast<std::int64_t>(v)); }
  // NaN binds NULL (SQLite stores NaN as NULL anyway; explicit is clearer).
  Statement& Bind(int i, double v);
  Statement& Bind(int i, const std::string& v);
  Statement& BindNull(int i);
  // The bytes must stay alive until the statement is stepped or reset.
  Statement& BindStaticBlob(int i, const void* data, std::size_t bytes);

  // Steps once: true when a row is available, false when done.
  bool Step();
  // Steps a statement that returns no row.
  void Run();
  void Reset();

  std::int64_t Int(int col) const;
  double Real(int col) const;  // NULL reads as NaN
  bool IsNull(int col) const;
  std::string Text(int col) const;

  sqlite3_stmt* get() { return stmt_; }

 private:
  sqlite3* db_;
  std::string path_;
  sqlite3_stmt* stmt_ = nullptr;
  std::string sql_;
};

// Runs SQL that returns no rows (may hold several statements).
void Exec(sqlite3* db, const std::string& path, const char* sql);
// Runs a single-value query ("PRAGMA user_version") and returns its integer.
std::int64_t QueryInt(sqlite3* db, const std::string& path, const char* sql);

// A transaction: BEGIN IMMEDIATE for writers (the write lock is taken at the
// start, so a busy database fails here, before any work) or BEGIN DEFERRED
// for readers (one consistent snapshot across several SELECTs). The
// destructor rolls back unless Commit() was called.
class Transaction {
 public:
  enum Kind { kRead, kWrite };
  Transaction(sqlite3* db, const std::string& path, Kind kind);
  ~Transaction();
  Transaction(const Transaction&) = delete;
  Transaction& operator=(const Transaction&) = delete;
  void Commit();

 private:
  sqlite3* db_;
  std::string path_;
  bool open_ = false;
};

// The current UTC time as ISO 8601 with milliseconds: 2026-03-01T12:34:56.789Z.
std::string UtcNowIso();

}  // namespace magmap::store::internal
