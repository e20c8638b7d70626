// PLACEHOLDER (being written now, issue #3): the columns reader.
#include "readers.h"

#include "magmap/navcore/errors.h"

namespace magmap::internal {

void ReadColumns(const std::string& path, const ReadOptions&, ProblemSink&, SensorLog&) {
  throw InputError(path, 0, "format", "the columns reader is not implemented yet");
}

}  // namespace magmap::internal
