// A flocking law given in code (`external`, the Python package's controllers)
// runs through the same step as the built-in laws.
#include "wingflock/run.hpp"
#include "wingflock/scenario_io.hpp"

#include "test_support.hpp"

#include <stdexcept>

namespace wingflock {
namespace {

using test::bits_of;
using test::paper_scenario;

/// Asks the built-in law `method` for every UAV, from the rows it is given, and counts calls.
class BuiltInByRows : public SwarmLaw {
 public:
  BuiltInByRows(ControlParams params, const FlockingLaw* method) : params_(std::move(params)) {
    params_.flocking = method;
    params_.external = nullptr;
  }
  std::string name() const override { return "by-rows"; }
  void accelerate(const SwarmInputs& in, std::span<Vec3> u) const override {
    ++calls;
    last_step = in.step;
    EXPECT_EQ(in.t, static_cast<double>(in.step) * 0.025);
    for (std::size_t i = 0; i < u.size(); ++i) {
      u[i] = flocking_acceleration(params_, in.kin, in.graph, in.leader, i);
    }
  }
  mutable std::int64_t calls = 0;
  mutable std::int64_t last_step = -1;

 private:
  ControlParams params_;
};

Scenario with_external(Scenario sc, std::shared_ptr<const SwarmLaw> law) {
  sc.control.flocking = &external_law();
  sc.control.external = std::move(law);
  return sc;
}

TEST(ExternalLaw, AskedOnceAStepItGivesTheBitsOfTheLawItComputes) {
  // The law answers for the whole swarm once a step from the graph's rows; the step adds the
  // avoidance term and commands the autopilot as for a built-in law, so the run is the built-in
  // law's bit for bit: the paper's size (whose built-in laws take the pass over the pairs) and
  // a swarm kept in cell order.
  for (const int n : {20, 400}) {
    for (const FlockingLaw* method : {&flocking_law("normal"), &flocking_law("altitude-consensus")}) {
      Scenario sc = load_scenario_file(paper_scenario("case1"),
                                       {{"swarm.n_uav", std::to_string(n)},
                                        {"simulation.duration", "5"}});
      sc.control.flocking = method;
      const auto law = std::make_shared<BuiltInByRows>(sc.control, method);
      const Scenario given = with_external(sc, law);
      validate_scenario(given);
      const RunResult built_in = simulate(sc), external = simulate(given);
      const std::string what = std::to_string(n) + " UAVs, " + method->name;
      EXPECT_EQ(external.state_hash, built_in.state_hash) << what;
      EXPECT_EQ(bits_of(external.series.back()), bits_of(built_in.series.back())) << what;
      EXPECT_EQ(law->calls, sc.simulation.steps()) << what;
      EXPECT_EQ(law->last_step, sc.simulation.steps() - 1) << what;
      EXPECT_EQ(variant_name(given.control), "by-rows+" + std::string(sc.control.avoidance->name));
    }
  }
}

class Throws : public SwarmLaw {
 public:
  std::string name() const override { return "throws"; }
  void accelerate(const SwarmInputs& in, std::span<Vec3> u) const override {
    if (in.step == 7) throw std::runtime_error("the law failed");
    if (in.step % 2 == 0) std::fill(u.begin(), u.end(), Vec3(0.0, 0.0, 0.1));  // else zero
  }
};

TEST(ExternalLaw, WhatTheLawThrowsEndsTheRunAsItWas) {
  const Scenario sc = with_external(load_scenario_file(paper_scenario("case1")),
                                    std::make_shared<Throws>());
  SwarmState state = initial_state(sc, 1);
  Workspace ws = make_workspace(sc);
  for (int k = 0; k < 7; ++k) step(sc, state, ws);
  const SwarmState before = state;
  EXPECT_THROW(step(sc, state, ws), std::runtime_error);
  EXPECT_EQ(hash_state(state), hash_state(before));
  EXPECT_EQ(state.step, 7);
  EXPECT_THROW((void)simulate(sc), std::runtime_error);
}

TEST(ExternalLaw, AFileCanNameItButNotGiveIt) {
  std::string text = test::slurp(paper_scenario("case1"));
  const std::string named = "flocking: altitude-consensus";
  text.replace(text.find(named), named.size(), "flocking: external");
  try {
    (void)load_scenario_text(text, "t.yaml");
    FAIL() << "accepted";
  } catch (const ScenarioError& e) {
    EXPECT_EQ(e.source, "t.yaml");
    EXPECT_EQ(e.line, 38);
    EXPECT_EQ(e.column, 13);
    EXPECT_EQ(e.key, "control.flocking");
    EXPECT_EQ(e.problem, "`external` is a law given in code (from Python: "
                         "wingflock.run(..., flocking=a_function)), and none is given");
    EXPECT_EQ(std::string(e.what()), "t.yaml:38:13: control.flocking: " + e.problem);
  }
  // A law given in code with another law named is refused too.
  Scenario sc;
  sc.control.external = std::make_shared<Throws>();
  EXPECT_THROW(validate_scenario(sc), ScenarioError);
  // The resolved form names it.
  EXPECT_NE(to_yaml(with_external(Scenario{}, std::make_shared<Throws>())).find("flocking: external"),
            std::string::npos);
}

}  // namespace
}  // namespace wingflock
