// Indoor Location Competition 2020 traces: the reader on the two real
// site1/F1 traces against an independent scan of the text, the
// raw/bias/calibrated magnetometer relation, waypoints, and a line that lost
// its newline.
#include <gtest/gtest.h>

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

std::string TracePath(const std::string& name) {
  return SharedDataPath("real/ilc2020_msft/data/site1/F1/path_data_files/" + name);
}

const std::vector<std::string> kTraces = {"5dd9ef829191710006b5707a.txt",
                                          "5dd9ef979191710006b57086.txt"};

double Num(const std::string& s) { return std::strtod(s.c_str(), nullptr); }
long long Ms(const std::string& s) { return std::atoll(s.c_str()); }

struct Scan {
  long long start_ms = -1;
  std::map<std::string, std::vector<std::vector<std::string>>> lines;  // type -> fields
};

Scan ScanTrace(const std::string& path) {
  Scan s;
  for (const std::string& line : Lines(ReadText(path))) {
    if (line.empty()) continue;
    if (line[0] == '#') {
      const std::size_t k = line.find("startTime:");
      if (k != std::string::npos) s.start_ms = Ms(line.substr(k + 10));
      continue;
    }
    std::vector<std::string> f = Split(line, '\t');
    s.lines[f[1]].push_back(std::move(f));
  }
  return s;
}

class IlcRealTest : public ::testing::TestWithParam<std::string> {};

TEST_P(IlcRealTest, MatchesAnIndependentScanOfTheFile) {
  const std::string path = TracePath(GetParam());
  const Scan scan = ScanTrace(path);
  ASSERT_GT(scan.start_ms, 0);
  const SensorLog log = ReadLog(path);  // detected
  EXPECT_EQ(log.format, "ilc2020");
  EXPECT_EQ(log.device, "OPPO PBCM10");
  EXPECT_EQ(log.axes, AxisConvention::kAndroid);
  EXPECT_TRUE(log.mag_calibrated);
  EXPECT_EQ(log.start_unix_s, static_cast<double>(scan.start_ms) / 1000.0);

  const auto t_of = [&](const std::vector<std::string>& f) {
    return static_cast<double>(Ms(f[0]) - scan.start_ms) / 1000.0;
  };
  struct Stream {
    const std::vector<Vec3Sample>* samples;
    const char* type;
  };
  for (const Stream& s :
       {Stream{&log.acc_mps2, "TYPE_ACCELEROMETER"}, Stream{&log.gyro_radps, "TYPE_GYROSCOPE"},
        Stream{&log.mag_uT, "TYPE_MAGNETIC_FIELD"},
        Stream{&log.mag_raw_uT, "TYPE_MAGNETIC_FIELD_UNCALIBRATED"}}) {
    const auto& lines = scan.lines.at(s.type);
    ASSERT_EQ(s.samples->size(), lines.size()) << s.type;
    for (const auto& [sample, f] : {std::make_pair(s.samples->front(), lines.front()),
                                    std::make_pair(s.samples->back(), lines.back())}) {
      EXPECT_EQ(sample.t_s, t_of(f)) << s.type;
      EXPECT_EQ(sample.v.x(), Num(f[2])) << s.type;
      EXPECT_EQ(sample.v.y(), Num(f[3])) << s.type;
      EXPECT_EQ(sample.v.z(), Num(f[4])) << s.type;
    }
    // 50 Hz (README: all IMU types at 20 ms).
    EXPECT_NEAR(ComputeStreamTiming(StreamTimes(*s.samples), 5.0).rate_hz, 50.0, 1.0) << s.type;
  }
  const auto& unc = scan.lines.at("TYPE_MAGNETIC_FIELD_UNCALIBRATED");
  ASSERT_EQ(log.mag_bias_uT.size(), unc.size());
  EXPECT_EQ(log.mag_bias_uT.front().v.z(), Num(unc.front()[7]));
  ASSERT_EQ(log.orientation.size(), scan.lines.at("TYPE_ROTATION_VECTOR").size());
  EXPECT_NEAR(log.orientation.front().q_wxyz.norm(), 1.0, 1e-9);

  const auto& wp = scan.lines.at("TYPE_WAYPOINT");
  ASSERT_EQ(log.reference.size(), wp.size());
  EXPECT_EQ(log.reference.size(), 17u);  // README: 17 waypoints per trace
  EXPECT_TRUE(log.reference.front().has_local);
  EXPECT_FALSE(log.reference.front().has_latlon);
  EXPECT_EQ(log.reference.front().east_m, Num(wp.front()[2]));
  EXPECT_EQ(log.reference.front().north_m, Num(wp.front()[3]));

  for (const char* type : {"TYPE_WIFI", "TYPE_ACCELEROMETER_UNCALIBRATED", "TYPE_BLUE"})
    EXPECT_EQ(log.skipped_tags.at(type), scan.lines.at(type).size()) << type;
  EXPECT_TRUE(log.problems.empty()) << ProblemList(log);
}

INSTANTIATE_TEST_SUITE_P(RealTraces, IlcRealTest, ::testing::ValuesIn(kTraces));

TEST(Ilc2020Test, HardIronAndCalibratedFieldAgree) {
  // README: Android's bias stays (-56.30, -90.86, -301.50) uT, and for
  // 91-99 % of same-time pairs raw - bias = calibrated within 0.01 uT.
  constexpr double kBiasTol_uT = 0.01;
  constexpr double kPairTol_uT = 0.01;
  constexpr double kMinAgreeingFraction = 0.9;
  const SensorLog log = ReadLog(TracePath(kTraces[0]));
  for (const Vec3Sample& b : log.mag_bias_uT) {
    ASSERT_NEAR(b.v.x(), -56.30, kBiasTol_uT);
    ASSERT_NEAR(b.v.y(), -90.86, kBiasTol_uT);
    ASSERT_NEAR(b.v.z(), -301.50, kBiasTol_uT);
  }
  ASSERT_EQ(log.mag_raw_uT.size(), log.mag_uT.size());
  std::size_t agree = 0, pairs = 0;
  for (std::size_t i = 0; i < log.mag_uT.size(); ++i) {
    if (log.mag_raw_uT[i].t_s != log.mag_uT[i].t_s) continue;
    ++pairs;
    const Eigen::Vector3d d = log.mag_raw_uT[i].v - log.mag_bias_uT[i].v - log.mag_uT[i].v;
    agree += d.cwiseAbs().maxCoeff() < kPairTol_uT;
  }
  ASSERT_GT(pairs, 0u);
  EXPECT_GE(static_cast<double>(agree) / static_cast<double>(pairs), kMinAgreeingFraction);
}

TEST(Ilc2020Test, LineWithoutItsNewlineIsSplitAndBothKept) {
  const std::string path = WriteScratch("glued.txt",
                                        "#\tstartTime:1574561832944\n"
                                        "1574561833000\tTYPE_ACCELEROMETER\t0.1\t0.2\t9.8\t3"
                                        "1574561833020\tTYPE_GYROSCOPE\t0.01\t0.02\t0.03\t3\n"
                                        "1574561833040\tTYPE_WAYPOINT\t1.5\t2.5"
                                        "1574561833041\tTYPE_ACCELEROMETER\t0.3\t0.4\t9.7\t3\n");
  const SensorLog log = ReadLog(path);
  ASSERT_EQ(log.acc_mps2.size(), 2u) << ProblemList(log);
  ASSERT_EQ(log.gyro_radps.size(), 1u);
  ASSERT_EQ(log.reference.size(), 1u);
  EXPECT_EQ(log.acc_mps2[0].t_s, 0.056);
  EXPECT_EQ(log.gyro_radps[0].v.z(), 0.03);
  EXPECT_EQ(log.reference[0].north_m, 2.5);
  EXPECT_EQ(log.acc_mps2[1].t_s, 0.097);
  const LogProblem* p = FindProblem(log, "missing_newline");
  ASSERT_NE(p, nullptr);
  EXPECT_EQ(p->line, 2u);
  EXPECT_EQ(p->count, 2u);
}

TEST(Ilc2020Test, OnlyUncalibratedMagnetometerBecomesThePrimaryStream) {
  const std::string path = WriteScratch(
      "uncal.txt",
      "#\tstartTime:1000000000000\n"
      "1000000000020\tTYPE_MAGNETIC_FIELD_UNCALIBRATED\t-87.4\t-65.9\t-332.5\t-56.3\t-90.9\t"
      "-301.5\t3\n");
  const SensorLog log = ReadLog(path);
  EXPECT_FALSE(log.mag_calibrated);
  ASSERT_EQ(log.mag_uT.size(), 1u);
  EXPECT_EQ(log.mag_uT[0].v.x(), -87.4);
  EXPECT_EQ(log.mag_bias_uT[0].v.z(), -301.5);
}

TEST(Ilc2020Test, BadLinesAreReportedWithTheirLine) {
  const std::string path = WriteScratch("bad_ilc.txt",
                                        "#\tstartTime:1000000000000\n"
                                        "1000000000020\tTYPE_ACCELEROMETER\t0.1\t0.2\t9.8\t3\n"
                                        "10000000x0040\tTYPE_ACCELEROMETER\t0.1\t0.2\t9.8\t3\n"
                                        "1000000000060\tTYPE_ACCELEROMETER\t0.1\tNaN\t9.8\t3\n"
                                        "1000000000080\tTYPE_ACCELEROMETER\t0.1\n"
                                        "1000000000100\tTYPE_ACCELEROMETER\t0.1\t0.2\t9.9\t3\n"
                                        "1000000000120\tTYPE_ACCELEROMETER\t0.1\t0.2");
  const SensorLog log = ReadLog(path);
  EXPECT_EQ(log.acc_mps2.size(), 2u);
  EXPECT_TRUE(HasProblem(log, "malformed", "time"));
  const LogProblem* nan = FindProblem(log, "nan");
  ASSERT_NE(nan, nullptr);
  EXPECT_EQ(nan->line, 4u);
  EXPECT_TRUE(HasProblem(log, "malformed", "acc"));
  const LogProblem* trunc = FindProblem(log, "truncated");
  ASSERT_NE(trunc, nullptr);
  EXPECT_EQ(trunc->line, 7u);
}

}  // namespace
}  // namespace magmap::test
