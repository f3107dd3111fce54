// Benchmarks of whole paper runs and of the step (docs/performance.md gives the numbers).
//   cmake --preset release -DWINGFLOCK_BUILD_BENCHMARKS=ON && cmake --build --preset release
//   build/release/bench/wingflock_bench

#include "wingflock/run.hpp"
#include "wingflock/scenario_io.hpp"

#include <benchmark/benchmark.h>

#include <filesystem>
#include <string>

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

/// The step alone (no metrics) at N UAVs, paper density is not kept: a cost curve only.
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
