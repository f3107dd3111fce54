#include "wingflock/simulation.hpp"

#include "wingflock/rng.hpp"

#include "environment.hpp"
#include "failing.hpp"
#include "perceive.hpp"

#include "parallel.hpp"
#include "simd.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <bit>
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
  m.state = sizeof(SwarmState) + bytes(state.uav) + bytes(state.nu) + bytes(state.id) +
            bytes(state.anchor) + bytes(state.comms.gps_bias) + bytes(state.wind.filter) +
            bytes(state.failures.at) + bytes(state.failures.mode) + bytes(state.failures.held);
  for (const Broadcast& b : state.comms.sent) {
    m.state += bytes(b.q) + bytes(b.p) + bytes(b.from.offsets) + bytes(b.from.indices) + bytes(b.arrives);
  }
  m.workspace = sizeof(Workspace) + bytes(ws.q) + bytes(ws.p) + bytes(ws.heading) +
                bytes(ws.command) + bytes(ws.nu_next) + bytes(ws.nearest2) + bytes(ws.clamp_bits) +
                bytes(ws.next) + bytes(ws.grid.cell) + bytes(ws.grid.order) + bytes(ws.grid.sorted_cell) +
                bytes(ws.grid.cell_start) + bytes(ws.grid.sorted_q) + bytes(ws.sums) +
                bytes(ws.graph_bits.bits) + bytes(ws.grid.anchor);  // the grid's own anchors: below cell order
  m.workspace += bytes(ws.heard_q) + bytes(ws.heard_p) + bytes(ws.heard.offsets) + bytes(ws.heard.indices) +
                 bytes(ws.heard_from) + bytes(ws.slot_of) + bytes(ws.mark) + bytes(ws.gps_bias_next) +
                 bytes(ws.outgoing.q) + bytes(ws.outgoing.p) + bytes(ws.outgoing.from.offsets) +
                 bytes(ws.outgoing.from.indices) + bytes(ws.outgoing.arrives) + bytes(ws.wind) + bytes(ws.freezing);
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

NumericalError::NumericalError(std::int64_t step_, double t_, std::size_t uav_, const std::string& law_,
                               const std::string& quantity_, const std::string& problem)
    : std::runtime_error(fmt::format("numerical failure at step {} (t = {:g} s): UAV {} under {}: {}",
                                     step_, t_, uav_, law_, problem)),
      step(step_),
      t(t_),
      uav(uav_),
      law(law_),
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
  s.nu.assign(n, scenario.control.law<LmApfParams>().nu_init);
  s.id.resize(n);
  std::iota(s.id.begin(), s.id.end(), 0);
  s.seed = seed;
  s.comms.gps_bias = detail::initial_gps_bias(scenario, seed, n);
  s.wind.filter = detail::initial_turbulence(scenario, seed, n);
  s.failures = detail::initial_failures(scenario, seed, n);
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
  const std::size_t n = state.uav.size(), ids = state.initial_size();
  if (state.id.empty() ? n != ids : state.id.size() != n || n > ids) {
    throw std::invalid_argument("SwarmState: " + std::to_string(state.id.size()) + " ids for " +
                                std::to_string(n) + " UAVs of " + std::to_string(ids));
  }
  std::vector<std::int32_t> slots(ids, -1);
  for (std::size_t k = 0; k < n; ++k) {
    const std::size_t i = state.uav_id(k);
    if (i >= ids || slots[i] >= 0) {
      throw std::invalid_argument("SwarmState: the id of slot " + std::to_string(k) +
                                  " is not a UAV of 0 .. " + std::to_string(ids - 1) +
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

/// A key of the anchors' bits (FNV-1a over their words, by fixed chunks, then over the
/// chunks'), never 0: a workspace's cells serve a state whose anchors have the key they were
/// built for.
std::uint64_t anchor_key(std::span<const Eigen::Vector3f> anchor) {
  constexpr std::uint64_t prime = 0x100000001b3ull, basis = 0xcbf29ce484222325ull;
  const auto parts = detail::parallel_chunks<std::uint64_t>(anchor.size(), [&](std::size_t b, std::size_t e) {
    std::uint64_t h = basis;
    for (std::size_t k = b; k < e; ++k) {
      for (const float x : {anchor[k].x(), anchor[k].y(), anchor[k].z()}) {
        h = (h ^ std::bit_cast<std::uint32_t>(x)) * prime;
      }
    }
    return h;
  });
  std::uint64_t h = basis;
  for (const std::uint64_t part : parts) h = (h ^ part) * prime;
  return h | 1;
}

/// Senses the snapshot `state` as it lies, for any size of swarm: the double-integrator view
/// (positions, headings, velocities), the leader and the neighbour graph: below 128 UAVs by
/// one pass over the pairs, which also sums each UAV's neighbour terms (the graph of brute
/// force and the sums of its rows, bit for bit), above by the grid, with cells of its own.
/// Each UAV writes only its own entries, so any number of threads gives the same bits.
void sense_in_place(const Scenario& scenario, const SwarmState& state, Workspace& ws) {
  const std::size_t n = state.uav.size();
  ws.q.resize(n);
  ws.p.resize(n);
  ws.heading.resize(n);
  ws.leader = sample_leader(scenario.leader, state.t);
  detail::parallel_for((n + detail::reduction_chunk - 1) / detail::reduction_chunk, [&](std::size_t c) {
    sense_uavs(state.uav, ws, c * detail::reduction_chunk, std::min(n, (c + 1) * detail::reduction_chunk));
  }, detail::parallel_min_chunks);
  if (detail::blows(scenario)) detail::sense_wind(scenario, state, ws);  // before the pairs' sums read p
  const FlockingLaw& law = *scenario.control.flocking;
  // Under comms the law reads what each UAV heard, row by row (perceive), not the pairs' sums.
  if (n < grid_min_uav && law.pairs && !detail::perceives(scenario)) {
    ws.sums.resize(n);
    ws.nearest2.resize(ws.nearest_in_pass ? n : 0);
    law.pairs(scenario.control, Kinematics{ws.q, ws.p}, ws.sums, ws.graph_bits, ws.nearest2);
    ws.graph.offsets.clear();
    ws.graph.indices.clear();
    return;
  }
  ws.sums.clear();  // the law reads the rows
  ws.graph_bits = {};
  ws.grid.skin = grid_skin(scenario);
  ws.cells_key = 0;  // the cells are the search's own, not those of the state's anchors
  ws.nearest2.resize(n);
  find_neighbors_grid(ws.q, scenario.control.r, ws.graph, ws.grid, ws.nearest2);
}

/// Gathers the UAVs into the order cell_order left in ws.grid.order and senses them there.
/// The states go through the workspace's next-state arrays (scratch until the step fills
/// them), then are swapped in. UAVs move a fraction of a cell per step, so after the first
/// sort the gather reads memory almost in sequence. The order array turns into the new ids in
/// place; the ids' array then becomes the grid's order, which adopt_cell_order makes the
/// identity. A chunk at a time, so that the headings are taken in lanes while the chunk's
/// states are in cache.
void gather_into_cell_order(SwarmState& state, Workspace& ws) {
  const std::size_t n = state.uav.size();
  std::vector<std::int32_t>& order = ws.grid.order;
  ws.next.resize(n);
  ws.nu_next.resize(n);
  constexpr std::size_t chunk = 512;
  detail::parallel_for((n + chunk - 1) / chunk, [&](std::size_t c) {
    const std::size_t begin = c * chunk, end = std::min(n, begin + chunk);
    for (std::size_t k = begin; k < end; ++k) {
      const auto from = static_cast<std::size_t>(order[k]);
      ws.next[k] = state.uav[from];
      ws.nu_next[k] = state.nu[from];
      order[k] = state.id[from];
    }
    sense_uavs(ws.next, ws, begin, end);
  }, detail::parallel_min_chunks);
  state.uav.swap(ws.next);
  state.nu.swap(ws.nu_next);
  state.id.swap(order);
}

/// Senses a swarm of cell_order_min_uav UAVs or more as sense_in_place does, but in the order
/// of the grid's cells, so that UAVs near in space are near in memory and every stage reads
/// its neighbours from cache. The slots change only where some UAV has moved more than half
/// the grid's skin from its anchor (its position at the last sort, kept in the state), or
/// where the state has no anchors: then the swarm is sorted into cells built on its
/// positions, which become the anchors. Until then the slots stay, and the cells of the last
/// sort serve the search where the workspace still holds them (else the search builds its
/// own). Whether the slots change is thus decided by the state alone.
void sort_and_sense(const Scenario& scenario, SwarmState& state, Workspace& ws) {
  const std::size_t n = state.uav.size();
  const double r = scenario.control.r;
  const double skin = grid_skin(scenario);
  if (state.id.size() != n) {
    state.id.resize(n);
    std::iota(state.id.begin(), state.id.end(), 0);
  }
  ws.q.resize(n);
  ws.p.resize(n);
  ws.heading.resize(n);
  ws.graph_bits = {};
  ws.sums.clear();  // the law reads the rows
  ws.grid.skin = skin;
  ws.nearest2.resize(n);
  ws.leader = sample_leader(scenario.leader, state.t);
  const bool anchored = skin > 0.0 && state.anchor.size() == n;
  const auto held = detail::parallel_chunks<char>(n, [&](std::size_t begin, std::size_t end) {
    sense_uavs(state.uav, ws, begin, end);
    return static_cast<char>(anchored && all_within_skin(std::span(ws.q).subspan(begin, end - begin),
                                                         std::span(state.anchor).subspan(begin, end - begin),
                                                         skin));
  });
  if (anchored && std::all_of(held.begin(), held.end(), [](char c) { return c != 0; })) {
    const CellGeometry& built = ws.grid.geometry;
    const bool cells_of_the_anchors = ws.cells_key == state.anchor_key && built.valid &&
                                      built.n == n && built.r == r && built.skin == skin;
    if (detail::blows(scenario)) detail::sense_wind(scenario, state, ws);
    if (cells_of_the_anchors) {
      find_neighbors_in_cells(ws.q, r, ws.graph, ws.grid, ws.nearest2);
    } else {
      ws.cells_key = 0;
      find_neighbors_grid(ws.q, r, ws.graph, ws.grid, ws.nearest2);
    }
    return;
  }
  if (!cell_order(ws.q, r, ws.grid)) gather_into_cell_order(state, ws);
  if (detail::blows(scenario)) detail::sense_wind(scenario, state, ws);  // in the new slots
  adopt_cell_order(ws.grid, ws.q);  // the cells hold for the positions in their slots
  // The grid's anchors become the state's. The grid keeps the state's old buffer, empty, for
  // its next build: the two alternate at each sort, and no sort allocates.
  state.anchor.swap(ws.grid.anchor);
  ws.grid.anchor.clear();
  ws.grid.geometry.anchored = false;
  state.anchor_key = state.anchor.empty() ? 0 : anchor_key(state.anchor);
  ws.cells_key = state.anchor_key;
  find_neighbors_in_cells(ws.q, r, ws.graph, ws.grid, ws.nearest2);
}

/// Sense: sort_and_sense for a swarm large enough to be kept in cell order, else
/// sense_in_place.
void sense(const Scenario& scenario, SwarmState& state, Workspace& ws) {
  if (state.uav.size() >= cell_order_min_uav) {
    sort_and_sense(scenario, state, ws);
  } else {
    sense_in_place(scenario, state, ws);
  }
}

/// UAVs a block of the step: decided, commanded and advanced together.
constexpr std::size_t block = 64;

/// Decide and command, a block of UAVs at a time, on the sensed snapshot: UAV i's flocking
/// terms plus the obstacle term (eq. 8 or eq. 18 + 21), its damping nu after Algorithm 1 to
/// ws.nu_next, and the autopilot commands for that acceleration (eq. 14-16, the speed command
/// clamped) to the block's commands and clamp bits. The block's accelerations are all taken
/// before its commands: a command that read its acceleration's stores still in flight stalled
/// the loads. Each UAV reads the snapshot and writes its own entries only.
class Commander {
 public:
  Commander(const Scenario& scenario, const SwarmState& state, Workspace& ws)
      : scenario_(scenario), state_(state), ws_(ws),
        law_(*scenario.control.flocking),
        inputs_(detail::perceives(scenario) ? FlockingInputs{scenario.control, Kinematics{ws.heard_q, ws.heard_p}, ws.heard,
                                                ws.sums, ws.leader, {}}
                               : FlockingInputs{scenario.control, Kinematics{ws.q, ws.p}, ws.graph, ws.sums,
                                                ws.leader, {}}) {
    if (state.failures.at.empty()) {
      ws.freezing.clear();
    } else {
      ws.freezing.assign(state.uav.size(), Command{std::numeric_limits<double>::quiet_NaN(), 0.0, 0.0});
    }
    if (const SwarmLaw* external = scenario.control.external.get()) {
      // A law given in code answers once for the swarm, before the blocks, on this thread.
      ws.given.assign(state.uav.size(), Vec3::Zero());  // what it leaves unwritten is zero
      external->accelerate(SwarmInputs{state.t, state.step, state.id, inputs_.kin, ws.graph,
                                       ws.leader, scenario.obstacles},
                           ws.given);
      inputs_.given = ws.given;
    }
  }

  /// UAVs [from, to), at most a block; UAV i's command and clamp bits to command[i - from]
  /// and clamp_bits[i - from]. The flocking law takes the block in one call; the rest it
  /// calls is inlined (`flatten`: the obstacle field and the autopilot), but it is not
  /// inlined into the step's pass over blocks, where the commands left the law out of line.
  [[gnu::noinline, gnu::flatten]] void operator()(std::size_t from, std::size_t to, Command* command,
                                                  unsigned* clamp_bits) const {
    std::array<Vec3, block> u;
    law_.accelerate(inputs_, from, to, u.data());
    for (std::size_t i = from; i < to; ++i) ws_.nu_next[i] = state_.nu[i];
    if (!scenario_.obstacles.empty()) {
      const std::size_t count = to - from;
      scenario_.control.avoidance->accelerate(scenario_.control, scenario_.obstacles,
                                              inputs_.kin.q.subspan(from, count),
                                              std::span<const Vec3>(ws_.p).subspan(from, count),
                                              std::span<double>(ws_.nu_next).subspan(from, count), u.data());
    }
    for (std::size_t i = from; i < to; ++i) {
      unsigned& bits = clamp_bits[i - from];
      bits = 0;
      command[i - from] = command_from_acceleration(scenario_.vehicle, state_.uav[i], ws_.heading[i],
                                                    u[i - from], bits);
    }
    if (!state_.failures.at.empty()) hold_frozen(from, to, command);
  }

 private:
  const Scenario& scenario_;
  const SwarmState& state_;
  Workspace& ws_;
  /// A frozen autopilot holds the command of the step it failed at: taken then (into
  /// ws.freezing, which the commit keeps), held after.
  void hold_frozen(std::size_t from, std::size_t to, Command* command) const {
    for (std::size_t i = from; i < to; ++i) {
      const std::size_t id = state_.uav_id(i);
      if (!detail::failed(state_, id, FailureMode::frozen)) continue;
      const Command& held = state_.failures.held[id];
      if (std::isnan(held.V_c)) {
        ws_.freezing[i] = command[i - from];
      } else {
        command[i - from] = held;
      }
    }
  }

  const FlockingLaw& law_;
  FlockingInputs inputs_;
};

}  // namespace

void sort_by_cell(const Scenario& scenario, SwarmState& state, Workspace& ws) {
  if (state.uav.size() >= cell_order_min_uav) sort_and_sense(scenario, state, ws);
}

void sort_by_id(SwarmState& state) {
  if (state.id.empty()) return;
  const std::vector<std::int32_t> slots = uav_slots(state);
  std::vector<VehicleState> uav;
  std::vector<double> nu;
  std::vector<std::int32_t> id;
  uav.reserve(state.uav.size());
  nu.reserve(state.uav.size());
  id.reserve(state.uav.size());
  for (std::size_t i = 0; i < slots.size(); ++i) {
    if (slots[i] < 0) continue;  // lost
    uav.push_back(state.uav[static_cast<std::size_t>(slots[i])]);
    nu.push_back(state.nu[static_cast<std::size_t>(slots[i])]);
    id.push_back(static_cast<std::int32_t>(i));
  }
  state.uav.swap(uav);
  state.nu.swap(nu);
  state.id.swap(id);
  state.anchor.clear();  // the next step sorts again
  state.anchor_key = 0;
}

void sense_snapshot(const Scenario& scenario, const SwarmState& state, Workspace& ws) {
  sense_in_place(scenario, state, ws);
}

void compute_commands(const Scenario& scenario, const SwarmState& state, Workspace& ws) {
  sense_in_place(scenario, state, ws);
  if (detail::perceives(scenario)) detail::perceive(scenario, state, ws);
  const std::size_t n = state.uav.size();
  ws.nu_next.resize(n);
  ws.command.resize(n);
  ws.clamp_bits.resize(n);
  const Commander command(scenario, state, ws);
  // Threads only for more than parallel_min_items UAVs (in whole blocks), as the step's loops.
  detail::parallel_for((n + block - 1) / block, [&](std::size_t b) {
    command(b * block, std::min(n, (b + 1) * block), ws.command.data() + b * block,
            ws.clamp_bits.data() + b * block);
  }, (detail::parallel_min_items + block) / block);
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

/// Throws the NumericalError of the state v (with damping nu) that slot k failed to reach,
/// naming the laws it flew under.
[[noreturn]] void throw_failure(const Scenario& scenario, const SwarmState& state, const VehicleState& v,
                                double nu, std::size_t k) {
  const std::size_t uav = state.uav_id(k);
  const std::string law = variant_name(scenario.control);
  const double reach = scenario.simulation.max_distance;
  if (const char* field = non_finite_field(v)) {
    throw NumericalError(state.step, state.t, uav, law, field, std::string(field) + " is not finite");
  }
  if (!std::isfinite(nu)) throw NumericalError(state.step, state.t, uav, law, "nu", "nu is not finite");
  for (const auto& [name, value] : {std::pair{"x", v.x}, {"y", v.y}, {"h", v.h}}) {
    if (std::abs(value) > reach) {
      throw NumericalError(state.step, state.t, uav, law, name,
                           fmt::format("{} = {:g} m is beyond simulation.max_distance = {:g} m", name, value, reach));
    }
  }
  throw std::logic_error("throw_failure: the state is healthy");
}

/// Decide, command, advance and check in one pass over blocks of UAVs, so that a block's
/// commands are still in cache when it advances. Advance: every UAV under its held command
/// (zero-order hold), into ws.next; RK4 takes the block several UAVs at a time in the lanes
/// of SIMD registers (the same bits as one at a time, on any CPU). Check: the only throw of
/// the step is a numerical-health failure (non-finite, or beyond the envelope, where a run
/// means nothing), reported for the first failing slot whatever the thread count; clamps are
/// counted into ws.clamps. Both folds are exact, so the chunks' size changes no bit.
void command_and_advance(const Scenario& scenario, const SwarmState& state, Workspace& ws) {
  const std::size_t n = state.uav.size();
  const double dt = scenario.simulation.dt;
  const double reach = scenario.simulation.max_distance;
  ws.next.resize(n);
  ws.nu_next.resize(n);
  const Commander command(scenario, state, ws);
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
    std::array<Command, block> commands;
    std::array<unsigned, block> clamp_bits;
    for (std::size_t from = begin; from < end; from += block) {
      const std::size_t to = std::min(end, from + block), count = to - from;
      command(from, to, commands.data(), clamp_bits.data());
      const auto held = std::span(commands).first(count);
      const auto bits = std::span(clamp_bits).first(count);
      if (scenario.simulation.integrator == Integrator::rk4) {
        advance_rk4(scenario.vehicle, std::span(state.uav).subspan(from, count),
                    std::span(ws.heading).subspan(from, count), held, dt,
                    std::span(ws.next).subspan(from, count), bits);
      } else {
        for (std::size_t i = from; i < to; ++i) {
          ws.next[i] = advance(scenario.vehicle, Integrator::euler, state.uav[i], ws.heading[i],
                               held[i - from], dt, bits[i - from]);
        }
      }
      if (!ws.wind.empty()) {
        // Ground velocity = air velocity + wind: the wind of t_k, held over the step, drifts
        // each UAV by w dt (exact for the horizontal, where the position feeds nothing back).
        for (std::size_t i = from; i < to; ++i) {
          ws.next[i].x += ws.wind[i].x() * dt;
          ws.next[i].y += ws.wind[i].y() * dt;
          ws.next[i].h += ws.wind[i].z() * dt;
        }
      }
      for (std::size_t i = from; i < to; ++i) {
        if (c.first_failure == none && !healthy(i)) c.first_failure = i;
        c.clamps.add(bits[i - from]);
      }
    }
    return c;
  });
  ws.clamps = {};
  for (const ChunkCheck& c : checks) {
    if (c.first_failure != none) {
      throw_failure(scenario, state, ws.next[c.first_failure], ws.nu_next[c.first_failure], c.first_failure);
    }
    ws.clamps += c.clamps;
  }
}

/// Commit: the new states and damping in, the snapshot's into ws.next and ws.nu_next. Time is
/// k dt, not a running sum, so it never drifts.
void commit(const Scenario& scenario, SwarmState& state, Workspace& ws) {
  state.uav.swap(ws.next);
  state.nu.swap(ws.nu_next);
  ++state.step;
  state.t = static_cast<double>(state.step) * scenario.simulation.dt;
  if (detail::perceives(scenario)) detail::commit_links(scenario, state, ws);
  if (!state.failures.at.empty()) detail::commit_failures(state, ws);
  if (!state.wind.filter.empty()) detail::commit_wind(scenario, state, ws);
}

}  // namespace

void step(const Scenario& scenario, SwarmState& state, Workspace& ws) {
  if (!state.failures.at.empty()) detail::leave_lost(state);  // before anything reads the swarm
  sense(scenario, state, ws);  // a large swarm re-sorted into cells first, where one left its skin
  if (detail::perceives(scenario)) detail::perceive(scenario, state, ws);  // what each UAV knows, when links are real
  command_and_advance(scenario, state, ws);  // decide, command, advance, check
  commit(scenario, state, ws);
}

}  // namespace wingflock
