#pragma once
/// Sweeps: many runs over scenarios x laws x factor values x seeds, one row each, and their
/// tables (docs/sweeps.md). The plan is a function of the sweep file alone, and each row of
/// its run alone, so whoever runs a row (a thread, an MPI rank, a resumed sweep) writes the
/// same bytes.

#include "wingflock/reproduce.hpp"
#include "wingflock/simulation.hpp"
#include "wingflock/scenario.hpp"
#include "wingflock/scenario_io.hpp"

#include <cstdint>
#include <filesystem>
#include <functional>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace wingflock {

/// A factor: a scenario key and the values it takes (YAML texts, as `--set` takes them).
struct SweepFactor {
  std::string key;                  ///< dotted key path, e.g. control.lm_apf.c_o
  std::vector<std::string> values;  ///< for a grid
};

/// A box side for a sample: the key's range; whole numbers at both ends sample whole numbers.
struct SweepRange {
  std::string key;
  double low = 0.0, high = 0.0;
  bool whole = false;
};

enum class SweepSampling { grid, random, latin_hypercube };

/// A sweep file, read and checked (load_sweep_file).
struct SweepSpec {
  std::filesystem::path file;                   ///< where it was read from
  std::string name;                             ///< names the default results folder
  std::vector<std::filesystem::path> scenarios; ///< the base scenario files
  std::vector<Variant> variants;                ///< the laws (law_variant of each name; reproduce's ablation)
  std::vector<std::uint64_t> seeds;             ///< every point runs every seed
  SweepSampling sampling = SweepSampling::grid;
  std::vector<SweepFactor> grid;                ///< the grid's factors (all combinations)
  std::vector<SweepRange> box;                  ///< the sample's box
  std::int64_t samples = 0;                     ///< points drawn from the box
  std::uint64_t sample_seed = 1;                ///< their draw's seed
  std::vector<Override> overrides;              ///< applied to every run before the factors
  std::vector<std::int64_t> folders;            ///< runs that also write a run folder
  std::string text;                             ///< the file's bytes (a results folder's key)
};

/// Reads a sweep file strictly: unknown keys (with did-you-mean), wrong types, empty lists,
/// sample counts out of range, factors that name no key of the scenario (tried on each base
/// scenario). Throws ScenarioError with the file, line and column, as for scenarios.
[[nodiscard]] SweepSpec load_sweep_file(const std::filesystem::path& path);
/// The same from the file's text; `path` names it in messages, and relative scenario paths
/// are taken from its folder.
[[nodiscard]] SweepSpec load_sweep_text(std::string_view text, const std::filesystem::path& path);

/// The sweep's runs, in their order: scenario, then variant, then point, then seed (fastest).
class SweepPlan {
 public:
  explicit SweepPlan(SweepSpec spec);

  [[nodiscard]] std::int64_t runs() const;
  [[nodiscard]] const SweepSpec& spec() const { return spec_; }
  [[nodiscard]] std::size_t points() const { return points_.size(); }
  /// The factors' keys, in column order.
  [[nodiscard]] const std::vector<std::string>& factor_keys() const { return keys_; }

  struct Run {
    std::int64_t index = 0;
    std::size_t scenario = 0, variant = 0, point = 0;
    std::uint64_t seed = 0;
    std::int64_t cell = 0;  ///< scenario x variant x point: the runs that differ by seed alone
  };
  [[nodiscard]] Run run(std::int64_t index) const;
  /// The resolved scenario of a run (its scenario file, the sweep's overrides, the variant's,
  /// the point's values, the seed).
  [[nodiscard]] Scenario scenario(std::int64_t index) const;
  /// The values of a point, as the rows write them.
  [[nodiscard]] const std::vector<std::string>& point(std::size_t p) const { return points_[p]; }
  [[nodiscard]] const std::vector<Variant>& variants() const { return spec_.variants; }
  [[nodiscard]] const std::string& scenario_name(std::size_t s) const { return names_[s]; }

  /// results.csv's header: run, cell, scenario, variant, the factors, seed, the metrics.
  [[nodiscard]] std::string header() const;
  /// One run, computed: its row of results.csv (without the line's end) and its wall time.
  struct Row {
    std::int64_t index = 0;
    std::string text;
    double wall_s = 0.0;
    RunMetrics metrics = {};                  ///< the run's metrics (default where it did not run)
    std::optional<NumericalError> diverged;   ///< where the run diverged (its status says so too)
  };
  /// Runs it (writing its run folder under `folders_root` where the sweep asks for one).
  [[nodiscard]] Row compute(std::int64_t index, const std::filesystem::path& folders_root = {}) const;

 private:
  SweepSpec spec_;
  std::uint64_t id_;  ///< this plan among all made (a thread's cache of the last cell's scenario)
  std::vector<std::string> names_;                 ///< the base scenarios' names
  std::vector<std::string> keys_;
  std::vector<std::vector<std::string>> points_;  ///< (points x factors) values as YAML text
};

/// Runs `todo` (run indices) on `jobs` threads (0: every core), each run on one thread, and
/// calls on_row with each row as it finishes (one call at a time, from the worker threads).
/// Returns the rows in the order they finished. The first exception a run or on_row throws
/// is rethrown once every thread has stopped; no run starts after it.
std::vector<SweepPlan::Row> run_sweep_rows(const SweepPlan& plan, std::span<const std::int64_t> todo,
                                           unsigned jobs,
                                           const std::function<void(const SweepPlan::Row&)>& on_row = {},
                                           const std::filesystem::path& folders_root = {});

/// The fields of a row (or of the header) as SweepPlan writes them, quotes undone.
[[nodiscard]] std::vector<std::string> split_sweep_row(const std::string& row);

/// The metric names of a row, in column order (summary.json's metrics).
[[nodiscard]] const std::vector<std::string>& sweep_metric_names();

/// The tables of a finished sweep from its rows (any order, each run once).
struct SweepTables {
  std::string results_csv;   ///< every row, by run
  std::string timings_csv;   ///< run, wall_s (which differ from repeat to repeat)
  std::string cells_csv;     ///< cell, scenario, variant, factors, metric, n, mean, sd, ci95_low, ci95_high
  std::string cells_markdown;
};
[[nodiscard]] SweepTables sweep_tables(const SweepPlan& plan, std::vector<SweepPlan::Row> rows);

/// results.h5: the results as one dataset per column under /results (int64 where every value
/// is a whole number, else float64 with NaN for none, or strings),
/// their order in the attribute `columns`, the sweep file as the root attribute `sweep`, and
/// each cell's resolved scenario (at its first seed) in /cells/scenario. Throws OutputError.
void write_sweep_hdf5(const std::filesystem::path& path, const SweepPlan& plan,
                      const std::vector<SweepPlan::Row>& rows);

}  // namespace wingflock
