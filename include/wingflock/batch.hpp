#pragma once
/// Many independent runs in parallel. Each run is deterministic by its scenario (seed
/// included) and its result lands at its own index, so the results do not depend on the
/// number of threads or on scheduling.

#include "wingflock/run.hpp"
#include "wingflock/scenario.hpp"

#include <span>
#include <vector>

namespace wingflock {

/// Runs every scenario with `simulate` on `threads` worker threads (0: one per hardware
/// thread) and returns their run metrics in the order of `jobs`. `on_progress`, if given, is
/// called from the calling thread only. The first exception a run throws is rethrown after
/// every worker has stopped.
[[nodiscard]] std::vector<RunMetrics> run_batch(std::span<const Scenario> jobs, unsigned threads,
                                                const ProgressSink& on_progress = {});

}  // namespace wingflock
