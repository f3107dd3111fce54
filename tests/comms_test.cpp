// The links as they are (include/wingflock/comms.hpp): perfect links at the defaults, loss,
// latency, timeout, noise and GPS against their models, and the determinism of the draws.

#include "wingflock/run.hpp"
#include "wingflock/run_folder.hpp"
#include "wingflock/scenario_io.hpp"

#include "test_support.hpp"
#include "../src/perceive.hpp"

#include <nlohmann/json.hpp>

#include <cmath>
#include <numeric>

namespace wingflock {
namespace {

Scenario paper(const char* name, std::vector<Override> overrides = {}) {
  return load_scenario_file(test::paper_scenario(name), overrides);
}

Scenario with_comms(const char* name, std::vector<Override> comms, const char* duration = "20") {
  comms.push_back({"simulation.duration", duration});
  return paper(name, comms);
}

/// The bits of a run: every step's metrics and the final state.
std::pair<std::vector<std::vector<std::uint64_t>>, std::uint64_t> bits_of_run(const Scenario& sc) {
  const RunResult r = simulate(sc);
  std::vector<std::vector<std::uint64_t>> series;
  for (const StepMetrics& m : r.series) series.push_back(test::bits_of(m));
  return {series, r.state_hash};
}

TEST(Comms, PerfectLinksAtTheDefaultsAreTheSameBitsAsNone) {
  // An empty block: every message sent at every step, at once, exact, none lost. The paper's
  // two methods (whose small swarms otherwise take the pass over pairs), a law of rows, and a
  // swarm sorted into cells (300 UAVs, whose slots are not its ids).
  std::vector<Scenario> cases{
      paper("case1", {{"simulation.duration", "20"}}),
      paper("case2", {{"simulation.duration", "20"}, {"control.flocking", "normal"}, {"control.avoidance", "apf"}}),
      paper("case1", {{"simulation.duration", "20"}, {"control.flocking", "olfati-saber"}}),
      load_scenario_file(test::source_dir() / "scenarios" / "scale" / "case1.yaml",
                         {{"swarm.n_uav", "300"}, {"simulation.duration", "3"}}),
  };
  for (const Scenario& plain : cases) {
    Scenario linked = plain;
    linked.comms.emplace();
    const auto a = bits_of_run(plain);
    const auto b = bits_of_run(linked);
    EXPECT_EQ(a.first, b.first) << plain.name << " " << variant_name(plain.control);
    EXPECT_EQ(a.second, b.second) << plain.name << " " << variant_name(plain.control);
  }
}

TEST(Comms, LossesFollowTheirProbability) {
  // Each message is lost with probability `loss`: the lost share of ~2 x 10^5 messages lies
  // within 4 binomial deviations of it; and a lost message leaves its neighbour out until the
  // next broadcast, so the share of links heard is 1 - loss, within the same bounds.
  const RunResult r = simulate(with_comms("case1", {{"comms.loss", "0.3"}}));
  const LinkCounts& l = r.metrics.links;
  ASSERT_GT(l.sent, 100000);
  const double sd = std::sqrt(0.3 * 0.7 / static_cast<double>(l.sent));
  EXPECT_NEAR(static_cast<double>(l.lost) / static_cast<double>(l.sent), 0.3, 4 * sd);
  EXPECT_NEAR(static_cast<double>(l.heard) / static_cast<double>(l.linked), 0.7, 4 * sd);

  // With distance: (1 - (rho / r)^k) loses the far pairs; a steeper k loses fewer.
  const auto lost_share = [](const char* k) {
    const RunResult run = simulate(with_comms("case1", {{"comms.loss_model", "range-power"},
                                                        {"comms.loss_exponent", k}}));
    return static_cast<double>(run.metrics.links.lost) / static_cast<double>(run.metrics.links.sent);
  };
  const double k1 = lost_share("1"), k4 = lost_share("4"), k50 = lost_share("50");
  EXPECT_GT(k1, k4);
  EXPECT_GT(k4, k50);
  EXPECT_GT(k1, 0.2);   // the mean of rho / r over linked pairs of a flock spaced near d / r = 0.8
  EXPECT_LT(k50, 0.05);
}

TEST(Comms, LatencyAndPeriodSetTheAgeOfWhatIsHeard) {
  // Broadcasts every 4 steps, each arriving 4 steps later: at step k a UAV acts on the
  // broadcast of 4 floor((k - 4) / 4), 4 to 7 steps old, each age as often: a mean of 5.5 steps.
  const Scenario sc = with_comms("case1", {{"comms.period", "0.1"}, {"comms.delay", "0.1"}});
  const RunResult r = simulate(sc);
  const LinkCounts& l = r.metrics.links;
  const double mean_age = l.age_sum / static_cast<double>(l.heard);
  EXPECT_NEAR(mean_age, 5.5 * sc.simulation.dt, 0.02 * 5.5 * sc.simulation.dt);
  // Nothing is lost, and something is heard.
  EXPECT_EQ(l.lost, 0);
  EXPECT_GT(l.heard, 0);

  // A jitter of up to one more period spreads the ages and raises their mean.
  const RunResult jittered = simulate(with_comms("case1", {{"comms.period", "0.1"}, {"comms.delay", "0.1"},
                                                          {"comms.jitter", "0.1"}}));
  const double jittered_age = jittered.metrics.links.age_sum / static_cast<double>(jittered.metrics.links.heard);
  EXPECT_GT(jittered_age, mean_age);
}

TEST(Comms, ATimeoutKeepsNeighboursWhoseMessagesWereLost) {
  // The default timeout leaves a neighbour out once its newest message is lost; one of 1 s
  // keeps acting on its older one: more links heard, older on average.
  const RunResult fresh = simulate(with_comms("case1", {{"comms.loss", "0.5"}}));
  const RunResult kept = simulate(with_comms("case1", {{"comms.loss", "0.5"}, {"comms.timeout", "1"}}));
  const auto share = [](const LinkCounts& l) { return static_cast<double>(l.heard) / static_cast<double>(l.linked); };
  EXPECT_NEAR(share(fresh.metrics.links), 0.5, 0.01);
  EXPECT_GT(share(kept.metrics.links), 0.95);
  EXPECT_EQ(fresh.metrics.links.age_sum, 0.0);  // every message heard is of this step
  EXPECT_GT(kept.metrics.links.age_sum, 0.0);
}

TEST(Comms, PositionFixesHaveTheGpsModelsStatistics) {
  // 2000 UAVs' fixes over 400 steps: fix - truth = bias + white noise, with the bias a
  // Gauss-Markov process of deviation 3 m and correlation time 2 s, and white noise of 1 m.
  Scenario sc = load_scenario_file(test::source_dir() / "scenarios" / "scale" / "case1.yaml",
                                   {{"swarm.n_uav", "2000"}, {"comms.gps.bias", "3"},
                                    {"comms.gps.bias_time", "2"}, {"comms.gps.noise", "1"}});
  SwarmState state = initial_state(sc, 7);
  Workspace ws = make_workspace(sc);
  const std::size_t n = state.uav.size();
  const int steps = 400;
  std::vector<std::vector<double>> error(steps, std::vector<double>(n));  // x error by step, UAV id
  std::vector<std::vector<double>> bias(steps, std::vector<double>(n));
  for (int k = 0; k < steps; ++k) {
    for (std::size_t i = 0; i < n; ++i) bias[static_cast<std::size_t>(k)][i] = state.comms.gps_bias[3 * i];
    step(sc, state, ws);
    // After the step ws holds the perception of the snapshot it started from, in the new slots.
    for (std::size_t s = 0; s < n; ++s) {
      error[static_cast<std::size_t>(k)][state.uav_id(s)] = ws.heard_q[s].x() - ws.q[s].x();
    }
  }
  double sum2 = 0.0, white2 = 0.0;
  for (int k = 0; k < steps; ++k) {
    for (std::size_t i = 0; i < n; ++i) {
      const double e = error[static_cast<std::size_t>(k)][i];
      sum2 += e * e;
      const double w = e - bias[static_cast<std::size_t>(k)][i];
      white2 += w * w;
    }
  }
  const double count = static_cast<double>(steps) * static_cast<double>(n);
  EXPECT_NEAR(std::sqrt(white2 / count), 1.0, 0.01);         // 8 x 10^5 samples
  EXPECT_NEAR(std::sqrt(sum2 / count), std::sqrt(10.0), 0.1);  // the bias's samples are correlated
  // The bias's autocorrelation at lag tau = 2 s (80 steps) is e^-1, at 0.5 s e^-1/4.
  for (const int lag : {20, 80}) {
    double c = 0.0, v = 0.0;
    for (int k = 0; k + lag < steps; ++k) {
      for (std::size_t i = 0; i < n; ++i) {
        c += bias[static_cast<std::size_t>(k)][i] * bias[static_cast<std::size_t>(k + lag)][i];
        v += bias[static_cast<std::size_t>(k)][i] * bias[static_cast<std::size_t>(k)][i];
      }
    }
    EXPECT_NEAR(c / v, std::exp(-lag * sc.simulation.dt / 2.0), 0.03) << lag;
  }
}

TEST(Comms, NoiseOnMessagesHasItsDeviation) {
  // Each received position carries its own noise: what a UAV heard, less the sender's true
  // position when sent (the same step: no latency), has the set deviation on each axis.
  Scenario sc = with_comms("case1", {{"comms.position_noise", "2"}, {"comms.velocity_noise", "0.5"}});
  SwarmState state = initial_state(sc, 1);
  Workspace ws = make_workspace(sc);
  double q2 = 0.0, p2 = 0.0;
  std::size_t count = 0;
  for (int k = 0; k < 200; ++k) {
    const SwarmState before = state;
    step(sc, state, ws);
    const std::size_t n = state.uav.size();
    for (std::size_t s = 0; s < n; ++s) {
      for (std::size_t e = static_cast<std::size_t>(ws.heard.offsets[s]); e < static_cast<std::size_t>(ws.heard.offsets[s + 1]); ++e) {
        const auto t = static_cast<std::size_t>(ws.heard_from[e]);
        const auto at = static_cast<std::size_t>(ws.heard.indices[e]);
        q2 += (ws.heard_q[at] - ws.q[t]).squaredNorm();
        p2 += (ws.heard_p[at] - ws.p[t]).squaredNorm();
        ++count;
      }
    }
  }
  ASSERT_GT(count, 10000u);
  EXPECT_NEAR(std::sqrt(q2 / (3.0 * static_cast<double>(count))), 2.0, 0.04);
  EXPECT_NEAR(std::sqrt(p2 / (3.0 * static_cast<double>(count))), 0.5, 0.01);
}

TEST(Comms, TheDrawsAreTheSameForAnyThreadCountAndAfterAResume) {
  // Everything at once, in a swarm sorted into cells: 1 and 2 threads give the same run, and a
  // state copied at step 30 (or written as a checkpoint and read back) goes on to the same bits.
  const Scenario sc = load_scenario_file(
      test::source_dir() / "scenarios" / "scale" / "case1.yaml",
      {{"swarm.n_uav", "600"}, {"simulation.duration", "2"}, {"comms.loss", "0.2"},
       {"comms.period", "0.1"}, {"comms.delay", "0.05"}, {"comms.jitter", "0.1"}, {"comms.timeout", "0.5"},
       {"comms.extrapolate", "true"}, {"comms.position_noise", "1"}, {"comms.velocity_noise", "0.2"},
       {"comms.gps.noise", "0.5"}, {"comms.gps.bias", "2"}});
  const SwarmState state = test::expect_the_same_bits_on_threads_and_resume(sc, 3, 30, 80);
  ASSERT_FALSE(state.comms.sent.empty());
  ASSERT_FALSE(state.comms.gps_bias.empty());
  const SwarmState copy = test::through_checkpoint(state);
  EXPECT_EQ(copy.seed, state.seed);
  EXPECT_EQ(copy.comms.sent.size(), state.comms.sent.size());
}

TEST(Comms, TheRunCountsWhatTheLinksDid) {
  // A lossy, late run: its summary's counts agree with each other and with the settings.
  const RunResult r = simulate(with_comms("case2", {{"comms.loss", "0.2"}, {"comms.period", "0.2"},
                                                    {"comms.timeout", "0.6"}}));
  const LinkCounts& l = r.metrics.links;
  EXPECT_GT(l.lost, 0);
  EXPECT_LT(l.lost, l.sent);
  EXPECT_LE(l.connected_steps, r.metrics.steps);
  EXPECT_EQ(l.lambda2_steps, r.metrics.steps);  // 20 UAVs: the dense solver at every step
  EXPECT_GE(l.lambda2_min, 0.0);
  EXPECT_LE(l.lambda2_min, l.lambda2_sum / static_cast<double>(l.lambda2_steps));
  // Without the block nothing is counted.
  EXPECT_EQ(simulate(paper("case2", {{"simulation.duration", "1"}})).metrics.links.sent, 0);
}

TEST(Comms, TheHeardGraphsLambdaTwoIsSampledAboveTheDenseSize) {
  // 120 UAVs linked far (r = 40 m) over 40 steps: by the dense solver at every step, or by the
  // sparse one at every 10th; the samples agree with the dense values of their steps.
  const auto run = [](const char* max_n, const char* every) {
    const Scenario sc = load_scenario_file(
        test::source_dir() / "scenarios" / "scale" / "case1.yaml",
        {{"swarm.n_uav", "120"}, {"simulation.duration", "1"}, {"control.r", "40"}, {"comms.period", "0.1"},
         {"comms.timeout", "0.5"},
         {"metrics.lambda2_max_n", max_n}, {"metrics.lambda2_sparse_every", every}});
    SwarmState state = initial_state(sc, 2);
    Workspace ws = make_workspace(sc);
    std::vector<double> values;
    for (int k = 0; k < 40; ++k) {
      step(sc, state, ws);
      values.push_back(ws.links.lambda2_steps > 0 ? ws.links.lambda2_sum : -1.0);
    }
    return values;
  };
  const std::vector<double> dense = run("200", "40"), sampled = run("50", "10");
  EXPECT_GT(*std::max_element(dense.begin(), dense.end()), 0.1);  // connected at some samples
  for (std::size_t k = 0; k < dense.size(); ++k) {
    ASSERT_GE(dense[k], 0.0) << k;
    if (k % 10 == 0) {
      EXPECT_NEAR(sampled[k], dense[k], 1e-7 * std::max(1.0, dense[k])) << k;
    } else {
      EXPECT_EQ(sampled[k], -1.0) << k;
    }
  }
}

TEST(Comms, TheSummaryNamesWhatTheLinksDidOnlyWhereThereAreLinks) {
  const Scenario linked = with_comms("case1", {{"comms.loss", "0.25"}}, "2");
  const RunResult r = simulate(linked);
  const nlohmann::json m = nlohmann::json::parse(summary_json(linked, r)).at("metrics");
  EXPECT_EQ(m.at("links_sent").get<std::int64_t>(), r.metrics.links.sent);
  EXPECT_EQ(m.at("links_lost").get<std::int64_t>(), r.metrics.links.lost);
  EXPECT_DOUBLE_EQ(m.at("links_lost_share").get<double>(),
                   static_cast<double>(r.metrics.links.lost) / static_cast<double>(r.metrics.links.sent));
  EXPECT_DOUBLE_EQ(m.at("links_Lambda").get<double>(),
                   static_cast<double>(r.metrics.links.connected_steps) / static_cast<double>(r.metrics.steps));
  EXPECT_TRUE(m.at("links_mean_age_s").is_number());
  const Scenario plain = paper("case1", {{"simulation.duration", "2"}});
  EXPECT_FALSE(nlohmann::json::parse(summary_json(plain, simulate(plain))).at("metrics").contains("links_sent"));
}

TEST(Comms, BadSettingsAreRefusedWithWhereAndWhy) {
  EXPECT_EQ(test::error_of_document("comms:\n  loss: 1\n"),
            "t.yaml:4:9: comms.loss: 1 is out of range (expected a number in [0, 1))");
  EXPECT_EQ(test::error_of_document("comms:\n  period: 0.03\n"),
            "t.yaml:4:11: comms.period: 0.03 s is not a whole number of steps of simulation.dt = 0.025 s");
  EXPECT_EQ(test::error_of_document("comms:\n  period: 0.1\n  timeout: 0.05\n"),
            "t.yaml:5:12: comms.timeout: 0.05 s is shorter than the broadcast period, 0.1 s (expected "
            "timeout >= period: else every neighbour is dropped between two broadcasts)");
  EXPECT_EQ(test::error_of_document("comms:\n  loss_model: range-powr\n"),
            "t.yaml:4:15: comms.loss_model: `range-powr` is not a choice here (expected one of independent, "
            "range-power; did you mean `range-power`?)");
  EXPECT_EQ(test::error_of_document("comms:\n  gps:\n    bias_tim: 3\n"),
            "t.yaml:5:5: comms.gps.bias_tim: unknown key (expected one of noise, bias, bias_time; did "
            "you mean `bias_time`?)");
  EXPECT_EQ(test::error_of_document("comms:\n  delay: -0.1\n"),
            "t.yaml:4:10: comms.delay: -0.1 is out of range (expected a number >= 0)");
  // Written back whole, and read back to the same scenario.
  const Scenario sc = load_scenario_text(
      "leader: {type: polyline, waypoints: [[0, 0], [100, 0]]}\nobstacles: []\ncomms:\n  loss: 0.25\n"
      "  gps: {bias: 2}\n",
      "t.yaml");
  const std::string text = to_yaml(sc);
  const Scenario back = load_scenario_text(text, "back.yaml");
  ASSERT_TRUE(back.comms);
  EXPECT_EQ(back.comms->loss, 0.25);
  EXPECT_EQ(back.comms->gps.bias, 2.0);
  EXPECT_FALSE(back.comms->timeout);
  EXPECT_EQ(to_yaml(back), text);
  EXPECT_FALSE(load_scenario_text("leader: {type: polyline, waypoints: [[0, 0], [100, 0]]}\nobstacles: []\n",
                                  "t.yaml")
                   .comms);
}

}  // namespace
}  // namespace wingflock
