#include "wingflock/simulation.hpp"

#include "wingflock/run.hpp"
#include "wingflock/scenario_io.hpp"

#include "test_support.hpp"

#ifdef _OPENMP
#include <omp.h>
#endif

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

TEST(Step, OneTwoAndFourThreadsGiveTheSameBits) {
#ifdef _OPENMP
  Scenario sc;
  sc.swarm.n_uav = 300;  // enough UAVs for every thread to get work
  const auto run = [&](int threads) {
    omp_set_num_threads(threads);
    SwarmState s = initial_state(sc, 9);
    Workspace ws = make_workspace(sc);
    for (int k = 0; k < 60; ++k) step(sc, s, ws);
    return hash_state(s);
  };
  const std::uint64_t one = run(1);
  EXPECT_EQ(run(2), one);
  EXPECT_EQ(run(4), one);
  omp_set_num_threads(omp_get_num_procs());
#else
  GTEST_SKIP() << "built without OpenMP";
#endif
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
  EXPECT_GE(static_cast<double>(m.state) / n, 56.0);  // 6 doubles of VehicleState + nu
  // The graph: offsets and one int32 per neighbour (at least what it holds).
  EXPECT_GE(m.graph, 8 * (10000 + 1) + 4 * ws.graph.indices.size());
  EXPECT_EQ(m.total(), m.state + m.workspace + m.graph);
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

}  // namespace
}  // namespace wingflock
