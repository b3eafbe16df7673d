// Deterministic random numbers shared by every module.
//
// PCG32 (O'Neill 2014, "PCG: a family of simple fast space-efficient statistically good
// algorithms for random number generation"), with its own normal deviates (Box-Muller), so
// that the same seed gives the same numbers with every compiler and standard library.
#pragma once

#include <cmath>
#include <cstdint>

namespace knit {

/// Mixes a 64-bit value into a well-distributed 64-bit hash (SplitMix64 finalizer);
/// used to derive independent seeds for sub-streams (a row, a pixel, a helix).
inline uint64_t mixSeed(uint64_t x) {
  x += 0x9E3779B97F4A7C15ull;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
  return x ^ (x >> 31);
}

/// Combines a seed with a stream index into a new seed.
inline uint64_t deriveSeed(uint64_t seed, uint64_t stream) {
  return mixSeed(seed ^ mixSeed(stream + 0x632BE59BD9B4E019ull));
}

/// PCG32 generator (XSH-RR output, 64-bit state).
class Rng {
 public:
  explicit Rng(uint64_t seed = 0, uint64_t stream = 0) { reseed(seed, stream); }

  void reseed(uint64_t seed, uint64_t stream = 0) {
    state_ = 0;
    inc_ = (mixSeed(stream) << 1u) | 1u;
    nextU32();
    state_ += mixSeed(seed);
    nextU32();
    hasSpare_ = false;
  }

  uint32_t nextU32() {
    uint64_t old = state_;
    state_ = old * 6364136223846793005ull + inc_;
    uint32_t xorshifted = static_cast<uint32_t>(((old >> 18u) ^ old) >> 27u);
    uint32_t rot = static_cast<uint32_t>(old >> 59u);
    return (xorshifted >> rot) | (xorshifted << ((~rot + 1u) & 31u));
  }

  /// Uniform float in [0, 1).
  float uniformF() { return static_cast<float>(nextU32() >> 8) * 0x1p-24f; }
  /// Uniform double in [0, 1).
  double uniform() {
    uint64_t hi = nextU32() >> 5, lo = nextU32() >> 6;
    return (static_cast<double>(hi) * 67108864.0 + static_cast<double>(lo)) * 0x1p-53;
  }
  /// Uniform double in [a, b).
  double uniform(double a, double b) { return a + (b - a) * uniform(); }
  /// Uniform integer in [lo, hi] (inclusive).
  int uniformInt(int lo, int hi) {
    uint32_t range = static_cast<uint32_t>(hi - lo) + 1u;
    return lo + static_cast<int>(static_cast<uint64_t>(nextU32()) * range >> 32);
  }
  /// Standard normal deviate N(0, 1) (the seed's R, Sec. 5.4.1), Box-Muller.
  double normal() {
    if (hasSpare_) {
      hasSpare_ = false;
      return spare_;
    }
    double u1 = uniform(), u2 = uniform();
    if (u1 < 1e-300) u1 = 1e-300;
    double r = std::sqrt(-2.0 * std::log(u1));
    spare_ = r * std::sin(2.0 * M_PI * u2);
    hasSpare_ = true;
    return r * std::cos(2.0 * M_PI * u2);
  }

 private:
  uint64_t state_ = 0, inc_ = 1;
  double spare_ = 0;
  bool hasSpare_ = false;
};

}  // namespace knit
