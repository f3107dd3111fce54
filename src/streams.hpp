#pragma once
// Internal: the run's random streams. Each draw is a pure function of (the run's seed, what it
// is for, and up to three counters such as the step and the UAVs involved), by Random123's
// Philox4x64 counter-based generator: no generator state to carry, so the draws are the same
// for any thread count, slot order, rank count and after a checkpoint.

#include <Random123/boxmuller.hpp>
#include <Random123/philox.h>
#include <Random123/uniform.hpp>

#include <array>
#include <cstdint>

namespace wingflock::detail {

/// What a draw is for: each purpose is a stream of its own.
enum class Stream : std::uint64_t {
  link = 1,        ///< (step sent, sender, receiver): a message lost or not, its latency
  link_noise = 2,  ///< (step sent, sender, receiver): the noise on what a message carries
  gps = 3,         ///< (step, UAV): a position fix's white noise and the bias's increment
  gps_start = 4,   ///< (UAV): the GPS bias at t = 0
  gust = 5,        ///< (step, UAV): the turbulence filters' increments
  gust_start = 6,  ///< (UAV): the turbulence filters at t = 0
  failure = 7,     ///< (UAV, entry of failures.random): when the UAV fails in that mode
};

/// Four independent 64-bit words of the stream `s` at counters (a, b, c, word).
inline std::array<std::uint64_t, 4> draw(std::uint64_t seed, Stream s, std::uint64_t a,
                                         std::uint64_t b = 0, std::uint64_t c = 0,
                                         std::uint64_t word = 0) {
  const r123::Philox4x64 philox;
  const r123::Philox4x64::key_type key = {{seed, static_cast<std::uint64_t>(s)}};
  const r123::Philox4x64::ctr_type counter = {{a, b, c, word}};
  const r123::Philox4x64::ctr_type out = philox(counter, key);
  return {out[0], out[1], out[2], out[3]};
}

/// Uniform in (0, 1] from a word.
inline double uniform(std::uint64_t w) { return r123::u01<double>(w); }

/// Four standard normals from four words (Box-Muller, two pairs).
inline std::array<double, 4> normals(const std::array<std::uint64_t, 4>& w) {
  const r123::double2 a = r123::boxmuller(w[0], w[1]);
  const r123::double2 b = r123::boxmuller(w[2], w[3]);
  return {a.x, a.y, b.x, b.y};
}

}  // namespace wingflock::detail
