#include "wingflock/simulation.hpp"

#include "wingflock/rng.hpp"

#include "parallel.hpp"
#include "simd.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <numeric>
#include <stdexcept>
#include <string>

namespace wingflock {

namespace {
template <class T>
std::size_t bytes(const std::vector<T>& v) {
  return v.capacity() * sizeof(T);
}
}  // namespace

MemoryUse memory_use(const SwarmState& state, const Workspace& ws) {
  MemoryUse m;
  m.state = sizeof(SwarmState) + bytes(state.uav) + bytes(state.nu) + bytes(state.id);
  m.workspace = sizeof(Workspace) + bytes(ws.q) + bytes(ws.p) + bytes(ws.heading) +
                bytes(ws.command) + bytes(ws.nu_next) + bytes(ws.nearest2) + bytes(ws.clamp_bits) +
                bytes(ws.next) + bytes(ws.grid.cell) + bytes(ws.grid.order) + bytes(ws.grid.sorted_cell) +
                bytes(ws.grid.cell_start) + bytes(ws.grid.sorted_q) + bytes(ws.sums) +
                bytes(ws.graph_bits.bits) + bytes(ws.grid.anchor);
  for (const auto& rows : ws.grid.rows) m.workspace += sizeof(rows) + bytes(rows);
  for (const auto& strays : ws.grid.strays) m.workspace += sizeof(strays) + bytes(strays);
  m.graph = bytes(ws.graph.offsets) + bytes(ws.graph.indices);
  return m;
}

namespace {

/// Below this many UAVs the pass over every pair beats the grid (bench/run_bench.cpp); it is
/// serial, and the per-UAV loops of a swarm this small run on one thread anyway.
constexpr std::size_t grid_min_uav = 128;
static_assert(grid_min_uav <= detail::parallel_min_items);

}  // namespace

NumericalError::NumericalError(std::int64_t step_, double t_, std::size_t uav_,
                               const std::string& quantity_, const std::string& problem)
    : std::runtime_error("numerical failure at step " + std::to_string(step_) + " (t = " +
                         std::to_string(t_) + " s): UAV " + std::to_string(uav_) + ": " +
                         problem),
      step(step_),
      t(t_),
      uav(uav_),
      quantity(quantity_) {}

SwarmState initial_state(const Scenario& scenario, std::uint64_t seed) {
  const InitialDraw& init = scenario.swarm.init;
  const auto n = static_cast<std::size_t>(scenario.swarm.n_uav);
  Rng rng(seed);
  SwarmState s;
  s.uav.resize(n);
  for (VehicleState& v : s.uav) {
    v.x = rng.uniform(init.box_min.x(), init.box_max.x());
    v.y = rng.uniform(init.box_min.y(), init.box_max.y());
    v.h = rng.uniform(init.box_min.z(), init.box_max.z());
    v.V = rng.uniform(init.speed_min, init.speed_max);
    v.psi = wrap_angle(rng.uniform(init.heading_min, init.heading_max));
    v.hdot = init.climb_rate;
  }
  s.nu.assign(n, scenario.control.lm_apf.nu_init);
  s.id.resize(n);
  std::iota(s.id.begin(), s.id.end(), 0);
  return s;
}

Workspace make_workspace(const Scenario& scenario) {
  const auto n = static_cast<std::size_t>(scenario.swarm.n_uav);
  Workspace ws;
  ws.q.resize(n);
  ws.p.resize(n);
  ws.heading.resize(n);
  ws.nu_next.resize(n);
  ws.next.resize(n);
  ws.graph.offsets.assign(n + 1, 0);
  return ws;
}

std::vector<std::int32_t> uav_slots(const SwarmState& state) {
  const std::size_t n = state.uav.size();
  if (!state.id.empty() && state.id.size() != n) {
    throw std::invalid_argument("SwarmState: " + std::to_string(state.id.size()) + " ids for " +
                                std::to_string(n) + " UAVs");
  }
  std::vector<std::int32_t> slots(n, -1);
  for (std::size_t k = 0; k < n; ++k) {
    const std::size_t i = state.uav_id(k);
    if (i >= n || slots[i] >= 0) {
      throw std::invalid_argument("SwarmState: the id of slot " + std::to_string(k) +
                                  " is not a UAV of 0 .. " + std::to_string(n - 1) +
                                  " held by no other slot");
    }
    slots[i] = static_cast<std::int32_t>(k);
  }
  return slots;
}

namespace {

/// The sensing of UAVs [begin, end) of `uav` into the same entries of ws: headings (a few at a
/// time in SIMD lanes), positions and velocities.
void sense_uavs(std::span<const VehicleState> uav, Workspace& ws, std::size_t begin, std::size_t end) {
  headings_of(uav.subspan(begin, end - begin), std::span(ws.heading).subspan(begin, end - begin));
  for (std::size_t k = begin; k < end; ++k) {
    ws.q[k] = uav[k].position();
    ws.p[k] = ws.heading[k].velocity(uav[k]);
  }
}

/// The skin of the grid's cells for this scenario [m]: simulation.grid_skin of r.
double grid_skin(const Scenario& scenario) {
  return scenario.simulation.grid_skin * scenario.control.r;
}

/// sort_by_cell; with `sense`, where it gathers the UAVs into their new slots, it also takes
/// their headings and velocities there, the sense pass's (ws.q it writes in any case). With a
/// skin, the UAVs keep their slots while every one is within it of its anchor (the grid's
/// cells then hold): with `sense` the pass that tests it senses them too. Returns whether ws
/// holds the sensing of the (sorted) state, with cells that hold for it.
bool sort_into_cells(const Scenario& scenario, SwarmState& state, Workspace& ws, bool sense) {
  const std::size_t n = state.uav.size();
  ws.grid.skin = grid_skin(scenario);
  if (n < cell_order_min_uav) return false;
  if (state.id.size() != n) {
    state.id.resize(n);
    std::iota(state.id.begin(), state.id.end(), 0);
  }
  ws.q.resize(n);
  if (anchored(ws.grid, n, scenario.control.r)) {
    if (sense) {
      ws.heading.resize(n);
      ws.p.resize(n);
    }
    const double skin = ws.grid.skin;
    const auto holds = detail::parallel_chunks<char>(n, [&](std::size_t begin, std::size_t end) {
      if (sense) {
        sense_uavs(state.uav, ws, begin, end);
      } else {
        for (std::size_t k = begin; k < end; ++k) ws.q[k] = state.uav[k].position();
      }
      bool all = true;
      for (std::size_t k = begin; k < end; ++k) all = all && within_skin(ws.q[k], ws.grid.anchor[k], skin);
      return static_cast<char>(all);
    });
    if (std::all_of(holds.begin(), holds.end(), [](char c) { return c != 0; })) return sense;
  } else {
    detail::parallel_for(n, [&](std::size_t k) { ws.q[k] = state.uav[k].position(); });
  }
  if (cell_order(ws.q, scenario.control.r, ws.grid)) {
    adopt_cell_order(ws.grid, ws.q);  // in order already: the anchors are where the UAVs are
    return false;
  }

  // Gather into the workspace's next-state arrays (scratch until the step fills them), then
  // swap. UAVs move a fraction of a cell per step, so after the first sort the gather reads
  // memory almost in sequence. The order array turns into the new ids in place; the ids'
  // array then becomes the grid's order, which adopt_cell_order makes the identity. The
  // positions are gathered too: the grid's cells, and ws.q, then hold for the new slots, and
  // the step's search takes the cells as they are. A chunk at a time, so that the headings
  // are taken in lanes while the chunk's states are in cache.
  std::vector<std::int32_t>& order = ws.grid.order;
  ws.next.resize(n);
  ws.nu_next.resize(n);
  if (sense) {
    ws.heading.resize(n);
    ws.p.resize(n);
  }
  constexpr std::size_t chunk = 512;
  detail::parallel_for((n + chunk - 1) / chunk, [&](std::size_t c) {
    const std::size_t begin = c * chunk, end = std::min(n, begin + chunk);
    for (std::size_t k = begin; k < end; ++k) {
      const auto from = static_cast<std::size_t>(order[k]);
      ws.next[k] = state.uav[from];
      ws.nu_next[k] = state.nu[from];
      ws.q[k] = ws.next[k].position();
      order[k] = state.id[from];
    }
    if (sense) sense_uavs(ws.next, ws, begin, end);
  }, detail::parallel_min_chunks);
  state.uav.swap(ws.next);
  state.nu.swap(ws.nu_next);
  state.id.swap(order);
  adopt_cell_order(ws.grid, ws.q);
  return sense;
}

}  // namespace

void sort_by_cell(const Scenario& scenario, SwarmState& state, Workspace& ws) {
  (void)sort_into_cells(scenario, state, ws, false);
}

void sort_by_id(SwarmState& state) {
  if (state.id.empty()) return;
  const std::vector<std::int32_t> slots = uav_slots(state);
  std::vector<VehicleState> uav(slots.size());
  std::vector<double> nu(slots.size());
  for (std::size_t i = 0; i < slots.size(); ++i) {
    uav[i] = state.uav[static_cast<std::size_t>(slots[i])];
    nu[i] = state.nu[static_cast<std::size_t>(slots[i])];
  }
  state.uav.swap(uav);
  state.nu.swap(nu);
  std::iota(state.id.begin(), state.id.end(), 0);
}

namespace {

/// Sense: the double-integrator view of the snapshot, the leader and the neighbour graph (for
/// small swarms, with every UAV's neighbour sums). Every per-UAV loop is parallel: each UAV
/// writes only its own entries and reads the snapshot, so the result is the same bit for bit
/// for any number of threads.
///
/// sensed: the sort's gather took the positions, headings and velocities of `state` into ws
/// (sort_into_cells), and its cells hold for them; only the leader and the graph are left.
void sense(const Scenario& scenario, const SwarmState& state, Workspace& ws, bool sensed = false) {
  const std::size_t n = state.uav.size();
  if (sensed) {
    ws.leader = sample_leader(scenario.leader, state.t);
    ws.nearest2.resize(n);
    find_neighbors_grid(ws.q, scenario.control.r, ws.graph, ws.grid, true, ws.nearest2);
    return;
  }
  ws.q.resize(n);
  ws.leader = sample_leader(scenario.leader, state.t);
  const Kinematics kin{ws.q, ws.p};
  if (n < grid_min_uav) {
    // A small swarm on one thread: one pass over the pairs finds the graph and every UAV's
    // neighbour sums, each pair once (the graph of brute force and the sums of the rows, bit
    // for bit).
    sense_uavs(state.uav, ws, 0, n);
    ws.nearest2.clear();  // the metrics walk the bits' few edges themselves
    ws.sums.resize(n);
    neighbours_and_sums(scenario.control, kin, ws.sums, ws.graph_bits);
    if (ws.graph_rows) {
      graph_from_bits(ws.graph_bits, ws.graph);
    } else {
      ws.graph.offsets.clear();
      ws.graph.indices.clear();
    }
    return;
  }
  // For the grid search: whether the grid's cells hold for the snapshot. With a skin, where
  // every UAV is within it of its anchor; without, where every position equals the one ws.q
  // held (as values, so -0 and +0 agree: they fall into the same cell, and the distance test
  // reads the positions written here), the cells having been built on ws.q, as sort_by_cell
  // leaves them.
  ws.grid.skin = grid_skin(scenario);
  const bool has_anchors = anchored(ws.grid, n, scenario.control.r);
  const auto unchanged = detail::parallel_chunks<char>(n, [&](std::size_t begin, std::size_t end) {
    bool same = true;
    for (std::size_t i = begin; i < end; ++i) {
      const VehicleState& v = state.uav[i];
      const Vec3& before = ws.q[i];
      same = same && (has_anchors ? within_skin(v.position(), ws.grid.anchor[i], ws.grid.skin)
                               : v.x == before.x() && v.y == before.y() && v.h == before.z());
    }
    sense_uavs(state.uav, ws, begin, end);
    return static_cast<char>(same);
  });
  const bool same_positions =
      std::all_of(unchanged.begin(), unchanged.end(), [](char c) { return c != 0; });
  // Both searches give the same graph bit for bit; the grid is linear in the swarm. Its
  // distance test also finds each UAV's nearest neighbour, for the metrics.
  ws.nearest2.resize(n);
  find_neighbors_grid(ws.q, scenario.control.r, ws.graph, ws.grid, same_positions, ws.nearest2);
}

/// UAVs a block of the step: decided, commanded and advanced together.
constexpr std::size_t block = 64;

/// Decide and command, a block of UAVs at a time, on the sensed snapshot: UAV i's flocking
/// terms plus the obstacle term (eq. 8 or eq. 18 + 21), its damping nu after Algorithm 1 to
/// ws.nu_next, and the autopilot commands for that acceleration (eq. 14-16, the speed command
/// clamped) to the block's commands and clamp bits. The block's accelerations are all taken before
/// its commands: a command read its acceleration's stores still in flight, which stalled the
/// loads (the paper run's steps took 14 % longer). Each UAV reads the snapshot and writes its
/// own entries only.
class Commander {
 public:
  Commander(const Scenario& scenario, const SwarmState& state, Workspace& ws)
      : scenario_(scenario), state_(state), ws_(ws), kin_{ws.q, ws.p},
        small_(state.uav.size() < grid_min_uav),
        avx2_(ws.commands_avx2 && detail::has_avx2_lanes()) {}

  /// UAVs [from, to), at most a block; UAV i's command and clamp bits to command[i - from]
  /// and clamp_bits[i - from]. By the build for AVX2 where the CPU has it (and the workspace
  /// does not ask for the other), else by the build for any x86-64: the same operations in
  /// the same order, so the same bits (the build contracts no multiply and add into an FMA).
  void operator()(std::size_t from, std::size_t to, Command* command, unsigned* clamp_bits) const {
#ifdef WINGFLOCK_AVX2_LANES
    if (avx2_) return command_avx2(from, to, command, clamp_bits);
#endif
    command_baseline(from, to, command, clamp_bits);
  }

 private:
  /// The block's commands, compiled twice below.
  [[gnu::always_inline]] void command_block(std::size_t from, std::size_t to, Command* command,
                                            unsigned* clamp_bits) const {
    const ControlParams& cp = scenario_.control;
    std::array<Vec3, block> u;
    for (std::size_t i = from; i < to; ++i) {
      const Vec3 flocking = small_ ? flocking_acceleration(cp, kin_, ws_.sums[i], ws_.leader, i)
                                   : flocking_acceleration(cp, kin_, ws_.graph, ws_.leader, i);
      ws_.nu_next[i] = state_.nu[i];
      u[i - from] = flocking + avoidance_acceleration(cp, scenario_.obstacles, ws_.q[i], ws_.nu_next[i]);
    }
    for (std::size_t i = from; i < to; ++i) {
      unsigned& bits = clamp_bits[i - from];
      bits = 0;
      command[i - from] = command_from_acceleration(scenario_.vehicle, state_.uav[i], ws_.heading[i],
                                                    u[i - from], bits);
    }
  }
  /// The two builds. Each inlines everything it calls (`flatten`): the flocking sums and
  /// laws, the obstacle field and the autopilot, which GCC otherwise inlines into no AVX2
  /// function, since they are built for any x86-64. Neither is inlined into the step's pass
  /// over blocks: there the commands left the flocking law and the obstacle field out of line,
  /// and the step took 3 % longer.
  [[gnu::noinline, gnu::flatten]] void command_baseline(std::size_t from, std::size_t to,
                                                        Command* command, unsigned* clamp_bits) const {
    command_block(from, to, command, clamp_bits);
  }
#ifdef WINGFLOCK_AVX2_LANES
  /// The same in AVX2's encoding (three-operand forms, no register copies): about 1 % off a
  /// large swarm's step, `flatten` another 1 % (docs/performance.md).
  [[gnu::noinline, gnu::flatten, gnu::target("avx2")]] void command_avx2(
      std::size_t from, std::size_t to, Command* command, unsigned* clamp_bits) const {
    command_block(from, to, command, clamp_bits);
  }
#endif

  const Scenario& scenario_;
  const SwarmState& state_;
  Workspace& ws_;
  Kinematics kin_;
  bool small_;  ///< the sums of the pass over pairs, not the rows of the grid's graph
  bool avx2_;   ///< command_avx2, not command_baseline
};

}  // namespace

void compute_commands(const Scenario& scenario, const SwarmState& state, Workspace& ws) {
  sense(scenario, state, ws);
  const std::size_t n = state.uav.size();
  ws.command.resize(n);
  ws.clamp_bits.resize(n);
  const Commander command(scenario, state, ws);
  detail::parallel_for((n + block - 1) / block, [&](std::size_t b) {
    command(b * block, std::min(n, (b + 1) * block), ws.command.data() + b * block,
            ws.clamp_bits.data() + b * block);
  }, detail::parallel_min_items / block);
}

namespace {

/// Names the first non-finite field of a state, or returns nullptr.
const char* non_finite_field(const VehicleState& v) {
  if (!std::isfinite(v.x)) return "x";
  if (!std::isfinite(v.y)) return "y";
  if (!std::isfinite(v.h)) return "h";
  if (!std::isfinite(v.V)) return "V";
  if (!std::isfinite(v.psi)) return "psi";
  if (!std::isfinite(v.hdot)) return "hdot";
  return nullptr;
}

/// Throws the NumericalError of the state v (with damping nu) that slot k failed to reach.
[[noreturn]] void throw_failure(const SwarmState& state, const VehicleState& v, double nu,
                                std::size_t k, double reach) {
  const std::size_t uav = state.uav_id(k);
  if (const char* field = non_finite_field(v)) {
    throw NumericalError(state.step, state.t, uav, field, std::string(field) + " is not finite");
  }
  if (!std::isfinite(nu)) throw NumericalError(state.step, state.t, uav, "nu", "nu is not finite");
  for (const auto& [name, value] : {std::pair{"x", v.x}, {"y", v.y}, {"h", v.h}}) {
    if (std::abs(value) > reach) {
      throw NumericalError(state.step, state.t, uav, name,
                           std::string(name) + " = " + std::to_string(value) +
                               " m is beyond simulation.max_distance = " + std::to_string(reach) +
                               " m");
    }
  }
  throw std::logic_error("throw_failure: the state is healthy");
}

/// step; sensed: as sense() takes it.
void step_sensed(const Scenario& scenario, SwarmState& state, Workspace& ws, bool sensed) {
  const std::size_t n = state.uav.size();
  const double dt = scenario.simulation.dt;
  sense(scenario, state, ws, sensed);

  // Decide, command, advance and check in one pass over blocks of UAVs, so that a block's
  // commands are still in cache when it advances. Advance: every UAV under its held command
  // (zero-order hold), into separate storage; RK4 takes the block several UAVs at a time in
  // the lanes of SIMD registers (the same bits as one at a time, on any CPU). Check: the only
  // throw of the step is a numerical-health failure (non-finite, or beyond the envelope, where
  // a run means nothing), reported for the first failing slot whatever the thread count;
  // clamps are counted. Both folds are exact, so the chunks' size changes no bit.
  const Commander command(scenario, state, ws);
  if (ws.keep_commands) {
    ws.command.resize(n);
    ws.clamp_bits.resize(n);
  }
  const double reach = scenario.simulation.max_distance;
  const auto healthy = [&](std::size_t i) {
    const VehicleState& v = ws.next[i];
    return !non_finite_field(v) && std::isfinite(ws.nu_next[i]) && std::abs(v.x) <= reach &&
           std::abs(v.y) <= reach && std::abs(v.h) <= reach;
  };
  constexpr std::size_t none = std::numeric_limits<std::size_t>::max();
  struct ChunkCheck {
    std::size_t first_failure = none;
    ClampCounts clamps;
  };
  constexpr std::size_t chunk = 8 * block;
  const auto checks = detail::parallel_chunks<ChunkCheck, chunk>(n, [&](std::size_t begin, std::size_t end) {
    ChunkCheck c;
    // A block's commands and clamp bits, where the workspace keeps none.
    std::array<Command, block> block_commands;
    std::array<unsigned, block> block_clamps;
    for (std::size_t from = begin; from < end; from += block) {
      const std::size_t to = std::min(end, from + block), count = to - from;
      const std::span<Command> commands =
          ws.keep_commands ? std::span(ws.command).subspan(from, count) : std::span(block_commands).first(count);
      const std::span<unsigned> clamp_bits =
          ws.keep_commands ? std::span(ws.clamp_bits).subspan(from, count) : std::span(block_clamps).first(count);
      command(from, to, commands.data(), clamp_bits.data());
      if (scenario.simulation.integrator == Integrator::rk4) {
        advance_rk4(scenario.vehicle, std::span(state.uav).subspan(from, count),
                    std::span(ws.heading).subspan(from, count), commands, dt,
                    std::span(ws.next).subspan(from, count), clamp_bits);
      } else {
        for (std::size_t i = from; i < to; ++i) {
          ws.next[i] = advance(scenario.vehicle, Integrator::euler, state.uav[i], ws.heading[i],
                               commands[i - from], dt, clamp_bits[i - from]);
        }
      }
      for (std::size_t i = from; i < to; ++i) {
        if (c.first_failure == none && !healthy(i)) c.first_failure = i;
        c.clamps.add(clamp_bits[i - from]);
      }
    }
    return c;
  });
  ws.clamps = {};
  for (const ChunkCheck& c : checks) {
    if (c.first_failure != none) {
      throw_failure(state, ws.next[c.first_failure], ws.nu_next[c.first_failure], c.first_failure, reach);
    }
    ws.clamps += c.clamps;
  }

  // Commit. Time is k dt, not a running sum, so it never drifts.
  state.uav.swap(ws.next);
  state.nu.swap(ws.nu_next);
  ++state.step;
  state.t = static_cast<double>(state.step) * dt;
}

}  // namespace

void step(const Scenario& scenario, SwarmState& state, Workspace& ws) {
  step_sensed(scenario, state, ws, false);
}

void sort_and_step(const Scenario& scenario, SwarmState& state, Workspace& ws) {
  step_sensed(scenario, state, ws, sort_into_cells(scenario, state, ws, true));
}

}  // namespace wingflock
