// PLACEHOLDER (being written now, issue #3): the nmea reader.
#include "readers.h"

#include "magmap/navcore/errors.h"

namespace magmap::internal {

void ReadNmea(const std::string& path, const ReadOptions&, ProblemSink&, SensorLog&) {
  throw InputError(path, 0, "format", "the nmea reader is not implemented yet");
}

}  // namespace magmap::internal
