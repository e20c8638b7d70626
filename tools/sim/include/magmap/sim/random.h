// Deterministic random numbers for the simulator.
//
// The same seed must give the same bytes on every build. The engine,
// std::mt19937_64, is specified exactly by the C++ standard; the standard
// distributions (std::normal_distribution, ...) are not, and differ between
// standard libraries. So the distributions are ours: uniform from the top 53
// bits of one draw, normal by the Box-Muller transform (Box & Muller 1958,
// "A note on the generation of random normal deviates", Ann. Math. Stat. 29)
// using both outputs. Box-Muller calls std::log, std::sqrt, std::cos and
// std::sin; sqrt is exact by IEEE 754, the others are glibc's correctly
// rounded-in-practice implementations: the bytes are reproducible with glibc
// on x86-64 (the platform this project builds on), not guaranteed elsewhere.
//
// Streams: each consumer (a sensor, the walker, the site's remanence) gets its
// own engine seeded from (seed, stream name) through SplitMix64 (Steele, Lea
// & Flood 2014, "Fast splittable pseudorandom number generators"), so adding
// a consumer never changes the numbers another one sees.
#pragma once

#include <cmath>
#include <cstdint>
#include <random>
#include <string>

#include <Eigen/Core>

namespace magmap::sim {

// SplitMix64 finaliser: a bijective 64-bit mix.
inline std::uint64_t SplitMix64(std::uint64_t x) {
  x += 0x9E3779B97F4A7C15ULL;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ULL;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBULL;
  return x ^ (x >> 31);
}

// FNV-1a hash of a stream name, mixed with the seed.
inline std::uint64_t StreamSeed(std::uint64_t seed, const std::string& stream) {
  std::uint64_t h = 0xCBF29CE484222325ULL;
  for (unsigned char c : stream) h = (h ^ c) * 0x100000001B3ULL;
  return SplitMix64(seed ^ SplitMix64(h));
}

class Rng {
 public:
  Rng(std::uint64_t seed, const std::string& stream) : engine_(StreamSeed(seed, stream)) {}

  // Uniform in [0, 1): the top 53 bits of one 64-bit draw.
  double Uniform() { return static_cast<double>(engine_() >> 11) * 0x1.0p-53; }
  double Uniform(double lo, double hi) { return lo + (hi - lo) * Uniform(); }

  // Standard normal N(0, 1), Box-Muller; the second deviate is kept.
  double Normal() {
    if (has_spare_) {
      has_spare_ = false;
      return spare_;
    }
    double u1 = Uniform();
    while (u1 <= 0.0) u1 = Uniform();  // log(0) guard: u1 in (0, 1)
    const double u2 = Uniform();
    const double r = std::sqrt(-2.0 * std::log(u1));
    const double a = 2.0 * 3.14159265358979323846 * u2;
    spare_ = r * std::sin(a);
    has_spare_ = true;
    return r * std::cos(a);
  }
  double Normal(double sigma) { return sigma * Normal(); }
  Eigen::Vector3d Normal3(double sigma) {
    const double x = Normal(sigma);
    const double y = Normal(sigma);
    const double z = Normal(sigma);
    return Eigen::Vector3d(x, y, z);
  }
  // Exponential with the given mean (inverse CDF).
  double Exponential(double mean) {
    double u = Uniform();
    while (u <= 0.0) u = Uniform();
    return -mean * std::log(u);
  }

 private:
  std::mt19937_64 engine_;
  bool has_spare_ = false;
  double spare_ = 0.0;
};

}  // namespace magmap::sim
