// `wingflock reproduce`: the paper's Table 3 over many seeds, the ablation, and the figures.

#include "cli.hpp"

#include "wingflock/reproduce.hpp"
#include "wingflock/run_folder.hpp"

#include <fmt/format.h>
#include <fmt/ranges.h>

#include <sys/wait.h>

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <optional>

namespace wingflock::cli {

namespace fs = std::filesystem;

namespace {

std::string quoted(const fs::path& p) {
  std::string out = "'";
  for (const char c : p.string()) out += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return out + "'";
}

}  // namespace

int run_reproduce(const ReproduceOptions& options) {
  const auto start = std::chrono::steady_clock::now();
  // Every scenario file of the folder, in name order (the paper's: case1, case2).
  const fs::path folder = options.scenarios;
  std::vector<fs::path> files;
  std::error_code list_error;
  for (const auto& entry : fs::directory_iterator(folder, list_error)) {
    if (entry.path().extension() == ".yaml") files.push_back(entry.path());
  }
  if (list_error) {
    throw ScenarioFileError(folder.string(), 0, 0, "",
                            "cannot list the scenario folder: " + list_error.message());
  }
  if (files.empty()) {
    throw ScenarioError(folder.string(), 0, 0, "", "no scenario files (*.yaml) in the folder");
  }
  std::sort(files.begin(), files.end());
  std::vector<Variant> variants;
  try {
    variants = options.laws.empty() ? ablation_variants() : law_variants(options.laws);
  } catch (const std::invalid_argument& e) {
    fmt::print(stderr, "error: --laws: {}\n", e.what());
    return exit_usage;
  }

  fs::path out = options.out.empty() ? fs::path("runs") / fmt::format("reproduce-{}", options.seeds)
                                     : fs::path(options.out);
  if (options.out.empty()) {
    for (int k = 2; fs::exists(out); ++k) {
      out = fs::path("runs") / fmt::format("reproduce-{}-{}", options.seeds, k);
    }
  } else if (fs::exists(out)) {
    throw OutputError(fmt::format("{}: the output folder exists already (choose another --out, "
                                  "or remove it)", out.string()));
  }

  std::vector<Override> common;
  for (const std::string& set : options.sets) common.push_back(parse_override(set));

  Reproduction r;
  {
    Progress progress("runs");
    r = run_reproduction(files, variants, options.seeds, options.first_seed, options.jobs,
                         std::ref(progress), common);
  }
  // Another setup of the paper's cases (a folder of case1.yaml, case2.yaml other than the
  // canonical one, as scenarios/paper-fit) is shown beside the canonical scenarios, run over
  // the same seeds with the paper's two methods.
  std::optional<Reproduction> canonical;
  const fs::path paper_folder = fs::path(WINGFLOCK_SOURCE_DIR) / "scenarios" / "paper";
  std::vector<fs::path> paper_files;
  for (const fs::path& file : files) paper_files.push_back(paper_folder / file.filename());
  std::error_code same_error;
  if (r.has_paper_methods() && !fs::equivalent(folder, paper_folder, same_error) &&
      std::all_of(paper_files.begin(), paper_files.end(), [](const fs::path& f) { return fs::exists(f); })) {
    Progress progress("canonical runs");
    canonical = run_reproduction(paper_files, law_variants({"normal", "proposed"}), options.seeds,
                                 options.first_seed, options.jobs, std::ref(progress), common);
  }
  const Reproduction* canonical_runs = canonical ? &*canonical : nullptr;
  const double run_seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();

  std::error_code ec;
  if (!fs::create_directories(out, ec) || ec) {
    throw OutputError(fmt::format("{}: cannot create the folder: {}", out.string(),
                                  ec ? ec.message() : "unknown error"));
  }
  std::string preface;
  for (const std::string& set : options.sets) preface += fmt::format("Override in every run: `{}`.\n", set);
  if (!preface.empty()) preface += "\n";
  const bool table3 = r.has_paper_methods();  // Table 3 pairs the paper's two methods
  if (table3) {
    write_text_file(out / "table3.csv", table3_csv(r));
    write_text_file(out / "table3_paired.csv", table3_paired_csv(r));
    write_text_file(out / "table3.md", "# Table 3, reproduced\n\n" + preface + table3_markdown(r, canonical_runs));
  }
  const std::string compared = (options.laws.empty() ? "# Ablation\n\n" : "# The laws compared\n\n") +
                               preface + ablation_markdown(r);
  write_text_file(out / "ablation.csv", ablation_csv(r));
  write_text_file(out / "ablation.md", compared);

  // One representative seed per case, as run folders: of the two shown variants, with their
  // figures and a replay, and of every other law compared, for the laws' figure.
  const auto [first, second] = r.shown();
  std::vector<std::size_t> represented{first};
  if (second != first) represented.push_back(second);
  if (!options.laws.empty()) {
    for (std::size_t v = 0; v < variants.size(); ++v) {
      if (v != first && v != second) represented.push_back(v);
    }
  }
  std::string figures_note;
  const std::optional<std::string> viewer = load_viewer(viewer_path());
  std::vector<std::string> replays;
  const fs::path scripts = fs::path(WINGFLOCK_SOURCE_DIR) / "scripts";
  for (std::size_t c = 0; c < r.cases.size(); ++c) {
    const std::uint64_t seed = representative_seed(r, c);
    std::vector<fs::path> runs;
    for (const std::size_t v : represented) {
      std::vector<Override> overrides = common;
      const auto& own = variants[v].overrides;
      overrides.insert(overrides.end(), own.begin(), own.end());
      Scenario sc = load_scenario_file(files[c], overrides);
      sc.simulation.seed = seed;
      runs.push_back(out / "runs" / fmt::format("{}-{}-seed{}", r.cases[c], variants[v].name, seed));
      (void)run_to_folder(sc, runs.back());
    }
    runs.resize(second != first ? 2 : 1);  // the shown ones
    if (viewer) {
      replays.push_back((out / fmt::format("replay-{}.html", r.cases[c])).string());
      (void)write_replay(*viewer, runs, replays.back());
    }
    if (!options.figures) continue;
    const fs::path script = options.plot_script.empty() ? scripts / "plot" : fs::path(options.plot_script);
    std::string folders;
    for (const fs::path& run : runs) folders += quoted(run) + " ";
    const std::string cmd = fmt::format("{} {}--out {}", quoted(script), folders, quoted(out / "figures" / r.cases[c]));
    const int status = std::system(cmd.c_str());
    if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) {
      figures_note = fmt::format(
          "figures: not drawn ({} failed; it needs Debian's python3-matplotlib, see "
          "scripts/install-deps)", script.string());
    }
  }

  if (options.figures && !options.laws.empty()) {  // the laws side by side, every case
    const fs::path script = scripts / "plot-laws";
    const std::string cmd = fmt::format("{} {} --out {}", quoted(script), quoted(out), quoted(out / "figures"));
    const int status = std::system(cmd.c_str());
    if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) {
      figures_note = fmt::format(
          "figures: not drawn ({} failed; it needs Debian's python3-matplotlib, see "
          "scripts/install-deps)", script.string());
    }
  }

  const double total =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  // The files keep the Markdown. Without the paper's two methods there is no Table 3.
  fmt::print("{}\n", plain_text(table3 ? table3_markdown(r, canonical_runs) : ablation_markdown(r)));
  fmt::print("{} runs ({} seeds x {} variants x {} cases) in {:.1f} s, {:.1f} s in all.\n",
             r.runs.size(), r.seeds.size(), r.variants.size(), r.cases.size(), run_seconds, total);
  fmt::print("{}, representative runs{}: {}\n", table3 ? "Tables, ablation" : "The laws compared",
             options.figures ? " and figures" : "", out.string());
  if (viewer) {
    fmt::print("3D replays, {} | {} (open in a browser): {}\n", variants[first].name, variants[second].name,
               fmt::join(replays, ", "));
  } else {
    fmt::print("3D replays: not written ({})\n", viewer_missing);
  }
  if (!figures_note.empty()) {
    fmt::print(stderr, "warning: {}\n", figures_note);
    return exit_io;
  }
  return exit_ok;
}

}  // namespace wingflock::cli
