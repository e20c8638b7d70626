// Files the site database must refuse with a clear error and leave as they
// were: a text file, another program's SQLite database, an empty file, a
// missing one, a directory, a newer schema, a corrupt file (damaged header,
// damaged schema page, a flipped bit inside a layer, a truncated file), a
// database locked by another writer, and a full disk.
#include <sqlite3.h>

#include <chrono>

#include <gtest/gtest.h>

#include "magmap/navcore/errors.h"
#include "store/store_test_util.h"

namespace magmap::test {
namespace {

using store::OpenOptions;
using store::SiteDatabase;

// Expects Open to throw an InputError whose text contains `expect`.
void ExpectOpenInputError(const std::string& path, const std::string& expect) {
  try {
    SiteDatabase::Open(path);
    ADD_FAILURE() << "opened " << path;
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find(expect), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
  } catch (const std::exception& e) {
    ADD_FAILURE() << "wrong error type: " << e.what();
  }
}

void RawExec(const std::string& path, const std::string& sql) {
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open(path.c_str(), &db), SQLITE_OK);
  ASSERT_EQ(sqlite3_exec(db, sql.c_str(), nullptr, nullptr, nullptr), SQLITE_OK)
      << sqlite3_errmsg(db);
  sqlite3_close(db);
}

TEST(StoreBadFileTest, TextFileIsNotADatabaseAndStaysUntouched) {
  ScratchDir dir;
  const std::string path = dir.File("notes.db");
  const std::string text = "floor,east_m,north_m\n0,1.0,2.0\n" + std::string(5000, 'x');
  WriteFileBytes(path, text);
  ExpectOpenInputError(path, "not a SQLite database");
  EXPECT_EQ(ReadFileBytes(path), text);
}

TEST(StoreBadFileTest, AnotherSqliteDatabaseIsNotOurs) {
  ScratchDir dir;
  const std::string path = dir.File("other.db");
  RawExec(path, "CREATE TABLE contacts(name TEXT); INSERT INTO contacts VALUES ('Ada');");
  const std::string before = ReadFileBytes(path);
  ExpectOpenInputError(path, "not a magmap site database");
  EXPECT_EQ(ReadFileBytes(path), before);
  EXPECT_FALSE(FileExists(path + "-wal"));
}

TEST(StoreBadFileTest, EmptyMissingAndDirectory) {
  ScratchDir dir;
  WriteFileBytes(dir.File("empty.db"), "");
  ExpectOpenInputError(dir.File("empty.db"), "not a magmap site database");
  EXPECT_EQ(ReadFileBytes(dir.File("empty.db")), "");
  ExpectOpenInputError(dir.File("missing.db"), "no such site database");
  EXPECT_FALSE(FileExists(dir.File("missing.db")));
  ExpectOpenInputError(dir.path(), "not a regular file");
}

TEST(StoreBadFileTest, NewerSchemaIsRefusedWithoutWriting) {
  ScratchDir dir;
  const std::string path = dir.File("future.db");
  CreateTestDb(path);
  RawExec(path, "PRAGMA user_version = 9");
  const std::string before = ReadFileBytes(path);
  ExpectOpenInputError(path, "schema version 9, newer than this magmap");
  EXPECT_EQ(ReadFileBytes(path), before);
}

TEST(StoreBadFileTest, DamagedHeaderOrSchemaPageIsAnInputError) {
  ScratchDir dir;
  const std::string path = dir.File("site.db");
  CreateTestDb(path);
  const std::string good = ReadFileBytes(path);
  ASSERT_GT(good.size(), 65536u);

  // The 16-byte magic string.
  std::string bad = good;
  for (int k = 0; k < 16; ++k) bad[k] = 'Z';
  WriteFileBytes(path, bad);
  ExpectOpenInputError(path, "not a SQLite database");
  EXPECT_EQ(ReadFileBytes(path), bad);

  // Page 1 after the 100-byte header holds the schema (sqlite_master).
  bad = good;
  for (std::size_t k = 100; k < 4096; ++k) bad[k] = static_cast<char>(0xA5);
  WriteFileBytes(path, bad);
  try {
    SiteDatabase::Open(path);
    ADD_FAILURE() << "opened a file with a destroyed schema page";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("corrupt"), std::string::npos) << e.what();
  }
  EXPECT_EQ(ReadFileBytes(path), bad);
}

// Finds the first byte of a value's bit pattern in a file image.
std::size_t FindDouble(const std::string& bytes, double v) {
  const std::string pattern(reinterpret_cast<const char*>(&v), sizeof v);
  return bytes.find(pattern);
}

TEST(StoreBadFileTest, AFlippedBitInsideALayerIsCaughtByItsChecksum) {
  ScratchDir dir;
  const std::string path = dir.File("site.db");
  const GridSpec grid = TestGrid(100, 50);
  {
    SiteDatabase db = CreateTestDb(path);
    store::MapWrite w;
    w.map = SeedMap(5, grid, 3);
    db.WriteMap(w);
  }
  std::string bytes = ReadFileBytes(path);
  // Node 1234 of layer 2: a value that is unique to that place.
  const std::size_t at = FindDouble(bytes, SeedValue(5, 2, 1234));
  ASSERT_NE(at, std::string::npos);
  bytes[at + 3] = static_cast<char>(bytes[at + 3] ^ 0x10);
  WriteFileBytes(path, bytes);

  SiteDatabase db = SiteDatabase::Open(path);  // the b-trees are fine
  try {
    db.LoadMap(1);
    ADD_FAILURE() << "loaded a damaged layer without noticing";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("checksum mismatch in map 1 floor 0 layer F_U_uT"),
              std::string::npos)
        << e.what();
  }
  // The other layers still load one by one.
  store::MapLoadOptions o;
  o.layers = {layer::kFieldEast};
  EXPECT_TRUE(BitEqual(db.LoadMap(1, o).floors[0].layers[0].values,
                       SeedMap(5, grid, 3).floors[0].layers[0].values));
  const std::vector<std::string> problems = db.Check();
  ASSERT_EQ(problems.size(), 1u);
  EXPECT_NE(problems[0].find("F_U_uT"), std::string::npos) << problems[0];
}

TEST(StoreBadFileTest, TruncatedFileIsCorruptNotACrash) {
  ScratchDir dir;
  const std::string path = dir.File("site.db");
  {
    SiteDatabase db = CreateTestDb(path);
    store::MapWrite w;
    w.map = SeedMap(5, TestGrid(300, 200), 4);
    db.WriteMap(w);
  }
  const std::string bytes = ReadFileBytes(path);
  WriteFileBytes(path, bytes.substr(0, bytes.size() / 2));
  // Either the open or the load notices; both as InputError "corrupt".
  try {
    SiteDatabase db = SiteDatabase::Open(path);
    EXPECT_FALSE(db.Check().empty());
    db.LoadMap(1);
    ADD_FAILURE() << "loaded a map from a truncated file";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("corrupt"), std::string::npos) << e.what();
  }
}

TEST(StoreBadFileTest, LockedDatabaseIsARuntimeErrorAfterTheBusyTimeout) {
  ScratchDir dir;
  const std::string path = dir.File("site.db");
  CreateTestDb(path);
  // Another connection holds the write lock.
  sqlite3* other = nullptr;
  ASSERT_EQ(sqlite3_open(path.c_str(), &other), SQLITE_OK);
  ASSERT_EQ(sqlite3_exec(other, "BEGIN IMMEDIATE; INSERT INTO devices(name, created_utc) "
                                "VALUES ('other', 'now');",
                         nullptr, nullptr, nullptr),
            SQLITE_OK);
  OpenOptions quick;
  quick.busy_timeout_ms = 100;
  SiteDatabase db = SiteDatabase::Open(path, quick);
  EXPECT_EQ(db.GetSite().name, TestSite().name);  // reading is fine
  try {
    db.AddDevice({"mine", "", "{}"});
    FAIL() << "wrote while locked";
  } catch (const RuntimeError& e) {
    EXPECT_NE(std::string(e.what()).find("locked by another connection"), std::string::npos)
        << e.what();
  }
  EXPECT_TRUE(db.ListDevices().empty());
  sqlite3_exec(other, "ROLLBACK", nullptr, nullptr, nullptr);
  sqlite3_close(other);
  EXPECT_GT(db.AddDevice({"mine", "", "{}"}), 0);
}

TEST(StoreBadFileTest, FullDiskIsARuntimeErrorAndKeepsThePreviousMap) {
  ScratchDir dir;
  const std::string path = dir.File("site.db");
  const GridSpec grid = TestGrid(200, 100);
  {
    SiteDatabase db = CreateTestDb(path);
    store::MapWrite w;
    w.map = SeedMap(1, grid, 4);
    ASSERT_EQ(db.WriteMap(w), 1);
  }
  sqlite3* raw = nullptr;
  ASSERT_EQ(sqlite3_open(path.c_str(), &raw), SQLITE_OK);
  sqlite3_stmt* s = nullptr;
  ASSERT_EQ(sqlite3_prepare_v2(raw, "PRAGMA page_count", -1, &s, nullptr), SQLITE_OK);
  ASSERT_EQ(sqlite3_step(s), SQLITE_ROW);
  const std::int64_t pages = sqlite3_column_int64(s, 0);
  sqlite3_finalize(s);
  sqlite3_close(raw);

  // Room for two more 64 KiB pages; the next map needs ~10.
  OpenOptions capped;
  capped.max_page_count = pages + 2;
  {
    SiteDatabase db = SiteDatabase::Open(path, capped);
    store::MapWrite w;
    w.map = SeedMap(2, grid, 4);
    try {
      db.WriteMap(w);
      FAIL() << "wrote beyond the page limit";
    } catch (const RuntimeError& e) {
      EXPECT_NE(std::string(e.what()).find("disk full"), std::string::npos) << e.what();
    }
    ASSERT_EQ(db.ListMaps().size(), 1u);
    EXPECT_TRUE(BitEqual(db.LoadMap(1).floors[0].layers[3].values,
                         SeedMap(1, grid, 4).floors[0].layers[3].values));
    // Small writes still fit.
    EXPECT_GT(db.AddDevice({"phone", "", "{}"}), 0);
    EXPECT_TRUE(db.Check().empty());
  }
  SiteDatabase db = SiteDatabase::Open(path);
  store::MapWrite w;
  w.map = SeedMap(2, grid, 4);
  EXPECT_EQ(db.WriteMap(w), 2);
}

}  // namespace
}  // namespace magmap::test
