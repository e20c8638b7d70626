// Tests of the GPX 1.1 reader through ReadLog: the hand-made track in
// tests/data/logs/walk.gpx as GNSS fixes and as reference positions, bad
// points (reported with their line, the others kept), truncated and non-GPX
// XML, strict mode, and a generated-input property test (truncations and
// byte flips never crash; every point that ends before the damage is kept).
#include <gtest/gtest.h>

#include <cmath>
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

constexpr double kDegTol = 1e-12;     // lat/lon are copied from the text
constexpr double kTimeTol_s = 1e-6;   // ISO times to the millisecond

std::string WriteTemp(const std::string& name, const std::string& text) {
  const std::string path = ::testing::TempDir() + "/magmap_gpx_" + name;
  std::ofstream(path, std::ios::binary) << text;
  return path;
}

SensorLog ReadGpxText(const std::string& name, const std::string& text, bool strict = false,
                      bool as_reference = false) {
  ReadOptions o;
  o.format = LogFormat::kGpx;
  o.strict = strict;
  o.gpx_as_reference = as_reference;
  return ReadLog(WriteTemp(name, text), o);
}

// A GPX document around the given track-segment body.
std::string Gpx(const std::string& trkseg_body) {
  return "<?xml version=\"1.0\"?>\n"
         "<gpx version=\"1.1\" creator=\"t\" xmlns=\"http://www.topografix.com/GPX/1/1\">\n"
         "<trk><trkseg>\n" +
         trkseg_body + "</trkseg></trk>\n</gpx>\n";
}

std::string Point(double lat, double lon, const std::string& time, const std::string& extra = "") {
  char buf[256];
  std::snprintf(buf, sizeof buf, "<trkpt lat=\"%.6f\" lon=\"%.6f\"><time>%s</time>%s</trkpt>\n",
                lat, lon, time.c_str(), extra.c_str());
  return buf;
}

TEST(GpxReader, ReadsTheHandMadeTrackAsGnssFixes) {
  const SensorLog log = ReadLog(test::SourcePath("tests/data/logs/walk.gpx"));  // detected
  EXPECT_EQ(log.format, "gpx");
  EXPECT_TRUE(log.problems.empty()) << log.problems.front().message;
  ASSERT_EQ(log.gnss.size(), 4u);
  const double day = static_cast<double>(DaysFromCivil(CivilDate{2024, 5, 1}));
  EXPECT_NEAR(log.start_unix_s, day * 86400.0 + 10 * 3600.0, kTimeTol_s);

  EXPECT_NEAR(log.gnss[0].lat_deg, 46.5191, kDegTol);
  EXPECT_NEAR(log.gnss[0].lon_deg, 6.5668, kDegTol);
  EXPECT_NEAR(log.gnss[0].height_m, 400.0, 1e-12);  // ele as given (no geoidheight)
  EXPECT_EQ(log.gnss[0].satellites, 8);
  EXPECT_NEAR(log.gnss[0].hdop, 0.9, 1e-12);
  EXPECT_TRUE(std::isnan(log.gnss[0].speed_mps));

  EXPECT_NEAR(log.gnss[1].t_s, 1.5, kTimeTol_s);
  EXPECT_NEAR(log.gnss[1].height_m, 400.5 + 48.5, 1e-12);  // ele + geoid height
  EXPECT_NEAR(log.gnss[1].speed_mps, 1.25, 1e-12);         // from the Garmin extension
  EXPECT_NEAR(log.gnss[1].course_deg, 51.5, 1e-12);

  EXPECT_NEAR(log.gnss[2].t_s, 3.0, kTimeTol_s);  // 12:00:03+02:00 is 10:00:03Z
  EXPECT_TRUE(std::isnan(log.gnss[2].height_m));

  // The second segment follows the first.
  EXPECT_NEAR(log.gnss[3].t_s, 10.0, kTimeTol_s);
  EXPECT_NEAR(log.gnss[3].lat_deg, -33.908333, kDegTol);
  EXPECT_NEAR(log.gnss[3].lon_deg, -151.2, kDegTol);
  EXPECT_NEAR(log.gnss[3].height_m, -2.5, 1e-12);
  EXPECT_EQ(log.skipped_tags.at("GPX:wpt"), 1u);
}

TEST(GpxReader, ReadsTheTrackAsReferencePositions) {
  ReadOptions o;
  o.gpx_as_reference = true;
  const SensorLog log = ReadLog(test::SourcePath("tests/data/logs/walk.gpx"), o);
  EXPECT_TRUE(log.gnss.empty());
  ASSERT_EQ(log.reference.size(), 4u);
  EXPECT_TRUE(log.reference[0].has_latlon);
  EXPECT_FALSE(log.reference[0].has_local);
  EXPECT_NEAR(log.reference[0].lat_deg, 46.5191, kDegTol);
  EXPECT_EQ(log.reference[0].label, "CP1");
  EXPECT_EQ(log.reference[3].label, "CP2");
  EXPECT_NEAR(log.reference[3].t_s, 10.0, kTimeTol_s);
}

TEST(GpxReader, BadPointsAreReportedWithTheirLineAndTheOthersKept) {
  const std::string body =
      Point(46.5, 6.5, "2024-05-01T10:00:00Z") +                                   // line 4
      "<trkpt lat=\"abc\" lon=\"6.5\"><time>2024-05-01T10:00:01Z</time></trkpt>\n"  // 5
      + Point(46.5, 6.5, "2024-05-01T10:00:02Z", "<ele>high</ele>") +              // 6
      "<trkpt lat=\"95.0\" lon=\"6.5\"><time>2024-05-01T10:00:03Z</time></trkpt>\n"  // 7
      "<trkpt lat=\"46.5\" lon=\"6.5\"></trkpt>\n" +                                 // 8
      Point(46.5, 6.5, "2024-05-01 10:00:05") +                                    // 9
      Point(46.5, 6.5, "2024-05-01T10:00:06Z", "<hdop>inf</hdop>") +               // 10
      Point(46.6, 6.5, "2024-05-01T10:00:07Z");                                    // 11
  const SensorLog log = ReadGpxText("bad.gpx", Gpx(body));
  ASSERT_EQ(log.gnss.size(), 2u);
  EXPECT_NEAR(log.gnss[1].t_s, 7.0, kTimeTol_s);
  const std::vector<std::tuple<std::size_t, std::string, std::string>> want = {
      {5, "lat", "malformed"}, {6, "ele", "malformed"}, {7, "lat", "range"},
      {8, "time", "missing"},  {9, "time", "malformed"}, {10, "hdop", "nan"}};
  ASSERT_EQ(log.problems.size(), want.size());
  for (std::size_t i = 0; i < want.size(); ++i) {
    EXPECT_EQ(log.problems[i].line, std::get<0>(want[i]));
    EXPECT_EQ(log.problems[i].field, std::get<1>(want[i]));
    EXPECT_EQ(log.problems[i].kind, std::get<2>(want[i]));
  }
}

TEST(GpxReader, TimeGoingBackwardsIsReportedAndKept) {
  const std::string body = Point(46.5, 6.5, "2024-05-01T10:00:00Z") +
                           Point(46.6, 6.5, "2024-05-01T10:00:05Z") +
                           Point(46.7, 6.5, "2024-05-01T10:00:02Z");
  const SensorLog log = ReadGpxText("backwards.gpx", Gpx(body));
  ASSERT_EQ(log.gnss.size(), 3u);
  ASSERT_FALSE(log.problems.empty());
  EXPECT_EQ(log.problems[0].kind, "non_monotonic");
  EXPECT_EQ(log.problems[0].line, 6u);
  // Sorted by the validation.
  EXPECT_NEAR(log.gnss[1].lat_deg, 46.7, kDegTol);
}

TEST(GpxReader, TruncatedFileKeepsThePointsBeforeTheCut) {
  std::string text = Gpx(Point(46.5, 6.5, "2024-05-01T10:00:00Z") +
                         Point(46.6, 6.5, "2024-05-01T10:00:01Z") +
                         Point(46.7, 6.5, "2024-05-01T10:00:02Z"));
  text.resize(text.find("46.700000") + 4);  // cut inside the third point
  const SensorLog log = ReadGpxText("cut.gpx", text);
  ASSERT_EQ(log.gnss.size(), 2u);
  ASSERT_EQ(log.problems.size(), 1u);
  EXPECT_EQ(log.problems[0].kind, "malformed");
  EXPECT_EQ(log.problems[0].field, "xml");
  EXPECT_EQ(log.problems[0].line, 6u);
}

TEST(GpxReader, NotGpxIsAnInputError) {
  EXPECT_THROW(ReadGpxText("kml.gpx", "<?xml version=\"1.0\"?><kml><Document/></kml>"),
               InputError);
  EXPECT_THROW(ReadGpxText("empty.gpx", ""), InputError);
}

TEST(GpxReader, StrictStopsAtTheFirstBadPoint) {
  const std::string body = Point(46.5, 6.5, "2024-05-01T10:00:00Z") +
                           "<trkpt lat=\"x\" lon=\"6.5\"><time>2024-05-01T10:00:01Z</time></trkpt>\n" +
                           Point(46.5, 6.5, "2024-05-01T10:00:02Z", "<ele>?</ele>");
  try {
    ReadGpxText("strict.gpx", Gpx(body), /*strict=*/true);
    FAIL() << "strict mode must throw";
  } catch (const InputError& e) {
    EXPECT_EQ(e.line(), 5u);
    EXPECT_EQ(e.field(), "lat");
  }
}

// Property: truncating a generated track anywhere, or flipping one byte,
// never crashes the reader, and every point whose closing tag ends before
// the damaged byte is read with its exact position.
TEST(GpxReader, PropertyDamageNeverCrashesAndEarlierPointsAreKept) {
  std::mt19937 rng(7);
  constexpr int kPoints = 30;
  std::string body;
  std::vector<double> lat;
  for (int i = 0; i < kPoints; ++i) {
    char t[32];
    std::snprintf(t, sizeof t, "2024-05-01T10:%02d:%02dZ", i / 60, i % 60);
    lat.push_back(46.5 + 0.0001 * i);
    body += Point(lat.back(), 6.5, t, "<ele>400</ele><hdop>1.0</hdop>");
  }
  const std::string text = Gpx(body);
  std::vector<std::size_t> point_end;  // offset just past each </trkpt>
  for (std::size_t pos = text.find("</trkpt>"); pos != std::string::npos;
       pos = text.find("</trkpt>", pos + 1)) {
    point_end.push_back(pos + 8);
  }
  ASSERT_EQ(point_end.size(), static_cast<std::size_t>(kPoints));
  constexpr int kRuns = 200;
  for (int run = 0; run < kRuns; ++run) {
    std::string damaged = text;
    const std::size_t pos = rng() % text.size();
    if (run % 2 == 0) {
      damaged.resize(pos);
    } else {
      char c;
      do {
        c = static_cast<char>(rng() % 256);
      } while (c == damaged[pos]);
      damaged[pos] = c;
    }
    SensorLog log;
    try {
      log = ReadGpxText("prop.gpx", damaged);
    } catch (const InputError&) {
      // Only damage to the root element may make it "not a GPX file".
      EXPECT_LT(pos, text.find("<trk>")) << "run " << run;
      continue;
    }
    std::size_t intact = 0;
    while (intact < point_end.size() && point_end[intact] <= pos) ++intact;
    // Look each intact point up by its time and position (a damaged later
    // point may sort anywhere).
    for (std::size_t i = 0; i < intact; ++i) {
      bool found = false;
      for (const GnssFix& f : log.gnss) {
        found = found || (std::fabs(f.t_s - static_cast<double>(i)) < kTimeTol_s &&
                          std::fabs(f.lat_deg - lat[i]) < 1e-9);
      }
      EXPECT_TRUE(found) << "run " << run << " pos " << pos << " point " << i;
    }
  }
}

}  // namespace
}  // namespace magmap
