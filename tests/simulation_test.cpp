#include "wingflock/simulation.hpp"

#include "wingflock/run.hpp"
#include "wingflock/scenario_io.hpp"

#include "reference_step.hpp"
#include "test_support.hpp"


#include <algorithm>
#include <cstring>
#include <numeric>

namespace wingflock {
namespace {

TEST(InitialState, DrawsWithinTheBoxAndIsReproducible) {
  const Scenario sc;
  const SwarmState a = initial_state(sc, 42);
  const SwarmState b = initial_state(sc, 42);
  const SwarmState c = initial_state(sc, 43);
  ASSERT_EQ(a.uav.size(), 20u);
  for (std::size_t i = 0; i < a.uav.size(); ++i) {
    const VehicleState& v = a.uav[i];
    EXPECT_GE(v.x, -40.0);
    EXPECT_LT(v.x, 40.0);
    EXPECT_GE(v.h, 90.0);
    EXPECT_LT(v.h, 110.0);
    EXPECT_GE(v.V, 5.0);
    EXPECT_LT(v.V, 15.0);
    EXPECT_EQ(v.hdot, 0.0);
    EXPECT_EQ(a.nu[i], 1.0);
    EXPECT_EQ(v.x, b.uav[i].x);
  }
  EXPECT_NE(a.uav[0].x, c.uav[0].x);
}

TEST(InitialState, StreamIsThePortableOne) {
  // mt19937_64's 10000th output is fixed by the C++ standard; the first UAV's x is the first
  // draw scaled into [-40, 40): any library gives these bits.
  std::mt19937_64 engine(1);
  const double u = static_cast<double>(engine() >> 11) * 0x1.0p-53;
  EXPECT_EQ(initial_state(Scenario{}, 1).uav[0].x, -40.0 + 80.0 * u);
  std::mt19937_64 reference;
  reference.discard(9999);
  EXPECT_EQ(reference(), 9981545732273789042ull);
}

TEST(Step, TimeIsStepTimesDtAndStatesMove) {
  const Scenario sc;
  SwarmState s = initial_state(sc, 1);
  Workspace ws = make_workspace(sc);
  const SwarmState start = s;
  for (int k = 0; k < 40; ++k) step(sc, s, ws);
  EXPECT_EQ(s.step, 40);
  EXPECT_EQ(s.t, 40 * 0.025);
  EXPECT_NE(s.uav[0].x, start.uav[0].x);
  // The step leaves the states it replaced in ws.next (what the metrics read).
  const SwarmState before = s;
  step(sc, s, ws);
  for (std::size_t i = 0; i < s.uav.size(); ++i) EXPECT_EQ(ws.next[i].x, before.uav[i].x);
}

TEST(Step, ASmallSwarmsGraphIsItsBitMatrix) {
  // Below 128 UAVs the step leaves the graph as the pass over the pairs found it, bits only:
  // brute force's graph at every step.
  const Scenario sc;
  SwarmState s = initial_state(sc, 4);
  Workspace ws = make_workspace(sc);
  std::size_t edges = 0;
  for (int k = 0; k < 60; ++k) {
    step(sc, s, ws);
    ASSERT_EQ(ws.graph.size(), 0u) << k;
    NeighborGraph from_bits, brute;
    graph_from_bits(ws.graph_bits, from_bits);
    find_neighbors_brute_force(ws.q, sc.control.r, brute);
    ASSERT_EQ(from_bits.offsets, brute.offsets) << k;
    ASSERT_EQ(from_bits.indices, brute.indices) << k;
    edges += brute.edge_count();
  }
  EXPECT_GT(edges, 0u);
}

TEST(Step, RelabellingUavsPermutesTheNextState) {
  Scenario sc;
  SwarmState s = initial_state(sc, 3);
  Workspace ws = make_workspace(sc);
  for (int k = 0; k < 100; ++k) step(sc, s, ws);  // into a state with neighbours and nu moved

  std::vector<std::size_t> perm(s.uav.size());
  std::iota(perm.begin(), perm.end(), 0);
  std::reverse(perm.begin(), perm.end());
  SwarmState r = s;
  for (std::size_t k = 0; k < perm.size(); ++k) {
    r.uav[k] = s.uav[perm[k]];
    r.nu[k] = s.nu[perm[k]];
  }
  Workspace wr = make_workspace(sc);
  step(sc, s, ws);
  step(sc, r, wr);
  for (std::size_t k = 0; k < perm.size(); ++k) {
    const VehicleState& a = r.uav[k];
    const VehicleState& b = s.uav[perm[k]];
    EXPECT_NEAR(a.x, b.x, 1e-9);
    EXPECT_NEAR(a.y, b.y, 1e-9);
    EXPECT_NEAR(a.h, b.h, 1e-9);
    EXPECT_NEAR(a.V, b.V, 1e-9);
    EXPECT_NEAR(a.psi, b.psi, 1e-9);
    EXPECT_NEAR(r.nu[k], s.nu[perm[k]], 1e-9 * std::max(1.0, s.nu[perm[k]]));
  }
}

/// Expects run() to give the same result on 1, 2 and 4 OpenMP threads.
template <class F>
void expect_same_for_one_two_and_four_threads(F&& run) {
#ifdef _OPENMP
  const auto on = [&](int threads) {
    const test::Threads use(threads);
    return run();
  };
  const auto one = on(1);
  EXPECT_EQ(on(2), one);
  EXPECT_EQ(on(4), one);
#else
  GTEST_SKIP() << "built without OpenMP";
#endif
}

TEST(Step, OneTwoAndFourThreadsGiveTheSameBits) {
  Scenario sc;
  sc.swarm.n_uav = 300;  // enough UAVs for every thread to get work
  expect_same_for_one_two_and_four_threads([&] {
    SwarmState s = initial_state(sc, 9);
    Workspace ws = make_workspace(sc);
    for (int k = 0; k < 60; ++k) step(sc, s, ws);
    return hash_state(s);
  });
}

TEST(Step, StateAndWorkspaceStayUnder300BytesPerUav) {
  // The scale family at 10^4 UAVs (the paper's density), a few steps in.
  const Scenario sc = load_scenario_file(test::source_dir() / "scenarios" / "scale" / "case1.yaml",
                                         {{"swarm.n_uav", "10000"}});
  SwarmState s = initial_state(sc, 1);
  Workspace ws = make_workspace(sc);
  for (int k = 0; k < 3; ++k) step(sc, s, ws);
  const MemoryUse m = memory_use(s, ws);
  const double n = 1e4;
  EXPECT_LT(static_cast<double>(m.state + m.workspace) / n, 300.0);
  EXPECT_GE(static_cast<double>(m.state) / n, 72.0);  // 6 doubles of VehicleState, nu, the id, the anchor
  // The graph: offsets and one int32 per neighbour (at least what it holds).
  EXPECT_GE(m.graph, 8 * (10000 + 1) + 4 * ws.graph.indices.size());
  // ... and not much more, step after step (a vector grown from its size doubles).
  const auto held = static_cast<double>(8 * (10000 + 1) + 4 * ws.graph.indices.size());
  EXPECT_LT(static_cast<double>(m.graph), 1.25 * held);
}

/// The scale family at n UAVs (the paper's density), above cell_order_min_uav.
Scenario large_swarm(int n = 5000) {
  return load_scenario_file(test::source_dir() / "scenarios" / "scale" / "case1.yaml",
                            {{"swarm.n_uav", std::to_string(n)}});
}

/// Whether two arrays hold the same bytes: the same bits, signed zeros and NaNs included.
template <class T>
bool same_bytes(const std::vector<T>& a, const std::vector<T>& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(T)) == 0;
}

TEST(Step, LeavesEachUavsNearestNeighbourForTheMetrics) {
  // A small swarm (the pass over the pairs) and a large one (the grid's search), both
  // flocking laws, a few steps in: ws.nearest2 is the smallest squared distance over the UAV's
  // row of the step's graph, infinity for a UAV without neighbours.
  for (const FlockingLaw* method : {&flocking_law("normal"), &flocking_law("altitude-consensus")}) {
    for (const int n : {20, 5000}) {
      Scenario sc = large_swarm(n);
      sc.control.flocking = method;
      SwarmState s = initial_state(sc, 3);
      Workspace ws = make_workspace(sc);
      s.uav[7].x += 1e4;  // alone, far from the swarm
      for (int k = 0; k < 3; ++k) step(sc, s, ws);
      ASSERT_EQ(ws.nearest2.size(), s.uav.size());
      EXPECT_EQ(ws.graph_bits.empty(), n != 20);
      NeighborGraph graph;
      find_neighbors_brute_force(ws.q, sc.control.r, graph);
      EXPECT_EQ(ws.nearest2, test::nearest_of(ws.q, graph)) << method->name;
      std::size_t alone = 0;
      for (std::size_t i = 0; i < s.uav.size(); ++i) alone += static_cast<std::size_t>(graph.degree(i) == 0);
      EXPECT_GE(alone, 1u) << method->name;
    }
  }
}

TEST(CellOrder, SortingMovesUavsBetweenSlotsAndBack) {
  const Scenario sc = large_swarm();
  const SwarmState start = initial_state(sc, 2);
  SwarmState s = start;
  Workspace ws = make_workspace(sc);
  sort_by_cell(sc, s, ws);
  ASSERT_NE(s.id, start.id);  // a random draw is not in cell order
  // Every slot holds some UAV's unchanged state, every UAV one slot.
  for (std::size_t k = 0; k < s.uav.size(); ++k) {
    const std::size_t i = s.uav_id(k);
    EXPECT_EQ(s.uav[k].x, start.uav[i].x);
    EXPECT_EQ(s.uav[k].psi, start.uav[i].psi);
    EXPECT_EQ(s.nu[k], start.nu[i]);
  }
  const std::vector<std::int32_t> slots = uav_slots(s);
  std::vector<std::int32_t> sorted = slots;
  std::sort(sorted.begin(), sorted.end());
  std::vector<std::int32_t> all(slots.size());
  std::iota(all.begin(), all.end(), 0);
  EXPECT_EQ(sorted, all);
  // The slots are in cell order now; sorting again changes nothing.
  std::vector<Vec3> q;
  for (const VehicleState& v : s.uav) q.push_back(v.position());
  NeighborGrid grid;
  grid.skin = sc.simulation.grid_skin * sc.control.r;  // the cells of the step's sort
  EXPECT_TRUE(cell_order(q, sc.control.r, grid));
  const std::vector<std::int32_t> id = s.id;
  sort_by_cell(sc, s, ws);
  EXPECT_EQ(s.id, id);
  EXPECT_EQ(hash_state(s), hash_state(start));  // the hash reads UAV order
  sort_by_id(s);
  EXPECT_EQ(s.id, start.id);
  for (std::size_t i = 0; i < s.uav.size(); ++i) EXPECT_EQ(s.uav[i].y, start.uav[i].y);
  // Small swarms keep their slots.
  const Scenario small;
  SwarmState few = initial_state(small, 2);
  Workspace wf = make_workspace(small);
  sort_by_cell(small, few, wf);
  EXPECT_EQ(few.id, initial_state(small, 2).id);
}

TEST(CellOrder, IdsMustBeAPermutation) {
  SwarmState s = initial_state(Scenario{}, 1);
  EXPECT_EQ(uav_slots(s)[5], 5);
  s.id[3] = 4;  // two slots hold UAV 4
  EXPECT_THROW((void)uav_slots(s), std::invalid_argument);
  s.id[3] = 20;  // no such UAV
  EXPECT_THROW((void)uav_slots(s), std::invalid_argument);
  s.id.pop_back();
  EXPECT_THROW((void)hash_state(s), std::invalid_argument);
  s.id.clear();  // no ids: slot k holds UAV k
  EXPECT_EQ(uav_slots(s)[7], 7);
}

TEST(Step, AgreesWithTheReferenceStep) {
  // The step against the plainest one (tests/reference_step.hpp) for 50 steps, both flocking
  // laws with both avoidance terms: bit for bit at 20 UAVs (the same sums in the same order).
  // At 300 and 5000 the swarm is sorted into cells and the neighbour sums run in another
  // order: the UAVs within 1e-12 relative, but for one UAV that a round-off put on the other
  // side of a clamp's edge, 1e-8 off after it, and its neighbours (1 % of 5000 UAVs under
  // altitude consensus); all within 1e-6.
  for (const int n : {20, 300, 5000}) {
    for (const FlockingLaw* flocking : {&flocking_law("normal"), &flocking_law("altitude-consensus")}) {
      for (const AvoidanceLaw* avoidance : {&avoidance_law("apf"), &avoidance_law("lm-apf")}) {
        Scenario sc = large_swarm(n);
        sc.control.flocking = flocking;
        sc.control.avoidance = avoidance;
        const std::string what = std::to_string(n) + " UAVs, " + flocking->name + " + " + avoidance->name;
        SwarmState fast = initial_state(sc, 9), plain = fast;
        Workspace ws = make_workspace(sc);
        for (int k = 0; k < 50; ++k) {
          step(sc, fast, ws);
          test::reference_step(sc, plain);
        }
        sort_by_id(fast);
        if (n == 20) {
          EXPECT_EQ(hash_state(fast), hash_state(plain)) << what;
          continue;
        }
        double worst = 0.0;
        std::size_t off = 0;  // UAVs beyond 1e-12
        for (std::size_t i = 0; i < plain.uav.size(); ++i) {
          const VehicleState& a = fast.uav[i];
          const VehicleState& b = plain.uav[i];
          double uav = std::abs(wrap_angle(a.psi - b.psi));
          for (const auto& [x, y] : {std::pair{a.x, b.x}, {a.y, b.y}, {a.h, b.h}, {a.V, b.V}, {a.hdot, b.hdot}}) {
            uav = std::max(uav, std::abs(x - y) / std::max(1.0, std::abs(y)));
          }
          worst = std::max(worst, uav);
          off += uav > 1e-12 ? 1 : 0;
        }
        EXPECT_LT(worst, 1e-6) << what;
        EXPECT_LE(off * 100, plain.uav.size() * 2) << what << ": " << off << " UAVs beyond 1e-12";
      }
    }
  }
}

TEST(CellOrder, TheStepsSearchTakesTheSortsCellsOnlyForTheSamePositions) {
  // sort_by_cell leaves the grid's cells for the sorted slots; the step's search takes them
  // when the snapshot's positions are the ones sorted, and builds them anew when not. Either
  // way the graph is brute force's.
  const Scenario sc = large_swarm();
  SwarmState s = initial_state(sc, 5);
  Workspace ws = make_workspace(sc);
  NeighborGraph brute;
  for (int k = 0; k < 12; ++k) {
    sort_by_cell(sc, s, ws);
    if (k % 3 == 2) {  // a UAV moved after the sort, into a cell of its own
      s.uav[static_cast<std::size_t>(k) * 101].x += 3.0 * sc.control.r;
      s.uav[static_cast<std::size_t>(k) * 101].h -= 0.5 * sc.control.r;
    }
    step(sc, s, ws);
    find_neighbors_brute_force(ws.q, sc.control.r, brute);
    ASSERT_EQ(ws.graph.offsets, brute.offsets) << "step " << k;
    ASSERT_EQ(ws.graph.indices, brute.indices) << "step " << k;
  }
}

TEST(CellOrder, TheSkinKeepsTheSlotsUntilAUavLeavesIt) {
  // With the scale family's skin (0.4 r) a step sorts only where some UAV has moved more than
  // half of it from its anchor in the state (where the last sort saw it); otherwise the slots
  // and the anchors stay, and the graph is still brute force's. With no skin every step sorts.
  for (const double skin : {0.4, 0.0}) {
    Scenario sc = large_swarm();
    sc.simulation.grid_skin = skin;
    SwarmState s = initial_state(sc, 7);
    Workspace ws = make_workspace(sc);
    NeighborGraph brute;
    int kept = 0, sorted = 0;
    for (int k = 0; k < 30; ++k) {
      std::vector<Vec3> q;
      for (const VehicleState& v : s.uav) q.push_back(v.position());
      bool holds = !s.anchor.empty();
      for (std::size_t i = 0; i < q.size() && holds; ++i) {
        holds = within_skin(q[i], s.anchor[i], skin * sc.control.r);
      }
      const std::vector<std::int32_t> id = s.id;
      const std::vector<Eigen::Vector3f> anchor = s.anchor;
      step(sc, s, ws);
      const std::string at = "skin " + std::to_string(skin) + ", step " + std::to_string(k);
      if (holds) {
        ++kept;
        ASSERT_EQ(s.id, id) << at;
        ASSERT_EQ(s.anchor, anchor) << at;
      } else {
        ++sorted;
        ASSERT_EQ(s.anchor, skin > 0.0 ? test::floats_of(ws.q) : std::vector<Eigen::Vector3f>{}) << at;
      }
      find_neighbors_brute_force(ws.q, sc.control.r, brute);
      ASSERT_EQ(ws.graph.offsets, brute.offsets) << at;
      ASSERT_EQ(ws.graph.indices, brute.indices) << at;
    }
    if (skin > 0.0) {
      EXPECT_GE(kept, 20) << "the slots kept for most steps";
      EXPECT_GE(sorted, 2) << "and sorted again when a UAV left the skin";
    } else {
      EXPECT_EQ(sorted, 30);
    }
  }
}

TEST(Step, AStateCopiedMidRunGoesOnWithAFreshWorkspaceBitForBit) {
  // Everything that decides a run's future is in its state: a copy taken at step k and
  // stepped with a new workspace (as a resumed run is) ends with the bits of the run that
  // went on, at the default grid skin, under every flocking law, small (the pass over the
  // pairs, or the grid for a law without one) and large (re-sorted into cells) swarms; a
  // workspace that served another state serves it too.
  for (const int n : {20, 5000, 50000}) {
    for (const FlockingLaw* method : flocking_laws()) {
      Scenario sc = large_swarm(n);
      sc.control.flocking = method;
      const std::string what = std::to_string(n) + " UAVs, " + method->name;
      SwarmState run = initial_state(sc, 3);
      Workspace ws = make_workspace(sc);
      const int steps = n > 5000 ? 24 : 60;
      for (int k = 0; k < steps / 2; ++k) step(sc, run, ws);
      SwarmState copy = run, other = initial_state(sc, 4);
      for (int k = steps / 2; k < steps; ++k) step(sc, run, ws);
      Workspace fresh = make_workspace(sc), used = make_workspace(sc);
      step(sc, other, used);  // cells of another swarm's anchors
      SwarmState copy2 = copy;
      for (int k = steps / 2; k < steps; ++k) {
        step(sc, copy, fresh);
        step(sc, copy2, used);
      }
      EXPECT_EQ(hash_state(copy), hash_state(run)) << what;
      EXPECT_EQ(hash_state(copy2), hash_state(run)) << what;
      EXPECT_EQ(copy.id, run.id) << what;
      EXPECT_EQ(copy.anchor, run.anchor) << what;
      if (n > 20) {
        EXPECT_NE(run.id, initial_state(sc, 3).id) << what;  // the slots were sorted
      }
    }
  }
}

TEST(Step, ComputeCommandsGivesTheCommandsTheStepApplied) {
  // The snapshot a step started from (in the slots it left: ws.next, ws.nu_next, the ids),
  // advanced one UAV at a time under compute_commands' commands, gives the step's new states
  // and damping bit for bit: for a large swarm (the grid, sorted), the paper's (the pass over
  // the pairs), by RK4 and Euler.
  Scenario euler;
  euler.simulation.integrator = Integrator::euler;
  for (const Scenario& sc : {large_swarm(), Scenario{}, euler}) {
    SwarmState s = initial_state(sc, 8);
    Workspace ws = make_workspace(sc), sink = make_workspace(sc);
    std::int64_t clamped = 0;
    for (int k = 0; k < 30; ++k) {
      step(sc, s, ws);
      SwarmState snapshot = s;
      snapshot.uav = ws.next;
      snapshot.nu = ws.nu_next;
      snapshot.step = s.step - 1;
      snapshot.t = static_cast<double>(snapshot.step) * sc.simulation.dt;
      compute_commands(sc, snapshot, sink);
      const std::string at = std::to_string(sc.swarm.n_uav) + " UAVs, step " + std::to_string(k);
      ASSERT_TRUE(same_bytes(sink.nu_next, s.nu)) << at;
      for (std::size_t i = 0; i < s.uav.size(); ++i) {
        unsigned bits = sink.clamp_bits[i];
        const VehicleState next = advance(sc.vehicle, sc.simulation.integrator, snapshot.uav[i],
                                          sink.command[i], sc.simulation.dt, bits);
        ASSERT_EQ(std::memcmp(&next, &s.uav[i], sizeof next), 0) << at << ", slot " << i;
      }
      clamped += ws.clamps.speed_command + ws.clamps.turn_rate + ws.clamps.climb_rate;
    }
    EXPECT_GT(clamped, 0);  // the clamps were counted, not all zero
    EXPECT_EQ(ws.command.capacity() + ws.clamp_bits.capacity(), 0u);  // the step keeps none
  }
}

TEST(CellOrder, LargeRunsAreTheSameForOneTwoAndFourThreads) {
  Scenario sc = large_swarm();
  sc.simulation.duration = 0.25;  // 10 steps, each re-sorted
  for (const FlockingLaw* method : flocking_laws()) {
    sc.control.flocking = method;
    expect_same_for_one_two_and_four_threads([&] {
      const RunResult r = simulate(sc);
      return std::pair{r.state_hash, r.metrics.e_q_bar};
    });
  }
}

TEST(CellOrder, RunsReportUavsNotSlots) {
  Scenario sc = large_swarm();
  sc.simulation.duration = 0.1;
  std::int64_t permuted = 0;
  RunHooks hooks;
  hooks.on_snapshot = [&](const SwarmState& s) {
    permuted += s.id != initial_state(sc, sc.simulation.seed).id ? 1 : 0;
  };
  const RunResult r = simulate(sc, hooks);
  EXPECT_EQ(permuted, 5);  // every snapshot saw the sorted slots ...
  std::vector<std::int32_t> all(r.final_state.id.size());
  std::iota(all.begin(), all.end(), 0);
  EXPECT_EQ(r.final_state.id, all);  // ... the result holds UAV k in slot k

  // A failure names the UAV, not its slot.
  SwarmState s = initial_state(sc, 1);
  Workspace ws = make_workspace(sc);
  s.uav[7].x = 1e5;  // far from the others: nobody reads it
  s.uav[7].hdot = std::numeric_limits<double>::infinity();
  sort_by_cell(sc, s, ws);
  ASSERT_NE(uav_slots(s)[7], 7);
  try {
    step(sc, s, ws);
    FAIL() << "no NumericalError";
  } catch (const NumericalError& e) {
    EXPECT_EQ(e.uav, 7u);
  }
}

TEST(Step, TheFirstFailingSlotIsReportedWhateverTheThreads) {
  // Two failures in different chunks of the parallel check: the first slot's is reported.
  const Scenario sc = large_swarm();
  for (const int threads : {1, 2}) {
    const test::Threads use(threads);
    SwarmState s = initial_state(sc, 1);
    Workspace ws = make_workspace(sc);
    s.uav[4500].y = -1e9;  // both beyond simulation.max_distance, far from every other UAV
    s.uav[12].x = 1e9;
    try {
      step(sc, s, ws);
      FAIL() << "no NumericalError";
    } catch (const NumericalError& e) {
      // The step sorted the swarm before it advanced it: the UAV in the earlier slot fails first.
      const std::vector<std::int32_t> slots = uav_slots(s);
      ASSERT_NE(slots[12] < slots[4500], slots[4500] < slots[12]);
      const bool twelve = slots[12] < slots[4500];
      EXPECT_EQ(e.uav, twelve ? 12u : 4500u) << threads;
      EXPECT_EQ(e.quantity, twelve ? "x" : "y") << threads;
    }
  }
}

TEST(Step, NonFiniteStateStopsWithTheStepTimeUavAndQuantity) {
  Scenario sc;
  SwarmState s = initial_state(sc, 1);
  Workspace ws = make_workspace(sc);
  // UAV 7, far from the others so that no neighbour reads it, gets an infinite climb rate.
  s.uav[7].x = 1e5;
  s.uav[7].hdot = std::numeric_limits<double>::infinity();
  try {
    step(sc, s, ws);
    FAIL() << "no NumericalError";
  } catch (const NumericalError& e) {
    EXPECT_EQ(e.step, 0);
    EXPECT_EQ(e.uav, 7u);
    EXPECT_EQ(e.quantity, "h");
    EXPECT_NE(std::string(e.what()).find("UAV 7 under proposed: h"), std::string::npos) << e.what();
    EXPECT_EQ(e.law, "proposed");
  }
}

TEST(Step, AGivenPositionThatIsNotFiniteIsRefusedNotSearched) {
  // A small swarm's pass over the pairs leaves the UAV without neighbours, and the check
  // stops the step; the grid has no cell for it and refuses the state.
  for (const int n : {20, 200, 5000}) {
    const Scenario sc = large_swarm(n);
    SwarmState s = initial_state(sc, 1);
    Workspace ws = make_workspace(sc);
    s.uav[3].y = std::numeric_limits<double>::quiet_NaN();
    if (n < 128) {
      EXPECT_THROW(step(sc, s, ws), NumericalError) << n;
    } else {
      EXPECT_THROW(step(sc, s, ws), std::invalid_argument) << n;
    }
    if (n >= static_cast<int>(cell_order_min_uav)) {
      EXPECT_THROW(sort_by_cell(sc, s, ws), std::invalid_argument) << n;
    }
  }
}

}  // namespace
}  // namespace wingflock
