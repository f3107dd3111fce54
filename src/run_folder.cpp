#include "wingflock/run_folder.hpp"

#include "wingflock/scenario_io.hpp"

#include "checkpoint.hpp"
#include "text_file.hpp"

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include <array>
#include <cmath>
#include <csignal>
#include <cstdlib>
#include <fstream>
#include <iterator>
#include <limits>
#include <optional>
#include <system_error>

namespace wingflock {

namespace fs = std::filesystem;

fs::path default_run_folder(const fs::path& root, const Scenario& scenario) {
  const std::string base = fmt::format("{}-{}-seed{}", scenario.name,
                                       variant_name(scenario.control), scenario.simulation.seed);
  fs::path folder = root / base;
  for (int k = 2; fs::exists(folder); ++k) folder = root / fmt::format("{}-{}", base, k);
  return folder;
}

namespace {

/// A number for JSON: finite values as they are, +-inf (no obstacle, one UAV) as null.
nlohmann::ordered_json json_number(double v) {
  return std::isfinite(v) ? nlohmann::ordered_json(v) : nlohmann::ordered_json(nullptr);
}

/// Rough size of what a run writes [bytes]: about 190 bytes a states.csv row and 330 a
/// timeseries.csv row (17-digit numbers); enough to refuse a run that cannot fit on the disk.
double estimated_output_bytes(const Scenario& sc) {
  const OutputParams& out = sc.output;
  const auto steps = static_cast<double>(sc.simulation.steps());
  double bytes = 330.0 * steps + 64.0 * 1024.0;
  if (out.states_every > 0 && sc.swarm.n_uav <= out.states_max_uav) {
    const double snapshots = std::floor(steps / static_cast<double>(out.states_every)) + 2.0;
    bytes += 190.0 * snapshots * static_cast<double>(sc.swarm.n_uav);
  }
  return bytes;
}

/// A size in the unit that fits it: 512 B, 3.1 kB, 42.0 MB, 1.5 GB, 7.6 TB.
std::string bytes_text(double bytes) {
  if (bytes < 1e3) return fmt::format("{:.0f} B", bytes);
  if (bytes < 1e6) return fmt::format("{:.1f} kB", bytes / 1e3);
  if (bytes < 1e9) return fmt::format("{:.1f} MB", bytes / 1e6);
  if (bytes < 1e12) return fmt::format("{:.1f} GB", bytes / 1e9);
  return fmt::format("{:.1f} TB", bytes / 1e12);
}

/// failed.json: why and where a run stopped. The folder then has no summary.json.
std::string failure_json(const Scenario& scenario, const std::string& error,
                         const NumericalError* numerical) {
  nlohmann::ordered_json j;
  j["schema"] = 1;
  j["status"] = "failed";
  j["scenario"] = scenario.name;
  j["seed"] = scenario.simulation.seed;
  j["error"] = error;
  if (numerical) {
    j["step"] = numerical->step;
    j["t"] = numerical->t;
    j["uav"] = numerical->uav;
    j["law"] = numerical->law;
    j["quantity"] = numerical->quantity;
  }
  return j.dump(2) + "\n";
}

}  // namespace

void write_text_file(const fs::path& path, const std::string& text) {
  try {
    detail::write_text_file(path, text);
  } catch (const detail::WriteError& e) {
    throw OutputError(e.what());
  }
}

std::string summary_json(const Scenario& scenario, const RunResult& result) {
  const RunMetrics& m = result.metrics;
  nlohmann::ordered_json j;
  const ControlParams& control = scenario.control;
  j["schema"] = 2;
  j["scenario"] = scenario.name;
  j["flocking"] = control.flocking->name;
  j["avoidance"] = control.avoidance->name;
  if (const char* preset = method_preset(*control.flocking, *control.avoidance)) {
    j["preset"] = preset;
  } else {
    j["preset"] = nullptr;
  }
  j["variant"] = variant_name(control);
  j["seed"] = scenario.simulation.seed;
  j["n_uav"] = scenario.swarm.n_uav;
  j["dt"] = scenario.simulation.dt;
  j["steps"] = scenario.simulation.steps();
  j["integrator"] = to_string(scenario.simulation.integrator);
  j["metrics"] = {
      {"kappa_bar", m.kappa_bar},
      {"e_q_bar", m.e_q_bar},
      {"e_h_bar", m.e_h_bar},
      {"Lambda", m.Lambda},
      {"lambda2_min", json_number(m.lambda2_min)},
      {"lambda2_mean", json_number(m.lambda2_mean)},
      {"lambda2_samples", m.lambda2_samples},
      {"lambda2_solver",
       scenario.swarm.n_uav <= scenario.metrics.lambda2_max_n ? "dense"
       : scenario.metrics.lambda2_sparse_every > 0           ? "sparse"
                                                             : "off"},
      {"lambda2_largest_mean", json_number(m.lambda2_largest_mean)},
      {"min_separation", json_number(m.min_separation)},
      {"spacing", json_number(m.spacing)},
      {"spacing_cv", json_number(m.spacing_cv)},
      {"collisions", m.collisions},
      {"collision_steps", m.collision_steps},
      {"collision_radius", scenario.metrics.collision_radius},
      {"min_obstacle_clearance", json_number(m.min_obstacle_clearance)},
      {"steps_inside_obstacles", m.steps_inside_obstacles},
      {"max_components", m.max_components},
      {"mean_neighbors", m.mean_neighbors},
      {"clamps",
       {{"speed_command", m.clamps.speed_command},
        {"speed_state", m.clamps.speed_state},
        {"turn_rate", m.clamps.turn_rate},
        {"climb_rate", m.clamps.climb_rate}}},
      {"last_connected_t", json_number(m.last_connected_t)},
  };
  nlohmann::ordered_json entered = nlohmann::ordered_json::array();
  for (const ObstacleIncursions& o : result.incursions) {
    entered.push_back({{"obstacle", o.obstacle},
                       {"uav_steps", o.uav_steps},
                       {"deepest", o.deepest},
                       {"first_t", o.first_t},
                       {"uavs", o.uavs}});
  }
  j["metrics"]["obstacles_entered"] = std::move(entered);
  if (scenario.comms) {
    // Flat keys, so that a sweep's table has a column for each.
    const LinkCounts& l = m.links;
    const auto share = [](double part, double whole) {
      return whole > 0.0 ? part / whole : std::numeric_limits<double>::quiet_NaN();
    };
    const auto lambda2 = [&](double v) {
      return json_number(l.lambda2_steps > 0 ? v : std::numeric_limits<double>::quiet_NaN());
    };
    nlohmann::ordered_json& out = j["metrics"];
    out["links_sent"] = l.sent;
    out["links_lost"] = l.lost;
    out["links_lost_share"] = json_number(share(static_cast<double>(l.lost), static_cast<double>(l.sent)));
    out["links_heard_share"] = json_number(share(static_cast<double>(l.heard), static_cast<double>(l.linked)));
    out["links_mean_age_s"] = json_number(share(l.age_sum, static_cast<double>(l.heard)));
    out["links_Lambda"] = json_number(share(static_cast<double>(l.connected_steps), static_cast<double>(m.steps)));
    out["links_lambda2_mean"] = lambda2(share(l.lambda2_sum, static_cast<double>(l.lambda2_steps)));
    out["links_lambda2_min"] = lambda2(l.lambda2_min);
  }
  if (scenario.failures) {
    // The UAVs that failed within the run, by UAV; they stay in every metric above.
    nlohmann::ordered_json failed = nlohmann::ordered_json::array();
    const FailureState& f = result.final_state.failures;
    for (std::size_t id = 0; id < f.at.size(); ++id) {
      if (f.at[id] > scenario.simulation.duration) continue;
      failed.push_back({{"uav", id}, {"t", f.at[id]}, {"mode", to_string(f.mode[id])}});
    }
    j["failures"] = std::move(failed);
  }
  nlohmann::ordered_json warnings = nlohmann::ordered_json::array();
  for (const RunWarning& w : run_warnings(scenario, result)) {
    warnings.push_back({{"kind", w.kind}, {"message", w.message}});
  }
  j["warnings"] = std::move(warnings);
  j["state_hash"] = fmt::format("{:016x}", result.state_hash);
  return j.dump(2) + "\n";
}

std::string resources_json(const Scenario& scenario, const RunResult& result) {
  nlohmann::ordered_json j;
  j["schema"] = 1;
  const auto n = static_cast<double>(scenario.swarm.n_uav);
  const auto per_uav = [n](std::size_t bytes) {
    return n > 0.0 ? static_cast<double>(bytes) / n : 0.0;
  };
  j["memory"] = {{"state_B_per_uav", per_uav(result.memory.state)},
                 {"workspace_B_per_uav", per_uav(result.memory.workspace)},
                 {"graph_B_per_uav", per_uav(result.memory.graph)}};
  const std::int64_t stepped = scenario.simulation.steps() - result.first_step;
  j["timing"] = {
      {"first_step", result.first_step},
      {"wall_time_s", result.wall_time_s},
      {"setup_wall_s", result.setup_wall_s},
      {"lambda2_sample_wall_s", result.lambda2_sample_wall_s},
      {"lambda2_window_wall_s", result.lambda2_window_wall_s},
      {"steps_beside_lambda2", result.steps_beside_lambda2},
      {"agent_steps_per_s", result.agent_steps_per_s(scenario.swarm.n_uav, stepped)}};
  return j.dump(2) + "\n";
}

std::span<const SeriesColumn> timeseries_columns() {
  using M = StepMetrics;
  // The rows are formatted in this order by FolderRun's on_step; the Python package's test
  // compares its series with the file's, column by column.
  static constexpr std::array<SeriesColumn, 20> columns{{
      {"t", [](const M& m) { return m.t; }},
      {"e_q", [](const M& m) { return m.e_q; }},
      {"e_h", [](const M& m) { return m.e_h; }},
      {"kappa", [](const M& m) { return m.kappa; }},
      {"lambda2", [](const M& m) { return m.lambda2; }},
      {"connected", [](const M& m) { return m.connected ? 1.0 : 0.0; }},
      {"components", [](const M& m) { return static_cast<double>(m.components); }},
      {"min_separation", [](const M& m) { return m.min_separation; }},
      {"min_obstacle_clearance", [](const M& m) { return m.min_clearance; }},
      {"inside_obstacles", [](const M& m) { return static_cast<double>(m.inside); }},
      {"mean_neighbors", [](const M& m) { return static_cast<double>(m.degree_sum) / static_cast<double>(m.uavs); }},
      {"x_L", [](const M& m) { return m.leader.x(); }},
      {"y_L", [](const M& m) { return m.leader.y(); }},
      {"h_L", [](const M& m) { return m.leader.z(); }},
      {"xdot_L", [](const M& m) { return m.leader_velocity.x(); }},
      {"ydot_L", [](const M& m) { return m.leader_velocity.y(); }},
      {"hdot_L", [](const M& m) { return m.leader_velocity.z(); }},
      {"lambda2_largest", [](const M& m) { return m.lambda2_largest; }},
      {"spacing", [](const M& m) { return m.spacing; }},
      {"spacing_cv", [](const M& m) { return m.spacing_cv; }},
  }};
  return columns;
}

namespace {

constexpr const char* checkpoint_name = "checkpoint.bin";

/// Whether the run records states.csv.
bool records_states(const Scenario& scenario) { return records_snapshot(scenario, 0); }

std::string read_bytes(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw ResumeError(ResumeError::missing, fmt::format("{}: cannot be read", path.string()));
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

/// A test hook: the environment variable's whole-number value, or -1 where it is unset.
std::int64_t pause_hook(const char* name) {
  const char* value = std::getenv(name);
  return value == nullptr ? -1 : std::strtoll(value, nullptr, 10);
}

/// Stops the process until it gets SIGCONT (or SIGKILL: what the kill tests send).
void pause_here() { std::raise(SIGSTOP); }

/// A run writing its folder: states.csv and timeseries.csv streamed while it goes, a
/// checkpoint now and then, and at the end resources.json and summary.json. Fresh or resumed
/// from a checkpoint, which the files then continue from the bytes it recorded.
class FolderRun {
 public:
  FolderRun(const Scenario& scenario, fs::path folder, const detail::CheckpointFile* from)
      : scenario_(scenario), folder_(std::move(folder)), record_(records_states(scenario)),
        key_(detail::fnv1a(read_bytes(folder_ / "scenario.yaml"))),
        series_(from ? detail::TextFile(folder_ / "timeseries.csv", from->timeseries_bytes)
                     : detail::TextFile(folder_ / "timeseries.csv")) {
    if (record_) {
      if (from) {
        states_.emplace(folder_ / "states.csv", from->states_bytes);
      } else {
        states_.emplace(folder_ / "states.csv");
        fmt::format_to(std::back_inserter(states_->buffer()), "t,uav,x,y,h,V,psi,hdot,V_c,psi_c,h_c,nu\n");
      }
    }
    if (!from) {
      std::string header;
      for (const SeriesColumn& c : timeseries_columns()) {
        if (!header.empty()) header += ',';
        header += c.name;
      }
      series_.buffer().append(header.data(), header.data() + header.size());
      series_.buffer().push_back('\n');
    }
  }

  RunResult run(const FolderRunOptions& options, const RunCheckpoint* from) {
    RunHooks hooks;
    hooks.on_progress = options.on_progress;
    hooks.keep_series = false;
    if (record_) {
      hooks.on_snapshot = [&, ws = make_workspace(scenario_),
                           rows = std::vector<StateRow>()](const SwarmState& s) mutable {
        if (!records_snapshot(scenario_, s.step)) return;
        state_rows(scenario_, s, ws, rows);
        auto& buf = states_->buffer();
        for (std::size_t i = 0; i < rows.size(); ++i) {
          const VehicleState& v = rows[i].uav;
          const Command& c = rows[i].command;
          fmt::format_to(std::back_inserter(buf), "{},{},{},{},{},{},{},{},{},{},{},{}\n", s.t, i,
                         v.x, v.y, v.h, v.V, v.psi, v.hdot, c.V_c, c.psi_c, c.h_c, rows[i].nu);
        }
        states_->flush_if_large();
      };
    }
    const std::int64_t pause_at_step = pause_hook("WINGFLOCK_PAUSE_AT_STEP");
    hooks.on_step = [&, step = from ? from->state.step : 0](const StepMetrics& m) mutable {
      fmt::format_to(std::back_inserter(series_.buffer()),
                     "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}\n", m.t, m.e_q, m.e_h,
                     m.kappa, m.lambda2, m.connected ? 1 : 0, m.components, m.min_separation,
                     m.min_clearance, m.inside, static_cast<double>(m.degree_sum) / static_cast<double>(m.uavs),
                     m.leader.x(), m.leader.y(), m.leader.z(), m.leader_velocity.x(),
                     m.leader_velocity.y(), m.leader_velocity.z(), m.lambda2_largest, m.spacing,
                     m.spacing_cv);
      series_.flush_if_large();
      if (step++ == pause_at_step) pause_here();
    };
    if (options.checkpoint_every_steps > 0) {
      hooks.checkpoint_every = options.checkpoint_every_steps;
      hooks.on_checkpoint = [&](const RunCheckpoint& c) { write_checkpoint(c, options.checkpoint_every_steps); };
    }

    RunResult result;
    try {
      result = from ? resume(scenario_, *from, hooks) : simulate(scenario_, hooks);
    } catch (const NumericalError& e) {
      // Keep what was written (the .partial files hold the run up to the failure) and mark
      // the folder as failed; it never gets a summary.
      if (states_) states_->flush();
      series_.flush();
      detail::write_text_file(folder_ / "failed.json", failure_json(scenario_, e.what(), &e));
      throw;
    }
    if (states_) states_->close();
    series_.close();
    detail::write_text_file(folder_ / "resources.json", resources_json(scenario_, result));
    // Last: the summary marks the folder as holding a complete run; the checkpoint goes then.
    detail::write_text_file(folder_ / "summary.json", summary_json(scenario_, result));
    std::error_code ec;
    fs::remove(folder_ / checkpoint_name, ec);
    return result;
  }

 private:
  /// checkpoint.bin, replaced whole: the streamed files are on the disk up to the checkpoint
  /// first, then the new checkpoint is written beside the old one and renamed over it, so a
  /// kill at any moment leaves one or the other.
  void write_checkpoint(const RunCheckpoint& c, std::int64_t every) {
    detail::CheckpointFile file;
    file.scenario_key = key_;
    file.every = every;
    file.run = c;
    file.timeseries_bytes = series_.sync();
    file.states_bytes = states_ ? states_->sync() : 0;
    detail::TextFile out(folder_ / checkpoint_name);
    const std::string bytes = detail::encode_checkpoint(file);
    out.buffer().append(bytes.data(), bytes.data() + bytes.size());
    (void)out.sync();
    if (++checkpoints_ == pause_in_checkpoint_) pause_here();  // the new one written, not in place
    out.close();
  }

  const Scenario& scenario_;
  fs::path folder_;
  bool record_;
  std::uint64_t key_;  ///< of scenario.yaml as the run found it
  detail::TextFile series_;
  std::optional<detail::TextFile> states_;
  std::int64_t checkpoints_ = 0;
  std::int64_t pause_in_checkpoint_ = pause_hook("WINGFLOCK_PAUSE_IN_CHECKPOINT");
};

}  // namespace

RunResult run_to_folder(const Scenario& scenario, const fs::path& folder,
                        const FolderRunOptions& options) {
  std::error_code ec;
  if (fs::exists(folder, ec)) {
    throw OutputError(fmt::format("{}: the run folder exists already (choose another --out, or "
                                  "remove it)", folder.string()));
  }
  // Refuse a run whose files cannot fit, before anything is written.
  const fs::path parent = fs::absolute(folder, ec).parent_path();
  for (fs::path p = parent; !p.empty(); p = p.parent_path()) {
    if (fs::exists(p, ec)) {
      const fs::space_info space = fs::space(p, ec);
      const double need = estimated_output_bytes(scenario);
      if (!ec && need > static_cast<double>(space.available)) {
        throw OutputError(fmt::format(
            "{}: the run would write about {} but only {} are free there (raise "
            "output.states_every or lower output.states_max_uav)", folder.string(), bytes_text(need),
            bytes_text(static_cast<double>(space.available))));
      }
      break;
    }
    if (p == p.parent_path()) break;
  }
  if (!fs::create_directories(folder, ec) || ec) {
    throw OutputError(fmt::format("{}: cannot create the run folder: {}", folder.string(),
                                  ec ? ec.message() : "unknown error"));
  }

  try {
    detail::write_text_file(folder / "scenario.yaml", to_yaml(scenario));
    return FolderRun(scenario, folder, nullptr).run(options, nullptr);
  } catch (const detail::WriteError& e) {
    throw OutputError(e.what());
  }
}

RunResult resume_run_folder(const fs::path& folder, const ProgressSink& on_progress) {
  std::error_code ec;
  if (!fs::is_directory(folder, ec)) {
    throw ResumeError(ResumeError::missing, fmt::format("{}: no such run folder", folder.string()));
  }
  if (fs::exists(folder / "summary.json", ec)) {
    throw ResumeError(ResumeError::finished,
                      fmt::format("{}: the run is complete (summary.json): nothing to resume", folder.string()));
  }
  if (fs::exists(folder / "failed.json", ec)) {
    throw ResumeError(ResumeError::finished,
                      fmt::format("{}: the run failed (failed.json) and would fail again at the same step",
                                  folder.string()));
  }
  const fs::path yaml = folder / "scenario.yaml";
  const fs::path checkpoint = folder / checkpoint_name;
  if (!fs::exists(yaml, ec)) {
    throw ResumeError(ResumeError::missing,
                      fmt::format("{}: not a run folder (no scenario.yaml)", folder.string()));
  }
  if (!fs::exists(checkpoint, ec)) {
    throw ResumeError(ResumeError::missing,
                      fmt::format("{}: the run left no checkpoint (run it with --checkpoint-every)",
                                  folder.string()));
  }
  const std::string bytes = read_bytes(checkpoint);
  detail::CheckpointFile file;
  try {
    file = detail::decode_checkpoint(bytes);
  } catch (const detail::CheckpointFormatError& e) {
    throw ResumeError(ResumeError::corrupt, fmt::format("{}: cannot resume from it: {}", checkpoint.string(), e.what()));
  }
  const std::string yaml_text = read_bytes(yaml);
  if (detail::fnv1a(yaml_text) != file.scenario_key) {
    throw ResumeError(ResumeError::corrupt,
                      fmt::format("{}: edited since the checkpoint was written; the run cannot go on "
                                  "from it (run the edited scenario anew)", yaml.string()));
  }
  const Scenario scenario = load_scenario_file(yaml);
  const auto n = static_cast<std::size_t>(scenario.swarm.n_uav);
  if (file.run.state.uav.size() != n || file.run.state.step > scenario.simulation.steps()) {
    throw ResumeError(ResumeError::corrupt,
                      fmt::format("{}: holds {} UAVs at step {}, not a state of this run ({} UAVs, {} steps)",
                                  checkpoint.string(), file.run.state.uav.size(), file.run.state.step, n,
                                  scenario.simulation.steps()));
  }
  // The streamed files as the checkpoint left them: under their .partial names (or their own,
  // if the run was killed between their renames at the end), at least as long as recorded.
  const bool record = records_states(scenario);
  for (const auto& [name, size] : {std::pair{"timeseries.csv", file.timeseries_bytes},
                                   std::pair{"states.csv", file.states_bytes}}) {
    if (std::string(name) == "states.csv" && !record) continue;
    const fs::path partial = folder / (std::string(name) + ".partial");
    const fs::path whole = folder / name;
    const fs::path& there = fs::exists(partial, ec) ? partial : whole;
    const std::uintmax_t have = fs::exists(there, ec) ? fs::file_size(there, ec) : 0;
    if (!fs::exists(there, ec) || have < size) {
      throw ResumeError(ResumeError::corrupt,
                        fmt::format("{}: {} bytes where the checkpoint recorded {}: the folder lost "
                                    "data since", there.string(), have, size));
    }
  }
  try {
    for (const char* name : {"timeseries.csv", "states.csv"}) {
      const fs::path partial = folder / (std::string(name) + ".partial");
      if (!fs::exists(partial, ec) && fs::exists(folder / name, ec)) fs::rename(folder / name, partial);
    }
    FolderRunOptions options;
    options.on_progress = on_progress;
    options.checkpoint_every_steps = file.every;
    return FolderRun(scenario, folder, &file).run(options, &file.run);
  } catch (const detail::WriteError& e) {
    throw OutputError(e.what());
  }
}

}  // namespace wingflock
