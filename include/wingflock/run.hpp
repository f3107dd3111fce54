#pragma once
/// A whole run: the initial draw, the step loop, the metrics of every step.

#include "wingflock/metrics.hpp"
#include "wingflock/scenario.hpp"
#include "wingflock/simulation.hpp"

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

namespace wingflock {

/// Called with every snapshot k = 0 .. steps, by slot: the UAV in slot k is state.uav_id(k),
/// and a large swarm's slots change from step to step. compute_commands on the snapshot gives
/// the commands the step applied from it (the last snapshot's are never applied).
using SnapshotSink = std::function<void(const SwarmState&)>;

/// Called now and then with the number of steps done and the total.
using ProgressSink = std::function<void(std::int64_t done, std::int64_t total)>;

/// Called with the metrics of every step as soon as they are measured.
using StepSink = std::function<void(const StepMetrics&)>;

/// Where a run stands between two steps: its state and the metrics of the steps before.
/// resume() goes on from it to the bits of the run that was not interrupted.
struct RunCheckpoint {
  SwarmState state;                        ///< at step k
  RunMetricsAccumulator::Sums metrics;     ///< of steps 0 .. k - 1
};

/// Called with a run's checkpoint, once every step before it has been measured and reported.
using CheckpointSink = std::function<void(const RunCheckpoint&)>;

/// What a run reports while it goes, and what it keeps.
struct RunHooks {
  SnapshotSink on_snapshot;  ///< every snapshot (optional)
  StepSink on_step;          ///< every step's metrics (optional)
  ProgressSink on_progress;  ///< progress (optional)
  CheckpointSink on_checkpoint;      ///< a checkpoint every checkpoint_every steps (optional)
  std::int64_t checkpoint_every = 0; ///< steps between checkpoints; 0: none
  bool keep_series = true;   ///< keep every step's metrics in RunResult::series (memory O(steps))
  /// A swarm too small to step on several threads (under 256 UAVs) whose lambda2 is solved at
  /// every step (up to metrics.lambda2_max_n UAVs) is measured on a thread of its own, a few
  /// steps behind, when OpenMP allows more than one thread; the steps then keep to one thread.
  /// The results are the same, and on_step is then called from that thread, in step order. A
  /// swarm measured in line solves its sparse lambda2 samples on a thread of their own, beside
  /// the next steps (on one OpenMP thread fewer meanwhile); the steps measured meanwhile are
  /// reported, in step order, once the sample's value is in. Off where runs already share the cores (run_batch).
  bool measure_beside = true;
};

struct RunResult {
  std::vector<StepMetrics> series;  ///< (steps) metrics of every step k = 0 .. steps - 1, if kept
  RunMetrics metrics;               ///< run-level metrics
  std::vector<ObstacleIncursions> incursions;  ///< the obstacles UAVs entered, ascending
  SwarmState final_state;           ///< state at T, UAV k in slot k
  std::uint64_t state_hash = 0;     ///< FNV-1a hash of the final state's bytes
  double wall_time_s = 0.0;         ///< wall time of the run: the setup, the steps, the metrics [s]
  double setup_wall_s = 0.0;        ///< of which the initial draw and the workspace [s]
  /// The sparse lambda2 samples' own wall time [s] (0 under the dense solver, part of every
  /// step), on the run's thread or on their own.
  double lambda2_sample_wall_s = 0.0;
  /// Of the run's wall time, the spans while a sparse sample ran [s]: the samples themselves
  /// when solved in line; beside the steps (RunHooks::measure_beside), from each sample's start
  /// (or the previous sample's end, if later: the spans do not overlap) until its value was
  /// in, the steps taken meanwhile included.
  double lambda2_window_wall_s = 0.0;
  std::int64_t steps_beside_lambda2 = 0;  ///< steps taken while a sample ran beside them
  MemoryUse memory;  ///< the state's and workspace's memory at the end of the step loop
  std::int64_t first_step = 0;  ///< the step the run went from: 0, or its checkpoint's

  /// UAV-steps per second of wall time in the steps and their per-step metrics, the setup and
  /// the spans of the sparse lambda2 samples apart (with the steps taken in them: those ran on
  /// one thread fewer); 0 when no time was measured.
  [[nodiscard]] double agent_steps_per_s(std::int64_t n_uav, std::int64_t steps) const {
    const double stepping_s = wall_time_s - setup_wall_s - lambda2_window_wall_s;
    const auto stepped = static_cast<double>(steps - steps_beside_lambda2);
    return stepping_s > 0.0 && stepped > 0.0
               ? static_cast<double>(n_uav) * stepped / stepping_s
               : 0.0;
  }
};

/// Runs the scenario from the initial draw of scenario.simulation.seed. Throws NumericalError
/// if a state becomes non-finite or leaves the envelope.
[[nodiscard]] RunResult simulate(const Scenario& scenario, const RunHooks& hooks = {});

/// Goes on with a run of the scenario from its checkpoint to the end: the same metrics, state
/// and sink calls from the checkpoint on as the run that was not interrupted (the series holds
/// the steps from the checkpoint on). Throws std::invalid_argument for a checkpoint that does
/// not fit the scenario (another swarm size, a step beyond the end).
[[nodiscard]] RunResult resume(const Scenario& scenario, const RunCheckpoint& from,
                               const RunHooks& hooks = {});

/// Something in a finished run that may defeat its purpose, in one line.
struct RunWarning {
  std::string kind;     ///< "obstacle", "collision", "disconnected" or "clamp"
  std::string message;  ///< what happened, with the UAVs, obstacle and figures it concerns
};

/// The swarm is expected to have gathered from its initial draw by then [s].
inline constexpr double settle_time_s = 10.0;

/// The run's warnings, in this order: for each obstacle UAVs entered, which UAVs, for how many
/// UAV-steps and how deep; colliding pairs; a swarm never connected at or after settle_time_s
/// (when the run gets that far); each limit on the motion (airspeed band, turn rate, climb
/// rate) active in more than half of the UAV-steps.
[[nodiscard]] std::vector<RunWarning> run_warnings(const Scenario& scenario, const RunResult& result);

/// One UAV of a recorded snapshot: what a row of states.csv holds.
struct StateRow {
  VehicleState uav;  ///< its state at t_k
  Command command;   ///< the command the step holds from t_k (compute_commands)
  double nu = 0.0;   ///< its damping at t_k [1/s^2]
};

/// Whether a run records the snapshot of `step`: every output.states_every-th and the last,
/// for a swarm of at most output.states_max_uav UAVs (states.csv, the Python package's states).
[[nodiscard]] bool records_snapshot(const Scenario& scenario, std::int64_t step);

/// The snapshot's UAVs in UAV order into rows (resized to the initial swarm), each with the
/// command the step applies from it; a UAV lost has a row of NaN. ws is scratch for
/// compute_commands.
void state_rows(const Scenario& scenario, const SwarmState& state, Workspace& ws,
                std::vector<StateRow>& rows);

/// FNV-1a 64-bit hash of the state's time, vehicle states and damping, byte by byte, in UAV
/// order (the same for any arrangement of the slots).
[[nodiscard]] std::uint64_t hash_state(const SwarmState& state);

}  // namespace wingflock
