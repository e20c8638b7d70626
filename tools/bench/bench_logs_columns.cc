// Benchmarks of the NMEA 0183, GPX and column-map readers (ReadLog with
// validation, navcore/log_io.h): parse throughput in MB/s on synthetic
// inputs written to /tmp once per process:
//   - NMEA: a 1 Hz receiver stream, RMC + GGA + GSA + GSV each second, as
//     real receivers emit it (the unread sentences cost their checksum);
//   - GPX: a 1 Hz track with ele, time, sat, hdop per point;
//   - column map: a 10-column CSV at 100 Hz in the layout of the xio_fusion
//     recording (time, gyro deg/s, acc g, mag uT, named by header), read
//     through a map like maps/columns/xio_fusion.yaml.
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <random>
#include <string>
#include <sys/stat.h>

#include "bench_registry.h"
#include "magmap/navcore/log_io.h"

namespace magmap::bench {
namespace {

constexpr int kFullEpochs = 100000;  // 1 Hz: ~28 h of NMEA, ~27 MB
constexpr int kQuickEpochs = 2000;
constexpr int kFullRows = 360000;    // 1 h at 100 Hz, ~36 MB of CSV
constexpr int kQuickRows = 6000;

std::string Sentence(const std::string& body) {
  unsigned x = 0;
  for (char c : body) x ^= static_cast<unsigned char>(c);
  char buf[8];
  std::snprintf(buf, sizeof buf, "*%02X\r\n", x);
  return "$" + body + buf;
}

double FileMegabytes(const std::string& path) {
  struct stat st {};
  if (stat(path.c_str(), &st) != 0) return 0.0;
  return static_cast<double>(st.st_size) / 1e6;
}

std::string Stem(bool quick) {
  return "/tmp/magmap_bench_cols_" + std::to_string(getpid()) + (quick ? "_quick" : "_full");
}

void WriteText(const std::string& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary);
  out << text;
}

const std::string& NmeaInput(bool quick) {
  static std::string paths[2];
  std::string& path = paths[quick ? 1 : 0];
  if (!path.empty()) return path;
  path = Stem(quick) + ".nmea";
  std::mt19937 rng(42);
  std::normal_distribution<double> noise(0.0, 1.0);
  std::string text;
  const int n = quick ? kQuickEpochs : kFullEpochs;
  for (int e = 0; e < n; ++e) {
    const int sod = (43200 + e) % 86400;
    const int day = 1 + (43200 + e) / 86400;
    char t[16], d[8], lat[16], lon[16], body[160];
    std::snprintf(t, sizeof t, "%02d%02d%02d.00", sod / 3600, sod / 60 % 60, sod % 60);
    std::snprintf(d, sizeof d, "%02d0524", day);
    std::snprintf(lat, sizeof lat, "4631.%04d", 1000 + static_cast<int>(e % 5000));
    std::snprintf(lon, sizeof lon, "00634.%04d", 2000 + static_cast<int>(e % 7000));
    std::snprintf(body, sizeof body, "GPRMC,%s,A,%s,N,%s,E,%.3f,%.1f,%s,1.2,E,A", t, lat, lon,
                  2.0 + 0.1 * noise(rng), 45.0 + noise(rng), d);
    text += Sentence(body);
    std::snprintf(body, sizeof body, "GPGGA,%s,%s,N,%s,E,1,%02d,%.1f,%.1f,M,48.5,M,,", t, lat,
                  lon, 8 + e % 4, 0.9 + 0.1 * (e % 3), 400.0 + 0.5 * noise(rng));
    text += Sentence(body);
    text += Sentence("GPGSA,A,3,03,04,06,13,17,19,,,,,,,1.5,0.9,1.2");
    text += Sentence("GPGSV,2,1,08,03,40,111,42,04,15,270,38,06,61,010,45,13,26,292,40");
  }
  WriteText(path, text);
  return path;
}

const std::string& GpxInput(bool quick) {
  static std::string paths[2];
  std::string& path = paths[quick ? 1 : 0];
  if (!path.empty()) return path;
  path = Stem(quick) + ".gpx";
  std::string text =
      "<?xml version=\"1.0\"?>\n<gpx version=\"1.1\" creator=\"bench\" "
      "xmlns=\"http://www.topografix.com/GPX/1/1\">\n<trk><trkseg>\n";
  const int n = quick ? kQuickEpochs : kFullEpochs;
  char buf[256];
  for (int e = 0; e < n; ++e) {
    std::snprintf(buf, sizeof buf,
                  "<trkpt lat=\"%.7f\" lon=\"%.7f\"><ele>%.2f</ele>"
                  "<time>2024-05-%02dT%02d:%02d:%02dZ</time><sat>9</sat><hdop>0.9</hdop></trkpt>\n",
                  46.5191 + 1e-6 * (e % 5000), 6.5668 + 1e-6 * (e % 7000), 400.0 + 0.01 * (e % 100),
                  1 + e / 86400, e / 3600 % 24, e / 60 % 60, e % 60);
    text += buf;
  }
  text += "</trkseg></trk>\n</gpx>\n";
  WriteText(path, text);
  return path;
}

struct ColumnsInput {
  std::string data, map;
};

const ColumnsInput& ColumnsFiles(bool quick) {
  static ColumnsInput inputs[2];
  ColumnsInput& in = inputs[quick ? 1 : 0];
  if (!in.data.empty()) return in;
  in.data = Stem(quick) + ".csv";
  in.map = Stem(quick) + "_map.yaml";
  WriteText(in.map, R"yaml(magmap_column_map: 1
tables:
  - header: true
    time: {column: "Time (s)", unit: s}
    gyro: {columns: ["Gyroscope X (deg/s)", "Gyroscope Y (deg/s)", "Gyroscope Z (deg/s)"], unit: deg/s}
    acc: {columns: ["Accelerometer X (g)", "Accelerometer Y (g)", "Accelerometer Z (g)"], unit: g}
    mag: {columns: ["Magnetometer X (uT)", "Magnetometer Y (uT)", "Magnetometer Z (uT)"], unit: uT}
)yaml");
  std::mt19937 rng(7);
  std::normal_distribution<double> noise(0.0, 1.0);
  std::string text =
      "Time (s),Gyroscope X (deg/s),Gyroscope Y (deg/s),Gyroscope Z (deg/s),Accelerometer X "
      "(g),Accelerometer Y (g),Accelerometer Z (g),Magnetometer X (uT),Magnetometer Y "
      "(uT),Magnetometer Z (uT)\n";
  const int n = quick ? kQuickRows : kFullRows;
  char buf[256];
  for (int i = 0; i < n; ++i) {
    // Seven significant digits, as the x-io file writes them.
    std::snprintf(buf, sizeof buf, "%.9g,%.7g,%.7g,%.7g,%.7g,%.7g,%.7g,%.7g,%.7g,%.7g\n",
                  0.01 * i + 1e-4 * noise(rng), 5.0 * noise(rng), 5.0 * noise(rng),
                  5.0 * noise(rng), 0.05 * noise(rng), 0.05 * noise(rng),
                  1.0 + 0.05 * noise(rng), 15.0 + noise(rng), 0.5 + noise(rng),
                  -41.0 + noise(rng));
    text += buf;
  }
  WriteText(in.data, text);
  return in;
}

// Reading twice keeps the page cache warm for the timed read: the figure is
// the parser's, not the disk's.
double TimedRead(const std::string& path, const ReadOptions& o) {
  SensorLog log = ReadLog(path, o);
  return TimeSeconds([&] { log = ReadLog(path, o); });
}

std::vector<Measurement> BenchNmea(const BenchContext& ctx) {
  const std::string& path = NmeaInput(ctx.quick);
  ReadOptions o;
  o.format = LogFormat::kNmea;
  const double s = TimedRead(path, o);
  const double mb = FileMegabytes(path);
  const int n = ctx.quick ? kQuickEpochs : kFullEpochs;
  return {{"parse throughput", mb / s, "MB/s", "", {}},
          {"fixes per second", n / s, "1/s", "", {}},
          {"file size", mb, "MB", "", {}}};
}

std::vector<Measurement> BenchGpx(const BenchContext& ctx) {
  const std::string& path = GpxInput(ctx.quick);
  ReadOptions o;
  o.format = LogFormat::kGpx;
  const double s = TimedRead(path, o);
  const double mb = FileMegabytes(path);
  const int n = ctx.quick ? kQuickEpochs : kFullEpochs;
  return {{"parse throughput", mb / s, "MB/s", "", {}},
          {"points per second", n / s, "1/s", "", {}},
          {"file size", mb, "MB", "", {}}};
}

std::vector<Measurement> BenchColumns(const BenchContext& ctx) {
  const ColumnsInput& in = ColumnsFiles(ctx.quick);
  ReadOptions o;
  o.format = LogFormat::kColumns;
  o.column_map_path = in.map;
  const double s = TimedRead(in.data, o);
  const double mb = FileMegabytes(in.data);
  const int n = ctx.quick ? kQuickRows : kFullRows;
  return {{"parse throughput", mb / s, "MB/s", "", {}},
          {"rows per second", n / s, "1/s", "", {}},
          {"file size", mb, "MB", "", {}}};
}

MAGMAP_BENCH_CASE({"Sensor logs: other formats", "NMEA 0183 read",
                   "ReadLog() of a synthetic 1 Hz receiver stream (RMC, GGA, GSA, GSV each "
                   "second, checksums verified; 100k epochs)",
                   BenchNmea});
MAGMAP_BENCH_CASE({"Sensor logs: other formats", "GPX 1.1 read",
                   "ReadLog() of a synthetic 1 Hz track (ele, time, sat, hdop; 100k points) "
                   "through expat",
                   BenchGpx});
MAGMAP_BENCH_CASE({"Sensor logs: other formats", "column-map CSV read",
                   "ReadLog() of a synthetic 1-hour 100 Hz CSV in the xio_fusion layout (10 "
                   "columns named by header, deg/s and g converted) through a YAML column map",
                   BenchColumns});

// Removes the temporary inputs at exit.
struct Cleanup {
  ~Cleanup() {
    for (bool quick : {false, true}) {
      const std::string stem = Stem(quick);
      for (const char* ext : {".nmea", ".gpx", ".csv", "_map.yaml"}) {
        std::remove((stem + ext).c_str());
      }
    }
  }
} cleanup;

}  // namespace
}  // namespace magmap::bench
