#pragma once
/// The run folder (SPEC 7): summary.json, timeseries.csv, states.csv, scenario.yaml.

#include "wingflock/run.hpp"
#include "wingflock/scenario.hpp"

#include <filesystem>
#include <stdexcept>
#include <string>

namespace wingflock {

/// A run folder could not be written.
class OutputError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// `runs/<name>-<preset>-seed<N>` under `root`, with `-2`, `-3`, ... appended while the
/// folder exists, so that no run is ever overwritten.
[[nodiscard]] std::filesystem::path default_run_folder(const std::filesystem::path& root,
                                                       const Scenario& scenario);

/// Runs the scenario and writes its folder. The folder must not exist, and the disk must have
/// room for the estimated output (OutputError otherwise). scenario.yaml is written first,
/// states.csv and timeseries.csv while the run goes, summary.json last; each file appears
/// under its name only when complete (written as `<name>.partial`, then renamed), so a
/// folder with a summary holds a complete run. A run that fails numerically keeps its
/// .partial files, gets a failed.json naming step, time, UAV and quantity, and rethrows.
RunResult run_to_folder(const Scenario& scenario, const std::filesystem::path& folder,
                        const ProgressSink& on_progress = {});

/// Writes a whole text file as `<path>.partial`, renamed to `path` when complete, so no reader
/// sees it half-written. Throws OutputError naming the file.
void write_text_file(const std::filesystem::path& path, const std::string& text);

/// The summary.json text of a finished run (schema 1).
[[nodiscard]] std::string summary_json(const Scenario& scenario, const RunResult& result);

}  // namespace wingflock
