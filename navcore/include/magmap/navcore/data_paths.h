// Finding the data magmap ships (geomagnetic models, scenarios, column maps).
//
// Search order for a relative name such as "models/WMM2025.COF":
//   1. $MAGMAP_DATA_DIR, when set;
//   2. share/magmap beside the navcore library that is running (an installed
//      tree, wherever its prefix was moved);
//   3. the configured install folder (CMAKE_INSTALL_PREFIX/share/magmap);
//   4. the source tree's maps/ folder (builds run from the build tree).
#pragma once

#include <string>

namespace magmap {

// Returns the full path of the first existing candidate. Throws
// RuntimeError listing the places searched when none exists.
std::string FindDataFile(const std::string& relative_name);

// The folder with the real data sets beside the project (../shared/data),
// as configured at build time; empty if unknown.
std::string SharedDataDir();

}  // namespace magmap
