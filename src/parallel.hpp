#pragma once
// Internal: the one place that runs per-UAV loops on OpenMP threads.

#include <cstddef>

namespace wingflock::detail {

/// Below this many items a parallel loop costs more in thread start-up than it saves.
constexpr std::size_t parallel_min_items = 256;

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

}  // namespace wingflock::detail
