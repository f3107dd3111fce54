// Benchmarks of whole paper runs and of the step (docs/performance.md gives the numbers).
//   cmake --preset release -DWINGFLOCK_BUILD_BENCHMARKS=ON && cmake --build --preset release
//   build/release/bench/wingflock_bench

#include "wingflock/run.hpp"
#include "wingflock/scenario_io.hpp"

#include <benchmark/benchmark.h>

#include <cmath>
#include <filesystem>
#include <string>

#ifdef _OPENMP
#include <omp.h>
#endif

#include "wingflock/rng.hpp"

namespace {

using namespace wingflock;

Scenario paper(const char* name, const char* method) {
  const bool normal = std::string(method) == "normal";
  return load_scenario_file(
      std::filesystem::path(WINGFLOCK_SOURCE_DIR) / "scenarios" / "paper" / (std::string(name) + ".yaml"),
      {{"control.flocking", normal ? "normal" : "altitude-consensus"},
       {"control.avoidance", normal ? "apf" : "lm-apf"}});
}

/// One whole paper run: 20 UAVs, 3200 steps, every metric at every step, no files.
void BM_PaperRun(benchmark::State& state, const char* name, const char* method) {
  const Scenario sc = paper(name, method);
  for (auto _ : state) benchmark::DoNotOptimize(simulate(sc).state_hash);
  state.counters["agent_steps/s"] = benchmark::Counter(
      static_cast<double>(sc.swarm.n_uav * sc.simulation.steps()), benchmark::Counter::kIsIterationInvariantRate);
}
BENCHMARK_CAPTURE(BM_PaperRun, case1_normal, "case1", "normal")->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_PaperRun, case1_proposed, "case1", "proposed")->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_PaperRun, case2_proposed, "case2", "proposed")->Unit(benchmark::kMillisecond);

/// The step alone (no metrics) at N UAVs in the paper's box (denser as N grows).
void BM_Step(benchmark::State& state) {
  Scenario sc = paper("case1", "proposed");
  sc.swarm.n_uav = state.range(0);
  SwarmState s = initial_state(sc, 1);
  Workspace ws = make_workspace(sc);
  for (auto _ : state) step(sc, s, ws);
  state.counters["agent_steps/s"] = benchmark::Counter(
      static_cast<double>(sc.swarm.n_uav), benchmark::Counter::kIsIterationInvariantRate);
}
BENCHMARK(BM_Step)->Arg(20)->Arg(200)->Arg(1000);

/// A swarm at the paper's density (20 UAVs in 80 m x 80 m x 20 m), the box grown with sqrt(N).
std::vector<Vec3> paper_density(std::int64_t n) {
  Rng rng(7);
  const double half = 40.0 * std::sqrt(static_cast<double>(n) / 20.0);
  std::vector<Vec3> q(static_cast<std::size_t>(n));
  for (Vec3& p : q) p = {rng.uniform(-half, half), rng.uniform(-half, half), rng.uniform(90, 110)};
  return q;
}

void BM_NeighborsBruteForce(benchmark::State& state) {
  const auto q = paper_density(state.range(0));
  NeighborGraph g;
  for (auto _ : state) find_neighbors_brute_force(q, 25.0, g);
  state.counters["agents/s"] = benchmark::Counter(static_cast<double>(q.size()),
                                                  benchmark::Counter::kIsIterationInvariantRate);
  state.counters["neighbours"] = static_cast<double>(g.indices.size()) / static_cast<double>(q.size());
}
BENCHMARK(BM_NeighborsBruteForce)->Arg(20)->Arg(1000)->Arg(10000);

void BM_NeighborsGrid(benchmark::State& state) {
  const auto q = paper_density(state.range(0));
  NeighborGraph g;
  NeighborGrid grid;
  for (auto _ : state) find_neighbors_grid(q, 25.0, g, grid);
  state.counters["agents/s"] = benchmark::Counter(static_cast<double>(q.size()),
                                                  benchmark::Counter::kIsIterationInvariantRate);
  state.counters["neighbours"] = static_cast<double>(g.indices.size()) / static_cast<double>(q.size());
}
BENCHMARK(BM_NeighborsGrid)->Arg(20)->Arg(1000)->Arg(10000)->Arg(100000);

/// The step at paper density with 1 or 2 threads: {N, threads}.
void BM_StepThreads(benchmark::State& state) {
  Scenario sc = paper("case1", "proposed");
  sc.swarm.n_uav = state.range(0);
  const double half = 40.0 * std::sqrt(static_cast<double>(sc.swarm.n_uav) / 20.0);
  sc.swarm.init.box_min = {-half, -half, 90.0};
  sc.swarm.init.box_max = {half, half, 110.0};
#ifdef _OPENMP
  omp_set_num_threads(static_cast<int>(state.range(1)));
#endif
  SwarmState s = initial_state(sc, 1);
  Workspace ws = make_workspace(sc);
  for (auto _ : state) step(sc, s, ws);
  state.counters["agent_steps/s"] = benchmark::Counter(
      static_cast<double>(sc.swarm.n_uav), benchmark::Counter::kIsIterationInvariantRate);
  state.counters["neighbours"] = static_cast<double>(ws.graph.indices.size()) / static_cast<double>(sc.swarm.n_uav);
#ifdef _OPENMP
  omp_set_num_threads(omp_get_num_procs());
#endif
}
BENCHMARK(BM_StepThreads)->Args({1000, 1})->Args({1000, 2})->Args({10000, 1})->Args({10000, 2})
    ->Args({100000, 1})->Args({100000, 2})->Unit(benchmark::kMillisecond);

/// lambda2 by the dense eigen-solver alone, the largest metric cost at paper size.
void BM_Lambda2(benchmark::State& state) {
  Scenario sc = paper("case1", "proposed");
  sc.swarm.n_uav = state.range(0);
  SwarmState s = initial_state(sc, 1);
  Workspace ws = make_workspace(sc);
  for (int k = 0; k < 200; ++k) step(sc, s, ws);
  for (auto _ : state) benchmark::DoNotOptimize(algebraic_connectivity(ws.graph));
}
BENCHMARK(BM_Lambda2)->Arg(20)->Arg(200);

}  // namespace

BENCHMARK_MAIN();
