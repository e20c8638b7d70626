// magmap_bench: runs the benchmark cases and writes the tables of
// BENCHMARKS.md. Each case runs several times; the table gives the median
// and the spread, with the machine noted.
#include "bench_registry.h"

int main(int argc, char** argv) { return magmap::bench::Main(argc, argv); }
