#pragma once
/// A random stream that is the same on every standard library: std::mt19937_64 is fully
/// specified by the standard; the conversion to doubles is ours, not a std distribution's.

#include <cstdint>
#include <random>

namespace wingflock {

class Rng {
 public:
  explicit Rng(std::uint64_t seed) : engine_(seed) {}

  /// Uniform in [0, 1): the top 53 bits of one 64-bit draw.
  double uniform01() { return static_cast<double>(engine_() >> 11) * 0x1.0p-53; }

  /// Uniform in [a, b).
  double uniform(double a, double b) { return a + (b - a) * uniform01(); }

 private:
  std::mt19937_64 engine_;
};

}  // namespace wingflock
