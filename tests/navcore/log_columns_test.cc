// Tests of the column-map reader through ReadLog: every shipped map in
// maps/columns/ on its real data set in ../shared/data/real (counts, rates,
// first and last values checked against the files through an independent
// simple parse, units converted), bad maps and bad cells on crafted files,
// and a generated-input property test (random damage never crashes the
// reader and never costs an intact row its samples).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "magmap/navcore/errors.h"
#include "magmap/navcore/log_io.h"
#include "test_paths.h"

namespace magmap {
namespace {

constexpr double kG0_mps2 = 9.80665;
constexpr double kDegToRad = M_PI / 180.0;
constexpr double kValueTol = 1e-9;   // values are copied from the text, times a unit factor
constexpr double kTimeTol_s = 1e-9;  // times are differences of values read exactly

// ---- an independent reader for the expected values ---------------------------

// Every line of a numeric text file split at `delim` (0: blanks), parsed
// with strtod ("nan" gives NaN); `skip` header lines dropped.
std::vector<std::vector<double>> ReadNumbers(const std::string& path, char delim, int skip) {
  std::ifstream in(path);
  EXPECT_TRUE(in) << path;
  std::vector<std::vector<double>> rows;
  std::string line;
  for (int i = 0; i < skip && std::getline(in, line); ++i) {
  }
  while (std::getline(in, line)) {
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.find_first_not_of(" \t") == std::string::npos) continue;
    std::vector<double> row;
    if (delim == 0) {
      std::istringstream ss(line);
      std::string tok;
      while (ss >> tok) row.push_back(std::strtod(tok.c_str(), nullptr));
    } else {
      std::size_t start = 0;
      while (true) {
        const std::size_t end = line.find(delim, start);
        row.push_back(std::strtod(line.substr(start, end - start).c_str(), nullptr));
        if (end == std::string::npos) break;
        start = end + 1;
      }
    }
    rows.push_back(row);
  }
  return rows;
}

std::string Real(const std::string& rel) { return test::SharedDataPath("real/" + rel); }
std::string Map(const std::string& name) { return test::SourcePath("maps/columns/" + name + ".yaml"); }

SensorLog ReadWithMap(const std::string& data, const std::string& map, bool strict = false) {
  ReadOptions o;
  o.format = LogFormat::kColumns;
  o.column_map_path = map;
  o.strict = strict;
  return ReadLog(data, o);
}

std::string ProblemsText(const SensorLog& log) {
  std::string s;
  for (const LogProblem& p : log.problems) {
    s += p.file + ":" + std::to_string(p.line) + " " + p.field + " " + p.kind + " x" +
         std::to_string(p.count) + ": " + p.message + "\n";
  }
  return s;
}

void ExpectVec(const Eigen::Vector3d& v, double x, double y, double z, double scale,
               const std::string& what) {
  EXPECT_NEAR(v.x(), x * scale, kValueTol) << what;
  EXPECT_NEAR(v.y(), y * scale, kValueTol) << what;
  EXPECT_NEAR(v.z(), z * scale, kValueTol) << what;
}

double MedianNorm(const std::vector<Vec3Sample>& v) { return ComputeNormStats(v).median; }

double RateHz(const std::vector<Vec3Sample>& v) {
  return ComputeStreamTiming(StreamTimes(v), 5.0).rate_hz;
}

// ---- the shipped maps on the real data sets ---------------------------------

TEST(ColumnMaps, XioFusionReadsWithUnitsConverted) {
  const std::string data = Real("xio_fusion/sensor_data.csv");
  const auto rows = ReadNumbers(data, ',', 1);  // header: Time (s), gyro x3, acc x3, mag x3
  ASSERT_EQ(rows.size(), 13514u);  // README: 13514 data rows
  const SensorLog log = ReadWithMap(data, Map("xio_fusion"));
  EXPECT_TRUE(log.problems.empty()) << ProblemsText(log);
  ASSERT_EQ(log.acc_mps2.size(), rows.size());
  ASSERT_EQ(log.gyro_radps.size(), rows.size());
  const auto& r0 = rows.front();
  const auto& rn = rows.back();
  ExpectVec(log.acc_mps2.front().v, r0[4], r0[5], r0[6], kG0_mps2, "first acc (g -> m/s^2)");
  ExpectVec(log.acc_mps2.back().v, rn[4], rn[5], rn[6], kG0_mps2, "last acc");
  ExpectVec(log.gyro_radps.front().v, r0[1], r0[2], r0[3], kDegToRad, "first gyro (deg/s -> rad/s)");
  ExpectVec(log.gyro_radps.back().v, rn[1], rn[2], rn[3], kDegToRad, "last gyro");
  EXPECT_NEAR(log.acc_mps2.back().t_s, rn[0] - r0[0], kTimeTol_s);
  EXPECT_TRUE(log.mag_calibrated);

  // The magnetometer is sample-and-hold: a sample where the value changes.
  std::size_t changes = 0;
  for (std::size_t i = 0; i < rows.size(); ++i) {
    if (i == 0 || rows[i][7] != rows[i - 1][7] || rows[i][8] != rows[i - 1][8] ||
        rows[i][9] != rows[i - 1][9]) {
      ++changes;
    }
  }
  EXPECT_EQ(log.mag_uT.size(), changes);
  EXPECT_EQ(log.skipped_tags.at("mag:held"), rows.size() - changes);
  ExpectVec(log.mag_uT.front().v, r0[7], r0[8], r0[9], 1.0, "first mag");

  // Physics: gravity and the earth's field after conversion. README: acc
  // norm mean 1.005 g, mag norm 37-51 uT; rate nominally 100 Hz.
  constexpr double kGravityTol_mps2 = 0.3;  // hand-held motion around the median
  EXPECT_NEAR(MedianNorm(log.acc_mps2), kG0_mps2, kGravityTol_mps2);
  const NormStats mag = ComputeNormStats(log.mag_uT);
  EXPECT_GT(mag.min, 37.0);
  EXPECT_LT(mag.max, 52.0);
  EXPECT_NEAR(RateHz(log.acc_mps2), 100.0, 1.0);  // mean dt 10.01 ms
}

TEST(ColumnMaps, TyrexTextingWalkReadsAllSensorsAndTheQualisysTruth) {
  const std::string dir = Real("tyrex_attitude/datasets/android/Guillaume_Nexus5_Dist_Texting/");
  const SensorLog log = ReadWithMap(dir + "accelerometer.txt", Map("tyrex_attitude"));
  EXPECT_TRUE(log.problems.empty()) << ProblemsText(log);
  EXPECT_EQ(log.axes, AxisConvention::kAndroid);
  EXPECT_EQ(log.device, "LGE Nexus 5");
  EXPECT_DOUBLE_EQ(log.start_unix_s, 1464964630.0);  // record.properties StartTime

  const auto acc = ReadNumbers(dir + "accelerometer.txt", 0, 0);
  const auto gyro = ReadNumbers(dir + "gyroscope.txt", 0, 0);
  const auto mag = ReadNumbers(dir + "magnetometer-calibrated.txt", 0, 0);
  const auto raw = ReadNumbers(dir + "magnetometer.txt", 0, 0);
  const auto rot = ReadNumbers(dir + "rotation-vector.txt", 0, 0);
  ASSERT_EQ(log.acc_mps2.size(), acc.size());
  ASSERT_EQ(log.gyro_radps.size(), gyro.size());
  ASSERT_EQ(log.mag_uT.size(), mag.size());
  ASSERT_EQ(log.mag_raw_uT.size(), raw.size());
  ASSERT_EQ(log.mag_bias_uT.size(), raw.size());
  ASSERT_EQ(log.orientation.size(), rot.size());
  // time_origin zero: the phone's own times.
  EXPECT_NEAR(log.acc_mps2.front().t_s, acc.front()[0], kTimeTol_s);
  ExpectVec(log.acc_mps2.back().v, acc.back()[1], acc.back()[2], acc.back()[3], 1.0, "last acc");
  ExpectVec(log.gyro_radps.front().v, gyro[0][1], gyro[0][2], gyro[0][3], 1.0, "first gyro");
  EXPECT_TRUE(log.mag_calibrated);
  ExpectVec(log.mag_raw_uT.front().v, raw[0][1], raw[0][2], raw[0][3], 1.0, "first raw mag");
  // README: Android keeps its bias at (60.78, -60.70, 408.01) uT here.
  ExpectVec(log.mag_bias_uT.back().v, 60.783203, -60.69641, 408.00934, 1.0, "last bias");
  // Rotation vector qx qy qz qw -> w x y z, unit norm.
  const Eigen::Vector4d q0(rot[0][4], rot[0][1], rot[0][2], rot[0][3]);
  constexpr double kQuatTol = 1e-6;  // the file's quaternions are unit to ~1e-7
  EXPECT_NEAR((log.orientation.front().q_wxyz - q0.normalized()).norm(), 0.0, kQuatTol);
  // The perturbed walk: calibrated |B| swings 20.5-106 uT, mean 46.9 (README).
  const NormStats m = ComputeNormStats(log.mag_uT);
  EXPECT_NEAR(m.min, 20.5, 0.1);
  EXPECT_NEAR(m.max, 106.0, 0.1);
  EXPECT_NEAR(RateHz(log.acc_mps2), 200.0, 2.0);
  EXPECT_NEAR(RateHz(log.mag_uT), 50.0, 1.0);

  // Qualisys: 7200 frames, 135 lost ("nan"), moved onto phone time by
  // timeAlignment.txt (Qualisys = phone + (-3.34 s)).
  const auto truth = ReadNumbers(Real("tyrex_attitude/datasets/qualisys/Guillaume_Nexus5_Dist_Texting.csv"), ',', 1);
  ASSERT_EQ(truth.size(), 7200u);
  std::size_t lost = 0;
  for (const auto& r : truth) lost += std::isnan(r[1]) ? 1 : 0;
  EXPECT_EQ(lost, 135u);
  ASSERT_EQ(log.reference.size(), truth.size() - lost);
  EXPECT_EQ(log.skipped_tags.at("reference:missing"), lost);
  EXPECT_NEAR(log.reference.front().t_s, truth.front()[0] + 3.34, kTimeTol_s);
  EXPECT_TRUE(log.reference.front().has_local);
  EXPECT_NEAR(log.reference.front().east_m, truth.front()[1], kValueTol);
  EXPECT_NEAR(log.reference.front().north_m, truth.front()[2], kValueTol);
  EXPECT_NEAR(log.reference.front().up_m, truth.front()[3], kValueTol);
}

TEST(ColumnMaps, TyrexCalibrationCaptureHasNoTruthAndASaturatedAccelerometer) {
  // The same map on the calibration folder (given as a directory): no
  // Qualisys file there (an optional table).
  const std::string dir = Real("tyrex_attitude/datasets/android/calib_mag_Nexus5_d3");
  const SensorLog log = ReadWithMap(dir, Map("tyrex_attitude"));
  EXPECT_TRUE(log.reference.empty());
  EXPECT_EQ(log.mag_raw_uT.size(), 1362u);  // README: 1362 samples, 27.4 s
  EXPECT_DOUBLE_EQ(log.start_unix_s, 1464965945.0);
  // Android's bias at the end of the capture (README): (58.98, -56.18, 409.82).
  constexpr double kReadmeRounding_uT = 0.006;
  EXPECT_NEAR(log.mag_bias_uT.back().v.x(), 58.98, kReadmeRounding_uT);
  EXPECT_NEAR(log.mag_bias_uT.back().v.z(), 409.82, kReadmeRounding_uT);
  // The rotations drive the Nexus 5 accelerometer (+/-2 g) into its stop:
  // the validation reports it, and nothing else.
  ASSERT_FALSE(log.problems.empty());
  for (const LogProblem& p : log.problems) {
    EXPECT_EQ(p.kind, "saturated") << ProblemsText(log);
    EXPECT_EQ(p.field, "acc");
  }
}

TEST(ColumnMaps, OxfordStepCounterNanosecondsAndStartFromTheFileName) {
  struct Case {
    const char* file;
    double start_unix_s;
  };
  for (const Case& c : {Case{"user1_hand_1506421989895.csv", 1506421989.895},
                        Case{"user2_frontpocket_1506422217391.csv", 1506422217.391}}) {
    const std::string data = Real(std::string("oxford_stepcounter/validation/") + c.file);
    const SensorLog log = ReadWithMap(data, Map("oxford_stepcounter"));
    EXPECT_TRUE(log.problems.empty()) << ProblemsText(log);
    // Independent parse with integer nanoseconds.
    std::ifstream in(data);
    std::string line, first, last;
    std::size_t n = 0;
    while (std::getline(in, line)) {
      if (line.empty()) continue;
      if (n++ == 0) first = line;
      last = line;
    }
    ASSERT_EQ(log.acc_mps2.size(), n) << c.file;
    const long long t0 = std::stoll(first.substr(0, first.find(',')));
    const long long tn = std::stoll(last.substr(0, last.find(',')));
    EXPECT_NEAR(log.acc_mps2.back().t_s, static_cast<double>(tn - t0) * 1e-9, kTimeTol_s);
    const auto rows = ReadNumbers(data, ',', 0);
    ExpectVec(log.acc_mps2.back().v, rows.back()[1], rows.back()[2], rows.back()[3], 1.0,
              "last acc");
    EXPECT_NEAR(log.start_unix_s, c.start_unix_s, 1e-6);
    EXPECT_EQ(log.axes, AxisConvention::kAndroid);
    EXPECT_NEAR(MedianNorm(log.acc_mps2), kG0_mps2, 0.5) << c.file;  // walking
    EXPECT_NEAR(RateHz(log.acc_mps2), 100.0, 5.0) << c.file;       // README: 100 Hz
  }
}

TEST(ColumnMaps, AaltoAllSequencesBothSensorsFromJoinedFiles) {
  // README table: mean |B| per sequence, to 0.1 uT.
  struct Seq {
    int k;
    double nexus_mean_uT, invensense_mean_uT;
  };
  const Seq seqs[] = {{1, 50.8, 52.2}, {2, 45.9, 48.4}, {3, 44.2, 48.4}, {6, 36.9, 46.3},
                      {7, 40.0, 50.9}, {8, 25.7, 46.8}, {9, 38.7, 42.5}};
  constexpr double kTableRounding_uT = 0.05 + 1e-9;
  for (const Seq& s : seqs) {
    for (const std::string sensor : {"nexus", "invensense"}) {
      const std::string base =
          Real("aalto_magnetic_data/data/" + sensor + "/" + std::to_string(s.k) + "-");
      // Any of the three files names the sequence.
      const SensorLog log = ReadWithMap(base + "loc.csv", Map("aalto_magnetic_data"));
      const std::string what = sensor + " " + std::to_string(s.k);
      EXPECT_TRUE(log.problems.empty()) << what << "\n" << ProblemsText(log);
      EXPECT_EQ(log.device, sensor);
      const auto t = ReadNumbers(base + "time.csv", ',', 0);
      const auto loc = ReadNumbers(base + "loc.csv", ',', 0);
      const auto mag = ReadNumbers(base + "mag.csv", ',', 0);
      ASSERT_EQ(log.mag_uT.size(), t.size()) << what;
      ASSERT_EQ(log.reference.size(), t.size()) << what;
      EXPECT_NEAR(log.mag_uT.back().t_s, t.back()[0] - t.front()[0], 1e-9) << what;
      ExpectVec(log.mag_uT.front().v, mag.front()[0], mag.front()[1], mag.front()[2], 1.0, what);
      ExpectVec(log.mag_uT.back().v, mag.back()[0], mag.back()[1], mag.back()[2], 1.0, what);
      EXPECT_NEAR(log.reference.back().east_m, loc.back()[0], kValueTol) << what;
      EXPECT_NEAR(log.reference.back().north_m, loc.back()[1], kValueTol) << what;
      double sum = 0.0;
      for (const Vec3Sample& m : log.mag_uT) sum += m.v.norm();
      const double mean = sum / static_cast<double>(log.mag_uT.size());
      EXPECT_NEAR(mean, sensor == "nexus" ? s.nexus_mean_uT : s.invensense_mean_uT,
                  kTableRounding_uT)
          << what;
      EXPECT_NEAR(RateHz(log.mag_uT), 50.0, 1.0) << what;  // README: 50 Hz
    }
  }
}

TEST(ColumnMaps, KokSolinWalks) {
  struct Walk {
    const char* name;
    std::size_t rows;  // README: N = 747 / 466 / 1585 / 2575
  };
  for (const Walk& w : {Walk{"square", 747}, Walk{"eight", 466}, Walk{"library", 1585},
                        Walk{"mall", 2575}}) {
    const std::string data = Real(std::string("kok_solin_1d_magslam/csv/") + w.name + ".csv");
    const SensorLog log = ReadWithMap(data, Map("kok_solin_1d_magslam"));
    EXPECT_TRUE(log.problems.empty()) << w.name << "\n" << ProblemsText(log);
    const auto rows = ReadNumbers(data, ',', 1);
    ASSERT_EQ(rows.size(), w.rows);
    ASSERT_EQ(log.mag_uT.size(), w.rows);
    ASSERT_EQ(log.orientation.size(), w.rows);
    ASSERT_EQ(log.reference.size(), w.rows);
    const auto& rn = rows.back();
    ExpectVec(log.mag_uT.back().v, rn[1], rn[2], rn[3], 1.0, w.name);
    EXPECT_NEAR(log.mag_uT.back().t_s, rn[0] - rows.front()[0], kTimeTol_s);
    const Eigen::Vector4d q(rn[4], rn[5], rn[6], rn[7]);
    EXPECT_NEAR((log.orientation.back().q_wxyz - q.normalized()).norm(), 0.0, 1e-12);
    EXPECT_NEAR(log.reference.back().up_m, rn[10], kValueTol);
    const NormStats m = ComputeNormStats(log.mag_uT);  // README: norm ~40-60 uT
    EXPECT_GT(m.median, 40.0);
    EXPECT_LT(m.median, 60.0);
  }
}

TEST(ColumnMaps, NliaudatHasNoTimeStamps) {
  const std::string data = Real("nliaudat_magcal/mag_out_sample.txt");
  const SensorLog log = ReadWithMap(data, Map("nliaudat_magcal"));
  EXPECT_TRUE(log.problems.empty()) << ProblemsText(log);
  const auto rows = ReadNumbers(data, ',', 0);
  ASSERT_EQ(log.mag_uT.size(), 243u);
  EXPECT_FALSE(log.mag_calibrated);
  EXPECT_DOUBLE_EQ(log.mag_uT.back().t_s, 242.0);  // rate_hz: 1, in file order
  ExpectVec(log.mag_uT.back().v, rows.back()[0], rows.back()[1], rows.back()[2], 1.0, "last");
}

// ---- crafted files ------------------------------------------------------------

class CraftedColumns : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::path(::testing::TempDir()) /
           ("magmap_columns_" + std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()));
    std::filesystem::remove_all(dir_);
    std::filesystem::create_directories(dir_);
  }
  std::string Write(const std::string& name, const std::string& text) {
    const std::string path = (dir_ / name).string();
    std::ofstream(path, std::ios::binary) << text;
    return path;
  }
  std::filesystem::path dir_;
};

const char* kImuMap = R"(magmap_column_map: 1
tables:
  - header: true
    time: {column: t, unit: ms}
    acc: {columns: [ax, ay, az], unit: g}
    gyro: {columns: [gx, gy, gz], unit: deg/s}
)";

TEST_F(CraftedColumns, NonNumericCellIsReportedWithLineAndColumnAndTheRowsOtherStreamsKept) {
  const std::string data = Write("imu.csv",
                                 "t,ax,ay,az,gx,gy,gz\n"
                                 "0,0,0,1,0,0,0\n"
                                 "10,0,x1,1,0,0,10\n"
                                 "20,0,0,nan,0,0,20\n"
                                 "30,0,0,1,0,0,30\n");
  const SensorLog log = ReadWithMap(data, Write("map.yaml", kImuMap));
  ASSERT_EQ(log.gyro_radps.size(), 4u);  // the gyro of the bad rows is good
  ASSERT_EQ(log.acc_mps2.size(), 2u);
  ASSERT_EQ(log.problems.size(), 2u) << ProblemsText(log);
  EXPECT_EQ(log.problems[0].line, 3u);
  EXPECT_EQ(log.problems[0].field, "ay");
  EXPECT_EQ(log.problems[0].kind, "malformed");
  EXPECT_EQ(log.problems[0].file, data);
  EXPECT_EQ(log.problems[1].line, 4u);
  EXPECT_EQ(log.problems[1].field, "az");
  EXPECT_EQ(log.problems[1].kind, "nan");
  // ms -> s, deg/s -> rad/s, g -> m/s^2.
  EXPECT_NEAR(log.gyro_radps[3].t_s, 0.030, 1e-12);
  EXPECT_NEAR(log.gyro_radps[3].v.z(), 30.0 * kDegToRad, 1e-12);
  EXPECT_NEAR(log.acc_mps2[1].v.z(), kG0_mps2, 1e-12);
}

TEST_F(CraftedColumns, MissingColumnIsAnInputErrorNamingIt) {
  const std::string data = Write("imu.csv", "t,ax,ay,az,gx,gy\n0,0,0,1,0,0\n");
  try {
    ReadWithMap(data, Write("map.yaml", kImuMap));
    FAIL() << "a column the file does not have is an error";
  } catch (const InputError& e) {
    EXPECT_EQ(e.field(), "gz");
    EXPECT_EQ(e.file(), data);
    EXPECT_EQ(e.line(), 1u);  // the header line
  }
}

TEST_F(CraftedColumns, UnitTypoAndUnknownKeysInTheMapAreInputErrorsWithTheMapLine) {
  const std::string data = Write("imu.csv", "t,ax,ay,az,gx,gy,gz\n0,0,0,1,0,0,0\n");
  std::string typo = kImuMap;
  typo.replace(typo.find("unit: g}"), 8, "unit: m/s/s}");
  const std::string map = Write("typo.yaml", typo);
  try {
    ReadWithMap(data, map);
    FAIL() << "unit typo accepted";
  } catch (const InputError& e) {
    EXPECT_EQ(e.file(), map);
    EXPECT_EQ(e.line(), 5u);
    EXPECT_EQ(e.field(), "tables[0].acc.unit");
    EXPECT_NE(std::string(e.what()).find("m/s/s"), std::string::npos);
  }
  std::string key = kImuMap;
  key.replace(key.find("columns: [gx"), 7, "colums");
  try {
    ReadWithMap(data, Write("key.yaml", key));
    FAIL() << "unknown key accepted";
  } catch (const InputError& e) {
    EXPECT_EQ(e.line(), 6u);
    EXPECT_EQ(e.field(), "tables[0].gyro.colums");
  }
  for (const char* bad : {"magmap_column_map: 2\ntables: []\n", "tables: [{}]\n", ": : :\n",
                          "magmap_column_map: 1\ntables:\n  - time: {column: 0, unit: hours}\n"
                          "    acc: {columns: [1, 2, 3], unit: g}\n",
                          "magmap_column_map: 1\nkey_pattern: '*.csv'\ntables:\n"
                          "  - time: {column: 0, unit: s}\n    acc: {columns: [1, 2, 3], unit: g}\n"}) {
    EXPECT_THROW(ReadWithMap(data, Write("bad.yaml", bad)), InputError) << bad;
  }
  EXPECT_THROW(ReadWithMap(data, (dir_ / "no_such_map.yaml").string()), InputError);
  ReadOptions no_map;
  no_map.format = LogFormat::kColumns;
  EXPECT_THROW(ReadLog(data, no_map), InputError);
}

TEST_F(CraftedColumns, TimeGoingBackwardsIsReportedWithItsLineAndKept) {
  const std::string data = Write("imu.csv",
                                 "t,ax,ay,az,gx,gy,gz\n"
                                 "0,0,0,1,0,0,0\n"
                                 "20,0,0,1,0,0,2\n"
                                 "10,0,0,1,0,0,1\n"
                                 "30,0,0,1,0,0,3\n");
  const SensorLog log = ReadWithMap(data, Write("map.yaml", kImuMap));
  ASSERT_EQ(log.gyro_radps.size(), 4u);
  bool found = false;
  for (const LogProblem& p : log.problems) {
    if (p.kind == "non_monotonic" && p.field == "gyro") {
      found = true;
      EXPECT_EQ(p.line, 4u);
    }
  }
  EXPECT_TRUE(found) << ProblemsText(log);
  // Sorted by the validation: 0, 10, 20, 30 ms.
  EXPECT_NEAR(log.gyro_radps[1].v.z(), 1.0 * kDegToRad, 1e-12);
  try {
    ReadWithMap(data, Write("map2.yaml", kImuMap), /*strict=*/true);
    FAIL() << "strict mode must stop";
  } catch (const InputError& e) {
    EXPECT_EQ(e.line(), 4u);
  }
}

TEST_F(CraftedColumns, ShortRowsAndCutLastLineAreTruncated) {
  const std::string data = Write("imu.csv",
                                 "t,ax,ay,az,gx,gy,gz\n"
                                 "0,0,0,1,0,0,0\n"
                                 "10,0,0,1,0\n"
                                 "20,0,0,1,0,0,2\n"
                                 "30,0,0,1,0,0,3");  // no newline, complete: fine
  const SensorLog log = ReadWithMap(data, Write("map.yaml", kImuMap));
  EXPECT_EQ(log.gyro_radps.size(), 3u);
  ASSERT_EQ(log.problems.size(), 1u) << ProblemsText(log);
  EXPECT_EQ(log.problems[0].kind, "truncated");
  EXPECT_EQ(log.problems[0].line, 3u);
  EXPECT_EQ(log.problems[0].field, "gy");

  const std::string cut = Write("cut.csv", "t,ax,ay,az,gx,gy,gz\n0,0,0,1,0,0,0\n10,0,0,1,0,0,1.");
  const SensorLog c = ReadWithMap(cut, Write("map2.yaml", kImuMap));
  // "1." still parses; a cut inside the number is indistinguishable from a
  // shorter number, but a cut before the delimiter is caught:
  EXPECT_EQ(c.gyro_radps.size(), 2u);
  const std::string cut2 = Write("cut2.csv", "t,ax,ay,az,gx,gy,gz\n0,0,0,1,0,0,0\n10,0,0,1,0,0,1e");
  const SensorLog c2 = ReadWithMap(cut2, Write("map3.yaml", kImuMap));
  ASSERT_EQ(c2.problems.size(), 1u) << ProblemsText(c2);
  EXPECT_EQ(c2.problems[0].kind, "truncated");
  EXPECT_EQ(c2.problems[0].line, 3u);
}

TEST_F(CraftedColumns, JoinedFilesWithMagUnitsMissingTokensAndUnequalRows) {
  Write("3-time.csv", "1000\n1001\n1002\n1003\n");
  Write("3-mag.csv", "0.2,0.3,0.1\nnan,nan,nan\n0.2,0.3,0.1\n");  // gauss; one row short
  Write("3-loc.csv", "1500,2500\n1510,2510\n1520,2520\n1530,2530\n");  // mm
  const std::string map = Write("joined.yaml", R"(magmap_column_map: 1
key_pattern: "{key}-*.csv"
tables:
  - files: ["{key}-time.csv", "{key}-mag.csv", "{key}-loc.csv"]
    missing: [nan]
    time: {column: 0, unit: s}
    mag: {columns: [1, 2, 3], unit: gauss}
    reference: {columns: [4, 5], unit: mm}
)");
  const SensorLog log = ReadWithMap((dir_ / "3-time.csv").string(), map);
  ASSERT_EQ(log.mag_uT.size(), 2u);
  EXPECT_NEAR(log.mag_uT[0].v.x(), 20.0, 1e-12);  // 0.2 G = 20 uT
  EXPECT_NEAR(log.mag_uT[1].t_s, 2.0, 1e-12);
  EXPECT_EQ(log.skipped_tags.at("mag:missing"), 1u);
  ASSERT_EQ(log.reference.size(), 3u);
  EXPECT_NEAR(log.reference[2].east_m, 1.52, 1e-12);
  EXPECT_NEAR(log.reference[2].north_m, 2.52, 1e-12);
  // The mag file ran out first: reported on it, at its last line.
  ASSERT_EQ(log.problems.size(), 1u) << ProblemsText(log);
  EXPECT_EQ(log.problems[0].kind, "truncated");
  EXPECT_EQ(log.problems[0].file, (dir_ / "3-mag.csv").string());
  EXPECT_EQ(log.problems[0].line, 3u);

  // A data file whose name does not give the key.
  EXPECT_THROW(ReadWithMap(Write("x.csv", "1\n"), map), InputError);
}

TEST_F(CraftedColumns, NanoteslaWhitespaceIntegerTimesAndPressure) {
  const std::string data = Write("baro.txt",
                                 "# a comment line\n"
                                 "  1700000000000000000   30000  -5000 40000  101325  21.5\n"
                                 "  1700000000010000000   30010  -5000 40000  101320\n");
  const std::string map = Write("baro.yaml", R"(magmap_column_map: 1
time_origin: unix
tables:
  - delimiter: whitespace
    time: {column: 0, unit: ns}
    mag: {columns: [1, 2, 3], unit: nT}
    pressure: {column: 4, unit: Pa, temperature_column: 5}
)");
  const SensorLog log = ReadWithMap(data, map);
  EXPECT_TRUE(log.problems.empty()) << ProblemsText(log);
  ASSERT_EQ(log.mag_uT.size(), 2u);
  EXPECT_NEAR(log.mag_uT[1].v.x(), 30.010, 1e-12);
  // Unix nanoseconds: the 10 ms step survives to the nanosecond (a double
  // of the raw value would keep only ~256 ns).
  constexpr double kNanosecond_s = 1e-9;
  EXPECT_NEAR(log.mag_uT[1].t_s, 0.010, kNanosecond_s);
  EXPECT_NEAR(log.start_unix_s, 1.7e9, 1e-3);
  ASSERT_EQ(log.pressure.size(), 2u);
  EXPECT_NEAR(log.pressure[0].pressure_hPa, 1013.25, 1e-12);
  EXPECT_NEAR(log.pressure[0].temperature_C, 21.5, 1e-12);
  EXPECT_TRUE(std::isnan(log.pressure[1].temperature_C));
}

// Property: random damage to a generated CSV (a cell replaced by junk, a
// line cut, a delimiter removed, junk lines inserted) never crashes the
// reader, and every intact row keeps both its samples with their exact
// values.
TEST_F(CraftedColumns, PropertyDamageNeverCrashesAndIntactRowsAreKept) {
  std::mt19937 rng(99);
  const std::string map = Write("map.yaml", R"(magmap_column_map: 1
tables:
  - header: true
    time: {column: t, unit: s}
    acc: {columns: [ax, ay, az], unit: m/s^2}
    mag: {columns: [mx, my, mz], unit: uT}
)");
  const char* kJunk[] = {"", "x", "1e999", "-", "nan", "\x01\xff", ",,", "1,2", "--1", "\"7\""};
  constexpr int kRuns = 40;
  constexpr int kRows = 150;
  for (int run = 0; run < kRuns; ++run) {
    std::uniform_real_distribution<double> value(-50.0, 50.0);
    std::string text = "t,ax,ay,az,mx,my,mz\n";
    std::vector<std::vector<double>> good;  // t + 6 values of intact rows
    for (int r = 0; r < kRows; ++r) {
      std::vector<double> row = {0.01 * r};
      for (int k = 0; k < 6; ++k) row.push_back(value(rng));
      std::vector<std::string> cells;
      for (double v : row) {
        char buf[32];
        std::snprintf(buf, sizeof buf, "%.17g", v);
        cells.push_back(buf);
      }
      const int what = r == 0 ? 0 : static_cast<int>(rng() % 6);
      std::string line;
      if (what == 1) cells[rng() % cells.size()] = kJunk[rng() % 10];
      for (std::size_t k = 0; k < cells.size(); ++k) line += (k ? "," : "") + cells[k];
      if (what == 2) line.resize(rng() % line.size());
      if (what == 3) {
        const std::size_t comma = line.find(',', rng() % line.size());
        if (comma != std::string::npos) line.erase(comma, 1);
      }
      if (what == 0 || what >= 4) good.push_back(row);
      text += line + "\n";
      if (rng() % 20 == 0) text += kJunk[rng() % 10] + std::string("\n");
    }
    SensorLog log;
    ASSERT_NO_THROW(log = ReadWithMap(Write("prop.csv", text), map)) << "run " << run;
    for (const auto& row : good) {
      bool acc = false, mag = false;
      for (const Vec3Sample& s : log.acc_mps2) {
        acc = acc || (s.t_s == row[0] && s.v == Eigen::Vector3d(row[1], row[2], row[3]));
      }
      for (const Vec3Sample& s : log.mag_uT) {
        mag = mag || (s.t_s == row[0] && s.v == Eigen::Vector3d(row[4], row[5], row[6]));
      }
      EXPECT_TRUE(acc && mag) << "run " << run << " t " << row[0];
    }
  }
}

}  // namespace
}  // namespace magmap
