// PLACEHOLDER (being written now, issue #3): the ipin reader.
#include "readers.h"

#include "magmap/navcore/errors.h"

namespace magmap::internal {

void ReadIpin(const std::string& path, const ReadOptions&, ProblemSink&, SensorLog&) {
  throw InputError(path, 0, "format", "the ipin reader is not implemented yet");
}

}  // namespace magmap::internal
