// The site database across processes: a writer killed with SIGKILL in the
// middle of writing a map leaves a valid file and the previous map; a reader
// works while a writer writes; a second writer meets a clear "locked" error.
// The writer is tests/store/store_writer_helper.cc, run as its own process.
#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <sqlite3.h>

#include <chrono>
#include <thread>

#include <gtest/gtest.h>

#include "magmap/navcore/errors.h"
#include "store/store_test_util.h"

extern char** environ;

namespace magmap::test {
namespace {

using store::SiteDatabase;

// A child process running the writer helper; killed with SIGKILL when the
// test leaves without killing it itself.
class Writer {
 public:
  explicit Writer(const std::vector<std::string>& args, const std::string& stdout_path = "") {
    std::vector<std::string> argv_s = {MAGMAP_TEST_STORE_WRITER};
    argv_s.insert(argv_s.end(), args.begin(), args.end());
    std::vector<char*> argv;
    for (std::string& a : argv_s) argv.push_back(a.data());
    argv.push_back(nullptr);
    posix_spawn_file_actions_t fa;
    posix_spawn_file_actions_init(&fa);
    if (!stdout_path.empty())
      posix_spawn_file_actions_addopen(&fa, 1, stdout_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC,
                                       0644);
    const int rc = posix_spawn(&pid_, argv[0], &fa, nullptr, argv.data(), environ);
    posix_spawn_file_actions_destroy(&fa);
    if (rc != 0) pid_ = -1;
  }
  ~Writer() {
    if (pid_ > 0) Kill();
  }
  bool started() const { return pid_ > 0; }
  // True while the child has not exited.
  bool Running() {
    int status = 0;
    return pid_ > 0 && waitpid(pid_, &status, WNOHANG) == 0;
  }
  // SIGKILL and reap; returns the signal that ended it (9), or -1.
  int Kill() {
    if (pid_ <= 0) return -1;
    kill(pid_, SIGKILL);
    int status = 0;
    waitpid(pid_, &status, 0);
    pid_ = -1;
    return WIFSIGNALED(status) ? WTERMSIG(status) : -1;
  }

 private:
  pid_t pid_ = -1;
};

// Waits up to `timeout_s` for a file to appear.
bool WaitForFile(const std::string& path, double timeout_s) {
  const auto until = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  while (std::chrono::steady_clock::now() < until) {
    if (FileExists(path)) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  return false;
}

std::string IntegrityCheck(const std::string& path) {
  sqlite3* db = nullptr;
  if (sqlite3_open_v2(path.c_str(), &db, SQLITE_OPEN_READWRITE, nullptr) != SQLITE_OK)
    return "cannot open";
  sqlite3_stmt* s = nullptr;
  std::string out;
  if (sqlite3_prepare_v2(db, "PRAGMA integrity_check", -1, &s, nullptr) == SQLITE_OK)
    while (sqlite3_step(s) == SQLITE_ROW)
      out += reinterpret_cast<const char*>(sqlite3_column_text(s, 0));
  sqlite3_finalize(s);
  sqlite3_close(db);
  return out;
}

// The map of a version, checked against what its seed says it must hold.
void ExpectMapMatchesSeed(const SiteDatabase& db, std::int64_t version, int seed, int nx, int ny,
                          int layers) {
  const SiteMap m = db.LoadMap(version);
  const SiteMap expect = SeedMap(seed, TestGrid(nx, ny), layers);
  ASSERT_EQ(m.floors.size(), 1u) << "version " << version;
  ASSERT_EQ(m.floors[0].layers.size(), static_cast<std::size_t>(layers))
      << "version " << version << " is incomplete";
  for (int l = 0; l < layers; ++l)
    EXPECT_TRUE(BitEqual(m.floors[0].layers[l].values, expect.floors[0].layers[l].values))
        << "version " << version << " layer " << l;
}

// 500 x 400 nodes x 6 layers: 9.6 MB per map, well beyond SQLite's 2 MB
// page cache, so half a map has spilled into the WAL when the writer stops.
constexpr int kNx = 500, kNy = 400, kLayers = 6;

class StoreProcessTest : public ::testing::Test {
 protected:
  void SetUp() override {
    path_ = dir_.File("site.db");
    SiteDatabase db = CreateTestDb(path_);
    store::MapWrite w;
    w.map = SeedMap(1, TestGrid(kNx, kNy), kLayers);
    w.label = "seed 1";
    ASSERT_EQ(db.WriteMap(w), 1);
  }
  ScratchDir dir_;
  std::string path_;
};

TEST_F(StoreProcessTest, WriterKilledMidTransactionLeavesThePreviousMap) {
  const std::string marker = dir_.File("halfway");
  Writer writer({"pause", path_, marker, std::to_string(kNx), std::to_string(kNy),
                 std::to_string(kLayers), "2"});
  ASSERT_TRUE(writer.started());
  ASSERT_TRUE(WaitForFile(marker, 60.0)) << "the writer never got halfway";
  // Half the new map is in the WAL, uncommitted.
  EXPECT_GT(ReadFileBytes(path_ + "-wal").size(), 2u << 20);
  EXPECT_EQ(writer.Kill(), SIGKILL);

  EXPECT_EQ(IntegrityCheck(path_), "ok");
  SiteDatabase db = SiteDatabase::Open(path_);
  EXPECT_TRUE(db.Check().empty());
  ASSERT_EQ(db.ListMaps().size(), 1u);
  EXPECT_EQ(*db.LatestMapVersion(), 1);
  ExpectMapMatchesSeed(db, 1, 1, kNx, kNy, kLayers);
  // The database takes the next write as usual.
  store::MapWrite w;
  w.map = SeedMap(3, TestGrid(kNx, kNy), kLayers);
  const std::int64_t v = db.WriteMap(w);
  EXPECT_EQ(v, 2);
  ExpectMapMatchesSeed(db, v, 3, kNx, kNy, kLayers);
}

TEST_F(StoreProcessTest, ReaderWorksAndSecondWriterIsToldItIsLockedWhileAWriterWrites) {
  const std::string marker = dir_.File("halfway");
  Writer writer({"pause", path_, marker, std::to_string(kNx), std::to_string(kNy),
                 std::to_string(kLayers), "2"});
  ASSERT_TRUE(writer.started());
  ASSERT_TRUE(WaitForFile(marker, 60.0));

  store::OpenOptions quick;
  quick.busy_timeout_ms = 200;
  SiteDatabase db = SiteDatabase::Open(path_, quick);
  // Reading while the other process holds the write lock mid-map.
  ASSERT_EQ(db.ListMaps().size(), 1u);
  ExpectMapMatchesSeed(db, 1, 1, kNx, kNy, kLayers);
  // A second writer waits its busy timeout, then gets a clear error.
  const auto t0 = std::chrono::steady_clock::now();
  try {
    db.AddDevice({"phone", "", "{}"});
    FAIL() << "wrote while another process held the write lock";
  } catch (const RuntimeError& e) {
    EXPECT_NE(std::string(e.what()).find("locked"), std::string::npos) << e.what();
  }
  const double waited_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_GE(waited_s, 0.15);  // the 200 ms busy timeout, less timer slack
  EXPECT_TRUE(writer.Running());
  writer.Kill();
  // Now the lock is gone.
  EXPECT_GT(db.AddDevice({"phone", "", "{}"}), 0);
  EXPECT_TRUE(db.ListDevices().size() == 1u);
}

TEST_F(StoreProcessTest, ReadsDuringAWritingLoopSeeOnlyCompleteMapsAndSurviveAKill) {
  // Smaller maps so the writer commits many versions during the test.
  constexpr int nx = 200, ny = 150, layers = 5;
  const std::string out = dir_.File("writer.out");
  Writer writer({"loop", path_, std::to_string(nx), std::to_string(ny), std::to_string(layers),
                 "100"},
                out);
  ASSERT_TRUE(writer.started());
  SiteDatabase db = SiteDatabase::Open(path_);
  int reads = 0;
  std::int64_t last_seen = 1;
  const auto until = std::chrono::steady_clock::now() + std::chrono::milliseconds(1500);
  while (std::chrono::steady_clock::now() < until) {
    const std::int64_t v = *db.LatestMapVersion();
    if (v == 1) continue;
    // The latest version is complete and exactly its seed's content.
    const store::MapRecord r = db.GetMap(v);
    const int seed = std::stoi(r.label.substr(5));
    ExpectMapMatchesSeed(db, v, seed, nx, ny, layers);
    last_seen = std::max(last_seen, v);
    ++reads;
  }
  EXPECT_TRUE(writer.Running());
  EXPECT_EQ(writer.Kill(), SIGKILL);
  EXPECT_GT(reads, 3) << "the reader saw too few new versions";

  EXPECT_EQ(IntegrityCheck(path_), "ok");
  SiteDatabase after = SiteDatabase::Open(path_);
  EXPECT_TRUE(after.Check().empty());
  const std::vector<store::MapRecord> maps = after.ListMaps();
  ASSERT_GE(maps.size(), 2u);
  EXPECT_GE(maps.back().version, last_seen);
  ExpectMapMatchesSeed(after, 1, 1, kNx, kNy, kLayers);
  for (const store::MapRecord& r : maps) {
    if (r.version == 1) continue;
    ExpectMapMatchesSeed(after, r.version, std::stoi(r.label.substr(5)), nx, ny, layers);
  }
  // Every version the writer reported committed is there.
  const std::string reported = ReadFileBytes(out);
  std::int64_t last_reported = 0;
  for (std::size_t p = 0; p < reported.size();) {
    const std::size_t nl = reported.find('\n', p);
    if (nl == std::string::npos) break;
    last_reported = std::stoll(reported.substr(p, nl - p));
    p = nl + 1;
  }
  EXPECT_GE(maps.back().version, last_reported);
}

}  // namespace
}  // namespace magmap::test
