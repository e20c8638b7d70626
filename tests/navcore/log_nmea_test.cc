// Tests of the NMEA 0183 reader through ReadLog: GGA + RMC merged by epoch,
// the date and the midnight wrap, checksums, truncated and malformed
// sentences, strict mode, and a generated-input property test (random
// mutations never crash the reader and never cost a good sentence its fix).
#include <gtest/gtest.h>

#include <cctype>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <random>
#include <string>
#include <vector>

#include "magmap/navcore/errors.h"
#include "magmap/navcore/log_io.h"
#include "magmap/navcore/time.h"
#include "test_paths.h"

namespace magmap {
namespace {

constexpr double kKnot_mps = 1852.0 / 3600.0;
// Coordinates are written to 1e-4 arc minutes (~0.2 m); the parse is exact
// up to floating-point rounding.
constexpr double kDegTol = 1e-9;
constexpr double kTimeTol_s = 1e-6;

// "$" + body + "*" + the XOR checksum of body in hex.
std::string Sentence(const std::string& body) {
  unsigned x = 0;
  for (char c : body) x ^= static_cast<unsigned char>(c);
  char buf[8];
  std::snprintf(buf, sizeof buf, "*%02X", x);
  return "$" + body + buf;
}

std::string WriteTemp(const std::string& name, const std::string& text) {
  const std::string path = ::testing::TempDir() + "/magmap_nmea_" + name;
  std::ofstream(path, std::ios::binary) << text;
  return path;
}

SensorLog ReadNmeaText(const std::string& name, const std::string& text, bool strict = false) {
  ReadOptions o;
  o.format = LogFormat::kNmea;
  o.strict = strict;
  return ReadLog(WriteTemp(name, text), o);
}

const LogProblem* FindProblem(const SensorLog& log, const std::string& kind) {
  for (const LogProblem& p : log.problems) {
    if (p.kind == kind) return &p;
  }
  return nullptr;
}

TEST(NmeaReader, ReadsTheCraftedWalkWithKnownValues) {
  ReadOptions o;  // detection from content
  const SensorLog log = ReadLog(test::SourcePath("tests/data/logs/walk.nmea"), o);
  EXPECT_EQ(log.format, "nmea");
  ASSERT_EQ(log.gnss.size(), 4u);
  EXPECT_TRUE(log.problems.empty()) << log.problems.front().message;

  // Epoch 1: RMC + GGA at 23:59:58 on 2023-12-31.
  const GnssFix& a = log.gnss[0];
  EXPECT_NEAR(a.t_s, 0.0, kTimeTol_s);
  EXPECT_NEAR(a.lat_deg, 46.0 + 31.1460 / 60.0, kDegTol);
  EXPECT_NEAR(a.lon_deg, 6.0 + 34.0080 / 60.0, kDegTol);
  EXPECT_NEAR(a.height_m, 400.0 + 48.5, 1e-9);  // MSL altitude + geoid separation
  EXPECT_EQ(a.satellites, 8);
  EXPECT_NEAR(a.hdop, 0.9, 1e-12);
  EXPECT_NEAR(a.speed_mps, 1.944 * kKnot_mps, 1e-12);
  EXPECT_NEAR(a.course_deg, 45.0, 1e-12);
  const double day = static_cast<double>(DaysFromCivil(CivilDate{2023, 12, 31}));
  EXPECT_NEAR(log.start_unix_s, day * 86400.0 + 23 * 3600 + 59 * 60 + 58, kTimeTol_s);

  // Epoch 3 is after midnight (the date of its RMC says 2024-01-01).
  const GnssFix& c = log.gnss[2];
  EXPECT_NEAR(c.t_s, 2.0, kTimeTol_s);
  EXPECT_EQ(c.satellites, 9);
  EXPECT_NEAR(c.course_deg, 90.5, 1e-12);
  EXPECT_NEAR(c.speed_mps, 2.0 * kKnot_mps, 1e-12);

  // Epoch 4: GGA only, southern and western hemispheres; no RMC speed.
  const GnssFix& d = log.gnss[3];
  EXPECT_NEAR(d.t_s, 3.0, kTimeTol_s);
  EXPECT_NEAR(d.lat_deg, -(33.0 + 54.5 / 60.0), kDegTol);
  EXPECT_NEAR(d.lon_deg, -(151.0 + 12.0 / 60.0), kDegTol);
  EXPECT_NEAR(d.height_m, 12.0 - 20.0, 1e-9);
  EXPECT_TRUE(std::isnan(d.speed_mps));

  // Sentences that are not read are counted, not reported.
  EXPECT_EQ(log.skipped_tags.at("NMEA:GSV"), 1u);
  EXPECT_EQ(log.skipped_tags.at("NMEA:GSA"), 1u);
  EXPECT_EQ(log.skipped_tags.at("NMEA:VTG"), 1u);
  EXPECT_EQ(log.skipped_tags.at("NMEA:PUBX"), 1u);
}

TEST(NmeaReader, BadChecksumIsReportedWithItsLineAndTheOthersKept) {
  std::string bad = Sentence("GPGGA,120001.00,4631.1460,N,00634.0080,E,1,08,0.9,400.0,M,48.5,M,,");
  bad[20] = bad[20] == '1' ? '2' : '1';  // one digit of the latitude flipped in transit
  const std::string text =
      Sentence("GPGGA,120000.00,4631.1460,N,00634.0080,E,1,08,0.9,400.0,M,48.5,M,,") + "\n" +
      bad + "\n" +
      Sentence("GPGGA,120002.00,4631.1460,N,00634.0080,E,1,08,0.9,400.0,M,48.5,M,,") + "\n";
  const SensorLog log = ReadNmeaText("checksum.nmea", text);
  ASSERT_EQ(log.gnss.size(), 2u);
  EXPECT_NEAR(log.gnss[1].t_s, 2.0, kTimeTol_s);
  const LogProblem* p = FindProblem(log, "checksum");
  ASSERT_NE(p, nullptr);
  EXPECT_EQ(p->line, 2u);
  EXPECT_EQ(p->field, "checksum");
  // Without any RMC there is no date, so no absolute time.
  EXPECT_TRUE(std::isnan(log.start_unix_s));
}

TEST(NmeaReader, TruncatedSentencesAreReported) {
  const std::string full =
      Sentence("GPRMC,120000.00,A,4631.1460,N,00634.0080,E,1.0,10.0,010524,,,A");
  // A sentence cut in the middle (no checksum), one with its fields cut but
  // a valid checksum, and a file that ends inside the last sentence.
  const std::string text = full + "\n" + full.substr(0, 30) + "\n" +
                           Sentence("GPGGA,120001.00,4631.1460,N") + "\n" + full.substr(0, 50);
  const SensorLog log = ReadNmeaText("truncated.nmea", text);
  ASSERT_EQ(log.gnss.size(), 1u);
  ASSERT_EQ(log.problems.size(), 3u);
  EXPECT_EQ(log.problems[0].line, 2u);
  EXPECT_EQ(log.problems[0].kind, "checksum");
  EXPECT_EQ(log.problems[1].line, 3u);
  EXPECT_EQ(log.problems[1].kind, "truncated");
  EXPECT_EQ(log.problems[1].field, "GGA");
  EXPECT_EQ(log.problems[2].line, 4u);
  EXPECT_EQ(log.problems[2].kind, "truncated");  // the file ends inside this line
}

TEST(NmeaReader, WrongFieldsAreReportedByName) {
  const std::string text =
      Sentence("GPGGA,120000.00,46x1.1460,N,00634.0080,E,1,08,0.9,400.0,M,48.5,M,,") + "\n" +
      Sentence("GPGGA,120001.00,4631.1460,Q,00634.0080,E,1,08,0.9,400.0,M,48.5,M,,") + "\n" +
      Sentence("GPGGA,120002.00,4631.1460,N,00634.0080,E,1,08,nan,400.0,M,48.5,M,,") + "\n" +
      Sentence("GPRMC,120003.00,A,4631.1460,N,00634.0080,E,1.0,10.0,320524,,,A") + "\n" +
      Sentence("GPGGA,126000.00,4631.1460,N,00634.0080,E,1,08,0.9,400.0,M,48.5,M,,") + "\n" +
      Sentence("GPGGA,120005.00,9131.1460,N,00634.0080,E,1,08,0.9,400.0,M,48.5,M,,") + "\n" +
      Sentence("GPGGA,120006.00,4631.1460,N,00634.0080,E,1,08,0.9,400.0,F,48.5,M,,") + "\n" +
      Sentence("GPGGA,120007.00,4631.1460,N,00634.0080,E,1,08,0.9,400.0,M,48.5,M,,") + "\n";
  const SensorLog log = ReadNmeaText("fields.nmea", text);
  ASSERT_EQ(log.gnss.size(), 1u);
  const std::vector<std::pair<std::string, std::string>> want = {
      {"GGA.lat", "malformed"}, {"GGA.ns", "malformed"},  {"GGA.hdop", "nan"},
      {"RMC.date", "malformed"}, {"GGA.time", "malformed"}, {"GGA.lat", "range"},
      {"GGA.unit", "unit"}};
  ASSERT_EQ(log.problems.size(), want.size());
  for (std::size_t i = 0; i < want.size(); ++i) {
    EXPECT_EQ(log.problems[i].line, i + 1);
    EXPECT_EQ(log.problems[i].field, want[i].first) << "line " << i + 1;
    EXPECT_EQ(log.problems[i].kind, want[i].second) << "line " << i + 1;
  }
}

TEST(NmeaReader, NoFixAndMissingGeoidSeparation) {
  const std::string text =
      Sentence("GPGGA,120000.00,,,,,0,00,99.9,,,,,,") + "\n" +
      Sentence("GPRMC,120000.00,V,,,,,,,010524,,,N") + "\n" +
      Sentence("GPGGA,120001.00,4631.1460,N,00634.0080,E,1,05,2.0,400.0,M,,,,") + "\n";
  const SensorLog log = ReadNmeaText("nofix.nmea", text);
  EXPECT_TRUE(log.problems.empty());
  ASSERT_EQ(log.gnss.size(), 1u);
  // The ellipsoidal height needs the geoid separation; without it, unknown.
  EXPECT_TRUE(std::isnan(log.gnss[0].height_m));
  EXPECT_EQ(log.skipped_tags.at("NMEA:GGA no fix"), 1u);
  EXPECT_EQ(log.skipped_tags.at("NMEA:RMC no fix"), 1u);
}

TEST(NmeaReader, TimeGoingBackwardsIsReportedAndKept) {
  const std::string text =
      Sentence("GPGGA,120000.00,4631.1460,N,00634.0080,E,1,08,0.9,400.0,M,48.5,M,,") + "\n" +
      Sentence("GPGGA,120002.00,4631.1460,N,00634.0080,E,1,08,0.9,400.0,M,48.5,M,,") + "\n" +
      Sentence("GPGGA,120001.00,4631.1460,N,00634.0080,E,1,08,0.9,400.0,M,48.5,M,,") + "\n";
  const SensorLog log = ReadNmeaText("backwards.nmea", text);
  const LogProblem* p = FindProblem(log, "non_monotonic");
  ASSERT_NE(p, nullptr);
  EXPECT_EQ(p->line, 3u);
  EXPECT_EQ(p->field, "gnss");
  // Kept and put in order by the validation.
  ASSERT_EQ(log.gnss.size(), 3u);
  EXPECT_NEAR(log.gnss[1].t_s, 1.0, kTimeTol_s);
  EXPECT_NEAR(log.gnss[2].t_s, 2.0, kTimeTol_s);
}

TEST(NmeaReader, StrictStopsAtTheFirstProblemWithItsLine) {
  const std::string text =
      Sentence("GPGGA,120000.00,4631.1460,N,00634.0080,E,1,08,0.9,400.0,M,48.5,M,,") + "\n" +
      "$GPGGA,garbage*00\n";
  try {
    ReadNmeaText("strict.nmea", text, /*strict=*/true);
    FAIL() << "strict mode must throw";
  } catch (const InputError& e) {
    EXPECT_EQ(e.line(), 2u);
    EXPECT_EQ(e.field(), "checksum");
  }
}

TEST(NmeaReader, NonNmeaLinesAreReportedNotFatal) {
  const std::string text = "hello world\n\x01\x02\xff binary\n" +
                           Sentence("GPGGA,120000.00,4631.1460,N,00634.0080,E,1,08,0.9,400.0,M,48.5,M,,") +
                           "\n";
  ReadOptions o;
  o.format = LogFormat::kNmea;
  const SensorLog log = ReadLog(WriteTemp("junk.nmea", text), o);
  EXPECT_EQ(log.gnss.size(), 1u);
  ASSERT_FALSE(log.problems.empty());
  EXPECT_EQ(log.problems[0].kind, "malformed");
  EXPECT_EQ(log.problems[0].line, 1u);
}

// Property: random byte flips and truncations of generated sentences never
// crash the reader, and every epoch that kept at least one intact sentence
// still has its fix with its exact position (the checksum rejects every
// single-byte change, so no corrupted sentence can produce a fix).
TEST(NmeaReader, PropertyMutationsNeverCrashAndGoodSentencesAreKept) {
  std::mt19937 rng(20240501);
  constexpr int kRuns = 60;
  constexpr int kEpochs = 40;
  for (int run = 0; run < kRuns; ++run) {
    std::string text;
    std::vector<double> lat(kEpochs);
    std::vector<bool> intact(kEpochs, false);
    for (int e = 0; e < kEpochs; ++e) {
      const int s = 10 + e;  // 12:00:10 + e
      char t[16], la[16];
      std::snprintf(t, sizeof t, "1200%02d.00", s % 60);
      const double minutes = 30.0 + 0.001 * e;
      std::snprintf(la, sizeof la, "46%07.4f", minutes);
      lat[e] = 46.0 + std::stod(std::string(la).substr(2)) / 60.0;
      const std::string rmc = Sentence(std::string("GPRMC,") + t + ",A," + la +
                                       ",N,00634.0080,E,1.0,10.0,010524,,,A");
      const std::string gga = Sentence(std::string("GPGGA,") + t + "," + la +
                                       ",N,00634.0080,E,1,08,0.9,400.0,M,48.5,M,,");
      for (const std::string* line : {&rmc, &gga}) {
        std::string l = *line;
        // The first epoch stays intact: it anchors t = 0.
        const int what = e == 0 ? 0 : static_cast<int>(rng() % 4);
        if (what == 1) {
          const std::size_t pos = rng() % l.size();
          char c;
          do {
            c = static_cast<char>(rng() % 256);
            // A checksum digit changed only in case still reads the same.
          } while (c == l[pos] || c == '\n' || c == '\r' ||
                   (pos + 2 >= l.size() && std::tolower(static_cast<unsigned char>(c)) ==
                                               std::tolower(static_cast<unsigned char>(l[pos]))));
          l[pos] = c;
        } else if (what == 2) {
          l.resize(rng() % l.size());
        } else {
          intact[e] = true;
        }
        text += l + "\n";
      }
      if (rng() % 10 == 0) text += "\x7f\x80junk,,**\n";
    }
    ReadOptions o;
    o.format = LogFormat::kNmea;
    SensorLog log;
    ASSERT_NO_THROW(log = ReadLog(WriteTemp("prop.nmea", text), o)) << "run " << run;
    for (int e = 0; e < kEpochs; ++e) {
      const double t = static_cast<double>(e);
      bool found = false;
      for (const GnssFix& f : log.gnss) {
        if (std::fabs(f.t_s - t) < kTimeTol_s) {
          found = true;
          EXPECT_NEAR(f.lat_deg, lat[e], kDegTol) << "run " << run << " epoch " << e;
        }
      }
      EXPECT_EQ(found, intact[e]) << "run " << run << " epoch " << e;
    }
  }
}

}  // namespace
}  // namespace magmap
