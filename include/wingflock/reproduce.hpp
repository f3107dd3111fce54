#pragma once
/// Reproduction of the paper's Table 3 over many seeds, with the ablation of the method's
/// parts: the runs, their statistics, and the tables that `wingflock reproduce` writes.

#include "wingflock/batch.hpp"
#include "wingflock/scenario_io.hpp"
#include "wingflock/stats.hpp"

#include <cstdint>
#include <filesystem>
#include <map>
#include <span>
#include <string>
#include <string_view>
#include <tuple>
#include <vector>

namespace wingflock {

/// One configuration of the ablation, made from a scenario file by overrides.
struct Variant {
  std::string name;                 ///< identifier in tables and folder names, e.g. "proposed"
  std::string label;                ///< what it is, in words
  std::vector<Override> overrides;  ///< how it is made from the scenario file
};

/// The six configurations: the four pairings of flocking (normal / altitude consensus) and
/// avoidance (APF / improved APF) with the default gains (docs/model.md §3), then the two altitude-consensus
/// pairings with the other reading of Table 2 (c_ql = 1, c_pl = 2). "normal" and "proposed"
/// are the paper's two methods.
[[nodiscard]] std::vector<Variant> ablation_variants();

/// The variant a name gives: a preset (`normal`, `proposed`), a pairing
/// `<flocking>+<avoidance>`, or a flocking law alone, which takes the paper's improved APF
/// (`<flocking>+lm-apf`). Throws std::invalid_argument naming an unknown law (with the
/// likeliest one meant).
[[nodiscard]] Variant law_variant(const std::string& name);

/// The variants `reproduce --laws` names, in its order: a preset (`normal`, `proposed`), a
/// pairing `<flocking>+<avoidance>`, or a flocking law alone, which takes the paper's
/// improved APF (`<flocking>+lm-apf`); named as variant_name names the pairing. Throws
/// std::invalid_argument naming an unknown law (with the likeliest one meant), or a repeated
/// name.
[[nodiscard]] std::vector<Variant> law_variants(const std::vector<std::string>& names);

/// One row of the paper's Table 3 (docs/model.md §6).
struct PaperCell {
  const char* scenario;  ///< "case1" or "case2"
  const char* method;    ///< "normal" or "proposed"
  double kappa_bar, e_q_bar, e_h_bar;
  double Lambda;         ///< a fraction
};
[[nodiscard]] const std::vector<PaperCell>& paper_table3();

/// What values a metric takes, which decides its interval over seeds.
enum class Domain {
  real,   ///< any value: the Student-t interval
  count,  ///< >= 0, often 0: the bootstrap interval (summarize_bootstrap), never below 0
  share,  ///< in [0, 1], often 1: the bootstrap interval, within [0, 1]
};

/// A per-run metric as the tables show it.
struct MetricColumn {
  const char* key;       ///< summary.json name, e.g. "e_q_bar"
  const char* heading;   ///< markdown heading with unit
  double (*get)(const RunMetrics&);
  double scale;          ///< multiplier for markdown (100 for Lambda in %)
  int digits;            ///< decimals in markdown
  bool higher_is_better; ///< Lambda, lambda2, separations: yes; errors and kappa: no
  Domain domain = Domain::real;
};

/// Every run of a reproduction: cases x variants x seeds.
struct Reproduction {
  std::vector<std::string> cases;      ///< scenario names, e.g. case1, case2
  std::vector<Variant> variants;       ///< configurations
  std::vector<std::uint64_t> seeds;    ///< the same seeds for every case and variant
  std::vector<RunMetrics> runs;        ///< (cases x variants x seeds) metrics, seed fastest

  [[nodiscard]] const RunMetrics& at(std::size_t c, std::size_t v, std::size_t s) const {
    return runs[(c * variants.size() + v) * seeds.size() + s];
  }
  [[nodiscard]] std::size_t variant(const std::string& name) const;  ///< index by name
  /// Whether the paper's two methods are among the variants: Table 3 compares them.
  [[nodiscard]] bool has_paper_methods() const;
  /// The two variants a reproduction draws and replays side by side: the paper's methods where
  /// both are there, else the first two (the first twice where there is one).
  [[nodiscard]] std::pair<std::size_t, std::size_t> shown() const;

  /// The metric `key`'s values over the seeds of case c and variant v summarised, with the
  /// interval its domain calls for; computed once (a bootstrap takes milliseconds, and the
  /// tables show each cell more than once).
  [[nodiscard]] const SampleSummary& summary(std::size_t c, std::size_t v,
                                             const MetricColumn& m) const;

 private:
  mutable std::map<std::tuple<std::size_t, std::size_t, std::string>, SampleSummary> summaries_;
};

/// Loads each scenario file once per variant (so that bad files fail before any run), then
/// runs every case x variant x seed on `jobs` threads (0: all cores). `common` overrides apply
/// to every case before each variant's own.
[[nodiscard]] Reproduction run_reproduction(const std::vector<std::filesystem::path>& scenario_files,
                                            const std::vector<Variant>& variants, int seeds,
                                            std::uint64_t first_seed, unsigned jobs,
                                            const ProgressSink& on_progress = {},
                                            const std::vector<Override>& common = {});

/// A metric's values over seeds summarised, with the interval its domain calls for.
[[nodiscard]] SampleSummary summarize(const MetricColumn& m, std::span<const double> x);
[[nodiscard]] const std::vector<MetricColumn>& table3_metrics();    ///< kappa, e_q, e_h, Lambda
[[nodiscard]] const std::vector<MetricColumn>& ablation_metrics();  ///< those and more

/// The values of one metric over the seeds of one case and variant.
[[nodiscard]] std::vector<double> sample(const Reproduction& r, std::size_t c, std::size_t v,
                                         const MetricColumn& m);

/// table3.csv: case,method,metric,paper,n,mean,sd,ci95_low,ci95_high (Lambda as a fraction).
[[nodiscard]] std::string table3_csv(const Reproduction& r);
/// table3_paired.csv: the paired comparison proposed - normal per case and metric.
[[nodiscard]] std::string table3_paired_csv(const Reproduction& r);
/// table3.md: both, for reading; with `canonical` (the canonical scenarios' reproduction over
/// the same seeds, for a folder of other setups of the paper's cases), its mean in each cell,
/// beside the paper's.
[[nodiscard]] std::string table3_markdown(const Reproduction& r, const Reproduction* canonical = nullptr);
/// ablation.csv: case,variant,metric,n,mean,sd,ci95_low,ci95_high.
[[nodiscard]] std::string ablation_csv(const Reproduction& r);
/// ablation.md.
[[nodiscard]] std::string ablation_markdown(const Reproduction& r);

/// Markdown text for a terminal: each pipe table as aligned plain columns, its header
/// underlined, `<br>` as " / " and `**bold**` as plain; every other line as it is.
[[nodiscard]] std::string plain_text(std::string_view markdown);

/// The seed of case c whose e_q_bar under both shown variants (Reproduction::shown) lies
/// nearest the medians (in units of each variant's standard deviation): a typical run to draw.
[[nodiscard]] std::uint64_t representative_seed(const Reproduction& r, std::size_t c);

}  // namespace wingflock
