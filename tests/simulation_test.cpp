#include "wingflock/simulation.hpp"

#include "wingflock/run.hpp"
#include "wingflock/scenario_io.hpp"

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

TEST(Step, WithoutTheGraphsRowsTheStepsAreTheSameAndTheBitsHoldTheGraph) {
  const Scenario sc;
  SwarmState with = initial_state(sc, 4), without = with;
  Workspace rows = make_workspace(sc), bits_only = make_workspace(sc);
  bits_only.graph_rows = false;
  for (int k = 0; k < 60; ++k) {
    step(sc, with, rows);
    step(sc, without, bits_only);
    ASSERT_EQ(bits_only.graph.size(), 0u) << k;
    NeighborGraph from_bits;
    graph_from_bits(bits_only.graph_bits, from_bits);
    ASSERT_EQ(from_bits.offsets, rows.graph.offsets) << k;
    ASSERT_EQ(from_bits.indices, rows.graph.indices) << k;
  }
  EXPECT_GT(rows.graph.edge_count(), 0u);
  EXPECT_EQ(hash_state(without), hash_state(with));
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
  for (int k = 0; k < 3; ++k) {  // as simulate() takes them
    sort_by_cell(sc, s, ws);
    step(sc, s, ws);
  }
  const MemoryUse m = memory_use(s, ws);
  const double n = 1e4;
  EXPECT_LT(static_cast<double>(m.state + m.workspace) / n, 300.0);
  EXPECT_GE(static_cast<double>(m.state) / n, 60.0);  // 6 doubles of VehicleState, nu, the id
  // The graph: offsets and one int32 per neighbour (at least what it holds).
  EXPECT_GE(m.graph, 8 * (10000 + 1) + 4 * ws.graph.indices.size());
  // ... and not much more, step after step (a vector grown from its size doubles).
  const auto held = static_cast<double>(8 * (10000 + 1) + 4 * ws.graph.indices.size());
  EXPECT_LT(static_cast<double>(m.graph), 1.25 * held);
  EXPECT_EQ(m.total(), m.state + m.workspace + m.graph);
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

/// One step of each of two copies of a swarm, as a run takes it: sorted by cell (a swarm of
/// at least cell_order_min_uav) and stepped.
void step_both(const Scenario& sc, SwarmState& a, Workspace& wa, SwarmState& b, Workspace& wb) {
  if (a.uav.size() >= cell_order_min_uav) {
    sort_and_step(sc, a, wa);
    sort_and_step(sc, b, wb);
  } else {
    step(sc, a, wa);
    step(sc, b, wb);
  }
}

/// Asserts that two copies of a swarm hold the same states, damping and ids, and their last
/// steps the same clamp counts, byte for byte; `at` names the step.
void expect_same_swarms(const SwarmState& a, const Workspace& wa, const SwarmState& b,
                        const Workspace& wb, const std::string& at) {
  ASSERT_TRUE(same_bytes(a.uav, b.uav)) << at;
  ASSERT_TRUE(same_bytes(a.nu, b.nu)) << at;
  ASSERT_EQ(a.id, b.id) << at;
  ASSERT_EQ(wa.clamps.speed_command, wb.clamps.speed_command) << at;
  ASSERT_EQ(wa.clamps.turn_rate, wb.clamps.turn_rate) << at;
  ASSERT_EQ(wa.clamps.climb_rate, wb.clamps.climb_rate) << at;
  ASSERT_EQ(wa.clamps.speed_state, wb.clamps.speed_state) << at;
}

TEST(Step, LeavesEachUavsNearestNeighbourForTheMetrics) {
  // A large swarm (the grid's search), both flocking laws, a few steps in: ws.nearest2 is the
  // smallest squared distance over the UAV's row of the step's graph, infinity for a UAV
  // without neighbours. A small swarm's (the pass over the pairs) is empty: the metrics walk
  // its bit matrix.
  for (const FlockingMethod method : {FlockingMethod::normal, FlockingMethod::altitude_consensus}) {
    for (const int n : {20, 5000}) {
      Scenario sc = large_swarm(n);
      sc.control.flocking = method;
      SwarmState s = initial_state(sc, 3);
      Workspace ws = make_workspace(sc);
      s.uav[7].x += 1e4;  // alone, far from the swarm
      for (int k = 0; k < 3; ++k) {
        sort_by_cell(sc, s, ws);
        step(sc, s, ws);
      }
      if (n == 20) {
        EXPECT_TRUE(ws.nearest2.empty()) << to_string(method);
        continue;
      }
      ASSERT_EQ(ws.nearest2.size(), s.uav.size());
      NeighborGraph graph;
      find_neighbors_brute_force(ws.q, sc.control.r, graph);
      EXPECT_EQ(ws.nearest2, test::nearest_of(ws.q, graph)) << to_string(method);
      std::size_t alone = 0;
      for (std::size_t i = 0; i < s.uav.size(); ++i) alone += static_cast<std::size_t>(graph.degree(i) == 0);
      EXPECT_GE(alone, 1u) << to_string(method);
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

TEST(CellOrder, SortedStepsAgreeWithUnsortedOnesUpToRoundOff) {
  // The same swarm stepped in the initial slots and in cell order, 20 steps: the order of the
  // neighbour sums differs, nothing else.
  const Scenario sc = large_swarm();
  SwarmState plain = initial_state(sc, 4);
  SwarmState sorted = plain;
  Workspace wp = make_workspace(sc), ws = make_workspace(sc);
  for (int k = 0; k < 20; ++k) {
    step(sc, plain, wp);
    sort_by_cell(sc, sorted, ws);
    step(sc, sorted, ws);
  }
  EXPECT_EQ(ws.graph.edge_count(), wp.graph.edge_count());
  sort_by_id(sorted);
  double worst = 0.0;
  for (std::size_t i = 0; i < plain.uav.size(); ++i) {
    worst = std::max({worst, std::abs(plain.uav[i].x - sorted.uav[i].x),
                      std::abs(plain.uav[i].h - sorted.uav[i].h),
                      std::abs(plain.uav[i].psi - sorted.uav[i].psi)});
  }
  EXPECT_LT(worst, 1e-9);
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
  // half of it from where the last sort saw it; otherwise the slots, the anchors and the cells
  // stay, and the graph is still brute force's. With no skin every step sorts.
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
      const bool holds = cells_hold(q, sc.control.r, ws.grid);
      const std::vector<std::int32_t> id = s.id;
      const std::vector<Eigen::Vector3f> anchor = ws.grid.anchor;
      sort_and_step(sc, s, ws);
      const std::string at = "skin " + std::to_string(skin) + ", step " + std::to_string(k);
      if (holds) {
        ++kept;
        ASSERT_EQ(s.id, id) << at;
        ASSERT_EQ(ws.grid.anchor, anchor) << at;
      } else {
        ++sorted;
        ASSERT_EQ(ws.grid.anchor, skin > 0.0 ? test::floats_of(ws.q) : std::vector<Eigen::Vector3f>{}) << at;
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

TEST(CellOrder, SortAndStepIsTheSortThenTheStepBitForBit) {
  // sort_and_step takes the headings and velocities in the sort's gather, and the step senses
  // no further: the same states, damping, ids, sensing, graph, commands and clamps as
  // sort_by_cell then step, under both flocking laws, also on a step whose swarm is in cell
  // order already (the sort gathers nothing).
  for (const FlockingMethod method : {FlockingMethod::normal, FlockingMethod::altitude_consensus}) {
    Scenario sc = large_swarm();
    sc.control.flocking = method;
    SwarmState apart = initial_state(sc, 6);
    SwarmState fused = apart;
    Workspace wa = make_workspace(sc), wf = make_workspace(sc);
    for (int k = 0; k < 12; ++k) {
      if (k == 7) {  // sorted already: the fused step's sort gathers nothing
        sort_by_cell(sc, apart, wa);
        sort_by_cell(sc, fused, wf);
      }
      sort_by_cell(sc, apart, wa);
      step(sc, apart, wa);
      sort_and_step(sc, fused, wf);
      const std::string at = "step " + std::to_string(k);
      ASSERT_TRUE(same_bytes(fused.uav, apart.uav)) << at;
      ASSERT_TRUE(same_bytes(fused.nu, apart.nu)) << at;
      ASSERT_EQ(fused.id, apart.id) << at;
      ASSERT_TRUE(same_bytes(wf.q, wa.q)) << at;
      ASSERT_TRUE(same_bytes(wf.p, wa.p)) << at;
      ASSERT_TRUE(same_bytes(wf.heading, wa.heading)) << at;
      ASSERT_TRUE(same_bytes(wf.nearest2, wa.nearest2)) << at;
      ASSERT_EQ(wf.graph.offsets, wa.graph.offsets) << at;
      ASSERT_EQ(wf.graph.indices, wa.graph.indices) << at;
      ASSERT_TRUE(same_bytes(wf.command, wa.command)) << at;
      ASSERT_EQ(wf.clamp_bits, wa.clamp_bits) << at;
    }
    EXPECT_NE(fused.id, initial_state(sc, 6).id);  // the slots were sorted
  }
}

TEST(Step, CommandsHeldABlockAtATimeGiveTheSameSteps) {
  // Without keep_commands the step holds each block's commands and clamp bits in its own
  // arrays: the same states, damping, ids and clamp counts as with them kept in the
  // workspace, for a large swarm (sort_and_step) and the paper's (step, RK4 and Euler); the
  // workspace's two arrays stay empty, 28 B a UAV less.
  Scenario euler;
  euler.simulation.integrator = Integrator::euler;
  for (const Scenario& sc : {large_swarm(), Scenario{}, euler}) {
    SwarmState kept = initial_state(sc, 8), held = kept;
    Workspace wk = make_workspace(sc), wh = make_workspace(sc);
    wh.keep_commands = false;
    std::int64_t clamped = 0;
    for (int k = 0; k < 30; ++k) {
      step_both(sc, kept, wk, held, wh);
      const std::string at = std::to_string(sc.swarm.n_uav) + " UAVs, step " + std::to_string(k);
      ASSERT_NO_FATAL_FAILURE(expect_same_swarms(held, wh, kept, wk, at));
      ASSERT_TRUE(same_bytes(wh.next, wk.next)) << at;
      clamped += wk.clamps.speed_command + wk.clamps.turn_rate + wk.clamps.climb_rate;
    }
    EXPECT_GT(clamped, 0);  // the clamps were counted, not all zero
    const auto n = static_cast<std::size_t>(sc.swarm.n_uav);
    EXPECT_EQ(wk.command.size(), n);
    EXPECT_EQ(wh.command.capacity() + wh.clamp_bits.capacity(), 0u);
    // 28 B a UAV in memory_use (within one workspace: the search's scratch grows by timing).
    const std::size_t without = memory_use(held, wh).workspace;
    wh.command.resize(n);
    wh.clamp_bits.resize(n);
    EXPECT_EQ(memory_use(held, wh).workspace - without, n * (sizeof(Command) + sizeof(unsigned)));
  }
}

TEST(Step, CommandsBuiltForAvx2GiveTheSameSteps) {
  // The commands' two builds (Workspace::commands_avx2): the same commands, states, damping,
  // ids and clamp counts, for both flocking laws with both avoidance laws and the saturated
  // leader feedback, on a large swarm (sort_and_step, the grid's rows) and one of the paper's
  // size (step, the pass over the pairs).
  if (rk4_lanes() < 4) GTEST_SKIP() << "no AVX2 on this CPU or in this build";
  for (const int n : {20, 5000}) {
    for (const bool proposed : {false, true}) {
      Scenario sc = large_swarm(n);
      sc.control.flocking = proposed ? FlockingMethod::altitude_consensus : FlockingMethod::normal;
      sc.control.avoidance = proposed ? AvoidanceMethod::lm_apf : AvoidanceMethod::apf;
      if (proposed) sc.control.leader_saturation = 40.0;
      SwarmState wide = initial_state(sc, 5), baseline = wide;
      Workspace ww = make_workspace(sc), wb = make_workspace(sc);
      wb.commands_avx2 = false;
      compute_commands(sc, wide, ww);
      compute_commands(sc, baseline, wb);
      const std::string what = std::to_string(n) + (proposed ? " UAVs, proposed" : " UAVs, normal");
      ASSERT_TRUE(same_bytes(wb.command, ww.command)) << what;
      ASSERT_TRUE(same_bytes(wb.nu_next, ww.nu_next)) << what;
      for (int k = 0; k < 30; ++k) {
        step_both(sc, wide, ww, baseline, wb);
        const std::string at = what + ", step " + std::to_string(k);
        ASSERT_NO_FATAL_FAILURE(expect_same_swarms(baseline, wb, wide, ww, at));
        ASSERT_TRUE(same_bytes(wb.command, ww.command)) << at;
      }
    }
  }
}

TEST(CellOrder, LargeRunsAreTheSameForOneTwoAndFourThreads) {
  Scenario sc = large_swarm();
  sc.simulation.duration = 0.25;  // 10 steps, each re-sorted
  expect_same_for_one_two_and_four_threads([&] {
    const RunResult r = simulate(sc);
    return std::pair{r.state_hash, r.metrics.e_q_bar};
  });
}

TEST(CellOrder, RunsReportUavsNotSlots) {
  Scenario sc = large_swarm();
  sc.simulation.duration = 0.1;
  std::int64_t permuted = 0;
  RunHooks hooks;
  hooks.on_snapshot = [&](const SwarmState& s, const Workspace&) {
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
      EXPECT_EQ(e.uav, 12u) << threads;
      EXPECT_EQ(e.quantity, "x") << threads;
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
    EXPECT_NE(std::string(e.what()).find("UAV 7"), std::string::npos);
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
