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

/// Runs the scenario and writes its folder. The folder must not exist (OutputError
/// otherwise); scenario.yaml is written first, states.csv while the run goes, timeseries.csv
/// after it and summary.json last, so a folder with a summary holds a complete run.
RunResult run_to_folder(const Scenario& scenario, const std::filesystem::path& folder,
                        const ProgressSink& on_progress = {});

/// The summary.json text of a finished run (schema 1).
[[nodiscard]] std::string summary_json(const Scenario& scenario, const RunResult& result);

}  // namespace wingflock
