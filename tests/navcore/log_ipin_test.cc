// IPIN / GetSensorData logfiles: the reader on the three real IPIN 2023
// Track 3 logs (counts, rates, time base, first and last values, against an
// independent scan of the file text), and the round trip through the IPIN
// writer.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <map>
#include <string>
#include <vector>

#include "magmap/navcore/log_io.h"
#include "navcore/log_test_util.h"
#include "test_paths.h"

namespace magmap::test {
namespace {

// Times are re-based and rounded to 1 ns by the reader.
constexpr double kTimeTol_s = 1e-8;
// GNSS times come from Unix seconds ~1.7e9, held to 0.24 us by a double.
constexpr double kGnssTimeTol_s = 1e-6;
// AppTimestamp - t_s is the delivery latency less the smallest one: tens of
// ms on these phones (the sensor-minus-app offsets span 59-95 ms).
constexpr double kMaxLatency_s = 0.25;

std::string LogPath(const std::string& name) {
  return SharedDataPath("real/ipin2023_t3/logfiles/" + name);
}

const std::vector<std::string> kFiles = {"IPIN2023_T3_TrainingTrial01_repetition01.txt",
                                         "IPIN2023_T3_TrainingTrial21_repetition01.txt",
                                         "IPIN2023_T3_TrainingTrial51_repetition02.txt"};

double Num(const std::string& s) { return std::strtod(s.c_str(), nullptr); }

// What a plain scan of the text says: lines per tag, the data lines of
// each sensor, the clock offset D and the start time as defined in
// docs/formats.md.
struct Scan {
  std::map<std::string, std::vector<std::vector<std::string>>> lines;  // tag -> fields
  double offset = -INFINITY;
  double start_unix = -INFINITY;
  std::size_t distinct_fixes = 0;
  std::vector<double> fix_unix_s;  // of the distinct fixes
};

Scan ScanFile(const std::string& path) {
  Scan s;
  std::vector<std::string> prev_fix;
  for (const std::string& line : Lines(ReadText(path))) {
    if (line.empty() || line[0] == '%') continue;
    std::vector<std::string> f = Split(line, ';');
    const std::string tag = f[0];
    if (tag == "ACCE" || tag == "GYRO" || tag == "MAGN" || tag == "PRES" || tag == "AHRS")
      s.offset = std::max(s.offset, Num(f[2]) - Num(f[1]));
    if (tag == "GNSS") {
      s.start_unix = std::max(s.start_unix, Num(f[2]) - Num(f[1]));
      // A new fix unless time and position fields (all but the satellite
      // count) repeat the previous line's.
      std::vector<std::string> key(f.begin() + 2, f.begin() + 9);
      if (key != prev_fix) {
        ++s.distinct_fixes;
        s.fix_unix_s.push_back(Num(f[2]));
      }
      prev_fix = key;
    }
    s.lines[tag].push_back(std::move(f));
  }
  return s;
}

class IpinRealTest : public ::testing::TestWithParam<std::string> {};

TEST_P(IpinRealTest, MatchesAnIndependentScanOfTheFile) {
  const std::string path = LogPath(GetParam());
  const Scan scan = ScanFile(path);
  const SensorLog log = ReadLog(path);  // detected
  EXPECT_EQ(log.format, "ipin");
  EXPECT_EQ(log.axes, AxisConvention::kAndroid);
  EXPECT_TRUE(log.mag_calibrated);
  EXPECT_EQ(log.device.rfind("samsung SM-", 0), 0u) << log.device;

  ASSERT_EQ(log.acc_mps2.size(), scan.lines.at("ACCE").size());
  ASSERT_EQ(log.gyro_radps.size(), scan.lines.at("GYRO").size());
  ASSERT_EQ(log.mag_uT.size(), scan.lines.at("MAGN").size());
  ASSERT_EQ(log.pressure.size(), scan.lines.at("PRES").size());
  ASSERT_EQ(log.orientation.size(), scan.lines.at("AHRS").size());
  ASSERT_EQ(log.reference.size(), scan.lines.at("POSI").size());
  EXPECT_EQ(log.gnss.size(), scan.distinct_fixes);
  EXPECT_EQ(log.skipped_tags.at("GNSS repeated fix"),
            scan.lines.at("GNSS").size() - scan.distinct_fixes);
  for (const char* tag : {"WIFI", "BLE4", "LIGH", "SOUN"})
    EXPECT_EQ(log.skipped_tags.at(tag), scan.lines.at(tag).size()) << tag;

  // First and last samples: values as written, times re-based.
  auto check_vec3 = [&](const std::vector<Vec3Sample>& v, const char* tag) {
    for (const auto& [sample, fields] : {std::make_pair(v.front(), scan.lines.at(tag).front()),
                                         std::make_pair(v.back(), scan.lines.at(tag).back())}) {
      EXPECT_NEAR(sample.t_s, Num(fields[2]) - scan.offset, kTimeTol_s) << tag;
      EXPECT_EQ(sample.v.x(), Num(fields[3])) << tag;
      EXPECT_EQ(sample.v.y(), Num(fields[4])) << tag;
      EXPECT_EQ(sample.v.z(), Num(fields[5])) << tag;
    }
  };
  check_vec3(log.acc_mps2, "ACCE");
  check_vec3(log.gyro_radps, "GYRO");
  check_vec3(log.mag_uT, "MAGN");
  EXPECT_EQ(log.pressure.back().pressure_hPa, Num(scan.lines.at("PRES").back()[3]));

  // Rotation vector -> quaternion, unit norm, vector part as written.
  const auto& ahrs = scan.lines.at("AHRS").front();
  const Eigen::Vector4d q = log.orientation.front().q_wxyz;
  EXPECT_NEAR(q.norm(), 1.0, 1e-12);
  EXPECT_EQ(q[1], Num(ahrs[6]));
  EXPECT_EQ(q[3], Num(ahrs[8]));

  // The time base: t_s is on the AppTimestamp's base, never after the
  // arrival and within the latency of it.
  const auto& acce = scan.lines.at("ACCE");
  for (std::size_t i = 0; i < acce.size(); ++i) {
    const double app = Num(acce[i][1]);
    ASSERT_LE(log.acc_mps2[i].t_s, app + kTimeTol_s) << i;
    ASSERT_LT(app - log.acc_mps2[i].t_s, kMaxLatency_s) << i;
  }

  // Absolute time from the GNSS fixes; GNSS times on the same base.
  EXPECT_NEAR(log.start_unix_s, scan.start_unix, kGnssTimeTol_s);
  std::vector<double> fix_t = scan.fix_unix_s;
  for (double& t : fix_t) t -= scan.start_unix;
  std::sort(fix_t.begin(), fix_t.end());
  for (std::size_t i = 0; i < fix_t.size(); ++i)
    ASSERT_NEAR(log.gnss[i].t_s, fix_t[i], kGnssTimeTol_s) << i;
  // The first line's fix, wherever it sorted to.
  const auto& g0 = scan.lines.at("GNSS").front();
  const auto it = std::find_if(log.gnss.begin(), log.gnss.end(), [&](const GnssFix& g) {
    return std::abs(g.t_s - (Num(g0[2]) - scan.start_unix)) < kGnssTimeTol_s;
  });
  ASSERT_NE(it, log.gnss.end());
  EXPECT_EQ(it->lat_deg, Num(g0[3]));
  EXPECT_EQ(it->satellites, std::atoi(g0[10].c_str()));

  // POSI: reference points on the app base with floors.
  const auto& p0 = scan.lines.at("POSI").front();
  EXPECT_EQ(log.reference.front().t_s, Num(p0[1]));
  EXPECT_EQ(log.reference.front().lat_deg, Num(p0[3]));
  EXPECT_EQ(log.reference.front().floor, std::atoi(p0[5].c_str()));
  EXPECT_TRUE(log.reference.front().has_floor);
  EXPECT_EQ(log.reference.front().label, "1");

  // Rates as the data set's README states them (50 Hz IMU).
  const StreamTiming acc = ComputeStreamTiming(StreamTimes(log.acc_mps2), 5.0);
  EXPECT_NEAR(acc.rate_hz, 50.0, 0.5);
  EXPECT_EQ(acc.gaps, 0u);
  // A clean recording: no unit, saturation or gap problems in the IMU.
  for (const char* kind : {"unit", "saturated", "gap", "malformed", "nan", "truncated"})
    EXPECT_EQ(FindProblem(log, kind), nullptr) << kind << "\n" << ProblemList(log);
}

INSTANTIATE_TEST_SUITE_P(RealLogs, IpinRealTest, ::testing::ValuesIn(kFiles));

TEST(IpinTest, KnownFactsOfTrial01) {
  // Values read from the file: line 51 is the first ACCE
  // ("ACCE;0.0542;65093.5471;-1.01514;8.26000;6.21535;3"), the first POSI
  // is "POSI;61.4235;1;49.461316433032;11.110964442580;0;100"; the phone is
  // an SM-A520F with its gyroscope at ~100 Hz (README).
  const SensorLog log = ReadLog(LogPath(kFiles[0]));
  EXPECT_EQ(log.device, "samsung SM-A520F");
  EXPECT_EQ(log.acc_mps2.front().v.x(), -1.01514);
  EXPECT_EQ(log.reference.front().t_s, 61.4235);
  EXPECT_EQ(log.reference.front().lon_deg, 11.110964442580);
  EXPECT_NEAR(ComputeStreamTiming(StreamTimes(log.gyro_radps), 5.0).rate_hz, 100.0, 1.0);
  // Android's other location provider reports a fix 20 s old every 20 s:
  // kept, sorted, reported.
  EXPECT_TRUE(HasProblem(log, "non_monotonic", "gnss")) << ProblemList(log);
  for (std::size_t i = 1; i < log.gnss.size(); ++i) ASSERT_LE(log.gnss[i - 1].t_s, log.gnss[i].t_s);
}

TEST(IpinTest, FloorsOfTrial51) {
  const SensorLog log = ReadLog(LogPath(kFiles[2]));
  std::vector<int> floors;
  for (const ReferencePoint& r : log.reference) floors.push_back(r.floor);
  EXPECT_NE(std::find(floors.begin(), floors.end(), 0), floors.end());
  EXPECT_NE(std::find(floors.begin(), floors.end(), -1), floors.end());
  EXPECT_NE(std::find(floors.begin(), floors.end(), -2), floors.end());
}

TEST(IpinTest, WriterRoundTripsTheRealLog) {
  const SensorLog log = ReadLog(LogPath(kFiles[1]));
  const std::string path = ScratchPath("ipin_roundtrip.txt");
  const LogWriteSummary s = WriteIpinLog(log, path);
  EXPECT_TRUE(s.not_written.empty());
  const SensorLog back = ReadLog(path);
  EXPECT_EQ(back.format, "ipin");
  EXPECT_EQ(back.device, log.device);
  EXPECT_EQ(back.start_unix_s, log.start_unix_s);
  ExpectStreamsEqual(log.acc_mps2, back.acc_mps2, "acc", SameVec3);
  ExpectStreamsEqual(log.gyro_radps, back.gyro_radps, "gyro", SameVec3);
  ExpectStreamsEqual(log.mag_uT, back.mag_uT, "mag", SameVec3);
  ASSERT_EQ(back.pressure.size(), log.pressure.size());
  ASSERT_EQ(back.orientation.size(), log.orientation.size());
  for (std::size_t i = 0; i < log.orientation.size(); ++i)
    ASSERT_EQ(back.orientation[i].q_wxyz, log.orientation[i].q_wxyz) << i;
  ASSERT_EQ(back.gnss.size(), log.gnss.size());
  for (std::size_t i = 0; i < log.gnss.size(); ++i) {
    ASSERT_NEAR(back.gnss[i].t_s, log.gnss[i].t_s, kGnssTimeTol_s) << i;
    ASSERT_EQ(back.gnss[i].lat_deg, log.gnss[i].lat_deg) << i;
    ASSERT_EQ(back.gnss[i].satellites, log.gnss[i].satellites) << i;
  }
  ASSERT_EQ(back.reference.size(), log.reference.size());
  EXPECT_EQ(back.reference.back().floor, log.reference.back().floor);
  EXPECT_EQ(back.reference.back().label, log.reference.back().label);
}

TEST(IpinTest, WriterEulerAnglesMatchGetSensorData) {
  // The writer's PitchX/RollY/YawZ from the quaternion must equal what the
  // app wrote (6 decimals) for the same rotation vector.
  // Android computes the angles in float32 (relative precision 6e-8, i.e.
  // ~1e-5 rad after the trigonometry) from the rotation vector that the file
  // rounds to 8 decimals.
  constexpr double kAngleTol_deg = 0.01;
  const std::string in = LogPath(kFiles[0]);
  const SensorLog log = ReadLog(in);
  const std::string path = ScratchPath("ipin_euler.txt");
  WriteIpinLog(log, path);
  std::vector<std::vector<std::string>> original, written;
  for (const std::string& l : Lines(ReadText(in)))
    if (l.rfind("AHRS;", 0) == 0) original.push_back(Split(l, ';'));
  for (const std::string& l : Lines(ReadText(path)))
    if (l.rfind("AHRS;", 0) == 0) written.push_back(Split(l, ';'));
  ASSERT_EQ(original.size(), written.size());
  for (std::size_t i = 0; i < original.size(); i += 7) {
    for (int k = 3; k <= 5; ++k) {
      double d = Num(written[i][k]) - Num(original[i][k]);
      if (k == 5) d = std::remainder(d, 360.0);  // yaw wraps
      ASSERT_NEAR(d, 0.0, kAngleTol_deg) << "line " << i << " angle " << k;
    }
  }
}

TEST(IpinTest, WriterCountsWhatTheLayoutCannotHold) {
  SensorLog log = RandomLog(7, 30);
  const std::string path = ScratchPath("ipin_lossy.txt");
  const LogWriteSummary s = WriteIpinLog(log, path);
  EXPECT_EQ(s.not_written.at("mag_raw"), 30u);
  EXPECT_EQ(s.not_written.at("mag_bias"), 30u);
  std::size_t local_only = 0;
  for (const ReferencePoint& r : log.reference) local_only += !r.has_latlon;
  EXPECT_EQ(s.not_written.at("reference without lat/lon"), local_only);
  const SensorLog back = ReadLog(path);
  EXPECT_EQ(back.axes, AxisConvention::kFlu);  // from the "% magmap axes:" line
  EXPECT_EQ(back.mag_calibrated, log.mag_calibrated);
  EXPECT_EQ(back.reference.size(), log.reference.size() - local_only);
}

TEST(IpinTest, CrafedQuirksAreHandled) {
  // The MAGN header line with the stray ';', trailing ';', unknown tags, an
  // unknown-start file without GNSS, a malformed line in between.
  const std::string path = WriteScratch(
      "quirks.txt",
      "% Magnetometer data: \t'MAGN;AppTimestamp(s);SensorTimestamp(s);Mag_X(uT);;Mag_Y(uT)'\n"
      "MAGN;0.010;100.000;1.0;2.0;3.0;3;\n"
      "MAGN;0.030;100.020;1.5;2.5;3.5;3\n"
      "XYZW;0.031;whatever\n"
      "MAGN;0.050;100.04\n"
      "MAGN;0.070;100.060;1.0;2.0;3.0;3\n");
  const SensorLog log = ReadLog(path);
  ASSERT_EQ(log.mag_uT.size(), 3u) << ProblemList(log);
  EXPECT_NEAR(log.mag_uT[0].t_s, 0.010, kTimeTol_s);  // D = 99.99: latency 0 everywhere
  EXPECT_NEAR(log.mag_uT[2].t_s, 0.070, kTimeTol_s);
  EXPECT_EQ(log.skipped_tags.at("XYZW"), 1u);
  const LogProblem* p = FindProblem(log, "malformed");
  ASSERT_NE(p, nullptr);
  EXPECT_EQ(p->line, 5u);
  EXPECT_EQ(p->field, "MAGN");
  EXPECT_TRUE(std::isnan(log.start_unix_s));
}

}  // namespace
}  // namespace magmap::test
