// PLACEHOLDER (being written now, issue #3): the gpx reader.
#include "readers.h"

#include "magmap/navcore/errors.h"

namespace magmap::internal {

void ReadGpx(const std::string& path, const ReadOptions&, ProblemSink&, SensorLog&) {
  throw InputError(path, 0, "format", "the gpx reader is not implemented yet");
}

}  // namespace magmap::internal
