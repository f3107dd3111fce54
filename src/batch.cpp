#include "wingflock/batch.hpp"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <exception>
#include <mutex>
#include <thread>

namespace wingflock {

std::vector<RunMetrics> run_batch(std::span<const Scenario> jobs, unsigned threads,
                                  const ProgressSink& on_progress) {
  if (threads == 0) threads = std::max(1u, std::thread::hardware_concurrency());
  threads = std::min<unsigned>(threads, static_cast<unsigned>(std::max<std::size_t>(1, jobs.size())));

  std::vector<RunMetrics> results(jobs.size());
  std::atomic<std::size_t> next{0};
  std::atomic<std::size_t> done{0};
  std::atomic<bool> failed{false};
  std::exception_ptr error;
  std::mutex error_mutex;

  const auto worker = [&] {
    for (std::size_t k = next++; k < jobs.size() && !failed; k = next++) {
      try {
        RunHooks hooks;
        hooks.keep_series = false;  // the metrics are all a batch keeps
        hooks.measure_beside = false;  // the pool has a run on every core
        results[k] = simulate(jobs[k], hooks).metrics;
      } catch (...) {
        const std::lock_guard lock(error_mutex);
        if (!error) error = std::current_exception();
        failed = true;
      }
      ++done;
    }
  };
  {
    std::vector<std::jthread> pool;
    for (unsigned t = 0; t < threads; ++t) pool.emplace_back(worker);
    // Report progress from this thread while the pool works.
    while (on_progress && done < jobs.size() && !failed) {
      on_progress(static_cast<std::int64_t>(done.load()), static_cast<std::int64_t>(jobs.size()));
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
  }  // joins
  if (error) std::rethrow_exception(error);
  if (on_progress) on_progress(static_cast<std::int64_t>(jobs.size()), static_cast<std::int64_t>(jobs.size()));
  return results;
}

}  // namespace wingflock
