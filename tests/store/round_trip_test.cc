// Round trips through the site database, bit for bit: the site, floors and
// grids, devices, surveys (every SensorLog stream as a blob) and maps with
// their layers; version numbering, immutability and deletion.
#include <sqlite3.h>

#include <cmath>
#include <cstring>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "magmap/navcore/errors.h"
#include "store/store_test_util.h"

namespace magmap::test {
namespace {

using store::MapWrite;
using store::SiteDatabase;

template <typename T>
bool SameBits(const T& a, const T& b) {
  return std::memcmp(&a, &b, sizeof(T)) == 0;
}

bool SameVec3(const std::vector<Vec3Sample>& a, const std::vector<Vec3Sample>& b) {
  if (a.size() != b.size()) return false;
  for (std::size_t i = 0; i < a.size(); ++i)
    if (!SameBits(a[i].t_s, b[i].t_s) || !SameBits(a[i].v.x(), b[i].v.x()) ||
        !SameBits(a[i].v.y(), b[i].v.y()) || !SameBits(a[i].v.z(), b[i].v.z()))
      return false;
  return true;
}

TEST(StoreRoundTripTest, SiteFloorsAndGrids) {
  ScratchDir dir;
  const std::string path = dir.File("site.db");
  CreateTestDb(path);
  SiteDatabase db = SiteDatabase::Open(path);
  const store::SiteInfo s = db.GetSite();
  EXPECT_EQ(s.name, TestSite().name);
  EXPECT_EQ(s.origin.lat_deg, 46.5191);
  EXPECT_EQ(s.origin.lon_deg, 6.5668);
  EXPECT_EQ(s.origin.height_m, 400.0);
  EXPECT_EQ(FormatIsoDate(s.date), "2026-03-01");
  EXPECT_EQ(s.notes, "test site");
  EXPECT_EQ(s.created_utc.size(), std::string("2026-03-01T12:34:56.789Z").size());

  const std::vector<store::FloorInfo> floors = db.ListFloors();
  ASSERT_EQ(floors.size(), 2u);
  EXPECT_EQ(floors[1].index, 1);
  EXPECT_EQ(floors[1].name, "first");
  EXPECT_EQ(floors[1].height_m, 3.5);
  EXPECT_EQ(floors[0].extent.east1_m, 20.0);
  EXPECT_EQ(floors[0].grid, GridSpec::FromExtent(-20, -10, 20, 15, 0.5));
  EXPECT_EQ(floors[0].grid.nx, 81);
  EXPECT_EQ(floors[0].grid.ny, 51);

  store::FloorSpec basement = TestFloors()[0];
  basement.index = -1;
  basement.name = "";
  basement.height_m = -3.0;
  basement.spacing_m = 1.0;
  db.AddFloor(basement);
  EXPECT_EQ(db.GetFloor(-1).name, "floor -1");
  EXPECT_EQ(db.GetFloor(-1).grid.nx, 41);
  EXPECT_THROW(db.AddFloor(basement), InputError);
  EXPECT_THROW(db.GetFloor(5), InputError);
}

TEST(StoreRoundTripTest, CreateValidatesAndRefusesToOverwrite) {
  ScratchDir dir;
  const std::string path = dir.File("site.db");
  store::SiteInfo bad = TestSite();
  bad.origin.lat_deg = 91.0;
  EXPECT_THROW(SiteDatabase::Create(path, bad, TestFloors()), InputError);
  EXPECT_FALSE(FileExists(path)) << "a failed create left a file";
  std::vector<store::FloorSpec> floors = TestFloors();
  floors[1].index = 0;
  EXPECT_THROW(SiteDatabase::Create(path, TestSite(), floors), InputError);
  floors = TestFloors();
  floors[0].spacing_m = 0.0;
  EXPECT_THROW(SiteDatabase::Create(path, TestSite(), floors), InputError);
  EXPECT_THROW(SiteDatabase::Create(path, TestSite(), {}), InputError);
  EXPECT_FALSE(FileExists(path));

  CreateTestDb(path);
  const std::string before = ReadFileBytes(path);
  try {
    CreateTestDb(path);
    FAIL() << "overwrote an existing database";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("already exists"), std::string::npos) << e.what();
  }
  EXPECT_EQ(ReadFileBytes(path), before);
  // Any existing file, not only a database.
  WriteFileBytes(dir.File("notes.txt"), "hello");
  EXPECT_THROW(SiteDatabase::Create(dir.File("notes.txt"), TestSite(), TestFloors()),
               InputError);
  EXPECT_EQ(ReadFileBytes(dir.File("notes.txt")), "hello");
}

TEST(StoreRoundTripTest, Devices) {
  ScratchDir dir;
  SiteDatabase db = CreateTestDb(dir.File("site.db"));
  const std::string profile =
      R"({"hard_iron_uT":[1.25,-3.5,0.0],"soft_iron":[[1,0,0],[0,1,0],[0,0,1]]})";
  const std::int64_t a = db.AddDevice({"phone A", "Pixel 7", profile});
  const std::int64_t b = db.AddDevice({"unit B", "Xsens MTi-3", "{}"});
  EXPECT_NE(a, b);
  EXPECT_THROW(db.AddDevice({"phone A", "other", "{}"}), InputError);
  EXPECT_THROW(db.AddDevice({"bad json", "", "{hard_iron"}), InputError);
  EXPECT_THROW(db.AddDevice({"", "", "{}"}), InputError);
  const std::vector<store::DeviceRecord> devices = db.ListDevices();
  ASSERT_EQ(devices.size(), 2u);
  EXPECT_EQ(devices[0].name, "phone A");
  EXPECT_EQ(devices[0].model, "Pixel 7");
  EXPECT_EQ(devices[0].profile_json, profile);
  EXPECT_EQ(db.GetDevice(b).model, "Xsens MTi-3");
  db.UpdateDeviceProfile(b, R"({"gyro_bias_radps":[0.001,0,0]})");
  EXPECT_EQ(db.GetDevice(b).profile_json, R"({"gyro_bias_radps":[0.001,0,0]})");
  EXPECT_THROW(db.UpdateDeviceProfile(b, "nope"), InputError);
  EXPECT_THROW(db.UpdateDeviceProfile(999, "{}"), InputError);
  EXPECT_THROW(db.GetDevice(999), InputError);
}

TEST(StoreRoundTripTest, SurveyKeepsEveryStreamBitForBit) {
  ScratchDir dir;
  SiteDatabase db = CreateTestDb(dir.File("site.db"));
  const std::int64_t dev = db.AddDevice({"phone A", "Pixel 7", "{}"});
  const SensorLog log = SyntheticLog(3000);
  store::SurveyImportOptions o;
  o.name = "walk 1";
  o.device_id = dev;
  o.floor_index = 1;
  o.notes = "clockwise loop";
  const std::int64_t id = db.ImportSurvey(log, o);

  const SensorLog back = db.LoadSurvey(id);
  EXPECT_EQ(back.source_path, log.source_path);
  EXPECT_EQ(back.format, log.format);
  EXPECT_EQ(back.device, log.device);
  EXPECT_EQ(back.axes, log.axes);
  EXPECT_TRUE(SameBits(back.start_unix_s, log.start_unix_s));
  EXPECT_EQ(back.mag_calibrated, log.mag_calibrated);
  EXPECT_TRUE(SameVec3(back.acc_mps2, log.acc_mps2));
  EXPECT_TRUE(SameVec3(back.gyro_radps, log.gyro_radps));
  EXPECT_TRUE(SameVec3(back.mag_uT, log.mag_uT));
  EXPECT_TRUE(SameVec3(back.mag_raw_uT, log.mag_raw_uT));
  EXPECT_TRUE(SameVec3(back.mag_bias_uT, log.mag_bias_uT));
  ASSERT_EQ(back.pressure.size(), log.pressure.size());
  for (std::size_t i = 0; i < log.pressure.size(); ++i) {
    EXPECT_TRUE(SameBits(back.pressure[i].t_s, log.pressure[i].t_s));
    EXPECT_TRUE(SameBits(back.pressure[i].pressure_hPa, log.pressure[i].pressure_hPa));
    EXPECT_TRUE(SameBits(back.pressure[i].temperature_C, log.pressure[i].temperature_C));
  }
  ASSERT_EQ(back.gnss.size(), log.gnss.size());
  for (std::size_t i = 0; i < log.gnss.size(); ++i) {
    const GnssFix &a = back.gnss[i], &b = log.gnss[i];
    EXPECT_TRUE(SameBits(a.t_s, b.t_s) && SameBits(a.lat_deg, b.lat_deg) &&
                SameBits(a.lon_deg, b.lon_deg) && SameBits(a.height_m, b.height_m) &&
                SameBits(a.h_accuracy_m, b.h_accuracy_m) && SameBits(a.speed_mps, b.speed_mps) &&
                SameBits(a.course_deg, b.course_deg) && SameBits(a.hdop, b.hdop))
        << i;
    EXPECT_EQ(a.satellites, b.satellites);
  }
  ASSERT_EQ(back.reference.size(), log.reference.size());
  for (std::size_t i = 0; i < log.reference.size(); ++i) {
    const ReferencePoint &a = back.reference[i], &b = log.reference[i];
    EXPECT_TRUE(SameBits(a.t_s, b.t_s) && SameBits(a.lat_deg, b.lat_deg) &&
                SameBits(a.lon_deg, b.lon_deg) && SameBits(a.east_m, b.east_m) &&
                SameBits(a.north_m, b.north_m) && SameBits(a.up_m, b.up_m))
        << i;
    EXPECT_EQ(a.has_latlon, b.has_latlon);
    EXPECT_EQ(a.has_local, b.has_local);
    EXPECT_EQ(a.has_floor, b.has_floor);
    EXPECT_EQ(a.floor, b.floor);
    EXPECT_EQ(a.label, b.label);
  }
  ASSERT_EQ(back.orientation.size(), log.orientation.size());
  for (std::size_t i = 0; i < log.orientation.size(); ++i)
    EXPECT_EQ(back.orientation[i].q_wxyz, log.orientation[i].q_wxyz);
  EXPECT_EQ(back.skipped_tags, log.skipped_tags);
  ASSERT_EQ(back.problems.size(), 1u);
  EXPECT_EQ(back.problems[0].line, 17u);
  EXPECT_EQ(back.problems[0].kind, "non_monotonic");
  EXPECT_EQ(back.problems[0].count, 2u);

  const store::SurveyRecord r = db.GetSurvey(id);
  EXPECT_EQ(r.name, "walk 1");
  EXPECT_EQ(r.device_id, dev);
  EXPECT_EQ(r.floor_index, 1);
  EXPECT_EQ(r.notes, "clockwise loop");
  EXPECT_EQ(r.stream_rows.at("acc_mps2"), 3000);
  EXPECT_EQ(r.stream_rows.at("gnss"), 7);
  EXPECT_EQ(r.stream_rows.count("reference_label"), 0u);
  EXPECT_DOUBLE_EQ(r.duration_s, log.Duration_s());
  // Compact: the blobs are the samples' binary size (32 bytes per 3-axis
  // sample), no per-row overhead; the small streams add a few kB.
  const std::int64_t vec3_bytes = 3 * 3000 * 32 + 2 * 300 * 32;
  EXPECT_GE(r.stored_bytes, vec3_bytes);
  EXPECT_LT(r.stored_bytes, vec3_bytes + 20000);
}

TEST(StoreRoundTripTest, EmptyLogAndDefaultName) {
  ScratchDir dir;
  SiteDatabase db = CreateTestDb(dir.File("site.db"));
  SensorLog empty;
  empty.source_path = "/x/y/empty.csv";
  const std::int64_t id = db.ImportSurvey(empty);
  const SensorLog back = db.LoadSurvey(id);
  EXPECT_TRUE(back.Empty());
  EXPECT_TRUE(std::isnan(back.start_unix_s));
  EXPECT_EQ(db.GetSurvey(id).name, "empty.csv");
  EXPECT_THROW(db.LoadSurvey(id + 1), InputError);
  db.DeleteSurvey(id);
  EXPECT_TRUE(db.ListSurveys().empty());
  EXPECT_THROW(db.DeleteSurvey(id), InputError);
}

TEST(StoreRoundTripTest, MapLayersBitForBitWithRecordAndLinks) {
  ScratchDir dir;
  SiteDatabase db = CreateTestDb(dir.File("site.db"));
  const std::int64_t s1 = db.ImportSurvey(SyntheticLog(100));
  const std::int64_t s2 = db.ImportSurvey(SyntheticLog(50, 9));
  const GridSpec grid = db.GetFloor(0).grid;
  MapWrite w;
  w.map = SeedMap(7, grid, 9);
  FloorMap upper;
  upper.floor_index = 1;
  upper.height_m = 3.5;
  upper.grid = GridSpec::FromExtent(-5, -5, 5, 5, 1.0);
  MapLayer& f4 = upper.SetLayer(layer::kCoverage, "m");
  f4.precision = LayerPrecision::kFloat32;
  for (std::size_t k = 0; k < f4.values.size(); ++k) f4.values[k] = 0.1 * k;
  w.map.floors.push_back(upper);
  w.label = "first solve";
  w.solver_settings_json = R"({"smoothness":0.5,"robust_loss":"huber"})";
  w.statistics_json = R"({"rms_uT":0.41,"iterations":12})";
  w.survey_ids = {s2, s1};
  std::vector<std::pair<std::int64_t, std::int64_t>> progress;
  const std::int64_t v =
      db.WriteMap(w, [&](std::int64_t d, std::int64_t t) { progress.emplace_back(d, t); });
  EXPECT_EQ(v, 1);
  ASSERT_GE(progress.size(), 2u);
  EXPECT_EQ(progress.back().first, progress.back().second);

  const store::MapRecord r = db.GetMap(v);
  EXPECT_EQ(r.label, "first solve");
  EXPECT_EQ(nlohmann::json::parse(r.solver_settings_json)["robust_loss"], "huber");
  EXPECT_EQ(nlohmann::json::parse(r.statistics_json)["iterations"], 12);
  EXPECT_EQ(r.survey_ids, (std::vector<std::int64_t>{s1, s2}));
  ASSERT_EQ(r.floors.size(), 2u);
  ASSERT_EQ(r.layers.size(), 10u);
  EXPECT_EQ(r.layers[0].dtype, "f8le");
  EXPECT_EQ(r.layers[0].bytes, static_cast<std::int64_t>(grid.NodeCount() * 8));
  EXPECT_EQ(r.layers.back().dtype, "f4le");
  EXPECT_EQ(r.layers.back().unit, "m");

  const SiteMap m = db.LoadMap(v);
  EXPECT_EQ(m.origin.lat_deg, TestSite().origin.lat_deg);
  ASSERT_EQ(m.floors.size(), 2u);
  EXPECT_EQ(m.floors[0].grid, grid);
  ASSERT_EQ(m.floors[0].layers.size(), 9u);
  for (std::size_t l = 0; l < 9; ++l) {
    EXPECT_EQ(m.floors[0].layers[l].name, w.map.floors[0].layers[l].name);
    EXPECT_EQ(m.floors[0].layers[l].unit, w.map.floors[0].layers[l].unit);
    EXPECT_TRUE(BitEqual(m.floors[0].layers[l].values, w.map.floors[0].layers[l].values)) << l;
  }
  const MapLayer* cov = m.floors[1].FindLayer(layer::kCoverage);
  ASSERT_NE(cov, nullptr);
  EXPECT_EQ(cov->precision, LayerPrecision::kFloat32);
  for (std::size_t k = 0; k < cov->values.size(); ++k)
    EXPECT_EQ(cov->values[k], static_cast<double>(static_cast<float>(0.1 * k)));
  EXPECT_EQ(m.floors[1].height_m, 3.5);

  // Partial loads.
  store::MapLoadOptions only;
  only.floor_index = 1;
  EXPECT_EQ(db.LoadMap(v, only).floors.size(), 1u);
  only.floor_index = 0;
  only.layers = {layer::kFieldNorth};
  const SiteMap part = db.LoadMap(v, only);
  ASSERT_EQ(part.floors[0].layers.size(), 1u);
  EXPECT_TRUE(BitEqual(part.floors[0].layers[0].values, w.map.floors[0].layers[1].values));
  only.floor_index = 9;
  EXPECT_THROW(db.LoadMap(v, only), InputError);
  EXPECT_THROW(db.LoadMap(v + 1), InputError);
  EXPECT_TRUE(db.Check().empty());
}

TEST(StoreRoundTripTest, InvalidMapsAreRefusedAndWriteNothing) {
  ScratchDir dir;
  SiteDatabase db = CreateTestDb(dir.File("site.db"));
  const GridSpec grid = TestGrid(10, 8);
  MapWrite w;
  w.map = SeedMap(1, grid, 2);
  w.map.floors[0].layers[1].values.pop_back();
  EXPECT_THROW(db.WriteMap(w), InputError);
  w.map = SeedMap(1, grid, 2);
  w.map.floors[0].floor_index = 5;
  EXPECT_THROW(db.WriteMap(w), InputError);
  w.map = SeedMap(1, grid, 2);
  w.statistics_json = "{rms:";
  EXPECT_THROW(db.WriteMap(w), InputError);
  w.statistics_json = "{}";
  w.map.floors.clear();
  EXPECT_THROW(db.WriteMap(w), InputError);
  EXPECT_TRUE(db.ListMaps().empty());
}

TEST(StoreRoundTripTest, AFailedSolveLeavesThePreviousMapAndNoVersion) {
  ScratchDir dir;
  SiteDatabase db = CreateTestDb(dir.File("site.db"));
  const GridSpec grid = TestGrid(200, 100);
  MapWrite first;
  first.map = SeedMap(1, grid);
  ASSERT_EQ(db.WriteMap(first), 1);
  MapWrite second;
  second.map = SeedMap(2, grid);
  // The solve gives up halfway through writing its layers.
  EXPECT_THROW(db.WriteMap(second,
                           [](std::int64_t done, std::int64_t total) {
                             if (done * 2 >= total) throw RuntimeError("solver diverged");
                           }),
               RuntimeError);
  ASSERT_EQ(db.ListMaps().size(), 1u);
  EXPECT_EQ(*db.LatestMapVersion(), 1);
  const SiteMap m = db.LoadMap(1);
  EXPECT_TRUE(BitEqual(m.floors[0].layers[0].values, first.map.floors[0].layers[0].values));
  EXPECT_TRUE(db.Check().empty());
  // The connection is usable afterwards.
  EXPECT_EQ(db.WriteMap(second), 2);
}

TEST(StoreRoundTripTest, VersionsAreNeverReusedAndDeleteRemovesAll) {
  ScratchDir dir;
  const std::string path = dir.File("site.db");
  SiteDatabase db = CreateTestDb(path);
  const std::int64_t survey = db.ImportSurvey(SyntheticLog(10));
  const GridSpec grid = TestGrid(20, 10);
  MapWrite w;
  w.survey_ids = {survey};
  for (int seed = 1; seed <= 3; ++seed) {
    w.map = SeedMap(seed, grid, 3);
    EXPECT_EQ(db.WriteMap(w), seed);
  }
  db.DeleteMap(3);
  db.DeleteMap(2);
  EXPECT_THROW(db.DeleteMap(2), InputError);
  w.map = SeedMap(4, grid, 3);
  EXPECT_EQ(db.WriteMap(w), 4) << "a deleted version number was reused";
  const std::vector<store::MapRecord> maps = db.ListMaps();
  ASSERT_EQ(maps.size(), 2u);
  EXPECT_EQ(maps[0].version, 1);
  EXPECT_EQ(maps[1].version, 4);
  // Surviving versions unchanged.
  EXPECT_TRUE(BitEqual(db.LoadMap(1).floors[0].layers[2].values,
                       SeedMap(1, grid, 3).floors[0].layers[2].values));
  // Nothing of the deleted versions is left in any table.
  sqlite3* raw = nullptr;
  ASSERT_EQ(sqlite3_open(path.c_str(), &raw), SQLITE_OK);
  for (const char* sql : {"SELECT count(*) FROM map_layers WHERE map_version IN (2, 3)",
                          "SELECT count(*) FROM map_floors WHERE map_version IN (2, 3)",
                          "SELECT count(*) FROM map_surveys WHERE map_version IN (2, 3)"}) {
    sqlite3_stmt* s = nullptr;
    ASSERT_EQ(sqlite3_prepare_v2(raw, sql, -1, &s, nullptr), SQLITE_OK);
    ASSERT_EQ(sqlite3_step(s), SQLITE_ROW);
    EXPECT_EQ(sqlite3_column_int(s, 0), 0) << sql;
    sqlite3_finalize(s);
  }
  sqlite3_close(raw);
  // A survey used by a map cannot go.
  EXPECT_THROW(db.DeleteSurvey(survey), InputError);
}

TEST(StoreRoundTripTest, MapRowsCannotBeUpdatedEvenWithRawSql) {
  ScratchDir dir;
  const std::string path = dir.File("site.db");
  {
    SiteDatabase db = CreateTestDb(path);
    MapWrite w;
    w.map = SeedMap(1, TestGrid(10, 10), 2);
    db.WriteMap(w);
    db.ImportSurvey(SyntheticLog(10));
  }
  sqlite3* raw = nullptr;
  ASSERT_EQ(sqlite3_open(path.c_str(), &raw), SQLITE_OK);
  for (const char* sql : {"UPDATE maps SET label = 'x'", "UPDATE map_layers SET data = x'00'",
                          "UPDATE map_floors SET spacing_m = 2", "UPDATE survey_streams SET rows = 0"}) {
    EXPECT_EQ(sqlite3_exec(raw, sql, nullptr, nullptr, nullptr), SQLITE_CONSTRAINT) << sql;
    EXPECT_NE(std::string(sqlite3_errmsg(raw)).find("immutable"), std::string::npos) << sql;
  }
  sqlite3_close(raw);
  SiteDatabase db = SiteDatabase::Open(path);
  EXPECT_EQ(db.GetMap(1).label, "");
  EXPECT_TRUE(db.Check().empty());
}

}  // namespace
}  // namespace magmap::test
