// Private: one entry point per log format, called by ReadLog() (log_io.cc).
// Each fills `log` (format, streams, problems) from the file at `path`,
// reporting bad lines through `sink`; ReadLog() then runs ValidateLog() and
// shrinks the streams. Each is implemented in its own reader_<format>.cc.
#pragma once

#include <string>

#include "magmap/navcore/log_io.h"
#include "magmap/navcore/sensor_log.h"

namespace magmap::internal {

void ReadMagmapCsv(const std::string& path, const ReadOptions& options, ProblemSink& sink,
                   SensorLog& log);
void ReadIpin(const std::string& path, const ReadOptions& options, ProblemSink& sink,
              SensorLog& log);
void ReadIlc2020(const std::string& path, const ReadOptions& options, ProblemSink& sink,
                 SensorLog& log);
void ReadNmea(const std::string& path, const ReadOptions& options, ProblemSink& sink,
              SensorLog& log);
void ReadGpx(const std::string& path, const ReadOptions& options, ProblemSink& sink,
             SensorLog& log);
void ReadColumns(const std::string& path, const ReadOptions& options, ProblemSink& sink,
                 SensorLog& log);

}  // namespace magmap::internal
