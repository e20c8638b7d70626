// PLACEHOLDER (being written now, issue #3): the magmap_csv reader.
#include "readers.h"

#include "magmap/navcore/errors.h"

namespace magmap::internal {

void ReadMagmapCsv(const std::string& path, const ReadOptions&, ProblemSink&, SensorLog&) {
  throw InputError(path, 0, "format", "the magmap_csv reader is not implemented yet");
}

}  // namespace magmap::internal
