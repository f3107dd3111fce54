#include "wingflock/run_folder.hpp"

#include "wingflock/scenario_io.hpp"

#include "text_file.hpp"

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include <cmath>
#include <optional>
#include <system_error>

namespace wingflock {

namespace fs = std::filesystem;

fs::path default_run_folder(const fs::path& root, const Scenario& scenario) {
  const std::string base = fmt::format("{}-{}-seed{}", scenario.name,
                                       method_preset(scenario.control), scenario.simulation.seed);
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
  j["schema"] = 1;
  j["scenario"] = scenario.name;
  j["method"] = to_string(scenario.control.flocking);
  j["avoidance"] = to_string(scenario.control.avoidance);
  j["preset"] = method_preset(scenario.control);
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
  };
  j["state_hash"] = fmt::format("{:016x}", result.state_hash);
  const auto n = static_cast<double>(scenario.swarm.n_uav);
  const auto per_uav = [n](std::size_t bytes) {
    return n > 0.0 ? static_cast<double>(bytes) / n : 0.0;
  };
  j["memory"] = {{"state_B_per_uav", per_uav(result.memory.state)},
                 {"workspace_B_per_uav", per_uav(result.memory.workspace)},
                 {"graph_B_per_uav", per_uav(result.memory.graph)}};
  // The only key that differs between two runs of the same scenario and seed.
  j["timing"] = {
      {"wall_time_s", result.wall_time_s},
      {"setup_wall_s", result.setup_wall_s},
      {"lambda2_sample_wall_s", result.lambda2_sample_wall_s},
      {"lambda2_window_wall_s", result.lambda2_window_wall_s},
      {"steps_beside_lambda2", result.steps_beside_lambda2},
      {"agent_steps_per_s",
       result.agent_steps_per_s(scenario.swarm.n_uav, scenario.simulation.steps())}};
  return j.dump(2) + "\n";
}

RunResult run_to_folder(const Scenario& scenario, const fs::path& folder,
                        const ProgressSink& on_progress) {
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
            "{}: the run would write about {:.1f} GB but only {:.1f} GB are free there (raise "
            "output.states_every or lower output.states_max_uav)", folder.string(), need / 1e9,
            static_cast<double>(space.available) / 1e9));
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

    // states.csv: one row per UAV per recorded snapshot, streamed while the run goes.
    const OutputParams& out = scenario.output;
    const bool record = out.states_every > 0 && scenario.swarm.n_uav <= out.states_max_uav;
    std::optional<detail::TextFile> states;
    if (record) {
      states.emplace(folder / "states.csv");
      fmt::format_to(std::back_inserter(states->buffer()),
                     "t,uav,x,y,h,V,psi,hdot,V_c,psi_c,h_c,nu\n");
    }
    const std::int64_t last = scenario.simulation.steps();
    RunHooks hooks;
    hooks.on_progress = on_progress;
    hooks.keep_series = false;
    if (record) {
      hooks.on_snapshot = [&, ws = make_workspace(scenario)](const SwarmState& s) mutable {
        if (s.step % out.states_every != 0 && s.step != last) return;
        compute_commands(scenario, s, ws);
        auto& buf = states->buffer();
        const std::vector<std::int32_t> slots = uav_slots(s);  // rows in UAV order
        for (std::size_t i = 0; i < slots.size(); ++i) {
          const auto k = static_cast<std::size_t>(slots[i]);
          const VehicleState& v = s.uav[k];
          const Command& c = ws.command[k];
          fmt::format_to(std::back_inserter(buf), "{},{},{},{},{},{},{},{},{},{},{},{}\n", s.t, i,
                         v.x, v.y, v.h, v.V, v.psi, v.hdot, c.V_c, c.psi_c, c.h_c, s.nu[k]);
        }
        states->flush_if_large();
      };
    }

    // timeseries.csv: one row per step, streamed too.
    detail::TextFile series(folder / "timeseries.csv");
    fmt::format_to(std::back_inserter(series.buffer()),
                   "t,e_q,e_h,kappa,lambda2,connected,components,min_separation,"
                   "min_obstacle_clearance,inside_obstacles,mean_neighbors,x_L,y_L,h_L,"
                   "xdot_L,ydot_L,hdot_L,lambda2_largest\n");
    const double n = static_cast<double>(scenario.swarm.n_uav);
    hooks.on_step = [&](const StepMetrics& m) {
      fmt::format_to(std::back_inserter(series.buffer()),
                     "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}\n", m.t, m.e_q, m.e_h,
                     m.kappa, m.lambda2, m.connected ? 1 : 0, m.components, m.min_separation,
                     m.min_clearance, m.inside, static_cast<double>(m.degree_sum) / n,
                     m.leader.x(), m.leader.y(), m.leader.z(), m.leader_velocity.x(),
                     m.leader_velocity.y(), m.leader_velocity.z(), m.lambda2_largest);
      series.flush_if_large();
    };

    RunResult result;
    try {
      result = simulate(scenario, hooks);
    } catch (const NumericalError& e) {
      // Keep what was written (the .partial files hold the run up to the failure) and mark
      // the folder as failed; it never gets a summary.
      if (states) states->flush();
      series.flush();
      detail::write_text_file(folder / "failed.json", failure_json(scenario, e.what(), &e));
      throw;
    }
    if (states) states->close();
    series.close();

    // Last: the summary marks the folder as holding a complete run.
    detail::write_text_file(folder / "summary.json", summary_json(scenario, result));
    return result;
  } catch (const detail::WriteError& e) {
    throw OutputError(e.what());
  }
}

}  // namespace wingflock
