#include "wingflock/scenario.hpp"

#include <cmath>

namespace wingflock {

std::int64_t SimulationParams::steps() const {
  return static_cast<std::int64_t>(std::llround(duration / dt));
}

std::vector<Obstacle> Scenario::paper_case1_obstacles() {
  return {Cylinder{{200.0, 30.0}, 8.0, {}, {}}, Cylinder{{200.0, -30.0}, 8.0, {}, {}}};
}

const char* to_string(FlockingMethod m) {
  return m == FlockingMethod::normal ? "normal" : "altitude-consensus";
}

const char* to_string(AvoidanceMethod m) { return m == AvoidanceMethod::apf ? "apf" : "lm-apf"; }

const char* to_string(Integrator m) { return m == Integrator::rk4 ? "rk4" : "euler"; }

const char* method_preset(const ControlParams& control) {
  if (control.flocking == FlockingMethod::normal && control.avoidance == AvoidanceMethod::apf) {
    return "normal";
  }
  if (control.flocking == FlockingMethod::altitude_consensus &&
      control.avoidance == AvoidanceMethod::lm_apf) {
    return "proposed";
  }
  return "custom";
}

}  // namespace wingflock
