#pragma once
/// The run folder (docs/cli.md): scenario.yaml, timeseries.csv, states.csv, resources.json,
/// summary.json, and checkpoint.bin while a checkpointed run goes.

#include "wingflock/run.hpp"
#include "wingflock/scenario.hpp"

#include <filesystem>
#include <span>
#include <stdexcept>
#include <string>

namespace wingflock {

/// A column of timeseries.csv: its header and its value at a step.
struct SeriesColumn {
  const char* name;
  double (*value)(const StepMetrics& m);
};

/// timeseries.csv's columns in file order (docs/cli.md), which the Python package's series
/// take too.
[[nodiscard]] std::span<const SeriesColumn> timeseries_columns();

/// A run folder could not be written.
class OutputError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// `runs/<name>-<variant>-seed<N>` (variant_name) under `root`, with `-2`, `-3`, ... appended while the
/// folder exists, so that no run is ever overwritten.
[[nodiscard]] std::filesystem::path default_run_folder(const std::filesystem::path& root,
                                                       const Scenario& scenario);

/// A run folder cannot be resumed; what() says why.
class ResumeError : public std::runtime_error {
 public:
  enum Kind {
    missing,   ///< no such folder, not a run folder, or a run that left no checkpoint
    corrupt,   ///< the checkpoint is cut short, altered or of another version; scenario.yaml
               ///< was edited since; the streamed files lost data
    finished,  ///< the run is complete, or failed (it would fail again)
  };
  ResumeError(Kind kind_, const std::string& what) : std::runtime_error(what), kind(kind_) {}
  Kind kind;
};

/// How run_to_folder reports and checkpoints.
struct FolderRunOptions {
  ProgressSink on_progress;  ///< progress (optional)
  /// Steps between checkpoints (checkpoint.bin, replaced whole each time); 0: none.
  std::int64_t checkpoint_every_steps = 0;
};

/// Runs the scenario and writes its folder. The folder must not exist, and the disk must have
/// room for the estimated output (OutputError otherwise). scenario.yaml is written first,
/// states.csv and timeseries.csv while the run goes, resources.json (memory and timing) and
/// summary.json last; each file appears under its name only when complete (written as
/// `<name>.partial`, then renamed), so a folder with a summary holds a complete run. With
/// checkpoints, checkpoint.bin holds the run's state every so many steps, from which
/// resume_run_folder goes on; it is removed once the summary is written. A run that fails
/// numerically keeps its .partial files, gets a failed.json naming step, time, UAV and
/// quantity, and rethrows.
RunResult run_to_folder(const Scenario& scenario, const std::filesystem::path& folder,
                        const FolderRunOptions& options = {});

/// Goes on with a run whose process was killed, from the last checkpoint in its folder, and
/// ends with summary.json, timeseries.csv and states.csv byte for byte those of the run that
/// was not interrupted. Throws ResumeError, before anything in the folder changes, for a
/// folder that cannot be resumed.
RunResult resume_run_folder(const std::filesystem::path& folder, const ProgressSink& on_progress = {});

/// Writes a whole text file as `<path>.partial`, renamed to `path` when complete, so no reader
/// sees it half-written. Throws OutputError naming the file.
void write_text_file(const std::filesystem::path& path, const std::string& text);

/// The summary.json text of a finished run (schema 1): a function of the scenario and seed
/// alone, the same bytes on every repeat.
[[nodiscard]] std::string summary_json(const Scenario& scenario, const RunResult& result);

/// The resources.json text of a finished run (schema 1): memory per UAV and wall times, which
/// differ from repeat to repeat.
[[nodiscard]] std::string resources_json(const Scenario& scenario, const RunResult& result);

}  // namespace wingflock
