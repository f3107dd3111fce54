// Benchmarks of whole paper runs and of the step (docs/performance.md gives the numbers).
//   cmake --preset release -DWINGFLOCK_BUILD_BENCHMARKS=ON && cmake --build --preset release
//   build/release/bench/wingflock_bench

#include "wingflock/metrics.hpp"
#include "wingflock/run.hpp"
#include "wingflock/simulation.hpp"
#include "wingflock/scenario_io.hpp"

#include <benchmark/benchmark.h>

#include <cmath>
#include <filesystem>
#include <string>


#include "wingflock/rng.hpp"

#include "../src/parallel.hpp"

#include <optional>

namespace {

using namespace wingflock;

Scenario paper(const char* name, const char* method) {
  const bool normal = std::string(method) == "normal";
  return load_scenario_file(
      std::filesystem::path(WINGFLOCK_SOURCE_DIR) / "scenarios" / "paper" / (std::string(name) + ".yaml"),
      {{"control.flocking", normal ? "normal" : "altitude-consensus"},
       {"control.avoidance", normal ? "apf" : "lm-apf"}});
}

/// One whole paper run: 20 UAVs, 3200 steps, every metric at every step, no files. By default
/// the metrics are measured on a second thread beside the steps; in_line measures them on the
/// stepping thread, as a run_batch job does (one run per core).
void paper_run(benchmark::State& state, const char* name, const char* method, bool in_line) {
  const Scenario sc = paper(name, method);
  RunHooks hooks;
  hooks.measure_beside = !in_line;
  for (auto _ : state) benchmark::DoNotOptimize(simulate(sc, hooks).state_hash);
  state.counters["agent_steps/s"] = benchmark::Counter(
      static_cast<double>(sc.swarm.n_uav * sc.simulation.steps()), benchmark::Counter::kIsIterationInvariantRate);
}
void BM_PaperRun(benchmark::State& state, const char* name, const char* method) {
  paper_run(state, name, method, false);
}
void BM_PaperRunInLine(benchmark::State& state, const char* name, const char* method) {
  paper_run(state, name, method, true);
}
BENCHMARK_CAPTURE(BM_PaperRun, case1_normal, "case1", "normal")->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK_CAPTURE(BM_PaperRun, case1_proposed, "case1", "proposed")->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK_CAPTURE(BM_PaperRun, case2_proposed, "case2", "proposed")->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK_CAPTURE(BM_PaperRunInLine, case1_normal, "case1", "normal")->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_PaperRunInLine, case1_proposed, "case1", "proposed")->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_PaperRunInLine, case2_proposed, "case2", "proposed")->Unit(benchmark::kMillisecond);

/// The steps of a paper run alone, without its metrics: the floor of BM_PaperRun, whose
/// stepping thread does this and hands every step over.
void BM_PaperSteps(benchmark::State& state, const char* name, const char* method) {
  const Scenario sc = paper(name, method);
  for (auto _ : state) {
    SwarmState s = initial_state(sc, sc.simulation.seed);
    Workspace ws = make_workspace(sc);
    for (std::int64_t k = 0; k < sc.simulation.steps(); ++k) step(sc, s, ws);
    benchmark::DoNotOptimize(s.uav.data());
  }
  state.counters["agent_steps/s"] = benchmark::Counter(
      static_cast<double>(sc.swarm.n_uav * sc.simulation.steps()), benchmark::Counter::kIsIterationInvariantRate);
}
BENCHMARK_CAPTURE(BM_PaperSteps, case1_normal, "case1", "normal")->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_PaperSteps, case1_proposed, "case1", "proposed")->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_PaperSteps, case2_proposed, "case2", "proposed")->Unit(benchmark::kMillisecond);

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

/// The scale family (scenarios/scale/case1.yaml: the paper's density at any N) with `threads`
/// OpenMP threads, from the initial draw.
struct ScaleSetup {
  Scenario sc;
  SwarmState s;
  Workspace ws;
  MeasureScratch scratch;
  std::optional<detail::ScopedThreads> threads_;  ///< the benchmark's threads while it runs
  ScaleSetup(std::int64_t n, int threads) {
    sc = load_scenario_file(
        std::filesystem::path(WINGFLOCK_SOURCE_DIR) / "scenarios" / "scale" / "case1.yaml",
        {{"swarm.n_uav", std::to_string(n)}});
    threads_.emplace(threads);
    s = initial_state(sc, 1);
    ws = make_workspace(sc);
  }
  /// One step as a run takes it (re-sorted into cells where a UAV left its skin).
  void run_step() { step(sc, s, ws); }
  /// The per-step metrics of the step just taken from time t, as a run's measurer takes them
  /// (its collision list and component search kept from call to call): the components.
  std::int64_t measure(double t) { return measure_step(sc, view_of_step(ws, t, s.uav), scratch).components; }
  /// Leaves lambda2 out of the metrics (it has its own benchmarks).
  void without_lambda2() {
    sc.metrics.lambda2_max_n = 0;
    sc.metrics.lambda2_sparse_every = 0;
  }
  ScaleSetup(const ScaleSetup&) = delete;
  ScaleSetup& operator=(const ScaleSetup&) = delete;
  /// Agent-steps per second, neighbours per UAV and bytes per UAV of state and workspace.
  void report(benchmark::State& state) const {
    const auto n = static_cast<double>(sc.swarm.n_uav);
    state.counters["agent_steps/s"] =
        benchmark::Counter(n, benchmark::Counter::kIsIterationInvariantRate);
    state.counters["neighbours"] = static_cast<double>(ws.graph.indices.size()) / n;
    const MemoryUse m = memory_use(s, ws);
    state.counters["B/UAV"] = static_cast<double>(m.state + m.workspace) / n;
    state.counters["graph_B/UAV"] = static_cast<double>(m.graph) / n;
  }
};

/// The whole step as a run takes it (slots sorted by cell, then sense, decide, command,
/// advance, check): {N, threads}.
void BM_ScaleStep(benchmark::State& state) {
  ScaleSetup x(state.range(0), static_cast<int>(state.range(1)));
  for (auto _ : state) x.run_step();
  x.report(state);
}

/// The same step, always from the initial draw (restored outside the timing), so that every
/// N is measured at the paper's density, not at whatever the swarm has contracted to. The
/// draw is sorted by cell once, as the first step of a run leaves it.
void BM_ScaleStepFixedDensity(benchmark::State& state) {
  ScaleSetup x(state.range(0), static_cast<int>(state.range(1)));
  sort_by_cell(x.sc, x.s, x.ws);
  const SwarmState start = x.s;
  for (auto _ : state) {
    state.PauseTiming();
    x.s = start;
    state.ResumeTiming();
    x.run_step();
  }
  x.report(state);
}

/// What a run spends per step at the paper's density, lambda2 aside: sort by cell, the step,
/// the per-step metrics with connectivity and the number of components (the issue's "step
/// with connectivity"). Every iteration starts from the same state: the draw sorted by cell
/// and moved one step on, so the sort has one step's worth of UAVs that changed cells to
/// put back in order, as in a run.
void BM_ScaleStepWithConnectivity(benchmark::State& state) {
  ScaleSetup x(state.range(0), static_cast<int>(state.range(1)));
  x.without_lambda2();
  x.run_step();
  const SwarmState start = x.s;
  for (auto _ : state) {  // as simulate() does it
    state.PauseTiming();
    x.s = start;
    state.ResumeTiming();
    const double t = x.s.t;
    x.run_step();
    benchmark::DoNotOptimize(x.measure(t));
  }
  x.report(state);
}

/// The same per-step work as a run does it, step after step from the draw: the swarm moves,
/// its neighbour count drifts, and the step's and the metrics' arrays are reused as they
/// stand (a run's state between steps, which restoring one state every iteration hides).
/// Only for large swarms, which stay near the paper's density over the iterations taken. The
/// first step, which sorts the draw, is taken before.
void BM_ScaleRunSteps(benchmark::State& state) {
  ScaleSetup x(state.range(0), static_cast<int>(state.range(1)));
  x.without_lambda2();
  x.run_step();
  for (auto _ : state) {
    const double t = x.s.t;
    x.run_step();
    benchmark::DoNotOptimize(x.measure(t));
  }
  x.report(state);
}

/// The target in its own words: a run's steps as BM_ScaleRunSteps takes them, with
/// connectivity every step (the number of components, exact) and no other metric.
void BM_ScaleRunStepsConnectivity(benchmark::State& state) {
  ScaleSetup x(state.range(0), static_cast<int>(state.range(1)));
  x.run_step();
  for (auto _ : state) {
    x.run_step();
    benchmark::DoNotOptimize(connected_components(x.ws.graph, x.scratch.components));
  }
  x.report(state);
}

/// BM_ScaleRunStepsConnectivity with the grid's skin at grid_skin / 100 of r: 0 sorts the
/// swarm before every step, 40 (the default, 0.4 r) only when a UAV leaves the skin.
void BM_ScaleRunStepsSkin(benchmark::State& state) {
  ScaleSetup x(state.range(0), static_cast<int>(state.range(2)));
  x.sc.simulation.grid_skin = static_cast<double>(state.range(1)) / 100.0;
  x.run_step();
  for (auto _ : state) {
    x.run_step();
    benchmark::DoNotOptimize(connected_components(x.ws.graph, x.scratch.components));
  }
  x.report(state);
}

/// Sense, decide and command only (neighbours, flocking, avoidance): the step less advance.
void BM_ScaleCommands(benchmark::State& state) {
  ScaleSetup x(state.range(0), static_cast<int>(state.range(1)));
  x.run_step();
  for (auto _ : state) compute_commands(x.sc, x.s, x.ws);
  x.report(state);
}

/// The neighbour graph alone, by the search the step uses at this size.
void BM_ScaleNeighbours(benchmark::State& state) {
  ScaleSetup x(state.range(0), static_cast<int>(state.range(1)));
  x.run_step();
  for (auto _ : state) {
    if (x.s.uav.size() < 128) {
      find_neighbors_brute_force(x.ws.q, x.sc.control.r, x.ws.graph);
    } else {
      find_neighbors_grid(x.ws.q, x.sc.control.r, x.ws.graph, x.ws.grid);
    }
  }
  x.report(state);
}

/// The step's search alone: the cells its sort built, the distance test `lanes` candidates at
/// a time (2: SSE2; 8: AVX-512, skipped where the CPU has none).
void BM_ScaleNeighboursLanes(benchmark::State& state) {
  ScaleSetup x(state.range(0), static_cast<int>(state.range(2)));
  x.run_step();  // ws.q: the positions the sort's cells were built for
  if (state.range(1) > grid_lanes()) {
    state.SkipWithError("no AVX-512 on this CPU");
    return;
  }
  x.ws.grid.lanes = static_cast<int>(state.range(1));
  for (auto _ : state) find_neighbors_in_cells(x.ws.q, x.sc.control.r, x.ws.graph, x.ws.grid);
  x.report(state);
}
BENCHMARK(BM_ScaleNeighboursLanes)
    ->ArgsProduct({{100000, 1000000}, {2, 8}, {1, 2}})
    ->ArgNames({"N", "lanes", "threads"})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

/// The per-step metrics with connectivity and components, lambda2 excluded.
void BM_ScaleMetrics(benchmark::State& state) {
  ScaleSetup x(state.range(0), static_cast<int>(state.range(1)));
  x.without_lambda2();
  x.run_step();  // ws.next: the states of t = 0, in the slots of the new ones
  for (auto _ : state) benchmark::DoNotOptimize(x.measure(0.0));
  x.report(state);
}

/// RK4 of every UAV on one thread, `lanes` UAVs at a time in SIMD registers (1, 2 or 4;
/// the step uses the widest the CPU has): {N, lanes}. The commands and headings are those of
/// the 41st step, when the swarm has turned from its random headings into the flock's (in
/// the first steps most UAVs turn at the limit).
void BM_ScaleAdvance(benchmark::State& state) {
  ScaleSetup x(state.range(0), 1);
  const auto width = static_cast<int>(state.range(1));
  if (width > rk4_lanes()) {
    state.SkipWithError("this CPU has no SIMD registers that wide");
    return;
  }
  for (int k = 0; k < 40; ++k) x.run_step();
  sort_by_cell(x.sc, x.s, x.ws);
  compute_commands(x.sc, x.s, x.ws);
  for (auto _ : state) {
    advance_rk4(x.sc.vehicle, x.s.uav, x.ws.heading, x.ws.command, x.sc.simulation.dt, x.ws.next,
                x.ws.clamp_bits, width);
    benchmark::ClobberMemory();
  }
  x.report(state);
}
BENCHMARK(BM_ScaleAdvance)
    ->ArgsProduct({{100000}, {1, 2, 4}})
    ->ArgNames({"N", "lanes"})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

void scale_args(benchmark::internal::Benchmark* b) {
  for (const std::int64_t n : {20, 1000, 10000, 100000, 1000000}) {
    for (const std::int64_t threads : {1, 2}) b->Args({n, threads});
  }
  b->ArgNames({"N", "threads"})->Unit(benchmark::kMillisecond)->UseRealTime();
}
BENCHMARK(BM_ScaleStep)->Apply(scale_args);
BENCHMARK(BM_ScaleStepFixedDensity)->Apply(scale_args);
BENCHMARK(BM_ScaleStepWithConnectivity)->Apply(scale_args);
BENCHMARK(BM_ScaleRunSteps)
    ->ArgsProduct({{100000, 1000000}, {1, 2}})
    ->ArgNames({"N", "threads"})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK(BM_ScaleRunStepsConnectivity)
    ->ArgsProduct({{100000, 1000000}, {1, 2}})
    ->ArgNames({"N", "threads"})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK(BM_ScaleRunStepsSkin)
    ->ArgsProduct({{100000, 1000000}, {0, 20, 40}, {2}})
    ->ArgNames({"N", "grid_skin", "threads"})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK(BM_ScaleCommands)->Apply(scale_args);
BENCHMARK(BM_ScaleNeighbours)->Apply(scale_args);
BENCHMARK(BM_ScaleMetrics)->Apply(scale_args);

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

/// lambda2 by the sparse solver (Spectra) on the largest component of the scale family's graph.
void BM_Lambda2Sparse(benchmark::State& state) {
  ScaleSetup x(state.range(0), 1);
  step(x.sc, x.s, x.ws);
  const NeighborGraph g = largest_component(x.ws.graph);
  for (auto _ : state) benchmark::DoNotOptimize(algebraic_connectivity_sparse(g));
  state.counters["component"] = static_cast<double>(g.size());
  state.counters["lambda2"] = algebraic_connectivity_sparse(g);
}
BENCHMARK(BM_Lambda2Sparse)->Arg(1000)->Arg(10000)->Arg(100000)->Arg(1000000)
    ->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
