// PLACEHOLDER (being written now, issue #3): ValidateLog().
#include "magmap/navcore/log_io.h"

namespace magmap {}  // namespace magmap
