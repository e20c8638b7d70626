// PLACEHOLDER (being written now, issue #3): the ilc2020 reader.
#include "readers.h"

#include "magmap/navcore/errors.h"

namespace magmap::internal {

void ReadIlc2020(const std::string& path, const ReadOptions&, ProblemSink&, SensorLog&) {
  throw InputError(path, 0, "format", "the ilc2020 reader is not implemented yet");
}

}  // namespace magmap::internal
