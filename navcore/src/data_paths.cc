#include "magmap/navcore/data_paths.h"

#include <dlfcn.h>

#include <cstdlib>
#include <filesystem>
#include <vector>

#include "magmap/navcore/errors.h"

#ifndef MAGMAP_SOURCE_DATA_DIR
#define MAGMAP_SOURCE_DATA_DIR ""
#endif
#ifndef MAGMAP_INSTALL_DATA_DIR
#define MAGMAP_INSTALL_DATA_DIR ""
#endif
#ifndef MAGMAP_SHARED_DATA_DIR
#define MAGMAP_SHARED_DATA_DIR ""
#endif

namespace magmap {

std::string FindDataFile(const std::string& relative_name) {
  std::vector<std::string> roots;
  if (const char* env = std::getenv("MAGMAP_DATA_DIR"); env != nullptr && *env != '\0')
    roots.emplace_back(env);
  // An installed library finds its data beside it: <prefix>/lib/../share/magmap.
  Dl_info info;
  if (dladdr(reinterpret_cast<void*>(&FindDataFile), &info) != 0 && info.dli_fname != nullptr) {
    const std::filesystem::path lib(info.dli_fname);
    roots.push_back((lib.parent_path().parent_path() / "share" / "magmap").string());
  }
  roots.emplace_back(MAGMAP_INSTALL_DATA_DIR);
  roots.emplace_back(MAGMAP_SOURCE_DATA_DIR);
  std::string searched;
  for (const auto& root : roots) {
    if (root.empty()) continue;
    const std::filesystem::path p = std::filesystem::path(root) / relative_name;
    std::error_code ec;
    if (std::filesystem::is_regular_file(p, ec)) return p.string();
    searched += (searched.empty() ? "" : ", ") + p.string();
  }
  throw RuntimeError("shipped data file '" + relative_name + "' not found (looked in: " +
                     searched + "); set MAGMAP_DATA_DIR to the folder holding maps/ content");
}

std::string SharedDataDir() { return MAGMAP_SHARED_DATA_DIR; }

}  // namespace magmap
