#pragma once
/// The step: sense -> decide -> command -> advance -> check, on a synchronous snapshot.

#include "wingflock/flocking.hpp"
#include "wingflock/neighbors.hpp"
#include "wingflock/scenario.hpp"

#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

namespace wingflock {

/// Everything that evolves, and nothing else. The UAVs sit in slots: slot k holds UAV id[k]
/// (its index in the initial draw). initial_state puts UAV k in slot k; sort_by_cell moves
/// large swarms into the order of space, and sort_by_id puts them back.
struct SwarmState {
  std::int64_t step = 0;            ///< index k of the current snapshot
  double t = 0.0;                   ///< time t_k = k dt [s]
  std::vector<VehicleState> uav;    ///< (n_uav) vehicle states at t_k, by slot
  std::vector<double> nu;           ///< (n_uav) Levenberg-Marquardt damping nu [1/s^2] (SPEC 4), by slot
  std::vector<std::int32_t> id;     ///< (n_uav) the UAV in each slot; empty: slot k holds UAV k

  /// The UAV held in slot k.
  [[nodiscard]] std::size_t uav_id(std::size_t k) const {
    return id.empty() ? k : static_cast<std::size_t>(id[k]);
  }
};


/// Scratch storage of one step, reused from step to step. After compute_commands it holds
/// the snapshot's sensing and decisions; after step, also the new states' clamp record.
struct Workspace {
  std::vector<Vec3> q;              ///< (n_uav) positions [x, y, h] [m] at t_k; ws.grid's cells hold for them
  std::vector<Vec3> p;              ///< (n_uav) velocities [m/s] at t_k
  std::vector<Heading> heading;     ///< (n_uav) cos psi, sin psi at t_k (for p, the commands and the first rate)
  NeighborGraph graph;              ///< neighbour graph of t_k (eq. 6)
  NeighborGrid grid;                ///< scratch of the grid neighbour search
  std::vector<NeighbourSums> sums;  ///< (n_uav, small swarms only) neighbour sums of each UAV
  /// Small swarms: the graph of t_k as the pass over the pairs left it, a bit matrix; empty
  /// for swarms searched by the grid.
  BitGraph graph_bits;
  /// Small swarms: whether compute_commands also writes the graph's rows into `graph`; when
  /// false, `graph` is left empty and the graph is in `graph_bits` only. The step itself needs
  /// no rows, nor do the metrics: simulate() clears it unless a snapshot sink looks on.
  bool graph_rows = true;
  LeaderSample leader;              ///< leader at t_k
  /// (n_uav) autopilot commands held over [t_k, t_k+1] (compute_commands; the step, where it
  /// keeps them)
  std::vector<Command> command;
  std::vector<double> nu_next;      ///< (n_uav) damping after Algorithm 1 [1/s^2]
  /// (n_uav; empty for small swarms, whose bit matrix the metrics walk) squared distance from
  /// each UAV to its nearest neighbour at t_k [m^2] (infinity: none), as the grid's search
  /// found it (find_neighbors_grid), for measure_step
  std::vector<double> nearest2;
  std::vector<unsigned> clamp_bits; ///< (n_uav) ClampBit set of the step (as `command`)
  /// Whether the step keeps every UAV's commands and clamp bits in `command` and `clamp_bits`
  /// (a snapshot sink reads them). When false the step holds them a block of UAVs at a time,
  /// and leaves both arrays as they were: 28 B a UAV that are neither held nor written back to
  /// memory every step. The states, the damping and `clamps` are the same bit for bit either
  /// way. simulate() clears it unless a snapshot sink looks on.
  bool keep_commands = true;
  /// Whether the commands run their build for AVX2 where the CPU has AVX2 (false: the build
  /// for any x86-64, as on a CPU without it). Both give the same bits; tests compare them.
  bool commands_avx2 = true;
  std::vector<VehicleState> next;   ///< (n_uav) states at t_k+1 before commit; after step, the states of t_k they replaced
  ClampCounts clamps;               ///< clamps of the last step, summed over UAVs
};

/// Bytes held by a state and its workspace (allocated capacity, not just size).
struct MemoryUse {
  std::size_t state = 0;      ///< SwarmState: vehicle states and damping
  std::size_t workspace = 0;  ///< Workspace without the neighbour graph
  std::size_t graph = 0;      ///< the neighbour graph (CSR: grows with the neighbours per UAV)
  [[nodiscard]] std::size_t total() const { return state + workspace + graph; }
};
[[nodiscard]] MemoryUse memory_use(const SwarmState& state, const Workspace& ws);

/// The run cannot go on: a state became non-finite or left the envelope.
class NumericalError : public std::runtime_error {
 public:
  NumericalError(std::int64_t step, double t, std::size_t uav, const std::string& quantity,
                 const std::string& problem);
  std::int64_t step;     ///< step index k of the failing advance
  double t;              ///< time t_k [s]
  std::size_t uav;       ///< UAV index
  std::string quantity;  ///< name of the failing field: x, y, h, V, psi, hdot or nu
};

/// The swarm at t = 0, drawn from `seed` (SPEC 5). Per UAV, in index order, the draws are
/// x, y, h, V, psi; hdot_i(0) and nu_i(0) are set from the scenario.
[[nodiscard]] SwarmState initial_state(const Scenario& scenario, std::uint64_t seed);

/// Sizes a workspace for the scenario's swarm (`command` and `clamp_bits` are sized by the
/// calls that fill them).
[[nodiscard]] Workspace make_workspace(const Scenario& scenario);

/// The slot of each UAV: slots[i] holds UAV i (the inverse of SwarmState::id). Throws
/// std::invalid_argument if id is not a permutation of 0 .. n_uav - 1.
[[nodiscard]] std::vector<std::int32_t> uav_slots(const SwarmState& state);

/// From this many UAVs on, sort_by_cell reorders the slots: below it the swarm's arrays fit in
/// the caches and order does not matter for speed.
constexpr std::size_t cell_order_min_uav = 256;

/// Moves the UAVs of a swarm of at least cell_order_min_uav into the order of the neighbour
/// grid's cells (cell_order), so that UAVs near in space are near in memory and every stage of
/// the step reads its neighbours from cache. No UAV's state changes, only its slot; smaller
/// swarms are left as they are. simulate() calls it before every step. It leaves the sorted
/// positions in ws.q and their cells in ws.grid, which the step's search then takes instead of
/// building them again (compute_commands checks that the positions are still the same). With
/// a grid skin (simulation.grid_skin > 0) it sorts only where some UAV has moved more than
/// half the skin from where the last sort saw it (cells_hold); until then the UAVs keep their
/// slots and the grid its cells.
/// Throws std::invalid_argument for a position that is not finite (which step never commits).
void sort_by_cell(const Scenario& scenario, SwarmState& state, Workspace& ws);

/// Puts UAV k back into slot k, for every k (id becomes 0, 1, 2, ...).
void sort_by_id(SwarmState& state);

/// Sense, decide and command on the snapshot `state`: fills ws.q, ws.p, ws.graph (and, for
/// small swarms, ws.graph_bits; see Workspace::graph_rows), ws.leader, ws.command,
/// ws.nu_next and the speed-command clamp bits. Reads `state` only. When the cells ws.grid
/// holds still hold for the snapshot (sort_by_cell's: with a grid skin, every UAV within half
/// of it of where they were built; without, every position equal to the one ws.q held), the
/// grid search takes them.
void compute_commands(const Scenario& scenario, const SwarmState& state, Workspace& ws);

/// One step from t_k to t_k+1: compute_commands' work, then advance every UAV under its held
/// command (a block of UAVs decided, commanded and advanced in one pass), check that the new
/// states are finite and within simulation.max_distance of the origin (throws
/// NumericalError), and commit them with the new damping. Every stage works slot by
/// slot and keeps the slots; the order of the slots changes only the round-off of sums over
/// UAVs (neighbour sums follow slot order), so a run is reproducible bit for bit. A given
/// state with a position that is not finite throws std::invalid_argument from the grid's
/// search (swarms of 128 UAVs or more; smaller ones reach the NumericalError).
void step(const Scenario& scenario, SwarmState& state, Workspace& ws);

/// sort_by_cell, then step, the way a run takes them: the same bits as the two calls. Where the
/// sort gathers the UAVs into new slots, it takes their headings and velocities there too,
/// while their states are in cache, and the step uses them, and the sort's positions and
/// cells, without sensing the swarm again (after sort_by_cell alone, step must: the state may
/// have changed in between).
void sort_and_step(const Scenario& scenario, SwarmState& state, Workspace& ws);

}  // namespace wingflock
