#include "rarbot/random.h"

#include <algorithm>
#include <cmath>

namespace rarbot {

std::uint64_t Rng::Next() {
  std::uint64_t z = (state_ += 0x9E3779B97F4A7C15ull);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

double Rng::Uniform(double lo, double hi) {
  const double u = static_cast<double>(Next() >> 11) * (1.0 / 9007199254740992.0);
  return lo + (hi - lo) * u;
}

int Rng::Int(int lo, int hi_inclusive) {
  const auto span = static_cast<std::uint64_t>(hi_inclusive - lo + 1);
  return lo + static_cast<int>(Next() % span);
}

double Rng::Gaussian() {
  const double u1 = std::max(Uniform(0, 1), 1e-300), u2 = Uniform(0, 1);
  return std::sqrt(-2 * std::log(u1)) * std::cos(2 * M_PI * u2);
}

std::uint64_t HashCombine(std::uint64_t seed, const std::string& text) {
  // FNV-1a over the text, mixed with the seed through one splitmix step.
  std::uint64_t h = 1469598103934665603ull;
  for (unsigned char c : text) h = (h ^ c) * 1099511628211ull;
  Rng mix(seed ^ h);
  return mix.Next();
}

}  // namespace rarbot
