// Reading and writing sensor logs: the formats, detection, options, and the
// problem reporting every reader shares.
//
// Contract of every reader:
//   - it never crashes on input and never drops a good sample (a sample
//     whose time or value no sensor gives is no good one: `range` below);
//   - a bad line is skipped and recorded as a LogProblem (file, line, field,
//     kind, count) in SensorLog::problems; with ReadOptions::strict the first
//     problem throws InputError instead (exit code 2 at the command line);
//   - it appends samples through the shared time-order policy (log_text.h:
//     an earlier time is reported and the stream later sorted; an identical
//     repeat is reported and dropped; the same time with other values kept);
//   - after parsing, ValidateLog() checks the streams (time order,
//     duplicates, gaps, NaN/Inf, times and values out of range, saturation,
//     units) and records what it finds;
//   - SensorLog::format is set to LogFormatName() of the reader's format;
//   - the vectors are shrunk to fit (the memory budget of sensor_log.h).
// The formats and the validation policy are documented in docs/formats.md.
// A file that cannot be opened throws InputError naming the file (the user
// gave a wrong path; exit code 2).
#pragma once

#include <cmath>
#include <cstddef>
#include <map>
#include <string>
#include <vector>

#include "magmap/navcore/sensor_log.h"

namespace magmap {

enum class LogFormat {
  kAuto,       // detect from content (DetectLogFormat)
  kMagmapCsv,  // the project's own CSV (docs/formats.md)
  kIpin,       // IPIN competition / GetSensorData logfile
  kIlc2020,    // Indoor Location Competition 2020 trace (TYPE_* lines)
  kNmea,       // NMEA 0183 GGA / RMC sentences
  kGpx,        // GPX 1.1 tracks
  kColumns,    // generic delimited text with a YAML column map
};
const char* LogFormatName(LogFormat f);  // "auto", "csv", "ipin", "ilc2020", "nmea", "gpx", "columns"
// Parses a --format / --from / --to value; throws InputError naming `field`.
LogFormat ParseLogFormat(const std::string& text, const std::string& field);

struct ReadOptions {
  LogFormat format = LogFormat::kAuto;
  bool strict = false;  // throw InputError at the first problem
  // For LogFormat::kColumns: the YAML column map (a path; see docs/formats.md).
  std::string column_map_path;
  // For GPX: what the track points are (true: ground-truth reference
  // positions; false: GNSS fixes).
  bool gpx_as_reference = false;
  // Gaps longer than this many nominal sample periods are reported.
  double gap_factor = 5.0;
};

// Collects problems for one file. In strict mode Report() throws InputError
// (file, line, field, message) at the first one.
// Consecutive reports of the same kind and field are merged into one
// LogProblem whose count grows (the first line and message are kept).
// `count` > 1 reports a problem that covers several samples at once (the
// validation's findings). The list is bounded: past kMaxEntries entries, a
// report is merged into the latest entry of its kind and field, so a binary
// file fed to a reader cannot grow it without bound.
class ProblemSink {
 public:
  static constexpr std::size_t kMaxEntries = 1000;

  ProblemSink(std::string file, bool strict, std::vector<LogProblem>* out)
      : file_(std::move(file)), strict_(strict), out_(out) {}
  void Report(std::size_t line, const std::string& field, const std::string& kind,
              const std::string& message, std::size_t count = 1);
  const std::string& file() const { return file_; }
  bool strict() const { return strict_; }
  // A sink for another file of the same log (multi-file formats), adding to
  // the same problem list with the same strictness.
  ProblemSink ForFile(std::string file) const { return ProblemSink(std::move(file), strict_, out_); }

 private:
  std::string file_;
  bool strict_;
  std::vector<LogProblem>* out_;
};

// Looks at the first bytes of a file and names its format; kAuto when it
// cannot tell. Throws InputError when the file cannot be opened.
LogFormat DetectLogFormat(const std::string& path);

// Reads any supported format (detecting it when options.format is kAuto).
// Throws InputError when the file cannot be opened, its format is unknown,
// or (strict) at the first problem.
SensorLog ReadLog(const std::string& path, const ReadOptions& options = {});

// Post-read checks shared by all readers (see the contract above).
void ValidateLog(SensorLog& log, ProblemSink& sink, const ReadOptions& options);

// What a writer wrote, and what the target format could not hold.
struct LogWriteSummary {
  std::size_t rows = 0;  // data lines written
  // Samples left out because the format has no place for them, by stream
  // ("mag_raw", "reference without lat/lon", ...). Empty for the magmap CSV,
  // which holds everything.
  std::map<std::string, std::size_t> not_written;
};

// Writers. They write to PATH.tmp and rename, so a failed write never
// leaves a half-written file. Throw RuntimeError on I/O failure.
// WriteMagmapCsv round-trips exactly: ReadLog(WriteMagmapCsv(log)) has the
// same metadata (device, axes, start_unix_s, mag_calibrated) and the same
// streams bit for bit (numbers are written in their shortest round-trip
// form). WriteIpinLog writes the GetSensorData layout (ACCE, GYRO, MAGN,
// PRES, AHRS, GNSS, POSI); the raw/bias magnetometer streams and reference
// points without lat/lon have no place there and are counted in
// not_written.
LogWriteSummary WriteMagmapCsv(const SensorLog& log, const std::string& path);
LogWriteSummary WriteIpinLog(const SensorLog& log, const std::string& path);

// ---- Statistics (magmap log info, tests) -------------------------------------

// Timing of one stream from its time stamps (sorted, as after ReadLog).
struct StreamTiming {
  std::size_t count = 0;
  double first_t_s = NAN;
  double last_t_s = NAN;
  double duration_s = 0.0;       // last - first
  double rate_hz = 0.0;          // (count - 1) / duration_s; 0 with < 2 samples
  double median_period_s = NAN;  // median of the positive intervals
  std::size_t gaps = 0;          // intervals longer than gap_factor x median period
  double longest_gap_s = 0.0;    // the longest interval of those (0 when none)
  double first_gap_t_s = NAN;    // where the first gap starts
};
StreamTiming ComputeStreamTiming(const std::vector<double>& t_s, double gap_factor);

template <typename Sample>
std::vector<double> StreamTimes(const std::vector<Sample>& samples) {
  std::vector<double> t;
  t.reserve(samples.size());
  for (const Sample& s : samples) t.push_back(s.t_s);
  return t;
}

// Norm statistics of a 3-axis stream (field magnitude in uT for the
// magnetometer); all NaN when empty.
struct NormStats {
  double min = NAN;
  double median = NAN;
  double max = NAN;
};
NormStats ComputeNormStats(const std::vector<Vec3Sample>& samples);

}  // namespace magmap
