#pragma once
// Internal: the one place that runs per-UAV loops on OpenMP threads.

#include <algorithm>
#include <atomic>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <thread>
#include <utility>
#include <vector>

#ifdef _OPENMP
#include <omp.h>
#endif

namespace wingflock::detail {

/// Below this many items a parallel loop costs more in thread start-up than it saves.
constexpr std::size_t parallel_min_items = 256;
/// The same for loops over chunks of hundreds of UAVs each: two are worth two threads.
constexpr std::size_t parallel_min_chunks = 2;

/// The threads the run may use: OpenMP's limit (OMP_NUM_THREADS), or without OpenMP the
/// machine's.
inline int max_threads() {
#ifdef _OPENMP
  return omp_get_max_threads();
#else
  return static_cast<int>(std::thread::hardware_concurrency());
#endif
}

/// Sets the threads this thread's next parallel loops may use (OpenMP's limit for the calling
/// thread); without OpenMP, nothing.
inline void set_threads(int threads) {
#ifdef _OPENMP
  omp_set_num_threads(threads);
#else
  (void)threads;
#endif
}

/// Limits the calling thread's parallel loops to `threads` until it goes out of scope, then
/// restores the limit it found.
class ScopedThreads {
 public:
  explicit ScopedThreads(int threads) : before_(max_threads()) { set_threads(threads); }
  ScopedThreads(const ScopedThreads&) = delete;
  ScopedThreads& operator=(const ScopedThreads&) = delete;
  ~ScopedThreads() { set_threads(before_); }

 private:
  int before_;
};

/// One thread's share of a parallel_for: the grains [front, back) not yet taken, in one word
/// that its owner takes from the front of and the other threads from the back of.
class Share {
 public:
  void assign(std::uint32_t front, std::uint32_t back) {
    left_.store(pack(front, back), std::memory_order_relaxed);
  }
  /// The first grain left, taken by the share's owner; none: `nothing`.
  std::uint32_t take_front() {
    return take([](std::uint32_t front, std::uint32_t back) {
      return std::pair{pack(front + 1, back), front};
    });
  }
  /// The last grain left, taken by another thread; none: `nothing`.
  std::uint32_t take_back() {
    return take([](std::uint32_t front, std::uint32_t back) {
      return std::pair{pack(front, back - 1), back - 1};
    });
  }
  static constexpr std::uint32_t nothing = std::numeric_limits<std::uint32_t>::max();

 private:
  static std::uint64_t pack(std::uint32_t front, std::uint32_t back) {
    return std::uint64_t{back} << 32 | front;
  }
  template <class Take>
  std::uint32_t take(Take next) {
    std::uint64_t left = left_.load(std::memory_order_relaxed);
    for (;;) {
      const auto front = static_cast<std::uint32_t>(left), back = static_cast<std::uint32_t>(left >> 32);
      if (front >= back) return nothing;
      const auto [rest, grain] = next(front, back);
      if (left_.compare_exchange_weak(left, rest, std::memory_order_relaxed)) return grain;
    }
  }
  alignas(64) std::atomic<std::uint64_t> left_{0};  // a cache line each: the owners' takes do not collide
};

/// Calls f(i) for i in [0, n); f must write only its own item's outputs, so the result is the
/// same for any number of threads and any order. Large loops run on the OpenMP threads: each
/// takes its own contiguous share, in order, a grain of items at a time, and a thread done
/// with its share takes the last grains left of the others'. Neighbouring items stay on one
/// thread, in its cache, and a thread that runs slower (a virtual machine's CPUs often do, by
/// a third and more for seconds at a time) holds the others up less than a static split. Small
/// loops run here, without entering the OpenMP runtime at all.
template <class F>
void parallel_for(std::size_t n, F&& f, std::size_t min_items = parallel_min_items) {
  if (n < min_items) {
    for (std::size_t i = 0; i < n; ++i) f(i);
    return;
  }
#ifdef _OPENMP
  const auto threads = static_cast<std::size_t>(std::max(1, omp_get_max_threads()));
  // Some 64 grains a thread: few enough takes, small enough tails.
  const std::size_t grain = std::max<std::size_t>(1, n / (64 * threads));
  const std::size_t grains = (n + grain - 1) / grain;
  // The shares are dealt before the threads start (no barrier inside). A team smaller than
  // asked for still runs every grain: the shares of threads that did not come are taken from
  // the back.
  std::vector<Share> shares(threads);
  for (std::size_t t = 0; t < threads; ++t) {
    shares[t].assign(static_cast<std::uint32_t>(grains * t / threads),
                     static_cast<std::uint32_t>(grains * (t + 1) / threads));
  }
#pragma omp parallel num_threads(static_cast<int>(threads))
  {
    const auto me = static_cast<std::size_t>(omp_get_thread_num());
    const auto run = [&](std::uint32_t g) {
      const std::size_t end = std::min(n, (g + 1) * grain);
      for (std::size_t i = g * grain; i < end; ++i) f(i);
    };
    for (std::uint32_t g; (g = shares[me].take_front()) != Share::nothing;) run(g);
    for (std::size_t k = 1; k < threads; ++k) {
      Share& other = shares[(me + k) % threads];
      for (std::uint32_t g; (g = other.take_back()) != Share::nothing;) run(g);
    }
  }
#else
  for (std::size_t i = 0; i < n; ++i) f(i);
#endif
}

/// Items per chunk of parallel_chunks: a fixed partition, whatever the thread count.
constexpr std::size_t reduction_chunk = 4096;

/// Splits [0, n) into chunks of `chunk` items and returns f(begin, end) of each, in chunk
/// order, computed in parallel. Folding the results in that order gives the same bits for any
/// number of threads; with a single chunk, the same bits as a serial loop. A fold whose bits
/// depend on where the chunks end (a floating-point sum) keeps the default size, so that it
/// stays the same whatever the caller.
template <class T, std::size_t chunk = reduction_chunk, class F>
std::vector<T> parallel_chunks(std::size_t n, F&& f) {
  const std::size_t chunks = (n + chunk - 1) / chunk;
  std::vector<T> out(chunks);
  parallel_for(
      chunks,
      [&](std::size_t c) {
        out[c] = f(c * chunk, std::min(n, (c + 1) * chunk));
      },
      parallel_min_chunks);
  return out;
}

}  // namespace wingflock::detail
