#pragma once
/// Shared pieces of the wingflock command-line tool.

#include "wingflock/replay.hpp"
#include "wingflock/run.hpp"

#include <chrono>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <span>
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
  exit_finished = 7,   ///< resume: the run is complete or failed already; nothing to go on with
  exit_warnings = 8,   ///< --strict: the run finished with warnings (run_warnings)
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
  std::vector<std::string> laws;              ///< the variants to run (law_variants); empty: the ablation
};

struct SweepOptions {
  std::string file;      ///< the sweep file
  std::string out;       ///< results folder; default runs/sweep-<name>
  unsigned jobs = 0;     ///< worker threads of this process; 0: all cores (1 a rank under mpirun)
  bool resume = false;   ///< finish a killed sweep's folder
  bool dry_run = false;  ///< say how many runs and about how long, run nothing
};

/// `wingflock sweep` (apps/sweep.cpp). Under mpirun it loads the MPI plugin and shares the
/// runs among the ranks; argc and argv go to MPI_Init.
int run_sweep(const SweepOptions& options, int argc, char** argv);

/// `wingflock laws`: the laws and their parameters, as text or as docs/scenario-format.md's
/// Markdown table.
int run_laws(bool as_markdown);

/// `wingflock reproduce`: Table 3 with statistics, the ablation, and the figures.
int run_reproduce(const ReproduceOptions& options);

struct ViewOptions {
  std::vector<std::string> runs;  ///< one or two run folders
  std::string out;                ///< the HTML file; default: in the first run folder
  std::int64_t max_uav = 1000;    ///< UAVs drawn per run (an even sample beyond)
  double max_mb = 48.0;           ///< size budget of the file [MB]
  std::string viewer;             ///< viewer template; default: viewer.html beside the binary
};

/// `wingflock view`: one self-contained HTML replay of one or two runs.
int run_view(const ViewOptions& options);

/// The viewer template: `given`, or viewer.html beside this binary (the build puts it there
/// when Node.js is present).
std::filesystem::path viewer_path(const std::string& given = {});
/// Its text; none when the file is missing.
std::optional<std::string> load_viewer(const std::filesystem::path& path);
inline constexpr const char* viewer_missing =
    "the 3D viewer is not built. It needs Node.js and npm: install them (apt install nodejs "
    "npm), run scripts/install-deps, and build again; or pass --viewer FILE";

/// Writes the replay page of the run folders to `out` (RunFolderError, std::length_error,
/// OutputError); returns what it kept of each run.
ReplayPayload write_replay(const std::string& page_template,
                           std::span<const std::filesystem::path> runs,
                           const std::filesystem::path& out, const ReplayOptions& options = {});

}  // namespace wingflock::cli
