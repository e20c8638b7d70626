// Paths the tests need: the source tree, the shared real data, the binary.
#pragma once

#include <string>

namespace magmap::test {

inline std::string SourcePath(const std::string& rel) {
  return std::string(MAGMAP_TEST_SOURCE_DIR) + "/" + rel;
}
inline std::string SharedDataPath(const std::string& rel) {
  return std::string(MAGMAP_TEST_SHARED_DATA_DIR) + "/" + rel;
}
inline std::string MagmapBinary() { return MAGMAP_TEST_BINARY; }
inline std::string BenchBinary() { return MAGMAP_TEST_BENCH_BINARY; }

}  // namespace magmap::test
