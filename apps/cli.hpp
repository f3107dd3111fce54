#pragma once
/// Shared pieces of the wingflock command-line tool.

#include "wingflock/run.hpp"

#include <chrono>
#include <cstdint>
#include <string>
#include <vector>

namespace wingflock::cli {

/// Exit codes, one per class of failure (docs/cli.md).
enum Exit : int {
  exit_ok = 0,
  exit_internal = 1,   ///< a bug: an unexpected exception
  exit_usage = 2,      ///< bad command line
  exit_data = 3,       ///< a scenario (file or --set) was rejected
  exit_missing = 4,    ///< an input file is missing or cannot be read
  exit_io = 5,         ///< an output folder or file could not be created or written
  exit_numerical = 6,  ///< the run diverged or left the envelope (the folder is marked failed)
};

/// Progress on stderr, only when it is a terminal and the work has taken over a second.
class Progress {
 public:
  explicit Progress(std::string unit);
  Progress(const Progress&) = delete;
  Progress& operator=(const Progress&) = delete;
  ~Progress();
  void operator()(std::int64_t done, std::int64_t total);

 private:
  std::string unit_;
  bool enabled_;
  bool shown_ = false;
  std::chrono::steady_clock::time_point start_;
};

struct ReproduceOptions {
  std::string scenarios = "scenarios/paper";  ///< folder of scenario files, each run as a case
  int seeds = 100;                            ///< seeds per cell
  unsigned long long first_seed = 1;          ///< seeds first_seed .. first_seed + seeds - 1
  unsigned jobs = 0;                          ///< worker threads; 0: all cores
  std::string out;                            ///< output folder; default runs/reproduce-K
  bool figures = true;                        ///< draw the figures with the plot script
  std::string plot_script;                    ///< default: scripts/plot of the source tree
  std::vector<std::string> sets;              ///< key.path=value overrides for every case
};

/// `wingflock reproduce`: Table 3 with statistics, the ablation, and the figures.
int run_reproduce(const ReproduceOptions& options);

}  // namespace wingflock::cli
