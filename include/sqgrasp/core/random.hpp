// The one seeded random generator: SplitMix64 (Steele, Lea and Flood 2014). Tiny, fast,
// and the same sequence on every platform and standard library, so a seed names a
// scene, a RANSAC run or a test cloud everywhere. Header-only; never allocates.
#pragma once

#include <cmath>
#include <cstdint>

#include "sqgrasp/core/geometry.hpp"  // kPi

namespace sqgrasp {

// The splitmix64 finaliser: a bijective mix of 64 bits, for counter-based (per-pixel)
// random streams.
constexpr std::uint64_t Mix64(std::uint64_t x) {
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ull;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebull;
  return x ^ (x >> 31);
}

class SplitMix64 {
 public:
  static constexpr std::uint64_t kGoldenGamma = 0x9e3779b97f4a7c15ull;

  explicit constexpr SplitMix64(std::uint64_t seed) : state_(seed) {}

  constexpr std::uint64_t Next() { return Mix64(state_ += kGoldenGamma); }
  // Uniform in [0, 1) with 53 random bits.
  double Uniform() { return static_cast<double>(Next() >> 11) * 0x1.0p-53; }
  double Uniform(double lo, double hi) { return lo + (hi - lo) * Uniform(); }
  // Uniform integer in [0, n), n > 0, from the high 31 bits.
  int UniformInt(int n) { return static_cast<int>((Next() >> 33) % static_cast<std::uint64_t>(n)); }
  // Uniform in [0, n), n > 0, by the modulo of all 64 bits (bias negligible for n << 2^64).
  std::uint64_t Below(std::uint64_t n) { return Next() % n; }
  // Standard normal (Box-Muller on two uniforms; no cached second value).
  double Gaussian() {
    const double u1 = 1.0 - Uniform();  // (0, 1]: log stays finite
    const double u2 = Uniform();
    return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * kPi * u2);
  }
  // Two independent standard normals from one Box-Muller draw.
  void GaussianPair(double* g0, double* g1) {
    const double u1 = 1.0 - Uniform();
    const double u2 = Uniform();
    const double r = std::sqrt(-2.0 * std::log(u1));
    *g0 = r * std::cos(2.0 * kPi * u2);
    *g1 = r * std::sin(2.0 * kPi * u2);
  }

 private:
  std::uint64_t state_;
};

}  // namespace sqgrasp
