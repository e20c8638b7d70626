// The benchmark runner's registry. A case is a function that does the work
// once and returns its measurements; the runner repeats it, takes medians,
// prints a table and (with --write) replaces the generated part of
// BENCHMARKS.md. Cases register themselves with MAGMAP_BENCH_CASE in the
// bench_*.cc files linked into magmap_bench.
#pragma once

#include <functional>
#include <string>
#include <vector>

namespace magmap::bench {

struct Measurement {
  std::string metric;  // e.g. "evaluations per second"
  double value = 0.0;
  std::string unit;    // e.g. "1/s", "s", "MB/s"
  std::string target;  // the target as text ("<= 1 s"), or empty
  // Whether the median meets the target; a case that has no target leaves it.
  std::function<bool(double)> meets;
};

struct BenchContext {
  bool quick = false;  // smaller inputs, for smoke runs in tests
};

struct BenchCase {
  std::string section;      // table the rows go into, e.g. "Geomagnetic model"
  std::string name;         // row name
  std::string description;  // what is measured, on what input
  std::function<std::vector<Measurement>(const BenchContext&)> run;
};

std::vector<BenchCase>& Registry();

struct Registrar {
  explicit Registrar(BenchCase c) { Registry().push_back(std::move(c)); }
};

// Seconds of wall time of fn(), from a steady clock.
double TimeSeconds(const std::function<void()>& fn);

int Main(int argc, char** argv);

}  // namespace magmap::bench

#define MAGMAP_BENCH_CONCAT2(a, b) a##b
#define MAGMAP_BENCH_CONCAT(a, b) MAGMAP_BENCH_CONCAT2(a, b)
#define MAGMAP_BENCH_CASE(...) \
  static ::magmap::bench::Registrar MAGMAP_BENCH_CONCAT(bench_registrar_, __LINE__)(__VA_ARGS__)
