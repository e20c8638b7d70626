// Runs the built magmap binary as a user would and captures what it prints.
#pragma once

#include <string>
#include <vector>

namespace magmap::test {

struct RunResult {
  int exit_code = -1;
  std::string out;  // stdout
  std::string err;  // stderr
};

// Runs `binary args...` through /bin/sh with each argument quoted; stdin is
// /dev/null. `env` entries ("NAME=value") are prepended.
RunResult Run(const std::string& binary, const std::vector<std::string>& args,
              const std::vector<std::string>& env = {});
// Runs the magmap binary.
RunResult RunMagmap(const std::vector<std::string>& args);

// Number of lines in a text.
int CountLines(const std::string& text);

// The whole content of a file (bytes as stored); empty when it cannot be
// read.
std::string Slurp(const std::string& path);

}  // namespace magmap::test
