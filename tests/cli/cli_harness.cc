#include "cli/cli_harness.h"

#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <fstream>
#include <sstream>

#include "test_paths.h"

namespace magmap::test {
namespace {

std::string Quote(const std::string& s) {
  std::string q = "'";
  for (char c : s) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

}  // namespace

std::string Slurp(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

RunResult Run(const std::string& binary, const std::vector<std::string>& args,
              const std::vector<std::string>& env) {
  static std::atomic<int> counter{0};
  const std::string base = "/tmp/magmap_cli_" + std::to_string(getpid()) + "_" +
                           std::to_string(counter++);
  std::string cmd;
  for (const auto& e : env) cmd += e + " ";
  cmd += Quote(binary);
  for (const auto& a : args) cmd += " " + Quote(a);
  cmd += " </dev/null >" + base + ".out 2>" + base + ".err";
  const int status = std::system(cmd.c_str());
  RunResult r;
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  r.out = Slurp(base + ".out");
  r.err = Slurp(base + ".err");
  std::remove((base + ".out").c_str());
  std::remove((base + ".err").c_str());
  return r;
}

RunResult RunMagmap(const std::vector<std::string>& args) { return Run(MagmapBinary(), args); }

int CountLines(const std::string& text) {
  int n = 0;
  for (char c : text) n += c == '\n';
  if (!text.empty() && text.back() != '\n') ++n;
  return n;
}

}  // namespace magmap::test
