#include "wingflock/sweep.hpp"

#include "wingflock/rng.hpp"
#include "wingflock/run.hpp"
#include "wingflock/run_folder.hpp"
#include "wingflock/stats.hpp"

#include <fmt/format.h>
#include <nlohmann/json.hpp>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <fstream>
#include <map>
#include <numeric>
#include <set>
#include <sstream>
#include <mutex>
#include <stdexcept>
#include <thread>

namespace wingflock {

namespace fs = std::filesystem;

namespace {

/// At most this many points in a sample, and runs in a sweep: beyond, a typo.
constexpr std::int64_t max_samples = 1'000'000;
constexpr std::int64_t max_runs = 100'000'000;

/// Reads a sweep file's YAML with each message at its place.
class Reader {
 public:
  Reader(std::string origin) : origin_(std::move(origin)) {}

  [[noreturn]] void fail(const YAML::Node& at, const std::string& key, const std::string& what) const {
    const YAML::Mark m = at.Mark();
    throw ScenarioError(origin_, m.is_null() ? 0 : m.line + 1, m.is_null() ? 0 : m.column + 1, key, what);
  }

  /// Every key of the map is one of `known` (did-you-mean otherwise).
  void only(const YAML::Node& map, const std::string& where, const std::vector<std::string>& known) const {
    if (!map.IsMap()) fail(map, where, "expected a map");
    for (const auto& item : map) {
      const std::string key = this->key(item.first, where);
      if (std::find(known.begin(), known.end(), key) == known.end()) {
        fail(item.first, where.empty() ? key : where + "." + key,
             fmt::format("unknown key (expected one of {}){}", fmt::format("{}", fmt::join(known, ", ")),
                         did_you_mean(key, known)));
      }
    }
  }

  /// A map's key, which must be a word.
  std::string key(const YAML::Node& k, const std::string& where) const {
    if (!k.IsScalar()) fail(k, where, "expected a key (a word), not " + shown(k));
    return k.Scalar();
  }

  std::string word(const YAML::Node& n, const std::string& key) const {
    if (!n.IsScalar()) fail(n, key, "expected a word");
    return n.Scalar();
  }

  /// A whole number within [low, high].
  std::int64_t whole(const YAML::Node& n, const std::string& key, std::int64_t low, std::int64_t high) const {
    std::int64_t v = 0;
    if (!n.IsScalar() || !YAML::convert<std::int64_t>::decode(n, v) ||
        n.Scalar().find_first_of(".eE") != std::string::npos) {
      fail(n, key, fmt::format("`{}` is not a whole number (expected {} to {})", shown(n), low, high));
    }
    if (v < low || v > high) fail(n, key, fmt::format("{} is out of range (expected {} to {})", v, low, high));
    return v;
  }

  double number(const YAML::Node& n, const std::string& key) const {
    double v = 0.0;
    if (!n.IsScalar() || !YAML::convert<double>::decode(n, v) || !std::isfinite(v)) {
      fail(n, key, fmt::format("`{}` is not a finite number", shown(n)));
    }
    return v;
  }

  /// A non-empty list; a scalar is a list of one.
  std::vector<YAML::Node> list(const YAML::Node& n, const std::string& key) const {
    if (n.IsScalar()) return {n};
    if (!n.IsSequence()) fail(n, key, "expected a list");
    if (n.size() == 0) fail(n, key, "the list is empty (expected at least one value)");
    std::vector<YAML::Node> out;
    for (const auto& item : n) out.push_back(item);
    return out;
  }

  static std::string shown(const YAML::Node& n) {
    if (n.IsScalar()) return n.Scalar();
    return n.IsSequence() ? "a list" : n.IsMap() ? "a map" : "nothing";
  }

 private:
  std::string origin_;
};

/// A YAML scalar or list as `--set` takes it.
std::string yaml_text(const YAML::Node& n) {
  if (n.IsScalar()) return n.Scalar();
  YAML::Emitter out;
  out << YAML::Flow << n;
  return out.c_str();
}

/// The values of a grid factor: a list, or {from, to, step}.
std::vector<std::string> grid_values(const Reader& r, const YAML::Node& n, const std::string& key) {
  if (n.IsMap()) {
    r.only(n, key, {"from", "to", "step"});
    for (const char* part : {"from", "to", "step"}) {
      if (!n[part]) r.fail(n, key, fmt::format("missing `{}` (expected from, to and step)", part));
    }
    const double from = r.number(n["from"], key + ".from"), to = r.number(n["to"], key + ".to");
    const double step = r.number(n["step"], key + ".step");
    if (!(step > 0.0)) r.fail(n["step"], key + ".step", "expected a number > 0");
    if (to < from) r.fail(n["to"], key + ".to", fmt::format("{} is below from = {} (expected to >= from)", to, from));
    const double count = std::floor((to - from) / step * (1.0 + 1e-12)) + 1.0;
    if (count > static_cast<double>(max_samples)) {
      r.fail(n, key, fmt::format("{} values (expected at most {})", count, max_samples));
    }
    const auto integral = [](double v) { return v == std::round(v); };
    const bool whole = integral(from) && integral(to) && integral(step) &&
                       n["from"].Scalar().find_first_of(".eE") == std::string::npos &&
                       n["step"].Scalar().find_first_of(".eE") == std::string::npos;
    std::vector<std::string> values;
    for (std::int64_t k = 0; k < static_cast<std::int64_t>(count); ++k) {
      const double v = from + static_cast<double>(k) * step;
      values.push_back(whole ? fmt::format("{}", static_cast<std::int64_t>(v)) : fmt::format("{}", v));
    }
    return values;
  }
  std::vector<std::string> values;
  for (const YAML::Node& v : r.list(n, key)) {
    if (!v.IsScalar() && !v.IsSequence()) r.fail(v, key, "expected a value (a number, a word or a list)");
    values.push_back(yaml_text(v));
  }
  std::set<std::string> seen;
  for (std::size_t k = 0; k < values.size(); ++k) {
    if (!seen.insert(values[k]).second) r.fail(n, key, fmt::format("`{}` is listed twice", values[k]));
  }
  return values;
}

/// A factor's values are checked on every base scenario: a key the scenarios lack, or a value
/// they refuse, is the sweep file's error, at the factor.
void check_factor(const Reader& r, const YAML::Node& at, const std::string& where,
                  const SweepSpec& spec, const std::string& key, const std::vector<std::string>& values) {
  for (const fs::path& file : spec.scenarios) {
    for (const std::string& value : values) {
      std::vector<Override> o = spec.overrides;
      o.push_back({key, value});
      try {
        (void)load_scenario_file(file, o);
      } catch (const ScenarioFileError&) {
        throw;
      } catch (const ScenarioError& e) {
        // A value the key itself refuses (or a key the scenario lacks) is the file's error; one
        // that only breaks a relation to another key (d < r) may hold at other points, and
        // is judged run by run (the run's row says `rejected`).
        if (!e.key.empty() && e.key != key && !e.key.starts_with(key + ".")) continue;
        r.fail(at, where, fmt::format("`{}` = {} in {}: {}{}", key, value, file.string(),
                                      e.key.empty() ? "" : e.key + ": ", e.problem));
      }
    }
  }
}

}  // namespace

SweepSpec load_sweep_file(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    std::error_code ec;
    throw ScenarioFileError(path.string(), 0, 0, "",
                            fs::exists(path, ec) ? "cannot read the file" : "cannot read the file: no such file");
  }
  std::stringstream buffer;
  buffer << in.rdbuf();
  return load_sweep_text(buffer.str(), path);
}

SweepSpec load_sweep_text(std::string_view text, const fs::path& path) {
  if (text.find('\0') != std::string_view::npos) {
    throw ScenarioError(path.string(), 0, 0, "", "a NUL byte: this is not a text file (expected a YAML sweep)");
  }
  SweepSpec spec;
  spec.file = path;
  spec.text = std::string(text);
  const Reader r(path.string());
  YAML::Node root;
  try {
    root = YAML::Load(spec.text);
  } catch (const YAML::ParserException& e) {
    throw ScenarioError(path.string(), e.mark.line + 1, e.mark.column + 1, "", "syntax error: " + e.msg);
  }
  if (!root || !root.IsMap()) {
    throw ScenarioError(path.string(), 0, 0, "", "expected a map of sweep keys (docs/sweeps.md)");
  }
  r.only(root, "", {"name", "scenarios", "laws", "seeds", "set", "grid", "sample", "folders"});

  spec.name = root["name"] ? r.word(root["name"], "name") : path.stem().string();
  if (!is_safe_name(spec.name)) {
    r.fail(root["name"] ? root["name"] : root, "name",
           fmt::format("`{}` is not a name for a folder (expected 1 to 64 letters, digits, '.', "
                       "'_' or '-', not starting with '.')", spec.name));
  }

  if (!root["scenarios"]) r.fail(root, "scenarios", "missing key (expected the scenario files to sweep)");
  for (const YAML::Node& n : r.list(root["scenarios"], "scenarios")) {
    fs::path file = r.word(n, "scenarios");
    if (file.is_relative()) file = path.parent_path() / file;
    std::error_code ec;
    if (!fs::is_regular_file(file, ec)) r.fail(n, "scenarios", fmt::format("{}: no such scenario file", file.string()));
    spec.scenarios.push_back(file);
  }

  const YAML::Node laws_node = root["laws"];
  if (laws_node) {
    for (const YAML::Node& n : r.list(laws_node, "laws")) {
      const std::string name = r.word(n, "laws");
      try {
        const Variant v = law_variant(name);
        if (std::any_of(spec.variants.begin(), spec.variants.end(), [&](const Variant& o) { return o.name == v.name; })) {
          r.fail(n, "laws", fmt::format("`{}` is named twice", name));
        }
        spec.variants.push_back(v);
      } catch (const std::invalid_argument& e) {
        r.fail(n, "laws", e.what());
      }
    }
  } else {
    spec.variants = {law_variant("normal"), law_variant("proposed")};
  }

  if (!root["seeds"]) r.fail(root, "seeds", "missing key (expected a count, or a list of seeds)");
  const YAML::Node seeds = root["seeds"];
  if (seeds.IsScalar()) {
    const std::int64_t count = r.whole(seeds, "seeds", 1, max_samples);
    for (std::int64_t s = 1; s <= count; ++s) spec.seeds.push_back(static_cast<std::uint64_t>(s));
  } else {
    std::set<std::int64_t> seen;
    for (const YAML::Node& n : r.list(seeds, "seeds")) {
      const std::int64_t s = r.whole(n, "seeds", 0, std::numeric_limits<std::int64_t>::max());
      if (!seen.insert(s).second) r.fail(n, "seeds", fmt::format("seed {} is listed twice", s));
      spec.seeds.push_back(static_cast<std::uint64_t>(s));
    }
  }

  if (const YAML::Node set = root["set"]) {
    if (!set.IsMap()) r.fail(set, "set", "expected a map of key.path: value");
    for (const auto& item : set) spec.overrides.push_back({r.key(item.first, "set"), yaml_text(item.second)});
    for (const fs::path& file : spec.scenarios) {
      try {
        (void)load_scenario_file(file, spec.overrides);
      } catch (const ScenarioFileError&) {
        throw;
      } catch (const ScenarioError& e) {
        r.fail(set, "set", fmt::format("in {}: {}{}", file.string(), e.key.empty() ? "" : e.key + ": ", e.problem));
      }
    }
  }

  if (root["grid"] && root["sample"]) {
    r.fail(root["sample"], "sample", "a sweep has a grid or a sample, not both");
  }
  std::vector<std::pair<YAML::Node, std::vector<std::string>>> to_check;  // each factor's values to try
  if (const YAML::Node grid = root["grid"]) {
    if (!grid.IsMap() || grid.size() == 0) r.fail(grid, "grid", "expected a map of key.path: values (at least one)");
    for (const auto& item : grid) {
      SweepFactor f{r.key(item.first, "grid"), {}};
      f.values = grid_values(r, item.second, "grid." + f.key);
      // A range's ends stand for it (a key's own checks are ranges); a list's every value.
      to_check.emplace_back(item.first, item.second.IsMap()
                                            ? std::vector<std::string>{f.values.front(), f.values.back()}
                                            : f.values);
      spec.grid.push_back(std::move(f));
    }
  }
  if (const YAML::Node sample = root["sample"]) {
    r.only(sample, "sample", {"method", "count", "seed", "box"});
    const std::string method = sample["method"] ? r.word(sample["method"], "sample.method") : "latin-hypercube";
    if (method == "latin-hypercube") {
      spec.sampling = SweepSampling::latin_hypercube;
    } else if (method == "random") {
      spec.sampling = SweepSampling::random;
    } else {
      r.fail(sample["method"], "sample.method",
             fmt::format("`{}` is not one of latin-hypercube, random{}", method,
                         did_you_mean(method, {"latin-hypercube", "random"})));
    }
    if (!sample["count"]) r.fail(sample, "sample.count", "missing key (expected the number of points)");
    spec.samples = r.whole(sample["count"], "sample.count", 1, max_samples);
    if (sample["seed"]) {
      spec.sample_seed = static_cast<std::uint64_t>(
          r.whole(sample["seed"], "sample.seed", 0, std::numeric_limits<std::int64_t>::max()));
    }
    const YAML::Node box = sample["box"];
    if (!box || !box.IsMap() || box.size() == 0) {
      r.fail(box ? box : sample, "sample.box", "expected a map of key.path: [low, high] (at least one)");
    }
    for (const auto& item : box) {
      const std::string key = r.key(item.first, "sample.box"), where = "sample.box." + key;
      const YAML::Node range = item.second;
      if (!range.IsSequence() || range.size() != 2) r.fail(range, where, "expected [low, high]");
      SweepRange b{key, r.number(range[0], where), r.number(range[1], where), false};
      if (!(b.low < b.high)) r.fail(range, where, fmt::format("low {} is not below high {}", b.low, b.high));
      b.whole = b.low == std::round(b.low) && b.high == std::round(b.high) &&
                range[0].Scalar().find_first_of(".eE") == std::string::npos &&
                range[1].Scalar().find_first_of(".eE") == std::string::npos;
      to_check.emplace_back(item.first, std::vector<std::string>{range[0].Scalar(), range[1].Scalar()});
      spec.box.push_back(b);
    }
  }
  if (const YAML::Node folders = root["folders"]) {
    for (const YAML::Node& n : r.list(folders, "folders")) {
      spec.folders.push_back(r.whole(n, "folders", 0, max_runs - 1));
    }
  }

  // The number of runs before the plan is built: a grid's points multiply.
  double runs = static_cast<double>(spec.scenarios.size() * spec.variants.size() * spec.seeds.size());
  if (spec.sampling == SweepSampling::grid) {
    for (const SweepFactor& f : spec.grid) runs *= static_cast<double>(f.values.size());
  } else {
    runs *= static_cast<double>(spec.samples);
  }
  if (runs > static_cast<double>(max_runs)) {
    throw ScenarioError(path.string(), 0, 0, "", fmt::format("{:.0f} runs is more than a sweep takes (expected "
                                                             "at most {})", runs, max_runs));
  }
  // Only now that the sweep's size is known to be sane: each factor tried on each scenario.
  const auto factor_keys = [&] {
    std::vector<std::string> keys;
    for (const SweepFactor& f : spec.grid) keys.push_back(f.key);
    for (const SweepRange& b : spec.box) keys.push_back(b.key);
    return keys;
  }();
  for (std::size_t k = 0; k < to_check.size(); ++k) {
    const std::string where = (spec.sampling == SweepSampling::grid ? "grid." : "sample.box.") + factor_keys[k];
    check_factor(r, to_check[k].first, where, spec, factor_keys[k], to_check[k].second);
  }
  const SweepPlan plan(spec);
  for (std::size_t k = 0; k < spec.folders.size(); ++k) {
    if (spec.folders[k] >= plan.runs()) {
      r.fail(root["folders"], "folders", fmt::format("run {} is past the sweep's {} runs (expected 0 to {})",
                                                     spec.folders[k], plan.runs(), plan.runs() - 1));
    }
  }
  return spec;
}

namespace {
std::atomic<std::uint64_t> plans_made{0};
}  // namespace

SweepPlan::SweepPlan(SweepSpec spec) : spec_(std::move(spec)), id_(++plans_made) {
  for (const fs::path& file : spec_.scenarios) names_.push_back(load_scenario_file(file, spec_.overrides).name);
  if (spec_.sampling == SweepSampling::grid) {
    for (const SweepFactor& f : spec_.grid) keys_.push_back(f.key);
    points_ = {{}};
    for (const SweepFactor& f : spec_.grid) {  // the last factor fastest
      std::vector<std::vector<std::string>> next;
      for (const auto& p : points_) {
        for (const std::string& v : f.values) {
          next.push_back(p);
          next.back().push_back(v);
        }
      }
      points_ = std::move(next);
    }
    return;
  }
  for (const SweepRange& b : spec_.box) keys_.push_back(b.key);
  const auto n = static_cast<std::size_t>(spec_.samples);
  Rng rng(spec_.sample_seed);
  points_.assign(n, std::vector<std::string>(spec_.box.size()));
  for (std::size_t d = 0; d < spec_.box.size(); ++d) {
    const SweepRange& b = spec_.box[d];
    // Latin hypercube: one point in each of n equal strata of every side, the strata's order
    // shuffled per side (Fisher-Yates on the sweep's own stream).
    std::vector<std::size_t> stratum(n);
    std::iota(stratum.begin(), stratum.end(), 0);
    if (spec_.sampling == SweepSampling::latin_hypercube) {
      for (std::size_t k = n; k > 1; --k) {
        const auto j = static_cast<std::size_t>(rng.uniform01() * static_cast<double>(k));
        std::swap(stratum[k - 1], stratum[std::min(j, k - 1)]);
      }
    }
    for (std::size_t k = 0; k < n; ++k) {
      const double u = spec_.sampling == SweepSampling::latin_hypercube
                           ? (static_cast<double>(stratum[k]) + rng.uniform01()) / static_cast<double>(n)
                           : rng.uniform01();
      if (b.whole) {
        const double v = std::min(b.high, std::floor(b.low + u * (b.high - b.low + 1.0)));
        points_[k][d] = fmt::format("{}", static_cast<std::int64_t>(v));
      } else {
        points_[k][d] = fmt::format("{}", b.low + u * (b.high - b.low));
      }
    }
  }
}

std::int64_t SweepPlan::runs() const {
  return static_cast<std::int64_t>(spec_.scenarios.size() * spec_.variants.size() * points_.size() *
                                   spec_.seeds.size());
}

SweepPlan::Run SweepPlan::run(std::int64_t index) const {
  if (index < 0 || index >= runs()) throw std::out_of_range(fmt::format("run {} of {}", index, runs()));
  const auto i = static_cast<std::size_t>(index);
  Run r;
  r.index = index;
  const std::size_t seeds = spec_.seeds.size(), points = points_.size(), variants = spec_.variants.size();
  r.seed = spec_.seeds[i % seeds];
  r.point = i / seeds % points;
  r.variant = i / seeds / points % variants;
  r.scenario = i / seeds / points / variants;
  r.cell = static_cast<std::int64_t>(i / seeds);
  return r;
}

Scenario SweepPlan::scenario(std::int64_t index) const {
  const Run r = run(index);
  // A cell's runs differ by their seed alone and come one after another (seeds fastest): each
  // thread keeps the last cell's scenario rather than read its file again for every seed.
  struct Cached {
    std::uint64_t plan = 0;
    std::int64_t cell = -1;
    Scenario scenario;
  };
  thread_local Cached cached;
  if (cached.plan != id_ || cached.cell != r.cell) {
    std::vector<Override> o = spec_.overrides;
    const Variant& v = spec_.variants[r.variant];
    o.insert(o.end(), v.overrides.begin(), v.overrides.end());
    for (std::size_t k = 0; k < keys_.size(); ++k) o.push_back({keys_[k], points_[r.point][k]});
    cached = {0, -1, load_scenario_file(spec_.scenarios[r.scenario], o)};  // may throw: no cache
    cached.plan = id_;
    cached.cell = r.cell;
  }
  Scenario sc = cached.scenario;
  sc.simulation.seed = r.seed;  // any seed is valid
  return sc;
}

const std::vector<std::string>& sweep_metric_names() {
  // summary.json's metrics, read once from a run's summary (its keys do not depend on the run).
  static const std::vector<std::string> names = [] {
    Scenario sc;
    sc.swarm.n_uav = 2;
    sc.simulation.duration = sc.simulation.dt;
    sc.comms.emplace();  // the links' columns too (empty in the rows of runs with perfect links)
    const nlohmann::json summary = nlohmann::json::parse(summary_json(sc, simulate(sc)));
    std::vector<std::string> out;
    for (const auto& [key, value] : summary.at("metrics").items()) {
      if (value.is_number() || value.is_null() || value.is_boolean()) out.push_back(key);
    }
    return out;
  }();
  return names;
}

std::string SweepPlan::header() const {
  std::string h = "run,cell,scenario,variant";
  for (const std::string& k : keys_) h.append(",").append(k);
  h += ",seed,status";
  for (const std::string& m : sweep_metric_names()) h.append(",").append(m);
  return h;
}

namespace {

/// A CSV field: quoted where it holds a comma, a quote or a line's end.
std::string csv_field(const std::string& s) {
  if (s.find_first_of(",\"\n\r") == std::string::npos) return s;
  std::string out = "\"";
  for (const char c : s) out += c == '"' ? std::string("\"\"") : std::string(1, c);
  return out + "\"";
}

}  // namespace

SweepPlan::Row SweepPlan::compute(std::int64_t index, const fs::path& folders_root) const {
  const auto start = std::chrono::steady_clock::now();
  const Run r = run(index);
  Scenario sc;
  RunResult result;
  std::string status = "ok";
  std::optional<NumericalError> diverged;
  try {
    sc = scenario(index);
  } catch (const ScenarioError& e) {
    // A point whose values break a relation between keys (docs/sweeps.md): no run, its row says why.
    status = fmt::format("rejected: {}: {}", e.key, e.problem);
  }
  if (status == "ok") try {
    if (!folders_root.empty() &&
        std::find(spec_.folders.begin(), spec_.folders.end(), index) != spec_.folders.end()) {
      result = run_to_folder(sc, folders_root / fmt::format("run{}-{}-{}-seed{}", index, sc.name,
                                                            variant_name(sc.control), r.seed));
    } else {
      RunHooks hooks;
      hooks.keep_series = false;
      hooks.measure_beside = false;  // the sweep's runs share the cores already
      result = simulate(sc, hooks);
    }
  } catch (const NumericalError& e) {
    // A point of a gain study may diverge: its row says where, with no metrics.
    status = fmt::format("diverged at step {} (UAV {}, {})", e.step, e.uav, e.quantity);
    diverged = e;
  }
  const nlohmann::json metrics = status == "ok" ? nlohmann::json::parse(summary_json(sc, result)).at("metrics")
                                                : nlohmann::json::object();
  std::string row = fmt::format("{},{},{},{}", index, r.cell, csv_field(names_[r.scenario]),
                                csv_field(spec_.variants[r.variant].name));
  for (const std::string& v : points_[r.point]) row.append(",").append(csv_field(v));
  row += fmt::format(",{},{}", r.seed, csv_field(status));
  for (const std::string& m : sweep_metric_names()) {
    const auto it = metrics.find(m);
    row += ",";
    if (it != metrics.end() && !it->is_null()) row += it->dump();
  }
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return {index, std::move(row), wall, result.metrics, std::move(diverged)};
}

std::vector<SweepPlan::Row> run_sweep_rows(const SweepPlan& plan, std::span<const std::int64_t> todo,
                                           unsigned jobs, const std::function<void(const SweepPlan::Row&)>& on_row,
                                           const fs::path& folders_root) {
  if (jobs == 0) jobs = std::max(1u, std::thread::hardware_concurrency());
  jobs = static_cast<unsigned>(std::min<std::size_t>(jobs, std::max<std::size_t>(1, todo.size())));
  std::vector<SweepPlan::Row> rows;
  rows.reserve(todo.size());
  std::mutex mutex;
  std::atomic<std::size_t> next{0};
  std::exception_ptr error;
  const auto work = [&] {
    for (std::size_t k; (k = next.fetch_add(1)) < todo.size();) {
      try {
        SweepPlan::Row row = plan.compute(todo[k], folders_root);
        std::lock_guard lock(mutex);
        if (on_row) on_row(row);
        rows.push_back(std::move(row));
      } catch (...) {
        std::lock_guard lock(mutex);
        if (!error) error = std::current_exception();
        next = todo.size();
      }
    }
  };
  std::vector<std::thread> pool;
  for (unsigned t = 1; t < jobs; ++t) pool.emplace_back(work);
  work();
  for (std::thread& t : pool) t.join();
  if (error) std::rethrow_exception(error);
  return rows;
}

std::vector<std::string> split_sweep_row(const std::string& row) {
  std::vector<std::string> fields;
  std::string field;
  bool quoted = false;
  for (std::size_t i = 0; i < row.size(); ++i) {
    const char c = row[i];
    if (quoted) {
      if (c == '"' && i + 1 < row.size() && row[i + 1] == '"') {
        field += '"';
        ++i;
      } else if (c == '"') {
        quoted = false;
      } else {
        field += c;
      }
    } else if (c == '"') {
      quoted = true;
    } else if (c == ',') {
      fields.push_back(std::move(field));
      field.clear();
    } else {
      field += c;
    }
  }
  fields.push_back(std::move(field));
  return fields;
}

namespace {

/// The interval a metric's values over seeds take: bootstrap for counts and shares (within
/// what they can be), Student t otherwise, as reproduce's tables.
SampleSummary summary_of(const std::string& metric, std::span<const double> x) {
  for (const MetricColumn& m : ablation_metrics()) {
    if (metric == m.key) return summarize(m, x);
  }
  const bool count = metric.find("steps") != std::string::npos || metric == "collisions" ||
                     metric == "max_components" || metric == "obstacles_entered";
  return count ? summarize_bootstrap(x) : summarize(x);
}

}  // namespace

SweepTables sweep_tables(const SweepPlan& plan, std::vector<SweepPlan::Row> rows) {
  std::sort(rows.begin(), rows.end(), [](const auto& a, const auto& b) { return a.index < b.index; });
  SweepTables t;
  t.results_csv = plan.header() + "\n";
  t.timings_csv = "run,wall_s\n";
  for (const auto& r : rows) {
    t.results_csv += r.text + "\n";
    t.timings_csv += fmt::format("{},{:.6f}\n", r.index, r.wall_s);
  }
  // Per cell and metric, over the cell's seeds.
  const std::vector<std::string>& metrics = sweep_metric_names();
  const std::size_t first_metric = 4 + plan.factor_keys().size() + 2;  // after seed and status
  std::map<std::int64_t, std::vector<std::vector<std::string>>> cells;
  for (const auto& r : rows) cells[plan.run(r.index).cell].push_back(split_sweep_row(r.text));
  std::string factors_header;
  for (const std::string& k : plan.factor_keys()) factors_header.append(",").append(k);
  t.cells_csv = "cell,scenario,variant" + factors_header + ",metric,n,mean,sd,ci95_low,ci95_high\n";
  t.cells_markdown = fmt::format("# Sweep `{}`: means over seeds [95 % interval]\n\n", plan.spec().name);
  std::string md_header = "| cell | scenario | variant |";
  std::string md_rule = "|---|---|---|";
  for (const std::string& k : plan.factor_keys()) {
    md_header.append(" ").append(k).append(" |");
    md_rule += "---|";
  }
  const std::vector<const MetricColumn*> shown = [] {
    std::vector<const MetricColumn*> out;
    for (const MetricColumn& m : table3_metrics()) out.push_back(&m);
    return out;
  }();
  for (const MetricColumn* m : shown) {
    md_header += fmt::format(" {} |", m->heading);
    md_rule += "---|";
  }
  t.cells_markdown += md_header + " seeds |\n" + md_rule + "---|\n";
  for (const auto& [cell, cell_rows] : cells) {
    const std::vector<std::string>& first = cell_rows.front();
    std::string prefix = fmt::format("{},{},{}", cell, csv_field(first[2]), csv_field(first[3]));
    std::string md = fmt::format("| {} | {} | {} |", cell, first[2], first[3]);
    for (std::size_t k = 0; k < plan.factor_keys().size(); ++k) {
      prefix.append(",").append(csv_field(first[4 + k]));
      md.append(" ").append(first[4 + k]).append(" |");
    }
    std::map<std::string, SampleSummary> by_metric;
    for (std::size_t m = 0; m < metrics.size(); ++m) {
      std::vector<double> x;
      for (const auto& row : cell_rows) {
        if (row.size() <= first_metric + m) continue;
        const std::string& v = row[first_metric + m];
        if (!v.empty() && v != "true" && v != "false") x.push_back(std::stod(v));
      }
      if (x.empty()) continue;
      const SampleSummary s = summary_of(metrics[m], x);
      by_metric[metrics[m]] = s;
      t.cells_csv += fmt::format("{},{},{},{},{},{},{}\n", prefix, metrics[m], s.n, s.mean, s.sd,
                                 s.ci_low, s.ci_high);
    }
    for (const MetricColumn* m : shown) {
      const auto it = by_metric.find(m->key);
      if (it == by_metric.end()) {
        md += " - |";
        continue;
      }
      const SampleSummary& s = it->second;
      md += fmt::format(" {:.{}f} [{:.{}f}, {:.{}f}] |", s.mean * m->scale, m->digits,
                        s.ci_low * m->scale, m->digits, s.ci_high * m->scale, m->digits);
    }
    t.cells_markdown += md + fmt::format(" {} |\n", cell_rows.size());
  }
  return t;
}

}  // namespace wingflock
