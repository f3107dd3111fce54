#include "wingflock/run.hpp"

#include "wingflock/scenario_io.hpp"

#include "test_support.hpp"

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
      const auto check = [&](const SwarmState& s, const Workspace& ws) {
        ++snapshots;
        for (std::size_t i = 0; i < s.uav.size(); ++i) {
          const VehicleState& v = s.uav[i];
          ASSERT_TRUE(std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.h) &&
                      std::isfinite(v.psi) && std::isfinite(s.nu[i]));
          ASSERT_TRUE(test::within_bands(vp, v)) << "UAV " << i << " at t = " << s.t;
          ASSERT_GE(ws.command[i].V_c, vp.v_min);
          ASSERT_LE(ws.command[i].V_c, vp.v_max);
          ASSERT_GE(s.nu[i], sc.control.lm_apf.nu_min);
          ASSERT_LE(s.nu[i], sc.control.lm_apf.nu_max);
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
  // Not the paper's digits (SPEC 6), but the same order: metres, not tens of metres.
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

TEST(Run, GoldenStateHash) {
  // The final state of case 1, proposed method, seed 1, 10 s, hashed bit for bit. It changes
  // when the numerics change (on purpose or not) or on a libm whose sin/cos differ in the last
  // bit. After a deliberate change, update it from `wingflock run ... --set
  // simulation.duration=10` (summary.json, "state_hash") and say why in the commit.
  const Scenario sc = load_scenario_file(test::paper_scenario("case1"),
                                         {{"simulation.duration", "10"}});
  EXPECT_EQ(simulate(sc).state_hash, 13619581419806212595ull);
}

}  // namespace
}  // namespace wingflock
