// wingflock: command-line front end. Thin: parses flags, calls the library, reports.

#include "cli.hpp"

#include "wingflock/run_folder.hpp"
#include "wingflock/scenario_io.hpp"

#include <CLI/CLI.hpp>
#include <fmt/format.h>
#include <fmt/ranges.h>

#include "wingflock/neighbors.hpp"
#include "wingflock/vehicle.hpp"

#include <algorithm>
#include <cstdio>
#include <exception>
#include <new>
#include <optional>
#include <span>
#include <string_view>
#include <vector>

#ifdef _OPENMP
#include <omp.h>
#endif

namespace {

using namespace wingflock;
using cli::Exit;

/// The name among `names` that `word` most likely misspells (at most two edits, and fewer
/// than half its letters), or an empty string.
std::string closest(std::string_view word, const std::vector<std::string>& names) {
  std::string best;
  std::size_t best_distance = 3;
  for (const std::string& name : names) {
    const std::size_t d = edit_distance(word, name);
    if (d < best_distance && 2 * d < word.size()) {
      best = name;
      best_distance = d;
    }
  }
  return best;
}

/// A flag's value must be one of `names`; a misspelt one is answered with the likeliest meant.
CLI::Validator one_of(std::vector<std::string> names) {
  std::string shown = "{";
  for (const std::string& name : names) shown += (shown.size() > 1 ? "," : "") + name;
  shown += "}";
  return CLI::Validator(
      [names](std::string& value) -> std::string {
        if (std::find(names.begin(), names.end(), value) != names.end()) return {};
        const std::string meant = closest(value, names);
        return fmt::format("`{}` is not one of {}{}", value, fmt::join(names, ", "),
                           meant.empty() ? "" : fmt::format(" (did you mean `{}`?)", meant));
      },
      shown);
}

/// The names of the laws of a kind, as the scenario takes them.
std::vector<std::string> law_names(LawKind kind) {
  std::vector<std::string> names;
  for (const LawInfo& law : laws()) {
    if (law.kind == kind) names.push_back(law.name);
  }
  return names;
}

/// Options shared by `run` and `check`: the scenario and what overrides it.
struct ScenarioOptions {
  std::string file;
  std::string method;
  std::string flocking;
  std::string avoidance;
  // Numbers as the user wrote them: the scenario's validation checks them as it checks a
  // file's values, and its message names the flag.
  std::optional<std::string> seed;
  std::optional<std::string> n_uav;
  std::optional<std::string> duration;
  std::vector<std::string> sets;

  void add_to(CLI::App& app) {
    app.add_option("SCENARIO", file, "Scenario file (YAML), e.g. scenarios/paper/case1.yaml")
        ->required();
    app.add_option("--method", method,
                   "Paper pairing: normal (normal flocking + basic APF) or proposed (altitude "
                   "consensus + improved APF)")
        ->check(one_of({"normal", "proposed"}));
    app.add_option("--flocking", flocking,
                   "Flocking law, overrides --method's half (`wingflock laws` lists them)")
        ->check(one_of(law_names(LawKind::flocking)));
    app.add_option("--avoidance", avoidance, "Obstacle avoidance, overrides --method's half")
        ->check(one_of(law_names(LawKind::avoidance)));
    app.add_option("--seed", seed, "Seed of the initial draw (default: the scenario's)");
    app.add_option("--n-uav", n_uav,
                   "Number of UAVs (= --set swarm.n_uav=N); a scenario with "
                   "swarm.scale_from_n_uav (scenarios/scale/) scales its geometry to keep its "
                   "density");
    app.add_option("--duration", duration,
                   "Simulated time in seconds, a whole number of steps (= --set "
                   "simulation.duration=S)");
    app.add_option("--set", sets,
                   "Override a scenario key: key.path=value (YAML value), repeatable; e.g. "
                   "--set swarm.n_uav=50 --set obstacles.0.radius=10")
        ->allow_extra_args(false);  // one value per --set, so a scenario after it stays positional
  }

  /// The overrides in the order they apply: the method flags, the seed, then every --set.
  std::vector<Override> overrides() const {
    std::vector<Override> out = method.empty() ? std::vector<Override>{} : method_overrides(method);
    if (!flocking.empty()) out.push_back({"control.flocking", flocking});
    if (!avoidance.empty()) out.push_back({"control.avoidance", avoidance});
    if (seed) out.push_back({"simulation.seed", *seed, "--seed " + *seed});
    if (n_uav) out.push_back({"swarm.n_uav", *n_uav, "--n-uav " + *n_uav});
    if (duration) out.push_back({"simulation.duration", *duration, "--duration " + *duration});
    for (const std::string& s : sets) out.push_back(parse_override(s));
    return out;
  }

  Scenario load() const { return load_scenario_file(file, overrides()); }
};

void print_metrics(const Scenario& sc, const RunResult& r) {
  const RunMetrics& m = r.metrics;
  fmt::print("{} | {} ({} flocking + {}) | seed {} | {} UAVs | {} steps of {} s | {:.3f} s wall\n",
             sc.name, variant_name(sc.control), sc.control.flocking->name,
             sc.control.avoidance->name, sc.simulation.seed, sc.swarm.n_uav,
             sc.simulation.steps(), sc.simulation.dt, r.wall_time_s);
  fmt::print("  kappa_bar {:.4f}   e_q_bar {:.3f} m   e_h_bar {:.3f} m   Lambda {:.2f} % of steps connected\n",
             m.kappa_bar, m.e_q_bar, m.e_h_bar, 100.0 * m.Lambda);
  fmt::print("  lambda2 min {:.4f} mean {:.4f}   max components {}   mean neighbours {:.2f}\n",
             m.lambda2_min, m.lambda2_mean, m.max_components, m.mean_neighbors);
  fmt::print("  min separation {:.3f} m   collisions {} (pairs closer than {} m)\n",
             m.min_separation, m.collisions, sc.metrics.collision_radius);
  fmt::print("  min obstacle clearance {:.3f} m   UAV-steps inside obstacles {}\n",
             m.min_obstacle_clearance, m.steps_inside_obstacles);
  // Shares: flying at a limit now and then is normal; past half of the UAV-steps, a limit on
  // the motion is a warning (run_warnings).
  const double uav_steps = std::max(1.0, static_cast<double>(m.steps) * static_cast<double>(sc.swarm.n_uav));
  const auto share = [&](std::int64_t count) { return 100.0 * static_cast<double>(count) / uav_steps; };
  fmt::print("  limits active, % of UAV-steps: speed command {:.1f}, speed {:.1f}, turn rate {:.1f}, "
             "climb rate {:.1f}\n",
             share(m.clamps.speed_command), share(m.clamps.speed_state), share(m.clamps.turn_rate),
             share(m.clamps.climb_rate));
  fmt::print("  speed {:.3g} UAV-steps/s (the initial draw and sparse lambda2 samples not counted)\n",
             r.agent_steps_per_s(sc.swarm.n_uav, sc.simulation.steps() - r.first_step));
  if (r.steps_beside_lambda2 > 0) {
    fmt::print("  lambda2 samples: {:.3f} s on a thread of their own, beside {} steps that ran "
               "on one thread fewer\n",
               r.lambda2_sample_wall_s, r.steps_beside_lambda2);
  }
  const double n = static_cast<double>(std::max<std::int64_t>(sc.swarm.n_uav, 1));
  fmt::print("  memory per UAV: state {:.0f} B, workspace {:.0f} B, neighbour graph {:.0f} B\n",
             static_cast<double>(r.memory.state) / n, static_cast<double>(r.memory.workspace) / n,
             static_cast<double>(r.memory.graph) / n);
}

/// Prints the run's warnings on stderr, one line each; under --strict, any of them is exit 8.
int report_warnings(const Scenario& sc, const RunResult& r, bool strict) {
  const std::vector<RunWarning> warnings = run_warnings(sc, r);
  for (const RunWarning& w : warnings) fmt::print(stderr, "warning: {}\n", w.message);
  return strict && !warnings.empty() ? cli::exit_warnings : cli::exit_ok;
}

int cmd_run(const ScenarioOptions& opts, const std::string& out,
            std::optional<double> checkpoint_every, bool strict) {
  const Scenario sc = opts.load();
  const std::filesystem::path folder =
      out.empty() ? default_run_folder("runs", sc) : std::filesystem::path(out);
  RunResult result;
  {
    cli::Progress progress("step");
    FolderRunOptions options;
    options.on_progress = std::ref(progress);
    if (checkpoint_every) {
      options.checkpoint_every_steps =
          std::max<std::int64_t>(1, std::llround(*checkpoint_every / sc.simulation.dt));
    }
    result = run_to_folder(sc, folder, options);
  }
  print_metrics(sc, result);
  fmt::print("  run folder: {}\n", folder.string());
  std::fflush(stdout);  // the summary before the warnings, where both go to one terminal
  return report_warnings(sc, result, strict);
}

int cmd_resume(const std::string& folder, bool strict) {
  RunResult result;
  {
    cli::Progress progress("step");
    result = resume_run_folder(folder, std::ref(progress));
  }
  const Scenario sc = load_scenario_file(std::filesystem::path(folder) / "scenario.yaml");
  fmt::print("resumed at step {} of {}\n", result.first_step, sc.simulation.steps());
  print_metrics(sc, result);
  fmt::print("  run folder: {}\n", folder);
  std::fflush(stdout);
  return report_warnings(sc, result, strict);
}

/// "error: ..." for an unknown command or flag, with the likeliest one meant.
int unknown(const std::string& what, const std::string& word, const std::string& meant) {
  fmt::print(stderr, "error: unknown {} `{}`{}\nRun with --help for more information.\n", what, word,
             meant.empty() ? "" : fmt::format(" (did you mean `{}`?)", meant));
  return cli::exit_usage;
}

/// The command's flags that `args` (after the command's name) holds and the command does not
/// know: the first, with the likeliest one meant; none: exit_ok.
int check_flags(const CLI::App& command, std::span<char*> args) {
  std::vector<std::string> names;
  for (const CLI::Option* option : command.get_options()) {
    for (const std::string& name : option->get_lnames()) names.push_back("--" + name);
  }
  for (const char* arg : args) {
    const std::string word(arg);
    if (!word.starts_with("--") || word == "--") continue;
    const std::string flag = word.substr(0, word.find('='));
    if (std::find(names.begin(), names.end(), flag) == names.end()) {
      return unknown("flag", flag, closest(flag, names));
    }
  }
  return cli::exit_ok;
}

/// What `wingflock --version` prints: the version and what the build can do.
std::string version_text() {
  std::string text = fmt::format("wingflock {}\n", WINGFLOCK_VERSION);
#if defined(__clang__)
  text += fmt::format("compiler: clang {}\n", __clang_version__);
#elif defined(__GNUC__)
  text += fmt::format("compiler: GCC {}\n", __VERSION__);
#endif
  text += fmt::format("SIMD: neighbour search {} doubles a lane group, RK4 {} UAVs at a time\n",
                      grid_lanes(), rk4_lanes());
#ifdef _OPENMP
  text += fmt::format("OpenMP: yes ({}, up to {} threads)\n", _OPENMP, omp_get_max_threads());
#else
  text += "OpenMP: no (one thread)\n";
#endif
  text += "MPI: no\nPython module: no";
  return text;
}

int cmd_check(const ScenarioOptions& opts) {
  const Scenario sc = opts.load();
  fmt::print("{}: ok: scenario `{}`, {} UAVs, {} steps of {} s, {} flocking + {}, {} obstacle(s)\n",
             opts.file, sc.name, sc.swarm.n_uav, sc.simulation.steps(), sc.simulation.dt,
             sc.control.flocking->name, sc.control.avoidance->name,
             sc.obstacles.size());
  return cli::exit_ok;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "wingflock: fixed-wing UAV swarm flocking with altitude consensus (Zhang & Duan, 2016).\n"
      "Exit codes: 0 ok, 1 internal error, 2 usage, 3 bad scenario, 4 missing input file, "
      "5 output I/O error, 6 numerical failure, 7 nothing to resume, 8 warnings under --strict."};
  app.require_subcommand(1);
  app.set_version_flag("--version", version_text());

  ScenarioOptions run_opts;
  std::string out;
  CLI::App* run = app.add_subcommand("run", "Run one simulation and write its run folder");
  run_opts.add_to(*run);
  run->add_option("-o,--out", out,
                  "Run folder to create (must not exist; default: a new folder under runs/ named "
                  "after the scenario, method and seed)");
  std::optional<double> checkpoint_every;
  run->add_option("--checkpoint-every", checkpoint_every,
                  "Write a checkpoint into the run folder every S seconds of simulated time, "
                  "from which `wingflock resume` goes on after a kill")
      ->check(CLI::PositiveNumber);
  bool strict = false;
  constexpr const char* strict_help =
      "Exit with code 8 when the run has warnings (UAVs inside obstacles, collisions, a swarm "
      "never connected after 10 s, the airspeed band, turn or climb rate limit active in over "
      "half the UAV-steps); the run folder is complete either way";
  run->add_flag("--strict", strict, strict_help);

  std::string resume_folder;
  CLI::App* resume = app.add_subcommand(
      "resume", "Go on with a killed run from the last checkpoint in its folder (written with "
                "--checkpoint-every); ends with the files of the run that was not interrupted");
  resume->add_option("RUN_FOLDER", resume_folder, "The run folder")->required();
  resume->add_flag("--strict", strict, strict_help);

  ScenarioOptions check_opts;
  CLI::App* check = app.add_subcommand("check", "Validate a scenario without running it");
  check_opts.add_to(*check);

  bool laws_markdown = false;
  CLI::App* laws = app.add_subcommand(
      "laws", "List the flocking and avoidance laws a scenario can pick, with their parameters "
              "(key, default, unit, meaning, valid values)");
  laws->add_flag("--markdown", laws_markdown,
                 "Print the parameters as the Markdown table of docs/scenario-format.md");

  cli::ReproduceOptions repro;
  CLI::App* reproduce = app.add_subcommand(
      "reproduce",
      "Run every case (default: the paper's two) under every ablation variant over many seeds; "
      "write Table 3 with confidence intervals and a paired comparison, the ablation, and the "
      "figures");
  reproduce->add_option("--seeds", repro.seeds, "Seeds per case and variant")
      ->check(CLI::Range(1, 100000))
      ->capture_default_str();
  reproduce->add_option("--first-seed", repro.first_seed, "First seed")->capture_default_str();
  reproduce->add_option("--jobs,-j", repro.jobs, "Worker threads (0: all cores)")
      ->capture_default_str();
  reproduce->add_option("--out", repro.out,
                        "Output folder to create (must not exist; default: runs/reproduce-K)");
  reproduce->add_option("--scenarios", repro.scenarios,
                        "Folder of scenario files, each one a case (the paper's: case1, case2)")
      ->capture_default_str();
  reproduce->add_option("--set", repro.sets,
                        "Override a scenario key in every case and variant (key.path=value), "
                        "repeatable; e.g. --set control.lm_apf.c_o=10")
      ->allow_extra_args(false);
  reproduce->add_option("--laws", repro.laws,
                        "Variants to run instead of the ablation, comma-separated: normal, "
                        "proposed, a flocking law (with the improved APF), "
                        "or FLOCKING+AVOIDANCE (Table 3 where normal and proposed are among them); e.g. "
                        "--laws normal,proposed,reynolds,olfati-saber+olfati-saber-beta")
      ->delimiter(',');
  reproduce->add_flag("!--no-figures", repro.figures, "Skip the figures");
  reproduce->add_option("--plot-script", repro.plot_script,
                        "Figure script to call (default: scripts/plot of this source tree)");

  cli::SweepOptions sweep_opts;
  CLI::App* sweep = app.add_subcommand(
      "sweep",
      "Run a sweep file's runs (scenarios x laws x factor values x seeds) on every core, or "
      "across ranks under mpirun; write one row a run (results.csv, results.h5) and a summary "
      "a cell (cells.csv, cells.md) into its results folder (docs/sweeps.md)");
  sweep->add_option("SWEEP", sweep_opts.file, "Sweep file (YAML), e.g. sweeps/c_o.yaml")
      ->required();
  sweep->add_option("-o,--out", sweep_opts.out,
                    "Results folder (default: runs/sweep-NAME, NAME the sweep's name)");
  sweep->add_option("--jobs,-j", sweep_opts.jobs,
                    "Worker threads (0: all cores; under mpirun each rank runs one at a time)")
      ->capture_default_str();
  sweep->add_flag("--resume", sweep_opts.resume,
                  "Finish a killed sweep: run only what its results folder lacks");
  sweep->add_flag("--dry-run", sweep_opts.dry_run,
                  "Print the number of runs and an estimate of their time, run nothing");

  cli::ViewOptions view_opts;
  CLI::App* view = app.add_subcommand(
      "view",
      "Write a self-contained 3D replay (one HTML file, no server, no network) of one run "
      "folder, or of two side by side on one clock");
  view->add_option("RUN", view_opts.runs, "One or two run folders (written by `wingflock run`)")
      ->required()
      ->expected(1, 2);
  view->add_option("-o,--out", view_opts.out,
                   "HTML file to write, replaced if it exists (default: replay.html in the "
                   "first run folder, or replay-vs-RUN2.html for two)");
  view->add_option("--max-uav", view_opts.max_uav,
                   "UAVs drawn per run; a larger swarm is shown by an even sample, stated on "
                   "screen")
      ->check(CLI::Range(1, 100000))
      ->capture_default_str();
  view->add_option("--max-mb", view_opts.max_mb,
                   "Size budget of the file in MB; frames are thinned in time to fit")
      ->check(CLI::Range(1.0, 2000.0))
      ->capture_default_str();
  view->add_option("--viewer", view_opts.viewer,
                   "Viewer template (default: viewer.html beside the wingflock binary)");

  // A mistyped command or flag names the likeliest one meant, where CLI11 would only say it
  // needs a command or did not expect the word.
  const std::span<char*> args(argv, static_cast<std::size_t>(argc));
  if (argc >= 2 && argv[1][0] != '-') {
    std::vector<std::string> commands;
    for (const CLI::App* command : app.get_subcommands({})) commands.push_back(command->get_name());
    if (std::find(commands.begin(), commands.end(), argv[1]) == commands.end()) {
      return unknown("command", argv[1], closest(argv[1], commands));
    }
    if (const int code = check_flags(*app.get_subcommand(argv[1]), args.subspan(2))) return code;
  }
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int code = app.exit(e);
    return code == 0 ? cli::exit_ok : cli::exit_usage;
  }

  try {
    if (*run) return cmd_run(run_opts, out, checkpoint_every, strict);
    if (*resume) return cmd_resume(resume_folder, strict);
    if (*check) return cmd_check(check_opts);
    if (*laws) return cli::run_laws(laws_markdown);
    if (*reproduce) return cli::run_reproduce(repro);
    if (*sweep) return cli::run_sweep(sweep_opts, argc, argv);
    if (*view) return cli::run_view(view_opts);
  } catch (const ScenarioFileError& e) {
    fmt::print(stderr, "error: {}\n", e.what());
    return cli::exit_missing;
  } catch (const ScenarioError& e) {
    fmt::print(stderr, "error: {}\n", e.what());
    return cli::exit_data;
  } catch (const ResumeError& e) {
    fmt::print(stderr, "error: {}\n", e.what());
    return e.kind == ResumeError::missing  ? cli::exit_missing
           : e.kind == ResumeError::corrupt ? cli::exit_data
                                            : cli::exit_finished;
  } catch (const OutputError& e) {
    fmt::print(stderr, "error: {}\n", e.what());
    return cli::exit_io;
  } catch (const NumericalError& e) {
    fmt::print(stderr, "error: {}\n", e.what());
    return cli::exit_numerical;
  } catch (const std::bad_alloc&) {
    fmt::print(stderr, "error: out of memory (a smaller swarm or shorter run may fit)\n");
    return cli::exit_internal;
  } catch (const std::exception& e) {
    fmt::print(stderr, "internal error: {}\n", e.what());
    return cli::exit_internal;
  } catch (...) {
    fmt::print(stderr, "internal error: unknown exception\n");
    return cli::exit_internal;
  }
  return cli::exit_usage;
}
