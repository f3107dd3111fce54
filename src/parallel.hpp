#pragma once
// Internal: the one place that runs per-UAV loops on OpenMP threads.

#include <algorithm>
#include <cstddef>
#include <thread>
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

/// Calls f(i) for i in [0, n). Large loops are split statically over the OpenMP threads; f must
/// write only its own item's outputs, so the result is the same for any number of threads.
/// Small loops run here, without entering the OpenMP runtime at all.
template <class F>
void parallel_for(std::size_t n, F&& f, std::size_t min_items = parallel_min_items) {
  if (n < min_items) {
    for (std::size_t i = 0; i < n; ++i) f(i);
    return;
  }
#pragma omp parallel for schedule(static)
  for (std::size_t i = 0; i < n; ++i) f(i);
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
