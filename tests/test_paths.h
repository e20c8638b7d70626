// Paths the tests need: the source tree, the shared real data, the binary.
#pragma once

#include <filesystem>
#include <string>

#include <gtest/gtest.h>

namespace magmap::test {

inline std::string SourcePath(const std::string& rel) {
  return std::string(MAGMAP_TEST_SOURCE_DIR) + "/" + rel;
}
// A file of the real data sets in ../shared/data (MAGMAP_SHARED_DATA_DIR).
inline std::string SharedDataPath(const std::string& rel) {
  return std::string(MAGMAP_TEST_SHARED_DATA_DIR) + "/" + rel;
}
inline bool HaveSharedData(const std::string& rel) {
  std::error_code ec;
  return std::filesystem::exists(SharedDataPath(rel), ec);
}
inline std::string MagmapBinary() { return MAGMAP_TEST_BINARY; }
inline std::string BenchBinary() { return MAGMAP_TEST_BENCH_BINARY; }

}  // namespace magmap::test

// Skips the current test, saying why, when a real data set of ../shared/data
// is not present beside this checkout (the data sets are not copied into the
// project; see the README of ../shared/data).
#define MAGMAP_REQUIRE_SHARED_DATA(rel)                                              \
  do {                                                                               \
    if (!::magmap::test::HaveSharedData(rel))                                        \
      GTEST_SKIP() << "real data set not found: " << ::magmap::test::SharedDataPath(rel); \
  } while (false)
