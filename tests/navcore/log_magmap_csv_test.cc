// The project's CSV ("magmap-log v1"): exact round trips through the writer,
// the documented layout, and the reader's handling of bad files.
#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "magmap/navcore/errors.h"
#include "magmap/navcore/log_io.h"
#include "navcore/log_test_util.h"

namespace magmap::test {
namespace {

constexpr const char* kHead =
    "# magmap-log v1\n"
    "# start_unix_s: 1700000000.25\n"
    "# device: unit test\n"
    "# axes: android\n"
    "# mag_calibrated: true\n"
    "sensor,t_s,c1,c2,c3,c4,c5,c6,c7,c8\n";

ReadOptions Csv() {
  ReadOptions o;
  o.format = LogFormat::kMagmapCsv;
  return o;
}

TEST(MagmapCsvTest, RoundTripIsBitExact) {
  for (std::uint32_t seed : {1u, 2u, 3u}) {
    const SensorLog log = RandomLog(seed, 500);
    const std::string path = ScratchPath("roundtrip.csv");
    const LogWriteSummary s = WriteMagmapCsv(log, path);
    EXPECT_EQ(s.rows, 500u * 9u);
    EXPECT_TRUE(s.not_written.empty());
    const SensorLog back = ReadLog(path);  // detected from the content
    EXPECT_EQ(back.format, "csv");
    ExpectLogsBitEqual(log, back);
    // And a second generation writes the same bytes.
    const std::string path2 = ScratchPath("roundtrip2.csv");
    WriteMagmapCsv(back, path2);
    EXPECT_EQ(ReadText(path), ReadText(path2));
  }
}

TEST(MagmapCsvTest, UnknownStartAndEmptyLogRoundTrip) {
  SensorLog log;
  log.axes = AxisConvention::kUnknown;
  const std::string path = ScratchPath("empty.csv");
  WriteMagmapCsv(log, path);
  const SensorLog back = ReadLog(path);
  EXPECT_TRUE(std::isnan(back.start_unix_s));
  EXPECT_TRUE(back.Empty());
  EXPECT_TRUE(back.problems.empty()) << ProblemList(back);
}

TEST(MagmapCsvTest, WriterFollowsTheDocumentedLayout) {
  SensorLog log;
  log.start_unix_s = 1700000000.5;
  log.axes = AxisConvention::kAndroid;
  log.device = "d";
  log.acc_mps2.push_back({0.5, Eigen::Vector3d(0.1, -0.2, 9.8)});
  log.gyro_radps.push_back({0.25, Eigen::Vector3d(0.0, 1.0, -1.0)});
  PressureSample p;
  p.t_s = 0.75;
  p.pressure_hPa = 1013.25;
  log.pressure.push_back(p);
  const std::string path = ScratchPath("layout.csv");
  WriteMagmapCsv(log, path);
  const std::vector<std::string> lines = Lines(ReadText(path));
  ASSERT_GE(lines.size(), 4u);
  EXPECT_EQ(lines[0], "# magmap-log v1");
  EXPECT_EQ(lines[1], "# start_unix_s: 1700000000.5");
  EXPECT_EQ(lines[2], "# start_utc: 2023-11-14T22:13:20.500000Z");
  // Rows merged in time order, shortest numbers, empty optional field.
  EXPECT_EQ(lines[lines.size() - 3], "gyro,0.25,0,1,-1");
  EXPECT_EQ(lines[lines.size() - 2], "acc,0.5,0.1,-0.2,9.8");
  EXPECT_EQ(lines[lines.size() - 1], "pressure,0.75,1013.25,");
}

TEST(MagmapCsvTest, ReadsHandWrittenRowsAndMetadata) {
  const std::string path =
      WriteScratch("hand.csv", std::string(kHead) +
                                   "acc,0,0.1,0.2,9.8\r\n"  // CRLF tolerated
                                   "pressure,0.1,1000\n"    // temperature column omitted
                                   "gnss,1,46.5,6.5,,,,,,\n"
                                   "ref,2,,,10,-5,,,\"a, \"\"b\"\"\"\n"
                                   "orient,3,1,0,0,0\n"
                                   "future_sensor,4,1,2\n");
  const SensorLog log = ReadLog(path, Csv());
  EXPECT_TRUE(log.problems.empty()) << ProblemList(log);
  EXPECT_EQ(log.device, "unit test");
  EXPECT_EQ(log.axes, AxisConvention::kAndroid);
  EXPECT_TRUE(log.mag_calibrated);
  EXPECT_EQ(log.start_unix_s, 1700000000.25);
  ASSERT_EQ(log.acc_mps2.size(), 1u);
  EXPECT_EQ(log.acc_mps2[0].v.z(), 9.8);
  ASSERT_EQ(log.pressure.size(), 1u);
  EXPECT_TRUE(std::isnan(log.pressure[0].temperature_C));
  ASSERT_EQ(log.gnss.size(), 1u);
  EXPECT_EQ(log.gnss[0].satellites, -1);
  EXPECT_TRUE(std::isnan(log.gnss[0].height_m));
  ASSERT_EQ(log.reference.size(), 1u);
  EXPECT_FALSE(log.reference[0].has_latlon);
  EXPECT_TRUE(log.reference[0].has_local);
  EXPECT_FALSE(log.reference[0].has_floor);
  EXPECT_EQ(log.reference[0].label, "a, \"b\"");
  EXPECT_EQ(log.skipped_tags.at("future_sensor"), 1u);
}

TEST(MagmapCsvTest, StartUtcIsUsedWithoutStartUnix) {
  const std::string path = WriteScratch(
      "utc.csv", "# magmap-log v1\n# start_utc: 2023-11-14T22:13:20.5Z\nacc,0,0,0,9.8\n");
  EXPECT_EQ(ReadLog(path).start_unix_s, 1700000000.5);
}

TEST(MagmapCsvTest, RefusesOtherFilesAndVersions) {
  const std::string other = WriteScratch("notcsv.csv", "time,ax,ay,az\n0,1,2,3\n");
  try {
    ReadLog(other, Csv());
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_EQ(e.line(), 1u);
    EXPECT_NE(std::string(e.what()).find("magmap-log v1"), std::string::npos);
  }
  const std::string v2 = WriteScratch("v2.csv", "# magmap-log v2\nacc,0,0,0,9.8\n");
  EXPECT_THROW(ReadLog(v2), InputError);
  const std::string layout =
      WriteScratch("layout_bad.csv", "# magmap-log v1\n# layout acc: t_s,z_mps2,y_mps2,x_mps2\n");
  try {
    ReadLog(layout);
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_EQ(e.line(), 2u);
    EXPECT_EQ(e.field(), "acc");
  }
}

TEST(MagmapCsvTest, BadRowsAreSkippedWithTheirLineAndGoodRowsKept) {
  const std::string path =
      WriteScratch("bad.csv", std::string(kHead) +        // lines 1-6
                                  "acc,0.00,0,0,9.8\n"    // 7 good
                                  "acc,0.01,0,0\n"        // 8 too few fields
                                  "acc,0.02,0,x,9.8\n"    // 9 not a number
                                  "acc,0.03,0,nan,9.8\n"  // 10 NaN
                                  "acc,0.04,0,0,9.8\n"    // 11 good
                                  "gnss,1,95,6,,,,,,\n"   // 12 latitude out of range
                                  "ref,2,46,,,,,,\n"      // 13 lat without lon
                                  "#comment\n"            // 14
                                  "garbage line\n"        // 15
                                  "acc,0.05,0,0,9.8");    // 16 good, no final newline
  const SensorLog log = ReadLog(path, Csv());
  ASSERT_EQ(log.acc_mps2.size(), 3u) << ProblemList(log);
  EXPECT_EQ(log.acc_mps2[2].t_s, 0.05);
  const LogProblem* fields = FindProblem(log, "malformed");
  ASSERT_NE(fields, nullptr);
  EXPECT_EQ(fields->line, 8u);
  EXPECT_EQ(fields->field, "acc");
  const LogProblem* nan = FindProblem(log, "nan");
  ASSERT_NE(nan, nullptr);
  EXPECT_EQ(nan->line, 10u);
  EXPECT_EQ(nan->field, "acc.y");
  EXPECT_TRUE(HasProblem(log, "malformed", "acc.y"));  // line 9
  EXPECT_TRUE(HasProblem(log, "malformed", "gnss.lat_deg"));
  EXPECT_TRUE(HasProblem(log, "malformed", "ref"));
  EXPECT_TRUE(HasProblem(log, "malformed", "sensor"));
  EXPECT_EQ(FindProblem(log, "truncated"), nullptr) << "a good last line is not truncated";
}

TEST(MagmapCsvTest, TruncatedLastLineIsReportedAsSuch) {
  const std::string path =
      WriteScratch("trunc.csv", std::string(kHead) + "acc,0,0,0,9.8\nacc,0.01,0,0");
  const SensorLog log = ReadLog(path);
  EXPECT_EQ(log.acc_mps2.size(), 1u);
  const LogProblem* p = FindProblem(log, "truncated");
  ASSERT_NE(p, nullptr) << ProblemList(log);
  EXPECT_EQ(p->line, 8u);
}

}  // namespace
}  // namespace magmap::test
