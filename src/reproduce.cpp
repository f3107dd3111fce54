#include "wingflock/reproduce.hpp"

#include "wingflock/sweep.hpp"

#include <fmt/format.h>
#include <fmt/ranges.h>

#include <algorithm>
#include <string_view>
#include <vector>
#include <cmath>
#include <limits>
#include <numeric>
#include <stdexcept>

namespace wingflock {

std::vector<Variant> ablation_variants() {
  const Override gains_b1{"control.altitude_consensus.c_ql", "1"};
  const Override gains_b2{"control.altitude_consensus.c_pl", "2"};
  // Named as runs are (variant_name), the other gain reading with "/B".
  const auto variant = [&](const char* flocking, const char* avoidance, const char* label,
                           bool gains_b = false) {
    Variant out{variant_name(flocking_law(flocking), avoidance_law(avoidance)), label,
                {{"control.flocking", flocking}, {"control.avoidance", avoidance}}};
    if (gains_b) {
      out.name += "/B";
      out.overrides.push_back(gains_b1);
      out.overrides.push_back(gains_b2);
    }
    return out;
  };
  std::vector<Variant> v{
      variant("normal", "apf", "normal flocking + basic APF (the paper's normal method)"),
      variant("normal", "lm-apf", "normal flocking + improved APF"),
      variant("altitude-consensus", "apf", "altitude consensus + basic APF"),
      variant("altitude-consensus", "lm-apf", "altitude consensus + improved APF (the paper's method)"),
      variant("altitude-consensus", "apf", "altitude consensus + basic APF, c_ql = 1, c_pl = 2", true),
      variant("altitude-consensus", "lm-apf", "the paper's method with c_ql = 1, c_pl = 2", true),
  };
  return v;
}

Variant law_variant(const std::string& name) {
  const auto law_named = [](const std::string& law_name, LawKind kind) -> const LawInfo& {
    std::vector<std::string> known;
    for (const LawInfo& law : laws()) {
      if (law.kind != kind) continue;
      if (law.name == law_name) return law;
      known.push_back(law.name);
    }
    throw std::invalid_argument(fmt::format(
        "`{}` is not {} law (expected one of {}){}", law_name,
        kind == LawKind::flocking ? "a flocking" : "an avoidance", fmt::join(known, ", "),
        did_you_mean(law_name, known)));
  };
  if (name == "normal" || name == "proposed") {
    const std::vector<Variant> presets = ablation_variants();
    return *std::find_if(presets.begin(), presets.end(), [&](const Variant& p) { return p.name == name; });
  }
  if (const std::size_t plus = name.find('+'); plus != std::string::npos) {
    const LawInfo& flocking = law_named(name.substr(0, plus), LawKind::flocking);
    const LawInfo& avoidance = law_named(name.substr(plus + 1), LawKind::avoidance);
    return {name, fmt::format("{} + {}", flocking.summary, avoidance.name),
            {{"control.flocking", flocking.name}, {"control.avoidance", avoidance.name}}};
  }
  // Alone, with the paper's avoidance law, and named as the pairing is everywhere.
  const LawInfo& flocking = law_named(name, LawKind::flocking);
  const char* avoidance = avoidance_law("lm-apf").name;
  return {fmt::format("{}+{}", flocking.name, avoidance), fmt::format("{} + {}", flocking.summary, avoidance),
          {{"control.flocking", flocking.name}, {"control.avoidance", avoidance}}};
}

std::vector<Variant> law_variants(const std::vector<std::string>& names) {
  std::vector<Variant> out;
  for (const std::string& name : names) {
    Variant v = law_variant(name);
    if (std::any_of(out.begin(), out.end(), [&](const Variant& o) { return o.name == v.name; })) {
      throw std::invalid_argument(fmt::format("`{}` is named twice", name));
    }
    out.push_back(std::move(v));
  }
  return out;
}

const std::vector<PaperCell>& paper_table3() {
  static const std::vector<PaperCell> cells{
      {"case1", "normal", 0.32, 4.57, 4.76, 0.9291},
      {"case1", "proposed", 0.30, 3.80, 5.49, 0.9800},
      {"case2", "normal", 0.20, 2.79, 1.66, 0.9828},
      {"case2", "proposed", 0.17, 1.70, 1.88, 0.9909},
  };
  return cells;
}

std::size_t Reproduction::variant(const std::string& name) const {
  for (std::size_t v = 0; v < variants.size(); ++v) {
    if (variants[v].name == name) return v;
  }
  throw std::out_of_range("no variant " + name);
}

bool Reproduction::has_paper_methods() const {
  const auto has = [&](const char* name) {
    return std::any_of(variants.begin(), variants.end(), [&](const Variant& v) { return v.name == name; });
  };
  return has("normal") && has("proposed");
}

std::pair<std::size_t, std::size_t> Reproduction::shown() const {
  if (has_paper_methods()) return {variant("normal"), variant("proposed")};
  return {0, std::min<std::size_t>(1, variants.size() - 1)};
}

Reproduction run_reproduction(const std::vector<std::filesystem::path>& scenario_files,
                              const std::vector<Variant>& variants, int seeds,
                              std::uint64_t first_seed, unsigned jobs,
                              const ProgressSink& on_progress,
                              const std::vector<Override>& common) {
  Reproduction r;
  r.variants = variants;
  for (int k = 0; k < seeds; ++k) r.seeds.push_back(first_seed + static_cast<std::uint64_t>(k));
  // A sweep without factors: its runs are cases x variants x seeds in this order, which is the
  // order of Reproduction::runs.
  SweepSpec spec;
  spec.name = "reproduce";
  spec.scenarios = scenario_files;
  spec.variants = variants;
  spec.seeds = r.seeds;
  spec.overrides = common;
  for (const auto& file : scenario_files) {
    for (const Variant& v : variants) {  // every file under every variant, before any run
      std::vector<Override> overrides = common;
      overrides.insert(overrides.end(), v.overrides.begin(), v.overrides.end());
      const Scenario base = load_scenario_file(file, overrides);
      if (&v == &variants.front()) r.cases.push_back(base.name);
    }
  }
  const SweepPlan plan(std::move(spec));
  std::vector<std::int64_t> all(static_cast<std::size_t>(plan.runs()));
  std::iota(all.begin(), all.end(), 0);
  std::int64_t done = 0;
  std::vector<SweepPlan::Row> rows = run_sweep_rows(plan, all, jobs, [&](const SweepPlan::Row&) {
    if (on_progress) on_progress(++done, plan.runs());
  });
  std::sort(rows.begin(), rows.end(), [](const auto& a, const auto& b) { return a.index < b.index; });
  r.runs.resize(rows.size());
  for (auto& row : rows) {
    if (row.diverged) throw *row.diverged;  // the first by run, whatever the threads
    r.runs[static_cast<std::size_t>(row.index)] = row.metrics;
  }
  return r;
}

const std::vector<MetricColumn>& table3_metrics() {
  static const std::vector<MetricColumn> m{
      {"kappa_bar", "kappa_bar", [](const RunMetrics& x) { return x.kappa_bar; }, 1.0, 3, false},
      {"e_q_bar", "e_q_bar [m]", [](const RunMetrics& x) { return x.e_q_bar; }, 1.0, 2, false},
      {"e_h_bar", "e_h_bar [m]", [](const RunMetrics& x) { return x.e_h_bar; }, 1.0, 2, false},
      {"Lambda", "Lambda [%]", [](const RunMetrics& x) { return x.Lambda; }, 100.0, 2, true,
       Domain::share},
  };
  return m;
}

const std::vector<MetricColumn>& ablation_metrics() {
  static const std::vector<MetricColumn> m = [] {
    std::vector<MetricColumn> all = table3_metrics();
    all.push_back({"lambda2_mean", "mean lambda2",
                   [](const RunMetrics& x) { return x.lambda2_mean; }, 1.0, 2, true});
    all.push_back({"min_separation", "min separation [m]",
                   [](const RunMetrics& x) { return x.min_separation; }, 1.0, 2, true});
    all.push_back({"spacing", "spacing [m]", [](const RunMetrics& x) { return x.spacing; }, 1.0, 2, true});
    all.push_back({"spacing_cv", "spacing CV", [](const RunMetrics& x) { return x.spacing_cv; }, 1.0, 3,
                   false});
    all.push_back({"min_obstacle_clearance", "min obstacle clearance [m]",
                   [](const RunMetrics& x) { return x.min_obstacle_clearance; }, 1.0, 2, true});
    all.push_back({"steps_inside_obstacles", "inside obstacles [UAV-steps]",
                   [](const RunMetrics& x) { return static_cast<double>(x.steps_inside_obstacles); },
                   1.0, 0, false, Domain::count});
    all.push_back({"turn_rate_clamps", "turn-rate clamps [UAV-steps]",
                   [](const RunMetrics& x) { return static_cast<double>(x.clamps.turn_rate); },
                   1.0, 0, false, Domain::count});
    return all;
  }();
  return m;
}

SampleSummary summarize(const MetricColumn& m, std::span<const double> x) {
  return m.domain == Domain::real ? summarize(x) : summarize_bootstrap(x);
}

const SampleSummary& Reproduction::summary(std::size_t c, std::size_t v, const MetricColumn& m) const {
  const auto key = std::tuple{c, v, std::string(m.key)};
  if (const auto it = summaries_.find(key); it != summaries_.end()) return it->second;
  return summaries_.emplace(key, summarize(m, sample(*this, c, v, m))).first->second;
}

std::vector<double> sample(const Reproduction& r, std::size_t c, std::size_t v,
                           const MetricColumn& m) {
  std::vector<double> x;
  for (std::size_t s = 0; s < r.seeds.size(); ++s) x.push_back(m.get(r.at(c, v, s)));
  return x;
}

namespace {

const PaperCell* paper_cell(const std::string& scenario, const std::string& method) {
  for (const PaperCell& p : paper_table3()) {
    if (scenario == p.scenario && method == p.method) return &p;
  }
  return nullptr;
}

double paper_value(const PaperCell& p, const std::string& key) {
  if (key == "kappa_bar") return p.kappa_bar;
  if (key == "e_q_bar") return p.e_q_bar;
  if (key == "e_h_bar") return p.e_h_bar;
  return p.Lambda;
}

std::string csv_number(double v) { return std::isfinite(v) ? fmt::format("{}", v) : ""; }

/// Fixed-point text without a negative zero ("-0.00" when a tiny negative rounds away).
std::string fixed(double v, int digits) {
  std::string text = fmt::format("{:.{}f}", v, digits);
  if (text.starts_with('-') && text.find_first_not_of("-0.") == std::string::npos) text.erase(0, 1);
  return text;
}

std::string md_interval(const SampleSummary& s, const MetricColumn& m) {
  return fmt::format("{} [{}, {}]", fixed(m.scale * s.mean, m.digits),
                     fixed(m.scale * s.ci_low, m.digits), fixed(m.scale * s.ci_high, m.digits));
}

/// Which method the mean difference favours, or "neither" when it is not significant.
const char* better(const PairedComparison& pc, const MetricColumn& m) {
  if (!pc.significant || pc.mean_diff == 0.0) return "neither";
  return (pc.mean_diff < 0) != m.higher_is_better ? "proposed" : "normal";
}

std::string p_text(double p) {
  if (!std::isfinite(p)) return "n/a";
  return p < 1e-4 ? "< 0.0001" : fmt::format("{:.4f}", p);
}

/// Indices of the paper's two methods among the variants.
std::pair<std::size_t, std::size_t> paper_methods(const Reproduction& r) {
  return {r.variant("normal"), r.variant("proposed")};
}

}  // namespace

std::string table3_csv(const Reproduction& r) {
  std::string out = "case,variant,metric,paper,n,mean,sd,ci95_low,ci95_high\n";
  const auto [vn, vp] = paper_methods(r);
  for (std::size_t c = 0; c < r.cases.size(); ++c) {
    for (const std::size_t v : {vn, vp}) {
      const PaperCell* p = paper_cell(r.cases[c], r.variants[v].name);
      for (const MetricColumn& m : table3_metrics()) {
        const SampleSummary s = r.summary(c, v, m);
        out += fmt::format("{},{},{},{},{},{},{},{},{}\n", r.cases[c], r.variants[v].name, m.key,
                           p ? csv_number(paper_value(*p, m.key)) : "", s.n, csv_number(s.mean),
                           csv_number(s.sd), csv_number(s.ci_low), csv_number(s.ci_high));
      }
    }
  }
  return out;
}

std::string table3_paired_csv(const Reproduction& r) {
  std::string out =
      "case,metric,n,mean_diff_proposed_minus_normal,ci95_low,ci95_high,t,p_value,"
      "proposed_lower_seeds,normal_lower_seeds,significant,better\n";
  const auto [vn, vp] = paper_methods(r);
  for (std::size_t c = 0; c < r.cases.size(); ++c) {
    for (const MetricColumn& m : table3_metrics()) {
      const PairedComparison pc = paired_t_test(sample(r, c, vn, m), sample(r, c, vp, m));
      out += fmt::format("{},{},{},{},{},{},{},{},{},{},{},{}\n", r.cases[c], m.key, pc.n,
                         csv_number(pc.mean_diff), csv_number(pc.ci_low), csv_number(pc.ci_high),
                         csv_number(pc.t), csv_number(pc.p_value), pc.b_lower, pc.a_lower,
                         pc.significant ? "yes" : "no", better(pc, m));
    }
  }
  return out;
}

std::string table3_markdown(const Reproduction& r, const Reproduction* canonical) {
  const auto [vn, vp] = paper_methods(r);
  std::string out = fmt::format(
      "Mean over {} seeds ({} .. {}) with its 95% confidence interval (Student t; bootstrap "
      "for Lambda, which stays within [0, 100] %), the "
      "standard deviation after ±, {}and the paper's single run in the last row of each cell.\n\n",
      r.seeds.size(), r.seeds.front(), r.seeds.back(),
      canonical ? "the canonical scenarios' mean over the same seeds (scenarios/paper), " : "");
  out += "| case | method |";
  for (const MetricColumn& m : table3_metrics()) out += fmt::format(" {} |", m.heading);
  out += "\n|---|---|";
  for (std::size_t k = 0; k < table3_metrics().size(); ++k) out += "---|";
  out += "\n";
  for (std::size_t c = 0; c < r.cases.size(); ++c) {
    for (const std::size_t v : {vn, vp}) {
      const PaperCell* p = paper_cell(r.cases[c], r.variants[v].name);
      out += fmt::format("| {} | {} |", r.cases[c], r.variants[v].name);
      for (const MetricColumn& m : table3_metrics()) {
        const SampleSummary s = r.summary(c, v, m);
        std::string beside;
        if (canonical) {
          const auto cc = std::find(canonical->cases.begin(), canonical->cases.end(), r.cases[c]);
          if (cc != canonical->cases.end()) {
            const SampleSummary k = canonical->summary(static_cast<std::size_t>(cc - canonical->cases.begin()),
                                                       canonical->variant(r.variants[v].name), m);
            beside = fmt::format("<br>canonical {:.{}f}", m.scale * k.mean, m.digits);
          }
        }
        out += fmt::format(" {} ± {:.{}f}{}<br>paper {} |", md_interval(s, m), m.scale * s.sd,
                           m.digits, beside,
                           p ? fmt::format("{:.{}f}", m.scale * paper_value(*p, m.key), m.digits)
                             : "—");
      }
      out += "\n";
    }
  }
  out += "\nPaired comparison on the same seeds: proposed − normal, mean with 95% interval, "
         "paired t-test p-value, and on how many seeds the proposed method was lower.\n\n";
  out += "| case | metric | proposed − normal | p | proposed lower on | better (5% level) |\n"
         "|---|---|---|---|---|---|\n";
  for (std::size_t c = 0; c < r.cases.size(); ++c) {
    for (const MetricColumn& m : table3_metrics()) {
      const PairedComparison pc = paired_t_test(sample(r, c, vn, m), sample(r, c, vp, m));
      out += fmt::format(
          "| {} | {} | {:+.{}f} [{:+.{}f}, {:+.{}f}] | {} | {} / {} | {} |\n",
          r.cases[c], m.heading, m.scale * pc.mean_diff, m.digits + 1, m.scale * pc.ci_low,
          m.digits + 1, m.scale * pc.ci_high, m.digits + 1, p_text(pc.p_value), pc.b_lower, pc.n,
          better(pc, m));
    }
  }
  return out;
}

std::string ablation_csv(const Reproduction& r) {
  std::string out = "case,variant,metric,n,mean,sd,ci95_low,ci95_high\n";
  for (std::size_t c = 0; c < r.cases.size(); ++c) {
    for (std::size_t v = 0; v < r.variants.size(); ++v) {
      for (const MetricColumn& m : ablation_metrics()) {
        const SampleSummary s = r.summary(c, v, m);
        out += fmt::format("{},{},{},{},{},{},{},{}\n", r.cases[c], r.variants[v].name, m.key,
                           s.n, csv_number(s.mean), csv_number(s.sd), csv_number(s.ci_low),
                           csv_number(s.ci_high));
      }
    }
  }
  return out;
}

std::string ablation_markdown(const Reproduction& r) {
  std::string out = fmt::format(
      "Mean over {} seeds with its 95% confidence interval (Student t; bootstrap for shares "
      "and counts, which stay within their range). Variants: ", r.seeds.size());
  for (std::size_t v = 0; v < r.variants.size(); ++v) {
    out += fmt::format("{}`{}` = {}", v ? "; " : "", r.variants[v].name, r.variants[v].label);
  }
  out += ".\n";
  for (std::size_t c = 0; c < r.cases.size(); ++c) {
    out += fmt::format("\n**{}**\n\n| variant |", r.cases[c]);
    for (const MetricColumn& m : ablation_metrics()) out += fmt::format(" {} |", m.heading);
    out += "\n|---|";
    for (std::size_t k = 0; k < ablation_metrics().size(); ++k) out += "---|";
    out += "\n";
    for (std::size_t v = 0; v < r.variants.size(); ++v) {
      out += fmt::format("| {} |", r.variants[v].name);
      for (const MetricColumn& m : ablation_metrics()) {
        out += fmt::format(" {} |", md_interval(r.summary(c, v, m), m));
      }
      out += "\n";
    }
  }
  return out;
}

std::uint64_t representative_seed(const Reproduction& r, std::size_t c) {
  const auto [vn, vp] = r.shown();
  const MetricColumn& e_q = table3_metrics()[1];
  const auto median = [](std::vector<double> x) {
    std::sort(x.begin(), x.end());
    const std::size_t n = x.size();
    return n % 2 ? x[n / 2] : 0.5 * (x[n / 2 - 1] + x[n / 2]);
  };
  const std::vector<double> a = sample(r, c, vn, e_q);
  const std::vector<double> b = sample(r, c, vp, e_q);
  const double ma = median(a), mb = median(b);
  const double sa = std::max(summarize(a).sd, 1e-12), sb = std::max(summarize(b).sd, 1e-12);
  std::size_t best = 0;
  double best_distance = std::numeric_limits<double>::infinity();
  for (std::size_t s = 0; s < r.seeds.size(); ++s) {
    const double dist = std::hypot((a[s] - ma) / sa, (b[s] - mb) / sb);
    if (dist < best_distance) {
      best_distance = dist;
      best = s;
    }
  }
  return r.seeds[best];
}

std::string plain_text(std::string_view markdown) {
  const auto cells_of = [](std::string_view line) {
    std::vector<std::string> cells;
    line.remove_prefix(1);  // the leading '|'
    for (std::size_t bar; (bar = line.find('|')) != std::string_view::npos; line.remove_prefix(bar + 1)) {
      std::string cell(line.substr(0, bar));
      for (std::size_t at; (at = cell.find("<br>")) != std::string::npos;) cell.replace(at, 4, " / ");
      const std::size_t first = cell.find_first_not_of(' '), last = cell.find_last_not_of(' ');
      cells.push_back(first == std::string::npos ? "" : cell.substr(first, last - first + 1));
    }
    return cells;
  };
  // Display width: the table's cells hold UTF-8 (±, −, —), one column a code point.
  const auto width = [](const std::string& text) {
    return static_cast<std::size_t>(std::count_if(text.begin(), text.end(),
                                                  [](char c) { return (c & 0xC0) != 0x80; }));
  };
  std::string out;
  std::vector<std::vector<std::string>> table;
  const auto flush_table = [&] {
    if (table.empty()) return;
    std::vector<std::size_t> widths;
    for (const auto& row : table) {
      widths.resize(std::max(widths.size(), row.size()), 0);
      for (std::size_t k = 0; k < row.size(); ++k) widths[k] = std::max(widths[k], width(row[k]));
    }
    for (std::size_t r = 0; r < table.size(); ++r) {
      std::string line;
      for (std::size_t k = 0; k < table[r].size(); ++k) {
        line += table[r][k];
        if (k + 1 < table[r].size()) line += std::string(widths[k] - width(table[r][k]) + 2, ' ');
      }
      out += line + "\n";
      if (r == 0) {
        std::string rule;
        for (std::size_t k = 0; k < widths.size(); ++k) rule += std::string(widths[k], '-') + (k + 1 < widths.size() ? "  " : "");
        out += rule + "\n";
      }
    }
    table.clear();
  };
  std::size_t start = 0;
  while (start < markdown.size()) {
    const std::size_t end = std::min(markdown.find('\n', start), markdown.size());
    const std::string_view line = markdown.substr(start, end - start);
    start = end + 1;
    if (line.starts_with('|')) {
      if (line.find_first_not_of("|-: ") != std::string_view::npos) table.push_back(cells_of(line));
      continue;  // the |---| line under a header
    }
    flush_table();
    std::string text(line);
    for (std::size_t at; (at = text.find("**")) != std::string::npos;) text.erase(at, 2);
    out += text + "\n";
  }
  flush_table();
  return out;
}

}  // namespace wingflock
