// Format names, detection from content, and ReadLog()'s errors.
#include "magmap/navcore/log_io.h"

#include <gtest/gtest.h>

#include <string>

#include "magmap/navcore/errors.h"
#include "navcore/log_test_util.h"
#include "test_paths.h"

namespace magmap::test {
namespace {

TEST(LogIoTest, FormatNamesRoundTrip) {
  for (LogFormat f : {LogFormat::kAuto, LogFormat::kMagmapCsv, LogFormat::kIpin,
                      LogFormat::kIlc2020, LogFormat::kNmea, LogFormat::kGpx, LogFormat::kColumns})
    EXPECT_EQ(ParseLogFormat(LogFormatName(f), "--format"), f);
  EXPECT_EQ(ParseLogFormat("magmap-csv", "--format"), LogFormat::kMagmapCsv);
  try {
    ParseLogFormat("xlsx", "--from");
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_EQ(e.field(), "--from");
    EXPECT_NE(std::string(e.what()).find("xlsx"), std::string::npos);
  }
}

TEST(LogIoTest, DetectsEachFormatFromContent) {
  struct Case {
    const char* text;
    LogFormat expected;
  };
  const Case cases[] = {
      {"# magmap-log v1\n", LogFormat::kMagmapCsv},
      {"\xEF\xBB\xBF# magmap-log v1\n", LogFormat::kMagmapCsv},
      {"% LogFile created by the 'GetSensorData' App\n", LogFormat::kIpin},
      {"ACCE;0.1;100.2;0;0;9.8;3\n", LogFormat::kIpin},
      {"#\tstartTime:1574561832944\n", LogFormat::kIlc2020},
      {"1574561832950\tTYPE_ACCELEROMETER\t0\t0\t9.8\t3\n", LogFormat::kIlc2020},
      {"$GPGSV,1,1,00*79\n$GPGGA,123519,4807.038,N,01131.000,E,1,08,0.9,545.4,M,46.9,M,,*47\n",
       LogFormat::kNmea},
      {"$GNRMC,123519,A,4807.038,N,01131.000,E,022.4,084.4,230394,003.1,W*6A\n", LogFormat::kNmea},
      {"<?xml version=\"1.0\"?>\n<gpx version=\"1.1\">\n", LogFormat::kGpx},
      {"  <gpx version=\"1.1\">\n", LogFormat::kGpx},
      {"time,ax,ay,az\n0,1,2,3\n", LogFormat::kAuto},  // a column-map CSV: not detectable
      {"", LogFormat::kAuto},
  };
  int i = 0;
  for (const Case& c : cases) {
    const std::string path = WriteScratch("detect" + std::to_string(i++), c.text);
    EXPECT_EQ(DetectLogFormat(path), c.expected) << c.text;
  }
  EXPECT_EQ(DetectLogFormat(SharedDataPath(
                "real/ipin2023_t3/logfiles/IPIN2023_T3_TrainingTrial01_repetition01.txt")),
            LogFormat::kIpin);
  EXPECT_EQ(DetectLogFormat(SharedDataPath(
                "real/ilc2020_msft/data/site1/F1/path_data_files/5dd9ef829191710006b5707a.txt")),
            LogFormat::kIlc2020);
}

TEST(LogIoTest, UndetectableFormatAsksForFormat) {
  const std::string path = WriteScratch("undetectable.csv", "time,ax,ay,az\n0,1,2,3\n");
  try {
    ReadLog(path);
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_EQ(e.file(), path);
    EXPECT_NE(std::string(e.what()).find("--format"), std::string::npos);
  }
}

TEST(LogIoTest, MissingFileOrDirectoryIsAnInputErrorNamingIt) {
  for (const std::string& path : {std::string("/nonexistent/dir/log.txt"), ::testing::TempDir()}) {
    for (LogFormat f :
         {LogFormat::kAuto, LogFormat::kMagmapCsv, LogFormat::kIpin, LogFormat::kIlc2020}) {
      ReadOptions o;
      o.format = f;
      try {
        ReadLog(path, o);
        FAIL() << "expected InputError for " << path;
      } catch (const InputError& e) {
        EXPECT_EQ(e.file(), path);
      }
    }
  }
}

TEST(LogIoTest, WriterFailureIsARuntimeErrorAndLeavesNoFile) {
  EXPECT_THROW(WriteMagmapCsv(SensorLog{}, "/nonexistent/dir/out.csv"), RuntimeError);
  EXPECT_THROW(WriteIpinLog(SensorLog{}, "/nonexistent/dir/out.txt"), RuntimeError);
}

}  // namespace
}  // namespace magmap::test
