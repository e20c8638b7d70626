// Benchmarks of the sensor-log readers (navcore/log_io.h): parse throughput
// of the project's CSV and of IPIN/GetSensorData logfiles, the time to read
// a 1-hour 100 Hz 9-axis log, and the memory a log costs against its binary
// sample size. The inputs are synthetic logs written by the writers into
// /tmp once per run (the same generator for every repeat).
#include <sys/stat.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <ctime>
#include <random>
#include <string>

#include "bench_registry.h"
#include "magmap/navcore/log_io.h"

namespace magmap::bench {
namespace {

constexpr double kImuRate_hz = 100.0;
constexpr double kFullDuration_s = 3600.0;  // the 1-hour log
constexpr double kQuickDuration_s = 60.0;

double Round(double v, double scale) { return std::round(v * scale) / scale; }

// A walking-like 9-axis log: acc, gyro, mag at 100 Hz, pressure at 10 Hz,
// GNSS at 1 Hz, reference points every 10 s. With `ipin_precision` the
// values are rounded as GetSensorData writes them (times 0.1 ms, values
// 1e-5), so the text looks like the real logfiles; otherwise they are full
// doubles (the CSV's worst case: 17 significant digits).
SensorLog SyntheticLog(double duration_s, bool ipin_precision) {
  std::mt19937 rng(20260101);
  std::normal_distribution<double> noise(0.0, 1.0);
  auto r = [&](double v, double scale) { return ipin_precision ? Round(v, scale) : v; };
  SensorLog log;
  log.device = "synthetic bench-phone";
  log.axes = AxisConvention::kAndroid;
  log.start_unix_s = 1767225600.0;
  log.mag_calibrated = true;
  const std::size_t n = static_cast<std::size_t>(duration_s * kImuRate_hz);
  log.acc_mps2.reserve(n);
  log.gyro_radps.reserve(n);
  log.mag_uT.reserve(n);
  for (std::size_t i = 0; i < n; ++i) {
    const double t = r(static_cast<double>(i) / kImuRate_hz + 1e-4 * noise(rng), 1e4);
    const double phase = 2.0 * M_PI * 1.8 * t;  // 1.8 Hz steps
    Vec3Sample a, g, m;
    a.t_s = g.t_s = m.t_s = t;
    a.v = Eigen::Vector3d(r(0.8 * std::sin(phase) + 0.1 * noise(rng), 1e5),
                          r(0.5 * std::cos(phase) + 0.1 * noise(rng), 1e5),
                          r(9.81 + 2.0 * std::sin(2 * phase) + 0.1 * noise(rng), 1e5));
    g.v = Eigen::Vector3d(r(0.3 * std::sin(phase) + 0.01 * noise(rng), 1e5),
                          r(0.2 * std::cos(phase) + 0.01 * noise(rng), 1e5),
                          r(0.05 * noise(rng), 1e5));
    m.v = Eigen::Vector3d(r(20.0 + 3.0 * std::sin(0.01 * t) + 0.3 * noise(rng), 1e2),
                          r(5.0 + 0.3 * noise(rng), 1e2), r(-42.0 + 0.3 * noise(rng), 1e2));
    log.acc_mps2.push_back(a);
    log.gyro_radps.push_back(g);
    log.mag_uT.push_back(m);
    if (i % 10 == 0) {
      PressureSample p;
      p.t_s = t;
      p.pressure_hPa = r(976.8 + 0.02 * noise(rng), 1e4);
      log.pressure.push_back(p);
    }
    if (i % 100 == 0) {
      GnssFix f;
      f.t_s = t;
      f.lat_deg = r(49.4612 + 1e-5 * noise(rng), 1e6);
      f.lon_deg = r(11.1114 + 1e-5 * noise(rng), 1e6);
      f.height_m = r(380.0 + noise(rng), 1e3);
      f.h_accuracy_m = 8.0;
      f.speed_mps = r(1.2 + 0.1 * noise(rng), 10);
      f.course_deg = r(90.0 + 5.0 * noise(rng), 1e3);
      f.satellites = 9;
      log.gnss.push_back(f);
    }
    if (i % 1000 == 0) {
      ReferencePoint p;
      p.t_s = t;
      p.has_latlon = true;
      p.lat_deg = 49.4612;
      p.lon_deg = 11.1114;
      p.has_floor = true;
      p.label = std::to_string(log.reference.size() + 1);
      log.reference.push_back(p);
    }
  }
  return log;
}

double FileMegabytes(const std::string& path) {
  struct stat st {};
  if (stat(path.c_str(), &st) != 0) return 0.0;
  return static_cast<double>(st.st_size) / 1e6;
}

// The synthetic inputs, written once per process and size.
struct Inputs {
  std::string csv_path, ipin_path;
  double csv_mb = 0.0, ipin_mb = 0.0;
  double duration_s = 0.0;
  double csv_write_s = 0.0;
};

const Inputs& GetInputs(bool quick) {
  static Inputs cache[2];
  Inputs& in = cache[quick ? 1 : 0];
  if (!in.csv_path.empty()) return in;
  const std::string stem =
      "/tmp/magmap_bench_logs_" + std::to_string(getpid()) + (quick ? "_quick" : "_full");
  in.duration_s = quick ? kQuickDuration_s : kFullDuration_s;
  in.csv_path = stem + ".csv";
  in.ipin_path = stem + "_ipin.txt";
  const SensorLog full = SyntheticLog(in.duration_s, /*ipin_precision=*/false);
  in.csv_write_s = TimeSeconds([&] { WriteMagmapCsv(full, in.csv_path); });
  WriteIpinLog(SyntheticLog(in.duration_s, /*ipin_precision=*/true), in.ipin_path);
  in.csv_mb = FileMegabytes(in.csv_path);
  in.ipin_mb = FileMegabytes(in.ipin_path);
  return in;
}

double ThreadCpuSeconds() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

// Reading twice keeps the page cache warm for the timed read: the figure is
// the parser's, not the disk's. *cpu_s gets the thread's CPU time of the
// read: on the shared 2-core machine the wall time also counts the other
// processes' time slices, the CPU time does not.
double TimedRead(const std::string& path, SensorLog* out, double* cpu_s) {
  *out = ReadLog(path);
  const double cpu0 = ThreadCpuSeconds();
  const double wall = TimeSeconds([&] { *out = ReadLog(path); });
  *cpu_s = ThreadCpuSeconds() - cpu0;
  return wall;
}

std::vector<Measurement> BenchCsv(const BenchContext& ctx) {
  const Inputs& in = GetInputs(ctx.quick);
  SensorLog log;
  double cpu_s = 0.0;
  const double s = TimedRead(in.csv_path, &log, &cpu_s);
  const double mbps = in.csv_mb / s;
  return {{"parse throughput", mbps, "MB/s", ">= 100 MB/s", [](double v) { return v >= 100.0; }},
          {"parse throughput per CPU second", in.csv_mb / cpu_s, "MB/s", "", {}},
          {"write throughput", in.csv_mb / in.csv_write_s, "MB/s", "", {}},
          {"file size", in.csv_mb, "MB", "", {}}};
}

std::vector<Measurement> BenchOneHour(const BenchContext& ctx) {
  const Inputs& in = GetInputs(ctx.quick);
  SensorLog log;
  double cpu_s = 0.0;
  const double s = TimedRead(in.csv_path, &log, &cpu_s);
  // The quick run reads a 1-minute log; scale to the hour it stands for.
  const double hour_s = s * kFullDuration_s / in.duration_s;
  return {
      {"read time, 1 h at 100 Hz (9 axes)", hour_s, "s", "< 1 s", [](double v) { return v < 1.0; }},
      {"CPU time of that read", cpu_s * kFullDuration_s / in.duration_s, "s", "", {}},
      {"samples per second", static_cast<double>(log.acc_mps2.size() * 3) / s, "1/s", "", {}}};
}

std::vector<Measurement> BenchIpin(const BenchContext& ctx) {
  const Inputs& in = GetInputs(ctx.quick);
  SensorLog log;
  double cpu_s = 0.0;
  const double s = TimedRead(in.ipin_path, &log, &cpu_s);
  return {{"parse throughput", in.ipin_mb / s, "MB/s", ">= 50 MB/s",
           [](double v) { return v >= 50.0; }},
          {"parse throughput per CPU second", in.ipin_mb / cpu_s, "MB/s", "", {}},
          {"file size", in.ipin_mb, "MB", "", {}}};
}

// Binary size of one sample: its fields packed, without padding.
constexpr double kVec3Binary = 4 * 8;               // t, x, y, z
constexpr double kPressureBinary = 3 * 8;           // t, p, temperature
constexpr double kGnssBinary = 8 * 8 + 4;           // t + 7 doubles, satellites
constexpr double kOrientationBinary = 5 * 8;        // t, w, x, y, z
constexpr double kReferenceBinary = 7 * 8 + 4 + 3;  // t + 6 doubles, floor, 3 flags

std::vector<Measurement> BenchMemory(const BenchContext& ctx) {
  const Inputs& in = GetInputs(ctx.quick);
  const SensorLog log = ReadLog(in.csv_path);
  auto cap = [](const auto& v) { return static_cast<double>(v.capacity() * sizeof(v[0])); };
  const double held = cap(log.acc_mps2) + cap(log.gyro_radps) + cap(log.mag_uT) +
                      cap(log.mag_raw_uT) + cap(log.mag_bias_uT) + cap(log.pressure) +
                      cap(log.gnss) + cap(log.reference) + cap(log.orientation);
  double labels = 0.0;  // heap bytes of labels beyond the small-string buffer
  for (const ReferencePoint& r : log.reference)
    if (r.label.capacity() > 15) labels += static_cast<double>(r.label.capacity() + 1);
  const double binary =
      kVec3Binary *
          static_cast<double>(log.acc_mps2.size() + log.gyro_radps.size() + log.mag_uT.size() +
                              log.mag_raw_uT.size() + log.mag_bias_uT.size()) +
      kPressureBinary * static_cast<double>(log.pressure.size()) +
      kGnssBinary * static_cast<double>(log.gnss.size()) +
      kReferenceBinary * static_cast<double>(log.reference.size()) +
      kOrientationBinary * static_cast<double>(log.orientation.size());
  return {{"memory / binary sample size", (held + labels) / binary, "x", "<= 1.5x",
           [](double v) { return v <= 1.5; }},
          {"SampleBytes / binary sample size",
           static_cast<double>(log.SampleBytes()) / binary,
           "x",
           "",
           {}},
          {"sample memory", (held + labels) / 1e6, "MB", "", {}}};
}

MAGMAP_BENCH_CASE({"Sensor logs", "magmap CSV read",
                   "ReadLog() of a synthetic 1-hour log (acc, gyro, mag at 100 Hz, pressure "
                   "10 Hz, GNSS 1 Hz; full-precision doubles) written by WriteMagmapCsv",
                   BenchCsv});
MAGMAP_BENCH_CASE({"Sensor logs", "1-hour 100 Hz 9-axis log",
                   "wall time of ReadLog() on that file (validation included)", BenchOneHour});
MAGMAP_BENCH_CASE({"Sensor logs", "IPIN logfile read",
                   "ReadLog() of the same hour in the GetSensorData layout (values at the "
                   "real files' precision) written by WriteIpinLog",
                   BenchIpin});
MAGMAP_BENCH_CASE({"Sensor logs", "log memory",
                   "capacity of the SensorLog vectors after ReadLog() against the packed "
                   "binary size of the samples",
                   BenchMemory});

// Removes the temporary inputs at exit.
struct Cleanup {
  ~Cleanup() {
    for (bool quick : {false, true}) {
      const std::string stem =
          "/tmp/magmap_bench_logs_" + std::to_string(getpid()) + (quick ? "_quick" : "_full");
      std::remove((stem + ".csv").c_str());
      std::remove((stem + "_ipin.txt").c_str());
    }
  }
} cleanup;

}  // namespace
}  // namespace magmap::bench
