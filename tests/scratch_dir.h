// A scratch directory for tests that write files: a fresh directory under
// /tmp, removed with everything in it when the object goes out of scope.
// Shared by the store, mapper and CLI tests.
#pragma once

#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <string>
#include <system_error>

namespace magmap::test {

class ScratchDir {
 public:
  // `prefix` names the directory (/tmp/<prefix>_XXXXXX) so that a left-over
  // one says which test made it. Aborts when /tmp is not writable (the test
  // cannot run at all).
  explicit ScratchDir(const std::string& prefix = "magmap_test") {
    std::string tmpl = "/tmp/" + prefix + "_XXXXXX";
    const char* d = mkdtemp(tmpl.data());
    if (d == nullptr) std::abort();
    path_ = d;
  }
  ~ScratchDir() {
    std::error_code ec;  // a file still open elsewhere must not throw here
    std::filesystem::remove_all(path_, ec);
  }
  ScratchDir(const ScratchDir&) = delete;
  ScratchDir& operator=(const ScratchDir&) = delete;

  std::string File(const std::string& name) const { return path_ + "/" + name; }
  const std::string& path() const { return path_; }

 private:
  std::string path_;
};

}  // namespace magmap::test
