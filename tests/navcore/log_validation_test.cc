// ValidateLog() and the readers' shared policy on crafted logs: time order,
// duplicates, NaN, gaps, saturation, wrong units, strict mode; plus the
// problem sink's merging and the statistics helpers.
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <string>

#include "magmap/navcore/errors.h"
#include "magmap/navcore/log_io.h"
#include "navcore/log_test_util.h"

namespace magmap::test {
namespace {

// A clean 50 Hz walking-like log of n samples in the project's CSV text.
std::string CleanCsv(std::size_t n, double acc_scale = 1.0, double mag_scale = 1.0) {
  std::mt19937 rng(42);
  std::normal_distribution<double> noise(0.0, 1.0);
  std::string s = "# magmap-log v1\n";
  for (std::size_t i = 0; i < n; ++i) {
    const double t = 0.02 * static_cast<double>(i);
    char buf[256];
    std::snprintf(buf, sizeof(buf), "acc,%.3f,%.5f,%.5f,%.5f\n", t,
                  acc_scale * (0.5 * std::sin(11.0 * t) + 0.05 * noise(rng)),
                  acc_scale * (0.3 * std::cos(11.0 * t) + 0.05 * noise(rng)),
                  acc_scale * (9.81 + std::sin(22.0 * t) + 0.05 * noise(rng)));
    s += buf;
    std::snprintf(buf, sizeof(buf), "gyro,%.3f,%.5f,%.5f,%.5f\n", t, 0.2 * std::sin(11.0 * t),
                  0.01 * noise(rng), 0.1 * noise(rng));
    s += buf;
    std::snprintf(buf, sizeof(buf), "mag,%.3f,%.3f,%.3f,%.3f\n", t,
                  mag_scale * (20.0 + 0.4 * noise(rng)), mag_scale * (5.0 + 0.4 * noise(rng)),
                  mag_scale * (-40.0 + 0.4 * noise(rng)));
    s += buf;
  }
  return s;
}

SensorLog ReadCsvText(const std::string& name, const std::string& text, bool strict = false) {
  ReadOptions o;
  o.strict = strict;
  return ReadLog(WriteScratch(name, text), o);
}

TEST(LogValidationTest, CleanLogHasNoProblems) {
  const SensorLog log = ReadCsvText("clean.csv", CleanCsv(500));
  EXPECT_TRUE(log.problems.empty()) << ProblemList(log);
  EXPECT_EQ(log.acc_mps2.size(), 500u);
}

TEST(LogValidationTest, NonMonotonicSamplesAreKeptSortedAndReportedWithTheLine) {
  const SensorLog log = ReadCsvText("nonmono.csv",
                                    "# magmap-log v1\n"
                                    "acc,0.00,0,0,9.8\n"
                                    "acc,0.02,0,0,9.8\n"
                                    "acc,0.01,1,0,9.8\n"  // line 4
                                    "acc,0.03,0,0,9.8\n");
  ASSERT_EQ(log.acc_mps2.size(), 4u);
  EXPECT_EQ(log.acc_mps2[1].t_s, 0.01);
  EXPECT_EQ(log.acc_mps2[1].v.x(), 1.0);
  const LogProblem* p = FindProblem(log, "non_monotonic");
  ASSERT_NE(p, nullptr);
  EXPECT_EQ(p->line, 4u);
  EXPECT_EQ(p->field, "acc");
  EXPECT_EQ(log.problems.size(), 1u) << "reported once, by the reader: " << ProblemList(log);
}

TEST(LogValidationTest, IdenticalDuplicateIsDroppedDifferentOneKept) {
  const SensorLog log = ReadCsvText("dup.csv",
                                    "# magmap-log v1\n"
                                    "gyro,0.00,0.1,0.2,0.3\n"
                                    "gyro,0.00,0.1,0.2,0.3\n"  // line 3: the same reading again
                                    "gyro,0.01,0.1,0.2,0.3\n"
                                    "gyro,0.01,0.5,0.2,0.3\n");  // line 5: same time, other values
  ASSERT_EQ(log.gyro_radps.size(), 3u);
  const LogProblem* dup = FindProblem(log, "duplicate");
  ASSERT_NE(dup, nullptr);
  EXPECT_EQ(dup->line, 3u);
  const LogProblem* same_time = FindProblem(log, "duplicate_time");
  ASSERT_NE(same_time, nullptr);
  EXPECT_EQ(same_time->line, 5u);
}

TEST(LogValidationTest, InMemoryLogsAreCheckedToo) {
  // A log built in memory (no lines): unsorted, a duplicate after sorting,
  // a NaN sample.
  SensorLog log;
  log.mag_uT = {{0.2, Eigen::Vector3d(1, 2, 3)},
                {0.1, Eigen::Vector3d(1, 2, 3)},
                {0.2, Eigen::Vector3d(1, 2, 3)},
                {0.3, Eigen::Vector3d(NAN, 2, 3)}};
  ProblemSink sink("memory", false, &log.problems);
  ValidateLog(log, sink, ReadOptions{});
  ASSERT_EQ(log.mag_uT.size(), 2u);
  EXPECT_EQ(log.mag_uT[0].t_s, 0.1);
  EXPECT_EQ(log.mag_uT[1].t_s, 0.2);
  EXPECT_TRUE(HasProblem(log, "nan", "mag"));
  EXPECT_TRUE(HasProblem(log, "non_monotonic", "mag"));
  EXPECT_TRUE(HasProblem(log, "duplicate", "mag"));
}

TEST(LogValidationTest, TimesAndValuesNoSensorGivesAreRemoved) {
  // A time typed 1e9 (had hung the time-window loops downstream, the
  // stream sorted it to its end), a time of -1e300, and a gyro of 1e308
  // rad/s (had turned the trajectory into NaN): removed and reported; the
  // edge cases at the limits are kept.
  std::string text = CleanCsv(200);
  text += "gyro,1e9,0.1,0.0,0.0\n";
  text += "gyro,-1e300,0.1,0.0,0.0\n";
  text += "gyro,2.005,1e308,0.0,0.0\n";
  text += "acc,2.005,0.0,0.0,9807\n";    // 1 g in mm/s^2 (the unit check's case): kept
  text += "mag,2.005,1e7,0.0,0.0\n";     // 10 T: kept
  const SensorLog log = ReadCsvText("range.csv", text);
  EXPECT_EQ(log.gyro_radps.size(), 200u);
  EXPECT_EQ(log.acc_mps2.size(), 201u);
  EXPECT_EQ(log.mag_uT.size(), 201u);
  EXPECT_TRUE(HasProblem(log, "range", "gyro"));
  EXPECT_FALSE(HasProblem(log, "range", "acc"));
  EXPECT_FALSE(HasProblem(log, "range", "mag"));
  EXPECT_LT(log.gyro_radps.back().t_s, 5.0);
  EXPECT_GT(log.gyro_radps.front().t_s, -1.0);
  // --strict stops at it (the bad value the only problem of this log).
  try {
    ReadCsvText("range_strict.csv", CleanCsv(200) + "gyro,4.0,1e308,0.0,0.0\n", true);
    ADD_FAILURE() << "accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("range"), std::string::npos) << e.what();
  }
  // Absolute times (a column map's time_origin: zero, here Unix seconds)
  // are judged against the stream's median: kept.
  std::string unix_text = "# magmap-log v1\n";
  for (int i = 0; i < 50; ++i)
    unix_text += "gyro," + std::to_string(1.7e9 + 0.02 * i) + ",0.1,0.0,0.0\n";
  EXPECT_EQ(ReadCsvText("unix.csv", unix_text).gyro_radps.size(), 50u);
}

TEST(LogValidationTest, GapIsReported) {
  std::string text = CleanCsv(200);
  // 3 s without any sample (150 periods of 20 ms) after t = 3.98 s.
  std::string tail;
  for (int i = 0; i < 50; ++i) {
    char buf[128];
    std::snprintf(buf, sizeof(buf), "acc,%.3f,0.1,0.2,9.8\n", 7.0 + 0.02 * i);
    tail += buf;
  }
  const SensorLog log = ReadCsvText("gap.csv", text + tail);
  const LogProblem* p = FindProblem(log, "gap");
  ASSERT_NE(p, nullptr) << ProblemList(log);
  EXPECT_EQ(p->field, "acc");
  EXPECT_EQ(p->count, 1u);
  const StreamTiming t = ComputeStreamTiming(StreamTimes(log.acc_mps2), 5.0);
  EXPECT_EQ(t.gaps, 1u);
  EXPECT_NEAR(t.longest_gap_s, 7.0 - 3.98, 1e-9);
  EXPECT_NEAR(t.first_gap_t_s, 3.98, 1e-9);
  EXPECT_NEAR(t.median_period_s, 0.02, 1e-9);
}

TEST(LogValidationTest, SaturatedAccelerometerIsReported) {
  // +-2 g range: 19.6133 m/s^2, held for 8 samples during an impact.
  std::string text = CleanCsv(300);
  for (int i = 0; i < 8; ++i) {
    char buf[128];
    std::snprintf(buf, sizeof(buf), "acc,%.3f,0.1,0.2,19.6133\n", 6.0 + 0.02 * i);
    text += buf;
  }
  const SensorLog log = ReadCsvText("sat.csv", text);
  const LogProblem* p = FindProblem(log, "saturated");
  ASSERT_NE(p, nullptr) << ProblemList(log);
  EXPECT_EQ(p->field, "acc");
  EXPECT_EQ(p->count, 8u);
  EXPECT_NE(p->message.find("axis z"), std::string::npos) << p->message;
}

TEST(LogValidationTest, DeviceAtRestIsNotSaturated) {
  std::string text = "# magmap-log v1\n";
  for (int i = 0; i < 100; ++i) text += "acc," + std::to_string(0.02 * i) + ",0,0,9.81\n";
  const SensorLog log = ReadCsvText("rest.csv", text);
  EXPECT_EQ(FindProblem(log, "saturated"), nullptr) << ProblemList(log);
}

TEST(LogValidationTest, MagnetometerInNanoteslaIsRecognised) {
  const SensorLog log = ReadCsvText("nt.csv", CleanCsv(100, 1.0, 1000.0));
  const LogProblem* p = FindProblem(log, "unit");
  ASSERT_NE(p, nullptr) << ProblemList(log);
  EXPECT_EQ(p->field, "mag");
  EXPECT_NE(p->message.find("looks like nT; the earth field is 25-65 uT"), std::string::npos)
      << p->message;
}

TEST(LogValidationTest, MagnetometerInGaussIsRecognised) {
  const SensorLog log = ReadCsvText("gauss.csv", CleanCsv(100, 1.0, 0.01));
  ASSERT_TRUE(HasProblem(log, "unit", "mag")) << ProblemList(log);
  EXPECT_NE(FindProblem(log, "unit")->message.find("gauss"), std::string::npos);
}

TEST(LogValidationTest, AccelerometerInGIsRecognised) {
  const SensorLog log = ReadCsvText("g.csv", CleanCsv(100, 1.0 / 9.80665));
  const LogProblem* p = FindProblem(log, "unit");
  ASSERT_NE(p, nullptr) << ProblemList(log);
  EXPECT_EQ(p->field, "acc");
  EXPECT_NE(p->message.find("looks like g"), std::string::npos) << p->message;
}

TEST(LogValidationTest, GyroscopeInDegreesPerSecondIsRecognised) {
  std::string text = "# magmap-log v1\n";
  for (int i = 0; i < 100; ++i)
    text +=
        "gyro," + std::to_string(0.02 * i) + "," + std::to_string(90.0 * std::sin(i)) + ",0,0\n";
  const SensorLog log = ReadCsvText("dps.csv", text);
  ASSERT_TRUE(HasProblem(log, "unit", "gyro")) << ProblemList(log);
}

TEST(LogValidationTest, PressureInPascalIsRecognised) {
  std::string text = "# magmap-log v1\n";
  for (int i = 0; i < 20; ++i) text += "pressure," + std::to_string(0.1 * i) + ",97684\n";
  const SensorLog log = ReadCsvText("pa.csv", text);
  ASSERT_TRUE(HasProblem(log, "unit", "pressure")) << ProblemList(log);
  EXPECT_NE(FindProblem(log, "unit")->message.find("Pa"), std::string::npos);
}

TEST(LogValidationTest, StrictModeThrowsAtTheFirstProblemWithLineAndField) {
  const std::string text = "# magmap-log v1\nacc,0,0,0,9.8\nacc,0.01,0,inf,9.8\nacc,0.02,0,x,9.8\n";
  try {
    ReadCsvText("strict.csv", text, /*strict=*/true);
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_EQ(e.line(), 3u);
    EXPECT_EQ(e.field(), "acc.y");
    EXPECT_NE(std::string(e.what()).find("strict.csv:3: field 'acc.y'"), std::string::npos)
        << e.what();
  }
  // Validation findings also stop a strict read.
  EXPECT_THROW(ReadCsvText("strict_nt.csv", CleanCsv(100, 1.0, 1000.0), true), InputError);
  EXPECT_NO_THROW(ReadCsvText("strict_ok.csv", CleanCsv(100), true));
}

TEST(ProblemSinkTest, MergesConsecutiveRepeatsAndKeepsTheFirstLine) {
  std::vector<LogProblem> out;
  ProblemSink sink("f.txt", false, &out);
  sink.Report(10, "acc", "malformed", "first");
  sink.Report(11, "acc", "malformed", "second");
  sink.Report(12, "gyro", "malformed", "third");
  sink.Report(13, "acc", "malformed", "fourth");
  sink.Report(0, "acc", "gap", "gaps", 7);
  ASSERT_EQ(out.size(), 4u);
  EXPECT_EQ(out[0].line, 10u);
  EXPECT_EQ(out[0].count, 2u);
  EXPECT_EQ(out[0].message, "first");
  EXPECT_EQ(out[2].line, 13u);
  EXPECT_EQ(out[3].count, 7u);
  EXPECT_EQ(out[3].file, "f.txt");
}

TEST(ProblemSinkTest, ListStaysBoundedUnderAlternatingProblems) {
  std::vector<LogProblem> out;
  ProblemSink sink("f.txt", false, &out);
  for (std::size_t i = 0; i < 100000; ++i)
    sink.Report(i + 1, i % 2 ? "acc" : "gyro", "malformed", "bad");
  EXPECT_LE(out.size(), ProblemSink::kMaxEntries);
  std::size_t total = 0;
  for (const LogProblem& p : out) total += p.count;
  EXPECT_EQ(total, 100000u);
}

TEST(ProblemSinkTest, StrictThrowsInputError) {
  std::vector<LogProblem> out;
  ProblemSink sink("f.txt", true, &out);
  EXPECT_THROW(sink.Report(3, "acc", "nan", "bad"), InputError);
  EXPECT_TRUE(out.empty());
}

TEST(LogStatsTest, NormStatsAndTimingOfSmallStreams) {
  const std::vector<Vec3Sample> v = {{0.0, Eigen::Vector3d(3, 4, 0)},
                                     {0.1, Eigen::Vector3d(0, 0, 1)},
                                     {0.2, Eigen::Vector3d(0, 0, 2)}};
  const NormStats n = ComputeNormStats(v);
  EXPECT_EQ(n.min, 1.0);
  EXPECT_EQ(n.median, 2.0);
  EXPECT_EQ(n.max, 5.0);
  EXPECT_TRUE(std::isnan(ComputeNormStats({}).median));
  const StreamTiming one = ComputeStreamTiming({5.0}, 5.0);
  EXPECT_EQ(one.count, 1u);
  EXPECT_EQ(one.rate_hz, 0.0);
  const StreamTiming t = ComputeStreamTiming({0.0, 0.5, 1.0}, 5.0);
  EXPECT_DOUBLE_EQ(t.rate_hz, 2.0);
}

}  // namespace
}  // namespace magmap::test
