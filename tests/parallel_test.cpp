#include "../src/parallel.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <cstddef>
#include <thread>
#include <vector>

namespace wingflock::detail {
namespace {

/// Runs the test body with `threads` OpenMP threads, and restores the limit after.
using Threads = ScopedThreads;

TEST(ParallelFor, CallsEveryItemOnceForAnyCountAndThreads) {
  for (const int threads : {1, 2, 3, 4, 7}) {
    const Threads use(threads);
    for (const std::size_t n : {0UL, 1UL, 255UL, 256UL, 257UL, 1000UL, 12293UL, 100000UL}) {
      std::vector<std::atomic<int>> calls(n);
      parallel_for(n, [&](std::size_t i) { calls[i].fetch_add(1, std::memory_order_relaxed); });
      std::size_t wrong = 0;
      for (const auto& c : calls) wrong += c.load() != 1;
      EXPECT_EQ(wrong, 0U) << n << " items on " << threads << " threads";
    }
  }
}

TEST(ParallelFor, HonoursTheSmallestCountWorthThreads) {
  const Threads use(2);
  std::vector<std::atomic<int>> calls(3);
  parallel_for(3, [&](std::size_t i) { calls[i].fetch_add(1); }, 2);
  for (const auto& c : calls) EXPECT_EQ(c.load(), 1);
}

#ifdef _OPENMP
// A thread held up on the first item of its share: the other, done with its own, takes the
// rest of that share from the back, and each thread runs one contiguous stretch (the first
// thread's may be empty: a thread that starts late can find its whole share taken).
/// The threads a parallel region of `threads` gets here (fewer where the runtime limits them).
int team_of(int threads) {
  int team = 0;
#pragma omp parallel num_threads(threads)
  {
#pragma omp single
    team = omp_get_num_threads();
  }
  return team;
}

TEST(ParallelFor, AThreadDoneWithItsShareTakesTheRestOfAnothersFromTheBack) {
  const Threads use(2);
  if (team_of(2) < 2) GTEST_SKIP() << "the OpenMP runtime gives one thread only";
  constexpr std::size_t n = 4096;  // grains of 32 items, 64 a thread
  std::vector<int> ran_on(n, -1);
  std::atomic<bool> taken{false};  // an item of thread 0's share ran on thread 1
  parallel_for(n, [&](std::size_t i) {
    const int me = omp_get_thread_num();
    ran_on[i] = me;
    if (i < n / 2 && me == 1) taken = true;
    if (i == 0) {  // waits (at most 10 s) for the other thread to take from this share
      const auto give_up = std::chrono::steady_clock::now() + std::chrono::seconds(10);
      while (!taken && std::chrono::steady_clock::now() < give_up) std::this_thread::yield();
    }
  });
  ASSERT_TRUE(taken) << "thread 1 never took an item of thread 0's share";
  std::size_t first_of_1 = 0;
  while (first_of_1 < n && ran_on[first_of_1] == 0) ++first_of_1;
  EXPECT_LT(first_of_1, n / 2);
  for (std::size_t i = first_of_1; i < n; ++i) ASSERT_EQ(ran_on[i], 1) << "item " << i;
}

// Inside another parallel region (no nested teams) a loop gets a team of one thread, though
// two are the limit: that thread runs the other's share too.
TEST(ParallelFor, ATeamSmallerThanAskedForRunsEveryItem) {
  const Threads use(2);
  if (omp_get_max_active_levels() > 1) GTEST_SKIP() << "nested teams are on (OMP_MAX_ACTIVE_LEVELS)";
  const std::size_t n = 5000;
  std::vector<std::atomic<int>> calls(n);
  std::atomic<int> team{0};
#pragma omp parallel num_threads(2)
  {
#pragma omp single
    parallel_for(n, [&](std::size_t i) {
      calls[i].fetch_add(1, std::memory_order_relaxed);
      team = std::max(team.load(), omp_get_num_threads());
    });
  }
  std::size_t wrong = 0;
  for (const auto& c : calls) wrong += c.load() != 1;
  EXPECT_EQ(wrong, 0U);
  EXPECT_EQ(team.load(), 1) << "the nested loop had a team of its own: the case is not tested";
}
#endif

TEST(ParallelChunks, FoldsChunkResultsInOrderWhateverTheThreads) {
  const std::size_t n = 100000;
  const auto sums = [&] {
    return parallel_chunks<double>(n, [](std::size_t begin, std::size_t end) {
      double s = 0;
      for (std::size_t i = begin; i < end; ++i) s += 1.0 / static_cast<double>(i + 1);
      return s;
    });
  };
  std::vector<double> one;
  {
    const Threads use(1);
    one = sums();
  }
  ASSERT_EQ(one.size(), (n + reduction_chunk - 1) / reduction_chunk);
  for (const int threads : {2, 3, 4}) {
    const Threads use(threads);
    EXPECT_EQ(sums(), one) << threads << " threads";
  }
}

}  // namespace
}  // namespace wingflock::detail
