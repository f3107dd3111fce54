#include "wingflock/run.hpp"

#include "wingflock/scenario_io.hpp"

#include "test_support.hpp"

#include <bit>
#include <cmath>
#include <stdexcept>
#include <thread>


namespace wingflock {
namespace {

Scenario paper(const std::string& name, const char* flocking, const char* avoidance,
               std::uint64_t seed = 1) {
  return load_scenario_file(test::paper_scenario(name),
                            {{"control.flocking", flocking},
                             {"control.avoidance", avoidance},
                             {"simulation.seed", std::to_string(seed)}});
}

TEST(Run, ConstraintsHoldAtEveryStepOfFullPaperRuns) {
  for (const char* name : {"case1", "case2"}) {
    for (const auto& [flocking, avoidance] :
         {std::pair{"normal", "apf"}, std::pair{"altitude-consensus", "lm-apf"}}) {
      const Scenario sc = paper(name, flocking, avoidance);
      const VehicleParams& vp = sc.vehicle;
      std::vector<VehicleState> previous;
      std::int64_t snapshots = 0;
      Workspace ws = make_workspace(sc);
      const auto check = [&](const SwarmState& s) {
        ++snapshots;
        compute_commands(sc, s, ws);
        for (std::size_t i = 0; i < s.uav.size(); ++i) {
          const VehicleState& v = s.uav[i];
          ASSERT_TRUE(std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.h) &&
                      std::isfinite(v.psi) && std::isfinite(s.nu[i]));
          ASSERT_TRUE(test::within_bands(vp, v)) << "UAV " << i << " at t = " << s.t;
          ASSERT_GE(ws.command[i].V_c, vp.v_min);
          ASSERT_LE(ws.command[i].V_c, vp.v_max);
          ASSERT_GE(s.nu[i], sc.control.law<LmApfParams>().nu_min);
          ASSERT_LE(s.nu[i], sc.control.law<LmApfParams>().nu_max);
          if (!previous.empty()) {
            // Turn rate (eq. 3): the airspeeds inside a step lie within ~1e-8 of its ends.
            const double turn = std::abs(wrap_angle(v.psi - previous[i].psi));
            ASSERT_LE(turn, vp.max_turn_rate(std::min(v.V, previous[i].V)) * sc.simulation.dt *
                                (1 + 1e-6));
          }
        }
        previous = s.uav;
      };
      RunHooks hooks;
      hooks.on_snapshot = check;
      const RunResult r = simulate(sc, hooks);
      EXPECT_EQ(snapshots, sc.simulation.steps() + 1);
      EXPECT_EQ(r.metrics.steps, 3200);
      EXPECT_EQ(r.series.size(), 3200u);
      EXPECT_GT(r.metrics.clamps.speed_command, 0) << "the paper's gains saturate the speed";
      EXPECT_EQ(r.metrics.clamps.speed_state, 0);
      EXPECT_TRUE(std::isfinite(r.metrics.kappa_bar));
      EXPECT_GE(r.metrics.Lambda, 0.0);
      EXPECT_LE(r.metrics.Lambda, 1.0);
    }
  }
}

TEST(Run, TracksTheLeaderOnBothPaperCases) {
  // Not the paper's digits (docs/model.md §6), but the same order: metres, not tens of metres.
  for (const char* name : {"case1", "case2"}) {
    const RunResult r = simulate(paper(name, "altitude-consensus", "lm-apf"));
    EXPECT_LT(r.metrics.e_q_bar, 10.0) << name;
    EXPECT_LT(r.metrics.e_h_bar, 6.0) << name;
    EXPECT_GT(r.metrics.Lambda, 0.9) << name;
  }
}

TEST(Run, SameScenarioAndSeedGiveTheSameRun) {
  const Scenario sc = paper("case1", "altitude-consensus", "lm-apf", 5);
  const RunResult a = simulate(sc);
  const RunResult b = simulate(sc);
  EXPECT_EQ(a.state_hash, b.state_hash);
  EXPECT_EQ(a.metrics.e_q_bar, b.metrics.e_q_bar);
  EXPECT_NE(a.state_hash, simulate(paper("case1", "altitude-consensus", "lm-apf", 6)).state_hash);
}

TEST(Run, KappaReadingsScaleTheSameSumsByTheUavsAndTheSteps) {
  // Eq. 26 as printed sums over the UAVs and the text sums kappa over t; the readings differ
  // by those factors only, and nothing else in the run moves.
  Scenario sc = paper("case1", "altitude-consensus", "lm-apf", 5);
  sc.simulation.duration = 4.0;
  const RunResult mean = simulate(sc);
  const double n = static_cast<double>(sc.swarm.n_uav);
  const double steps = static_cast<double>(sc.simulation.steps());
  ASSERT_GT(mean.metrics.kappa_bar, 0.0);
  for (const auto& [reading, factor] : {std::pair{KappaReading::uav_sum, n},
                                        std::pair{KappaReading::time_sum, steps},
                                        std::pair{KappaReading::printed, n * steps}}) {
    sc.metrics.kappa = reading;
    const RunResult r = simulate(sc);
    EXPECT_NEAR(r.metrics.kappa_bar, factor * mean.metrics.kappa_bar, 1e-12 * factor * mean.metrics.kappa_bar);
    const bool per_uav = reading == KappaReading::time_sum;
    for (std::size_t k = 0; k < r.series.size(); k += 40) {
      EXPECT_NEAR(r.series[k].kappa, (per_uav ? 1.0 : n) * mean.series[k].kappa, 1e-12 * n) << k;
    }
    EXPECT_EQ(r.state_hash, mean.state_hash);
    EXPECT_EQ(r.metrics.e_q_bar, mean.metrics.e_q_bar);
  }
}

/// Runs with the metrics measured in line and on a thread of their own (two OpenMP threads,
/// so even a one-core machine takes the second path).
template <class Check>
void in_line_and_beside(Check&& check) {
  const test::Threads use(2);
  for (const bool beside : {false, true}) check(beside);
}

TEST(Run, ReportsItsTimesMemoryAndRate) {
  // A swarm above lambda2_max_n, sampled every 5th step: 4 samples in 20 steps.
  Scenario sc = load_scenario_file(test::source_dir() / "scenarios" / "scale" / "case1.yaml",
                                   {{"swarm.n_uav", "2000"},
                                    {"simulation.duration", "0.5"},
                                    {"metrics.lambda2_max_n", "100"},
                                    {"metrics.lambda2_sparse_every", "5"}});
  in_line_and_beside([&](bool beside) {
    RunHooks hooks;
    hooks.measure_beside = beside;
    const RunResult r = simulate(sc, hooks);
    ASSERT_EQ(r.metrics.lambda2_samples, 4);
    EXPECT_GT(r.setup_wall_s, 0.0);
    EXPECT_GT(r.lambda2_sample_wall_s, 0.0);
    EXPECT_LT(r.setup_wall_s + r.lambda2_window_wall_s, r.wall_time_s);
    double sampled = 0.0;
    for (const StepMetrics& m : r.series) {
      EXPECT_EQ(m.lambda2_sample_wall_s > 0.0, !std::isnan(m.lambda2)) << m.t;
      sampled += m.lambda2_sample_wall_s;
    }
    EXPECT_EQ(sampled, r.lambda2_sample_wall_s);
    // In line the spans are the samples; beside, each runs from a sample's start until its
    // value is in, and holds at least the step after it (each sample is followed by steps).
    if (beside) {
      EXPECT_GE(r.steps_beside_lambda2, 4);
      EXPECT_LE(r.steps_beside_lambda2, 16);
      EXPECT_GE(r.lambda2_window_wall_s, r.lambda2_sample_wall_s * 0.999);
    } else {
      EXPECT_EQ(r.steps_beside_lambda2, 0);
      EXPECT_EQ(r.lambda2_window_wall_s, r.lambda2_sample_wall_s);
    }
    // The rate leaves the set-up and the samples out: in line, it is above the whole run's.
    EXPECT_GT(r.agent_steps_per_s(2000, 20), 0.0);
    if (!beside) {
      EXPECT_GT(r.agent_steps_per_s(2000, 20), 2000.0 * 20.0 / r.wall_time_s);
    }
  });
  const RunResult r = simulate(sc);
  // The state: six doubles, the damping, the id and the anchor (three floats) per UAV (the
  // vectors hold just those).
  EXPECT_GE(r.memory.state, 2000u * 72u);
  EXPECT_LT(r.memory.state, 2000u * 72u + 1024u);
  EXPECT_GT(r.memory.workspace, 2000u * 100u);
  EXPECT_GE(r.memory.graph, 8u * 2001u);

  // Under the dense solver lambda2 is part of every step: no samples to time apart.
  const RunResult dense = simulate(load_scenario_file(
      test::source_dir() / "scenarios" / "scale" / "case1.yaml",
      {{"swarm.n_uav", "50"}, {"simulation.duration", "0.1"}}));
  EXPECT_EQ(dense.metrics.lambda2_samples, 4);
  EXPECT_EQ(dense.lambda2_sample_wall_s, 0.0);
  EXPECT_GT(dense.agent_steps_per_s(50, 4), 0.0);
}

TEST(Run, LambdaTwoEveryStepUpToFiftyUavsAndEveryFortiethAbove) {
  // The defaults: the paper's 20 UAVs and 50 get lambda2 at every step (dense), 51 and 1000
  // every 40th step (sparse), starting at step 0; 10 s are 400 steps.
  for (const auto& [n_uav, samples] : {std::pair{20, 400}, {50, 400}, {51, 10}, {1000, 10}}) {
    const Scenario sc = load_scenario_file(
        test::source_dir() / "scenarios" / "scale" / "case1.yaml",
        {{"swarm.n_uav", std::to_string(n_uav)}, {"simulation.duration", "10"}});
    const RunResult r = simulate(sc);
    EXPECT_EQ(r.metrics.lambda2_samples, samples) << n_uav;
    for (std::size_t k = 0; k < r.series.size(); ++k) {
      EXPECT_EQ(std::isnan(r.series[k].lambda2), samples == 10 && k % 40 != 0) << n_uav << " " << k;
    }
  }
}

TEST(Run, LeavesTheThreadCountAsItFoundIt) {
  // A swarm measured beside its steps steps on one thread meanwhile, then gives the rest back.
  const test::Threads two(2);
  const RunResult r = simulate(load_scenario_file(test::paper_scenario("case1"),
                                                  {{"simulation.duration", "1"}}));
  EXPECT_EQ(r.metrics.steps, 40);
  EXPECT_EQ(detail::max_threads(), 2);
}

/// The bits of every number in a run's metrics, in order.
std::vector<std::uint64_t> bits_of(const RunMetrics& m) {
  std::vector<std::uint64_t> bits;
  for (const double x : {m.kappa_bar, m.e_q_bar, m.e_h_bar, m.Lambda, m.lambda2_min,
                         m.lambda2_mean, m.lambda2_largest_mean, m.min_separation,
                         m.min_obstacle_clearance, m.mean_neighbors}) {
    bits.push_back(std::bit_cast<std::uint64_t>(x));
  }
  for (const std::int64_t x : {m.steps, m.lambda2_samples, m.collisions, m.collision_steps,
                               m.steps_inside_obstacles, m.max_components, m.clamps.speed_command,
                               m.clamps.speed_state, m.clamps.turn_rate, m.clamps.climb_rate}) {
    bits.push_back(static_cast<std::uint64_t>(x));
  }
  return bits;
}

TEST(Run, MetricsMeasuredBesideTheStepsAreTheSameBits) {
  // 20 UAVs hand the graph over as bits, 150 (searched by the grid; lambda2 at every step, so
  // measured beside) and 20 under a law without a pass over pairs as rows; 396 steps are no
  // whole number of the batches in which steps are handed over.
  for (const auto& [method, n_uav] : {std::pair{"normal", 20}, std::pair{"altitude-consensus", 20},
                                      std::pair{"altitude-consensus", 150}, std::pair{"reynolds", 20},
                                      std::pair{"olfati-saber", 20}}) {
    const Scenario sc = load_scenario_file(
        test::paper_scenario("case2"),
        {{"control.flocking", method}, {"control.avoidance", "lm-apf"}, {"simulation.seed", "3"},
         {"swarm.n_uav", std::to_string(n_uav)}, {"metrics.lambda2_max_n", "200"},
         {"simulation.duration", n_uav > 20 ? "9.9" : "80"}});
    std::vector<std::vector<std::uint64_t>> series[2], sunk[2];
    std::vector<std::uint64_t> metrics[2];
    std::uint64_t hash[2] = {};
    in_line_and_beside([&](bool beside) {
      RunHooks hooks;
      hooks.measure_beside = beside;
      const std::thread::id caller = std::this_thread::get_id();
      bool elsewhere = false;
      hooks.on_step = [&](const StepMetrics& m) {
        sunk[beside].push_back(test::bits_of(m));
        elsewhere = std::this_thread::get_id() != caller;
      };
      const RunResult r = simulate(sc, hooks);
      EXPECT_EQ(elsewhere, beside) << method;
      for (const StepMetrics& m : r.series) series[beside].push_back(test::bits_of(m));
      metrics[beside] = bits_of(r.metrics);
      hash[beside] = r.state_hash;
    });
    EXPECT_EQ(series[0].size(), static_cast<std::size_t>(sc.simulation.steps())) << method;
    EXPECT_EQ(series[1], series[0]) << method;
    EXPECT_EQ(sunk[0], series[0]) << method;  // every step, in order
    EXPECT_EQ(sunk[1], series[0]) << method;
    EXPECT_EQ(metrics[1], metrics[0]) << method;
    EXPECT_EQ(hash[1], hash[0]) << method;
  }
}

TEST(Run, LambdaTwoSamplesSolvedBesideTheStepsGiveTheSameBits) {
  // Sparse samples every 3rd step of 5000 UAVs linked far (connected, solved sparse) and near
  // (components: the largest one solved), on their own thread or in line: the same series,
  // on_step calls in order, metrics and state.
  for (const auto& [r, d] : {std::pair{"40", "20"}, std::pair{"12", "10"}}) {
    const Scenario sc = load_scenario_file(
        test::source_dir() / "scenarios" / "scale" / "case1.yaml",
        {{"swarm.n_uav", "5000"}, {"simulation.duration", "0.5"}, {"control.r", r},
         {"control.d", d}, {"metrics.lambda2_max_n", "4000"},
         {"metrics.lambda2_sparse_every", "3"}});
    std::vector<std::vector<std::uint64_t>> series[2], sunk[2];
    std::vector<std::uint64_t> metrics[2];
    std::uint64_t hash[2] = {};
    std::int64_t held[2] = {};
    in_line_and_beside([&](bool beside) {
      RunHooks hooks;
      hooks.measure_beside = beside;
      hooks.on_step = [&](const StepMetrics& m) { sunk[beside].push_back(test::bits_of(m)); };
      const RunResult run = simulate(sc, hooks);
      for (const StepMetrics& m : run.series) series[beside].push_back(test::bits_of(m));
      metrics[beside] = bits_of(run.metrics);
      hash[beside] = run.state_hash;
      held[beside] = run.steps_beside_lambda2;
      EXPECT_EQ(run.metrics.lambda2_samples, 7) << r;
      EXPECT_EQ(run.metrics.max_components > 1, r == std::string("12")) << r;
    });
    EXPECT_EQ(held[0], 0) << r;
    EXPECT_GE(held[1], 6) << r;  // every sample but the last has steps after it
    EXPECT_EQ(series[0].size(), 20u) << r;
    EXPECT_EQ(series[1], series[0]) << r;
    EXPECT_EQ(sunk[0], series[0]) << r;
    EXPECT_EQ(sunk[1], series[0]) << r;
    EXPECT_EQ(metrics[1], metrics[0]) << r;
    EXPECT_EQ(hash[1], hash[0]) << r;
  }
}

TEST(Run, ASnapshotSinkSeesEverySnapshotInStepOrder) {
  // Snapshots 0 .. steps, each with its step and time, also with the metrics beside, and the
  // last is the final state.
  const Scenario sc = load_scenario_file(test::paper_scenario("case1"), {{"simulation.duration", "2"}});
  in_line_and_beside([&](bool beside) {
    RunHooks hooks;
    hooks.measure_beside = beside;
    std::int64_t snapshots = 0;
    std::uint64_t last = 0;
    hooks.on_snapshot = [&](const SwarmState& s) {
      ASSERT_EQ(s.step, snapshots) << beside;
      ASSERT_EQ(s.t, static_cast<double>(snapshots) * sc.simulation.dt) << beside;
      ASSERT_EQ(s.uav.size(), 20u) << beside;
      last = hash_state(s);
      ++snapshots;
    };
    const RunResult r = simulate(sc, hooks);
    EXPECT_EQ(snapshots, sc.simulation.steps() + 1) << beside;
    EXPECT_EQ(last, r.state_hash) << beside;
  });
}

TEST(Run, AStepSinkThatThrowsStopsTheRun) {
  const Scenario sc = paper("case1", "altitude-consensus", "lm-apf");
  in_line_and_beside([&](bool beside) {
    RunHooks hooks;
    hooks.measure_beside = beside;
    std::int64_t calls = 0;
    hooks.on_step = [&](const StepMetrics& m) {
      ++calls;
      if (m.t >= 1.0) throw std::runtime_error("sink full");
    };
    try {
      (void)simulate(sc, hooks);
      FAIL() << "no exception";
    } catch (const std::runtime_error& e) {
      EXPECT_STREQ(e.what(), "sink full") << beside;
    }
    EXPECT_EQ(calls, std::llround(1.0 / sc.simulation.dt) + 1) << beside;  // none after the throw
  });
}

TEST(Run, ANumericalFailureComesAfterTheMetricsOfEveryStepBeforeIt) {
  // The swarm starts within 250 m of the origin and follows the leader out of it. A swarm of
  // 5000 starts within 632.5 m and leaves 633 m at step 3, while its sample of step 2 (samples
  // every 2nd step, solved beside the steps) is being solved: step 2 is still reported.
  const Scenario paper_size = load_scenario_file(test::paper_scenario("case1"),
                                                 {{"simulation.max_distance", "250"}});
  const Scenario large = load_scenario_file(
      test::source_dir() / "scenarios" / "scale" / "case1.yaml",
      {{"swarm.n_uav", "5000"}, {"simulation.duration", "1"}, {"simulation.max_distance", "633"},
       {"metrics.lambda2_max_n", "4000"}, {"metrics.lambda2_sparse_every", "2"}});
  for (const Scenario* sc : {&paper_size, &large}) {
    std::int64_t failed_at[2] = {-1, -1}, measured[2] = {};
    in_line_and_beside([&](bool beside) {
      RunHooks hooks;
      hooks.measure_beside = beside;
      hooks.on_step = [&](const StepMetrics&) { ++measured[beside]; };
      try {
        (void)simulate(*sc, hooks);
        FAIL() << "no NumericalError";
      } catch (const NumericalError& e) {
        failed_at[beside] = e.step;
      }
    });
    EXPECT_GT(failed_at[0], 2) << sc->swarm.n_uav;
    EXPECT_EQ(failed_at[1], failed_at[0]) << sc->swarm.n_uav;
    EXPECT_EQ(measured[0], failed_at[0]) << sc->swarm.n_uav;  // steps 0 .. k - 1, before the throw
    EXPECT_EQ(measured[1], failed_at[0]) << sc->swarm.n_uav;
  }
}

TEST(Run, GoldenStateHash) {
  // The final state of case 1, proposed method, seed 1, 10 s, hashed bit for bit. It changes
  // when the numerics change (on purpose or not). The headings' sin and cos are the project's
  // own (Heading::of); a libm whose sin/cos differ in the last bit still changes it through
  // RK4's turns beyond 1/4 rad and the leader's trajectory. After a deliberate change, update
  // it from `wingflock run ... --set simulation.duration=10` (summary.json, "state_hash") and
  // say why in the commit.
  const Scenario sc = load_scenario_file(test::paper_scenario("case1"),
                                         {{"simulation.duration", "10"}});
  EXPECT_EQ(simulate(sc).state_hash, 1712264182605809792ull);
}

}  // namespace
}  // namespace wingflock

namespace wingflock {
namespace {

TEST(Run, NamesTheUavsEachObstacleHeldWhenAndHowDeep) {
  // 300 UAVs, stepped in cell order (slots are not UAVs): a ball around the initial draw holds
  // some from the start, a weakly repelling tower stands ahead. The run's account of each
  // obstacle against one taken UAV by UAV from every snapshot measured (t_0 .. t_{K-1}).
  Scenario sc = load_scenario_file(test::source_dir() / "scenarios" / "scale" / "case1.yaml",
                                   {{"swarm.n_uav", "300"},
                                    {"simulation.duration", "8"},
                                    {"control.potential.eta", "1"}});
  sc.obstacles = {Sphere{{0.0, 0.0, 100.0}, 60.0}, Cylinder{{150.0, 0.0}, 25.0, {}, {}}};
  in_line_and_beside([&](bool beside) {
    std::vector<ObstacleIncursions> expected(sc.obstacles.size());
    for (std::size_t k = 0; k < expected.size(); ++k) expected[k].obstacle = static_cast<std::int32_t>(k);
    RunHooks hooks;
    hooks.measure_beside = beside;
    hooks.on_snapshot = [&](const SwarmState& s) {
      if (s.step == sc.simulation.steps()) return;  // the final state is not measured
      for (std::size_t slot = 0; slot < s.uav.size(); ++slot) {
        const auto id = static_cast<std::int32_t>(s.uav_id(slot));
        for (ObstacleIncursions& e : expected) {
          const double rho = signed_distance(sc.obstacles[static_cast<std::size_t>(e.obstacle)],
                                             s.uav[slot].position());
          if (rho > 0.0) continue;
          if (e.uav_steps++ == 0) e.first_t = s.t;
          e.deepest = std::max(e.deepest, -rho);
          if (std::find(e.uavs.begin(), e.uavs.end(), id) == e.uavs.end()) e.uavs.push_back(id);
        }
      }
    };
    const RunResult r = simulate(sc, hooks);
    std::erase_if(expected, [](const ObstacleIncursions& e) { return e.uav_steps == 0; });
    for (ObstacleIncursions& e : expected) std::sort(e.uavs.begin(), e.uavs.end());
    ASSERT_EQ(expected.size(), 2u) << "the scenario no longer sends UAVs into both obstacles";
    ASSERT_EQ(r.incursions.size(), expected.size()) << beside;
    for (std::size_t k = 0; k < expected.size(); ++k) {
      EXPECT_EQ(r.incursions[k].obstacle, expected[k].obstacle) << beside;
      EXPECT_EQ(r.incursions[k].uav_steps, expected[k].uav_steps) << beside;
      EXPECT_EQ(r.incursions[k].deepest, expected[k].deepest) << beside;
      EXPECT_EQ(r.incursions[k].first_t, expected[k].first_t) << beside;
      EXPECT_EQ(r.incursions[k].uavs, expected[k].uavs) << beside;
    }
    EXPECT_EQ(expected[0].first_t, 0.0) << "the ball holds UAVs from the start";
  });
}

TEST(Run, WarnsOfWhatDefeatsARun) {
  Scenario sc = load_scenario_file(test::paper_scenario("case1"));
  RunResult r;
  RunMetrics& m = r.metrics;
  m.steps = sc.simulation.steps();  // 3200 steps of 20 UAVs: 64 000 UAV-steps
  m.uav_steps = m.steps * sc.swarm.n_uav;
  m.last_connected_t = 79.975;
  EXPECT_TRUE(run_warnings(sc, r).empty());

  r.incursions = {{1, 639, 6.614, 17.25, {2, 5, 7}}};
  m.collisions = 2;
  m.collision_steps = 3;
  m.min_separation = 0.42;
  m.last_connected_t = 9.975;  // the last step before 10 s
  m.clamps.turn_rate = 32001;  // just over half
  m.clamps.climb_rate = 32000;  // half: no warning
  m.clamps.speed_command = 64000;  // the command's clamp: never a warning
  const std::vector<RunWarning> w = run_warnings(sc, r);
  ASSERT_EQ(w.size(), 4u);
  EXPECT_EQ(w[0].kind, "obstacle");
  EXPECT_EQ(w[0].message, "3 UAVs (2, 5 and 7) entered obstacle 1 (cylinder at (200, -30) m, "
                          "radius 8 m): 639 UAV-steps inside from t = 17.25 s, 6.61 m deep at most");
  EXPECT_EQ(w[1].kind, "collision");
  EXPECT_EQ(w[1].message, "2 pairs of UAVs came closer than 1 m (metrics.collision_radius) at 3 "
                          "steps; the closest 0.42 m apart");
  EXPECT_EQ(w[2].kind, "disconnected");
  EXPECT_EQ(w[2].message, "the swarm was never connected after t = 10 s (last at t = 9.975 s; "
                          "at most 0 components)");
  EXPECT_EQ(w[3].kind, "clamp");
  EXPECT_NE(w[3].message.find("turn rate"), std::string::npos);
  EXPECT_NE(w[3].message.find("50.0 %"), std::string::npos);

  m.last_connected_t = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(run_warnings(sc, r)[2].message.find("the swarm was never connected ("), 0u);
  // A run that ends before 10 s is not judged on its connection.
  m.steps = 400;
  for (const RunWarning& each : run_warnings(sc, r)) EXPECT_NE(each.kind, "disconnected");
  // Twelve UAVs are named by their first eight.
  r.incursions[0].uavs = {0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11};
  EXPECT_NE(run_warnings(sc, r)[0].message.find("12 UAVs (0, 1, 2, 3, 4, 5, 6, 7 and 4 more)"),
            std::string::npos);
}

}  // namespace
}  // namespace wingflock
