// Reading and writing sensor logs: the formats, detection, options, and the
// problem reporting every reader shares.
//
// Contract of every reader:
//   - it never crashes on input and never drops a good sample;
//   - a bad line is skipped and recorded as a LogProblem (file, line, field,
//     kind, count) in SensorLog::problems; with ReadOptions::strict the first
//     problem throws InputError instead (exit code 2 at the command line);
//   - after parsing, ValidateLog() checks the streams (time order,
//     duplicates, gaps, NaN/Inf, saturation, units) and records what it finds;
//   - the vectors are shrunk to fit (the memory budget of sensor_log.h).
// A file that cannot be opened throws InputError naming the file (the user
// gave a wrong path; exit code 2).
#pragma once

#include <cstddef>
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

// Collects problems for one file. In strict mode Report() throws InputError.
// Consecutive reports of the same kind and field are merged into one
// LogProblem whose count grows (the first line is kept).
class ProblemSink {
 public:
  ProblemSink(std::string file, bool strict, std::vector<LogProblem>* out)
      : file_(std::move(file)), strict_(strict), out_(out) {}
  void Report(std::size_t line, const std::string& field, const std::string& kind,
              const std::string& message);
  const std::string& file() const { return file_; }
  bool strict() const { return strict_; }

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

// Writers. They write to PATH.tmp and rename, so a failed write never
// leaves a half-written file. Throw RuntimeError on I/O failure.
void WriteMagmapCsv(const SensorLog& log, const std::string& path);
void WriteIpinLog(const SensorLog& log, const std::string& path);

}  // namespace magmap
