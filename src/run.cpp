#include "wingflock/run.hpp"

#include <algorithm>
#include <chrono>
#include <tuple>

namespace wingflock {

std::uint64_t hash_state(const SwarmState& state) {
  std::uint64_t h = 0xcbf29ce484222325ull;
  const auto mix = [&h](const void* data, std::size_t size) {
    const auto* bytes = static_cast<const unsigned char*>(data);
    for (std::size_t k = 0; k < size; ++k) {
      h ^= bytes[k];
      h *= 0x100000001b3ull;
    }
  };
  mix(&state.t, sizeof state.t);
  const std::vector<std::int32_t> slots = uav_slots(state);  // UAV order, whatever the slots
  for (const std::int32_t k : slots) {
    const VehicleState& v = state.uav[static_cast<std::size_t>(k)];
    for (const double x : {v.x, v.y, v.h, v.V, v.psi, v.hdot}) mix(&x, sizeof x);
  }
  for (const std::int32_t k : slots) mix(&state.nu[static_cast<std::size_t>(k)], sizeof(double));
  return h;
}

RunResult simulate(const Scenario& scenario, const RunHooks& hooks) {
  const SnapshotSink& on_snapshot = hooks.on_snapshot;
  const ProgressSink& on_progress = hooks.on_progress;
  const auto start = std::chrono::steady_clock::now();
  const std::int64_t steps = scenario.simulation.steps();
  const auto n = static_cast<std::size_t>(scenario.swarm.n_uav);

  RunResult result;
  if (hooks.keep_series) result.series.reserve(static_cast<std::size_t>(steps));
  SwarmState state = initial_state(scenario, scenario.simulation.seed);
  Workspace ws = make_workspace(scenario);
  RunMetricsAccumulator accumulator(n);
  SwarmState before;  // snapshot k for the sink, kept while the state moves on to k + 1
  std::vector<std::pair<std::int32_t, std::int32_t>> collisions;
  Lambda2Memo lambda2_memo;
  const std::int64_t progress_every = std::max<std::int64_t>(1, steps / 100);

  for (std::int64_t k = 0; k < steps; ++k) {
    sort_by_cell(scenario, state, ws);  // large swarms: neighbours near in memory
    const double t_k = state.t;
    if (on_snapshot) before = state;  // reuses its storage after the first step
    step(scenario, state, ws);
    // The sink sees snapshot k with the commands that were applied from it.
    if (on_snapshot) on_snapshot(before, ws);
    // The step left snapshot k's states in ws.next, in the slots of the new ones.
    collisions.clear();
    const StepMetrics m = measure_step(scenario, t_k, ws.next, ws.graph, ws.leader, state.uav,
                                       collisions, &lambda2_memo);
    for (auto& [i, j] : collisions) {  // slots to UAVs, the smaller first
      const auto a = static_cast<std::int32_t>(state.uav_id(static_cast<std::size_t>(i)));
      const auto b = static_cast<std::int32_t>(state.uav_id(static_cast<std::size_t>(j)));
      std::tie(i, j) = std::minmax(a, b);
    }
    accumulator.add(m, collisions, ws.clamps);
    if (hooks.on_step) hooks.on_step(m);
    if (hooks.keep_series) result.series.push_back(m);
    if (on_progress && (k + 1) % progress_every == 0) on_progress(k + 1, steps);
  }
  if (on_snapshot) {
    // The final snapshot, with the commands the controllers would issue at T.
    compute_commands(scenario, state, ws);
    on_snapshot(state, ws);
  }

  result.metrics = accumulator.result();
  sort_by_id(state);
  result.state_hash = hash_state(state);
  result.final_state = std::move(state);
  result.wall_time_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return result;
}

}  // namespace wingflock
