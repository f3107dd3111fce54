// Failing UAVs (include/wingflock/failures.hpp): none at the defaults, a silent UAV heard by
// nobody, a frozen autopilot holding its command, a lost UAV out of the swarm and its metrics,
// random failures at their rate, and the determinism of the draws.

#include "wingflock/run.hpp"
#include "wingflock/run_folder.hpp"
#include "wingflock/scenario_io.hpp"

#include "test_support.hpp"
#include "../src/failing.hpp"

#include <nlohmann/json.hpp>

#include <cmath>

namespace wingflock {
namespace {

Scenario paper(std::vector<Override> overrides) {
  overrides.insert(overrides.begin(), {"simulation.duration", "20"});
  return load_scenario_file(test::paper_scenario("case1"), overrides);
}

TEST(Failures, AnEmptyBlockIsTheSameBitsAsNone) {
  const Scenario plain = paper({});
  Scenario none = plain;
  none.failures.emplace();
  const RunResult a = simulate(plain), b = simulate(none);
  EXPECT_EQ(a.state_hash, b.state_hash);
  ASSERT_EQ(a.series.size(), b.series.size());
  for (std::size_t k = 0; k < a.series.size(); ++k) ASSERT_EQ(test::bits_of(a.series[k]), test::bits_of(b.series[k])) << k;
}

TEST(Failures, ASilentUavIsHeardByNoneAndStillHearsTheOthers) {
  const Scenario sc = paper({{"failures.events", "[{uav: 4, t: 5, mode: silent}]"}});
  SwarmState state = initial_state(sc, 1);
  Workspace ws = make_workspace(sc);
  std::int64_t heard_before = 0, heard_after = 0, hearing_after = 0;
  for (int k = 0; k < 400; ++k) {
    const double t = state.t;
    step(sc, state, ws);
    for (std::size_t s = 0; s < state.uav.size(); ++s) {
      for (auto e = static_cast<std::size_t>(ws.heard.offsets[s]); e < static_cast<std::size_t>(ws.heard.offsets[s + 1]); ++e) {
        const bool from_four = state.uav_id(static_cast<std::size_t>(ws.heard_from[e])) == 4;
        if (from_four) (t < 5.0 ? heard_before : heard_after) += 1;
        if (state.uav_id(s) == 4 && t >= 5.0) ++hearing_after;
      }
    }
  }
  EXPECT_GT(heard_before, 0);
  EXPECT_EQ(heard_after, 0);
  EXPECT_GT(hearing_after, 0);
}

TEST(Failures, AFrozenAutopilotHoldsTheCommandOfTheStepItFailedAt) {
  const Scenario sc = paper({{"failures.events", "[{uav: 7, t: 3, mode: frozen}]"}});
  SwarmState state = initial_state(sc, 2);
  Workspace ws = make_workspace(sc);
  Workspace look = make_workspace(sc);
  std::vector<Command> seen, other;
  for (int k = 0; k < 400; ++k) {
    compute_commands(sc, state, look);  // the commands step applies from this snapshot
    if (state.t >= 3.0) {
      seen.push_back(look.command[7]);
      other.push_back(look.command[6]);
    }
    step(sc, state, ws);
  }
  ASSERT_GT(seen.size(), 100u);
  const Command& held = state.failures.held[7];
  EXPECT_FALSE(std::isnan(held.V_c));
  for (const Command& c : seen) {
    EXPECT_EQ(c.V_c, held.V_c);
    EXPECT_EQ(c.psi_c, held.psi_c);
    EXPECT_EQ(c.h_c, held.h_c);
  }
  // The others go on commanding.
  EXPECT_NE(other.front().psi_c, other.back().psi_c);
}

TEST(Failures, ALostUavLeavesTheSwarmAndEveryMetric) {
  // UAV 4 lost at 5 s, under 10 Hz links: from the step that starts at the first t_k >= 5 s it
  // is in no slot, no message, no metric and no recorded snapshot.
  const Scenario sc = paper({{"failures.events", "[{uav: 4, t: 5, mode: lost}]"},
                             {"comms.period", "0.1"}, {"comms.delay", "0.05"}});
  SwarmState state = initial_state(sc, 1);
  Workspace ws = make_workspace(sc);
  MeasureScratch scratch;
  for (int k = 0; k < 400; ++k) {
    const double t = state.t;
    const bool lost = t >= 5.0;
    step(sc, state, ws);
    ASSERT_EQ(state.uav.size(), lost ? 19u : 20u);
    if (lost) {
      for (std::size_t s = 0; s < state.uav.size(); ++s) ASSERT_NE(state.uav_id(s), 4u);
    }
    for (const std::int32_t from : ws.heard_from) ASSERT_GE(from, 0);  // nothing heard from it
    // The step's metrics are those of the UAVs that flew it: kappa's 1/N and the means too.
    const StepMetrics m = measure_step(sc, view_of_step(ws, t, state.uav), scratch);
    ASSERT_EQ(m.uavs, lost ? 19 : 20);
    double h = 0.0;
    for (const VehicleState& v : ws.next) h += v.h;  // snapshot k, as the step flew it
    ASSERT_NEAR(m.e_h, std::abs(h / static_cast<double>(m.uavs) - m.leader.z()), 1e-9) << "t = " << t;
  }

  // The run: the recorded snapshots hold NaN for it from 5 s on, its UAV-steps and mean
  // neighbours count the UAVs flying, and it names the loss.
  RunHooks hooks;
  Workspace look = make_workspace(sc);
  std::vector<StateRow> rows;
  std::int64_t shown = 0, hidden = 0;
  hooks.on_snapshot = [&](const SwarmState& s) {
    state_rows(sc, s, look, rows);
    ASSERT_EQ(rows.size(), 20u);
    ASSERT_EQ(std::isnan(rows[4].uav.x), s.t >= 5.0) << "t = " << s.t;
    ASSERT_FALSE(std::isnan(rows[5].uav.x));
    ++(s.t >= 5.0 ? hidden : shown);
  };
  const RunResult r = simulate(sc, hooks);
  EXPECT_EQ(shown, 200);   // t = 0 .. 4.975 s
  EXPECT_EQ(hidden, 601);  // t = 5 .. 20 s
  std::int64_t uav_steps = 0, degrees = 0;
  for (const StepMetrics& m : r.series) {
    uav_steps += m.uavs;
    degrees += m.degree_sum;
  }
  EXPECT_EQ(r.metrics.uav_steps, uav_steps);
  EXPECT_EQ(uav_steps, 200 * 20 + 600 * 19);
  EXPECT_DOUBLE_EQ(r.metrics.mean_neighbors, static_cast<double>(degrees) / static_cast<double>(uav_steps));
  EXPECT_EQ(r.final_state.uav.size(), 19u);
  RunHooks in_line;  // the metrics measured on the stepping thread: the same
  in_line.measure_beside = false;
  const RunResult b = simulate(sc, in_line);
  ASSERT_EQ(b.series.size(), r.series.size());
  for (std::size_t k = 0; k < b.series.size(); ++k) ASSERT_EQ(test::bits_of(b.series[k]), test::bits_of(r.series[k])) << k;
  const nlohmann::json failed = nlohmann::json::parse(summary_json(sc, r)).at("failures");
  ASSERT_EQ(failed.size(), 1u);
  EXPECT_EQ(failed[0].at("mode"), "lost");
}

TEST(Failures, LostUavsResumeToTheSameBitsOnAnyThreadCount) {
  // 600 UAVs in cell order under links, about 6 % lost in 1.5 s: 1 and 2 threads give the same
  // run, and a state written as a checkpoint after some losses and read back goes on alike.
  const Scenario sc = load_scenario_file(
      test::source_dir() / "scenarios" / "scale" / "case1.yaml",
      {{"swarm.n_uav", "600"}, {"simulation.duration", "2"}, {"comms.period", "0.1"},
       {"comms.delay", "0.05"}, {"failures.random", "[{mode: lost, rate: 0.04}]"}});
  const SwarmState at_split = test::expect_the_same_bits_on_threads_and_resume(sc, 3, 30, 60);
  EXPECT_LT(at_split.uav.size(), 600u);
  EXPECT_EQ(at_split.initial_size(), 600u);
}

TEST(Failures, RandomFailuresComeAtTheirRateAndTheEarliestWins) {
  // 4000 UAVs, silent at 0.01 / s and frozen at 0.02 / s: by 20 s, 1 - exp(-0.6) of them have
  // failed, a third of those silent; UAV 9's listed failure at 0 s comes before any draw.
  Scenario sc = paper({{"swarm.n_uav", "4000"},
                       {"failures.random", "[{mode: silent, rate: 0.01}, {mode: frozen, rate: 0.02}]"},
                       {"failures.events", "[{uav: 9, t: 0, mode: frozen}]"}});
  const FailureState f = detail::initial_failures(sc, 3, 4000);
  std::int64_t failed = 0, silent = 0;
  for (std::size_t id = 0; id < 4000; ++id) {
    if (f.at[id] <= 20.0) {
      ++failed;
      silent += f.mode[id] == FailureMode::silent ? 1 : 0;
    }
  }
  const double p = 1.0 - std::exp(-0.6), sd = std::sqrt(p * (1 - p) / 4000.0);
  EXPECT_NEAR(static_cast<double>(failed) / 4000.0, p, 4 * sd);
  EXPECT_NEAR(static_cast<double>(silent) / static_cast<double>(failed), 1.0 / 3.0, 0.04);
  EXPECT_EQ(f.at[9], 0.0);
  EXPECT_EQ(f.mode[9], FailureMode::frozen);
  // The same draws from the same seed, others from another.
  EXPECT_EQ(detail::initial_failures(sc, 3, 4000).at, f.at);
  EXPECT_NE(detail::initial_failures(sc, 4, 4000).at, f.at);
}

TEST(Failures, ARunWithFailuresResumesToTheSameBitsAndNamesThem) {
  const Scenario sc = paper({{"failures.events", "[{uav: 1, t: 2, mode: frozen}, {uav: 2, t: 4, mode: silent}]"},
                             {"failures.random", "[{mode: silent, rate: 0.02}]"}});
  (void)test::expect_the_same_bits_on_threads_and_resume(sc, 1, 200, 400);
  const RunResult r = simulate(sc);
  const nlohmann::json failed = nlohmann::json::parse(summary_json(sc, r)).at("failures");
  ASSERT_GE(failed.size(), 2u);
  bool one = false, two = false;
  for (const auto& f : failed) {
    one |= f.at("uav") == 1 && f.at("t") == 2.0 && f.at("mode") == "frozen";
    two |= f.at("uav") == 2 && f.at("t") == 4.0 && f.at("mode") == "silent";
    EXPECT_LE(f.at("t").get<double>(), 20.0);
  }
  EXPECT_TRUE(one && two) << failed.dump();
}

TEST(Failures, BadFailuresAreRefusedWithWhereAndWhy) {
  EXPECT_EQ(test::error_of_document("failures:\n  events: [{uav: 20, t: 1, mode: silent}]\n"),
            "t.yaml:4:18: failures.events.0.uav: 20 is not a UAV of this swarm (expected 0 .. 19)");
  EXPECT_EQ(test::error_of_document("failures:\n  events: [{uav: 2, t: 90, mode: silent}]\n"),
            "t.yaml:4:24: failures.events.0.t: 90 s is after the run's end, simulation.duration = 80 s");
  EXPECT_EQ(test::error_of_document("failures:\n  events: [{uav: 2, t: 1, mode: silent}, {uav: 2, t: 3, mode: frozen}]\n"),
            "t.yaml:4:48: failures.events.1.uav: UAV 2 fails twice (a UAV fails once)");
  EXPECT_EQ(test::error_of_document("failures:\n  events: [{uav: 2, t: 1, mode: silnt}]\n"),
            "t.yaml:4:33: failures.events.0.mode: `silnt` is not a choice here (expected one of silent, "
            "frozen, lost; did you mean `silent`?)");
  EXPECT_EQ(test::error_of_document("failures:\n  random: [{mode: silent}]\n"),
            "t.yaml:4:12: failures.random.0.rate: missing key (expected failures per UAV and second)");
  EXPECT_EQ(test::error_of_document("failures:\n  random: [{mode: frozen, rate: -1}]\n"),
            "t.yaml:4:33: failures.random.0.rate: -1 is out of range (expected a number >= 0)");
}

}  // namespace
}  // namespace wingflock
