#pragma once
/// Shared pieces of the wingflock command-line tool.

#include <string>
#include <vector>

namespace wingflock::cli {

/// Exit codes, one per class of failure (docs/cli.md).
enum Exit : int {
  exit_ok = 0,
  exit_internal = 1,   ///< a bug: an unexpected exception
  exit_usage = 2,      ///< bad command line
  exit_data = 3,       ///< a scenario (file or --set) was rejected
  exit_io = 4,         ///< a file or folder could not be read or written
  exit_numerical = 5,  ///< the simulation diverged (non-finite state)
};

struct Table3Options {
  std::string scenarios = "scenarios/paper";  ///< folder holding case1.yaml and case2.yaml
  int seeds = 10;                             ///< seeds per cell
  unsigned long long first_seed = 1;          ///< seeds first_seed .. first_seed + seeds - 1
  std::vector<std::string> sets;              ///< key.path=value overrides for every cell
};

/// Runs both paper cases with both methods and prints Table 3 beside the paper's values.
int run_table3(const Table3Options& options);

}  // namespace wingflock::cli
