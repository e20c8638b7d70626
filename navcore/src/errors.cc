#include "magmap/navcore/errors.h"

#include <cstdio>
#include <cstdlib>

namespace magmap {

std::string FormatLocation(const std::string& file, std::size_t line, const std::string& field,
                           const std::string& message) {
  std::string out;
  if (!file.empty()) {
    out += file;
    if (line > 0) out += ":" + std::to_string(line);
    out += ": ";
  } else if (line > 0) {
    out += "line " + std::to_string(line) + ": ";
  }
  if (!field.empty()) out += "field '" + field + "': ";
  out += message;
  return out;
}

InputError::InputError(std::string file, std::size_t line, std::string field,
                       const std::string& message)
    : std::runtime_error(FormatLocation(file, line, field, message)),
      file_(std::move(file)),
      line_(line),
      field_(std::move(field)) {}

InputError::InputError(const std::string& message) : std::runtime_error(message) {}

void CheckFailed(const char* expr, const char* file, int line, const std::string& msg) {
  std::fprintf(stderr, "magmap: internal error: check '%s' failed at %s:%d: %s\n", expr, file,
               line, msg.c_str());
  std::abort();
}

}  // namespace magmap
