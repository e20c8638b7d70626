// Errors and exit codes shared by every magmap library and the command line.
//
// Expected failures travel as exceptions of two kinds, caught once in the
// command line's main(), which prints one line and returns the exit code:
//   InputError   -> exit 2: bad usage or bad input (names file, line, field);
//   RuntimeError -> exit 1: the input was fine but the work failed at run time
//                           (no convergence, a failed calibration gate, I/O).
// Programming errors (broken invariants) abort through MAGMAP_CHECK instead.
#pragma once

#include <cstddef>
#include <stdexcept>
#include <string>

namespace magmap {

enum ExitCode : int {
  kExitOk = 0,
  kExitRuntime = 1,  // failure at run time
  kExitUsage = 2,    // bad usage or bad input
};

// A problem with what the user gave us. `file` may be empty (a command-line
// value); `line` is 1-based, 0 when the problem is not tied to one line;
// `field` names the column, key or option. what() is the full one-line
// message: "FILE:LINE: field 'F': MESSAGE".
class InputError : public std::runtime_error {
 public:
  InputError(std::string file, std::size_t line, std::string field, const std::string& message);
  explicit InputError(const std::string& message);

  const std::string& file() const { return file_; }
  std::size_t line() const { return line_; }
  const std::string& field() const { return field_; }

 private:
  std::string file_;
  std::size_t line_ = 0;
  std::string field_;
};

// The work failed although the input was valid.
class RuntimeError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Formats "FILE:LINE: field 'F': MESSAGE", leaving out the empty parts.
std::string FormatLocation(const std::string& file, std::size_t line, const std::string& field,
                           const std::string& message);

[[noreturn]] void CheckFailed(const char* expr, const char* file, int line, const std::string& msg);

}  // namespace magmap

// Aborts with a message when an invariant that the code itself guarantees is
// broken. Never used for user input: that is an InputError.
#define MAGMAP_CHECK(cond, msg)                                             \
  do {                                                                      \
    if (!(cond)) ::magmap::CheckFailed(#cond, __FILE__, __LINE__, (msg));   \
  } while (false)
