#include "wingflock/scenario.hpp"

#include <cmath>

namespace wingflock {

std::int64_t SimulationParams::steps() const {
  return static_cast<std::int64_t>(std::llround(duration / dt));
}

std::vector<Obstacle> Scenario::paper_case1_obstacles() {
  return {Cylinder{{200.0, 30.0}, 8.0, {}, {}}, Cylinder{{200.0, -30.0}, 8.0, {}, {}}};
}

void scale_geometry(Scenario& s, double factor) {
  for (Vec3* corner : {&s.swarm.init.box_min, &s.swarm.init.box_max}) {
    corner->x() *= factor;
    corner->y() *= factor;
  }
  if (auto* poly = std::get_if<PolylineTrajectory>(&s.leader)) {
    for (Vec2& w : poly->waypoints) w *= factor;
    for (AltitudeStep& step : poly->altitude_steps) step.t *= factor;
  } else {
    auto& harmonic = std::get<HarmonicTrajectory>(s.leader);
    for (HarmonicAxis* axis : {&harmonic.x, &harmonic.y}) {
      axis->offset *= factor;
      for (HarmonicTerm& term : axis->terms) term.amp *= factor;
    }
    // Same speeds on a path `factor` times larger: every frequency slows down by `factor`.
    for (HarmonicAxis* axis : {&harmonic.x, &harmonic.y, &harmonic.h}) {
      for (HarmonicTerm& term : axis->terms) term.omega /= factor;
    }
  }
  for (Obstacle& o : s.obstacles) {
    if (auto* c = std::get_if<Cylinder>(&o)) {
      c->axis *= factor;
      c->radius *= factor;
    } else {
      auto& sphere = std::get<Sphere>(o);
      sphere.center.x() *= factor;
      sphere.center.y() *= factor;
      sphere.radius *= factor;
    }
  }
}

const char* to_string(Integrator m) { return m == Integrator::rk4 ? "rk4" : "euler"; }

const char* to_string(FailureMode m) {
  switch (m) {
    case FailureMode::silent: return "silent";
    case FailureMode::frozen: return "frozen";
    case FailureMode::lost: return "lost";
  }
  return "?";
}

const char* method_preset(const FlockingLaw& flocking, const AvoidanceLaw& avoidance) {
  const std::string_view f = flocking.name, a = avoidance.name;
  if (f == "normal" && a == "apf") return "normal";
  if (f == "altitude-consensus" && a == "lm-apf") return "proposed";
  return nullptr;
}

std::string variant_name(const FlockingLaw& flocking, const AvoidanceLaw& avoidance) {
  if (const char* preset = method_preset(flocking, avoidance)) return preset;
  return std::string(flocking.name) + "+" + avoidance.name;
}

std::string variant_name(const ControlParams& control) {
  if (control.flocking == &external_law() && control.external) {
    return control.external->name() + "+" + control.avoidance->name;
  }
  return variant_name(*control.flocking, *control.avoidance);
}

}  // namespace wingflock
