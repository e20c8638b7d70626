// PLACEHOLDER (being written now, issue #3): format names, detection,
// dispatch, the problem sink and the writers.
#include "magmap/navcore/log_io.h"

#include "magmap/navcore/errors.h"
#include "readers.h"

namespace magmap {

void ProblemSink::Report(std::size_t line, const std::string& field, const std::string& kind,
                         const std::string& message) {
  if (strict_) throw InputError(file_, line, field, message);
  out_->push_back(LogProblem{file_, line, field, kind, message, 1});
}

}  // namespace magmap
