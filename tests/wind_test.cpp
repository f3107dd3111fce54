// Wind (include/wingflock/wind.hpp): still air at the defaults, a steady wind's drift, the
// Dryden turbulence's scales, variance and autocorrelation, and the determinism of its draws.

#include "wingflock/run.hpp"
#include "wingflock/scenario_io.hpp"

#include "test_support.hpp"
#include "../src/environment.hpp"

#include <cmath>

namespace wingflock {
namespace {

Scenario paper(std::vector<Override> overrides) {
  return load_scenario_file(test::paper_scenario("case1"), overrides);
}

TEST(Wind, StillAirAtTheDefaultsIsTheSameBitsAsNone) {
  for (const char* n : {"20", "300"}) {
    const Scenario plain = paper({{"simulation.duration", "10"}, {"swarm.n_uav", n}});
    Scenario still = plain;
    still.environment.emplace();
    const RunResult a = simulate(plain), b = simulate(still);
    EXPECT_EQ(a.state_hash, b.state_hash) << n;
    ASSERT_EQ(a.series.size(), b.series.size());
    for (std::size_t k = 0; k < a.series.size(); ++k) {
      ASSERT_EQ(test::bits_of(a.series[k]), test::bits_of(b.series[k])) << n << " step " << k;
    }
  }
}

TEST(Wind, ASteadyWindDriftsEveryUavByItsVelocity) {
  // A law that does not read velocities (normal flocking without its velocity terms, no
  // neighbour within r of another, no obstacles): the same commands with wind and without, so
  // one step leaves the same airspeed, heading and climb rate, and moves each UAV w dt further.
  const std::vector<Override> common{{"control.flocking", "normal"}, {"control.normal.c1", "0"},
                                     {"control.normal.c4", "0"}, {"control.avoidance", "apf"},
                                     {"control.r", "0.5"}, {"control.d", "0.4"}, {"control.s_min", "0.1"},
                                     {"metrics.collision_radius", "0.1"}};
  std::vector<Override> blowing = common;
  blowing.push_back({"environment.wind.mean", "[3, -2, 0.5]"});
  Scenario still = paper(common), windy = paper(blowing);
  still.obstacles.clear();
  windy.obstacles.clear();
  SwarmState a = initial_state(still, 4), b = initial_state(windy, 4);
  Workspace wa = make_workspace(still), wb = make_workspace(windy);
  step(still, a, wa);
  step(windy, b, wb);
  const double dt = still.simulation.dt;
  for (std::size_t k = 0; k < a.uav.size(); ++k) {
    EXPECT_EQ(a.uav[k].V, b.uav[k].V);
    EXPECT_EQ(a.uav[k].psi, b.uav[k].psi);
    EXPECT_EQ(a.uav[k].hdot, b.uav[k].hdot);
    EXPECT_NEAR(b.uav[k].x - a.uav[k].x, 3.0 * dt, 1e-12);
    EXPECT_NEAR(b.uav[k].y - a.uav[k].y, -2.0 * dt, 1e-12);
    EXPECT_NEAR(b.uav[k].h - a.uav[k].h, 0.5 * dt, 1e-12);
    // And the sensed velocity, which the laws read, is the ground velocity.
    EXPECT_NEAR((wb.p[k] - wa.p[k] - Vec3(3.0, -2.0, 0.5)).norm(), 0.0, 1e-12);
  }
}

TEST(Wind, DrydenScalesAreMilF8785CsLowAltitudeForms) {
  // At 100 m (328.1 ft), moderate (W20 = 30 kt): sigma_w = 0.1 W20 = 1.5433 m/s,
  // sigma_u = sigma_w / (0.177 + 0.000823 h)^0.4 = 2.1298 m/s, L_u = h / (...)^1.2 = 262.79 m.
  const DrydenScales d = dryden_scales(Turbulence::moderate, 100.0);
  EXPECT_NEAR(d.sigma_w, 1.54333, 1e-5);
  EXPECT_NEAR(d.sigma_u, 2.12976, 1e-5);
  EXPECT_EQ(d.sigma_v, d.sigma_u);
  EXPECT_NEAR(d.L_u, 262.794, 1e-3);
  EXPECT_EQ(d.L_v, d.L_u);
  EXPECT_EQ(d.L_w, 100.0);
  EXPECT_EQ(dryden_scales(Turbulence::none, 100.0).sigma_u, 0.0);
  EXPECT_NEAR(dryden_scales(Turbulence::severe, 100.0).sigma_w / dryden_scales(Turbulence::light, 100.0).sigma_w, 3.0, 1e-12);
}

TEST(Wind, TurbulenceHasTheDrydenVarianceAndAutocorrelation) {
  // 4000 UAVs' filters over 60 s from their stationary start: each component's variance is
  // sigma^2, and its autocorrelation at lag tau is exp(-tau / T) for u (first order) and
  // (1 - tau / (2 T)) exp(-tau / T) for v and w (the second-order form), T = L / V.
  const Scenario sc = paper({{"environment.wind.turbulence", "severe"}, {"environment.wind.altitude", "50"},
                             {"environment.wind.airspeed", "12"}});
  const DrydenScales d = dryden_scales(Turbulence::severe, 50.0);
  const auto filters = detail::gust_filters(sc);
  const std::size_t n = 4000;
  const int steps = 2400;
  SwarmState state;
  state.seed = 11;
  state.wind.filter = detail::initial_turbulence(sc, state.seed, n);
  Workspace ws;
  // gusts[c][k][i]: component c of UAV i at step k, every 8th step kept.
  const int every = 8;
  std::vector<std::vector<std::vector<double>>> gusts(3, std::vector<std::vector<double>>(steps / every, std::vector<double>(n)));
  for (int k = 0; k < steps; ++k) {
    if (k % every == 0) {
      for (std::size_t i = 0; i < n; ++i) {
        const double* f = state.wind.filter.data() + 5 * i;
        const auto kk = static_cast<std::size_t>(k / every);
        gusts[0][kk][i] = filters[0].c[0] * f[0];
        gusts[1][kk][i] = filters[1].c[0] * f[1] + filters[1].c[1] * f[2];
        gusts[2][kk][i] = filters[2].c[0] * f[3] + filters[2].c[1] * f[4];
      }
    }
    state.step = k + 1;
    detail::commit_wind(sc, state, ws);
  }
  const double dt = sc.simulation.dt * every;
  const double sigma[3] = {d.sigma_u, d.sigma_v, d.sigma_w};
  const double T[3] = {d.L_u / 12.0, d.L_v / 12.0, d.L_w / 12.0};
  const std::size_t samples = gusts[0].size();
  for (int c = 0; c < 3; ++c) {
    double var = 0.0;
    for (const auto& at : gusts[static_cast<std::size_t>(c)]) {
      for (const double g : at) var += g * g;
    }
    var /= static_cast<double>(samples * n);
    EXPECT_NEAR(std::sqrt(var), sigma[c], 0.03 * sigma[c]) << c;
    for (const std::size_t lag : {std::size_t{5}, std::size_t{25}, std::size_t{75}}) {
      double cov = 0.0, v0 = 0.0;
      for (std::size_t k = 0; k + lag < samples; ++k) {
        for (std::size_t i = 0; i < n; ++i) {
          cov += gusts[static_cast<std::size_t>(c)][k][i] * gusts[static_cast<std::size_t>(c)][k + lag][i];
          v0 += gusts[static_cast<std::size_t>(c)][k][i] * gusts[static_cast<std::size_t>(c)][k][i];
        }
      }
      const double tau = static_cast<double>(lag) * dt;
      const double model = c == 0 ? std::exp(-tau / T[c]) : (1.0 - tau / (2.0 * T[c])) * std::exp(-tau / T[c]);
      EXPECT_NEAR(cov / v0, model, 0.04) << "component " << c << " lag " << tau << " s";
    }
  }
}

TEST(Wind, TurbulentRunsAreTheSameForAnyThreadCountAndAfterAResume) {
  const Scenario sc = load_scenario_file(
      test::source_dir() / "scenarios" / "scale" / "case1.yaml",
      {{"swarm.n_uav", "600"}, {"environment.wind.mean", "[2, 1, 0]"},
       {"environment.wind.turbulence", "moderate"}, {"comms.period", "0.1"}, {"comms.loss", "0.1"}});
  const SwarmState state = test::expect_the_same_bits_on_threads_and_resume(sc, 5, 20, 60);
  ASSERT_EQ(state.wind.filter.size(), 5u * 600u);
  EXPECT_EQ(test::through_checkpoint(state).wind.filter, state.wind.filter);
}

TEST(Wind, BadSettingsAreRefusedWithWhereAndWhy) {
  EXPECT_EQ(test::error_of_document("environment:\n  wind:\n    altitude: 400\n"),
            "t.yaml:5:15: environment.wind.altitude: 400 is out of range (expected a number in [3, 305] "
            "(MIL-F-8785C's low-altitude forms, 10 to 1000 ft))");
  EXPECT_EQ(test::error_of_document("environment:\n  wind:\n    turbulence: moderat\n"),
            "t.yaml:5:17: environment.wind.turbulence: `moderat` is not a choice here (expected one of "
            "none, light, moderate, severe; did you mean `moderate`?)");
  EXPECT_EQ(test::error_of_document("environment:\n  wind:\n    mean: [1, 2]\n"),
            "t.yaml:5:11: environment.wind.mean: a list of 2 given (expected a list of 3 numbers [x, y, h])");
  EXPECT_EQ(test::error_of_document("environment:\n  wnd: {}\n"),
            "t.yaml:4:3: environment.wnd: unknown key (expected one of wind; did you mean `wind`?)");
  const Scenario sc = load_scenario_text(
      "leader: {type: polyline, waypoints: [[0, 0], [100, 0]]}\nobstacles: []\n"
      "environment: {wind: {mean: [3, 0, 0], turbulence: light}}\n",
      "t.yaml");
  const Scenario back = load_scenario_text(to_yaml(sc), "back.yaml");
  ASSERT_TRUE(back.environment);
  EXPECT_EQ(back.environment->wind.mean, Vec3(3, 0, 0));
  EXPECT_EQ(back.environment->wind.turbulence, Turbulence::light);
  EXPECT_EQ(to_yaml(back), to_yaml(sc));
}

}  // namespace
}  // namespace wingflock
