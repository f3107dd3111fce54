// `wingflock table3`: the paper's Table 3 from our runs, over several seeds.

#include "cli.hpp"

#include "wingflock/run.hpp"
#include "wingflock/scenario_io.hpp"

#include <fmt/format.h>

#include <array>
#include <cmath>
#include <cstdio>
#include <filesystem>

namespace wingflock::cli {

namespace {

/// One cell row of Table 3 as the paper printed it (SPEC 6).
struct PaperRow {
  const char* scenario;
  const char* method;
  double kappa_bar, e_q_bar, e_h_bar, Lambda;
};

constexpr std::array<PaperRow, 4> paper{{
    {"case1", "normal", 0.32, 4.57, 4.76, 0.9291},
    {"case1", "proposed", 0.30, 3.80, 5.49, 0.9800},
    {"case2", "normal", 0.20, 2.79, 1.66, 0.9828},
    {"case2", "proposed", 0.17, 1.70, 1.88, 0.9909},
}};

/// Running mean and sample standard deviation (Welford).
struct Moments {
  int n = 0;
  double mean = 0.0, m2 = 0.0;
  void add(double x) {
    ++n;
    const double d = x - mean;
    mean += d / n;
    m2 += d * (x - mean);
  }
  [[nodiscard]] double sd() const { return n > 1 ? std::sqrt(m2 / (n - 1)) : 0.0; }
};

std::string cell(const Moments& m, int digits, double scale = 1.0) {
  if (m.n == 1) return fmt::format("{:.{}f}", scale * m.mean, digits);
  return fmt::format("{:.{}f} ± {:.{}f}", scale * m.mean, digits, scale * m.sd(), digits);
}

}  // namespace

int run_table3(const Table3Options& options) {
  const std::filesystem::path folder = options.scenarios;
  fmt::print("Table 3 — ours: mean ± sd over {} seed(s) ({} .. {}); paper's value in brackets.\n",
             options.seeds, options.first_seed,
             options.first_seed + static_cast<unsigned long long>(options.seeds) - 1);
  for (const std::string& set : options.sets) fmt::print("Override in every cell: {}\n", set);
  fmt::print("\n");
  fmt::print("| case | method | kappa_bar | e_q_bar [m] | e_h_bar [m] | Lambda [%] |\n");
  fmt::print("|------|--------|-----------|-------------|-------------|------------|\n");
  for (const PaperRow& row : paper) {
    const std::filesystem::path file = folder / (std::string(row.scenario) + ".yaml");
    const bool normal = std::string_view(row.method) == "normal";
    Moments kappa, e_q, e_h, Lambda;
    for (int k = 0; k < options.seeds; ++k) {
      std::vector<Override> overrides{
          {"control.flocking", normal ? "normal" : "altitude-consensus"},
          {"control.avoidance", normal ? "apf" : "lm-apf"},
          {"simulation.seed", std::to_string(options.first_seed + static_cast<unsigned>(k))}};
      for (const std::string& set : options.sets) overrides.push_back(parse_override(set));
      const RunResult r = simulate(load_scenario_file(file, overrides));
      kappa.add(r.metrics.kappa_bar);
      e_q.add(r.metrics.e_q_bar);
      e_h.add(r.metrics.e_h_bar);
      Lambda.add(r.metrics.Lambda);
    }
    fmt::print("| {} | {} | {} [{:.2f}] | {} [{:.2f}] | {} [{:.2f}] | {} [{:.2f}] |\n",
               row.scenario, row.method, cell(kappa, 3), row.kappa_bar, cell(e_q, 2), row.e_q_bar,
               cell(e_h, 2), row.e_h_bar, cell(Lambda, 2, 100.0), 100.0 * row.Lambda);
    std::fflush(stdout);
  }
  return exit_ok;
}

}  // namespace wingflock::cli
