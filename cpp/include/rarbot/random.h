// Deterministic random numbers independent of the standard library's distributions (whose
// algorithms differ between implementations): splitmix64 + 53-bit doubles. The catalog's
// procedural objects and the collection poses are drawn from it, so a seed gives the same
// objects and poses on every platform.
#pragma once

#include <cstdint>
#include <string>

namespace rarbot {

class Rng {
 public:
  explicit Rng(std::uint64_t seed) : state_(seed) {}
  std::uint64_t Next();
  double Uniform(double lo, double hi);
  int Int(int lo, int hi_inclusive);
  bool Chance(double p) { return Uniform(0, 1) < p; }
  // Standard normal (Box-Muller on this generator).
  double Gaussian();

 private:
  std::uint64_t state_;
};

// A seed derived from `seed` and a text (one stream per purpose).
std::uint64_t HashCombine(std::uint64_t seed, const std::string& text);

}  // namespace rarbot
