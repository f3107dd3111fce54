#include "wingflock/run.hpp"

#include <fmt/format.h>

#include <cmath>
#include <string>
#include <type_traits>
#include <variant>
#include <vector>

namespace wingflock {

namespace {

/// "obstacle 2 (sphere at (120, 40, 100) m, radius 15 m)": the index as in the scenario file.
std::string obstacle_text(const std::vector<Obstacle>& obstacles, std::int32_t k) {
  if (k < 0 || static_cast<std::size_t>(k) >= obstacles.size()) return fmt::format("obstacle {}", k);
  return std::visit(
      [&](const auto& o) {
        using T = std::decay_t<decltype(o)>;
        if constexpr (std::is_same_v<T, Sphere>) {
          return fmt::format("obstacle {} (sphere at ({:g}, {:g}, {:g}) m, radius {:g} m)", k,
                             o.center.x(), o.center.y(), o.center.z(), o.radius);
        } else {
          return fmt::format("obstacle {} (cylinder at ({:g}, {:g}) m, radius {:g} m)", k,
                             o.axis.x(), o.axis.y(), o.radius);
        }
      },
      obstacles[static_cast<std::size_t>(k)]);
}

/// "UAV 3", "3 UAVs (3, 7 and 12)", "18 UAVs (0, 1, 2, 3, 4, 5, 6, 7 and 10 more)".
std::string uavs_text(const std::vector<std::int32_t>& uavs) {
  constexpr std::size_t shown = 8;
  if (uavs.size() == 1) return fmt::format("UAV {}", uavs.front());
  std::string out = fmt::format("{} UAVs (", uavs.size());
  const std::size_t listed = uavs.size() > shown + 1 ? shown : uavs.size() - 1;
  for (std::size_t k = 0; k < listed; ++k) out += fmt::format("{}{}", k ? ", " : "", uavs[k]);
  if (listed < uavs.size() - 1) return out + fmt::format(" and {} more)", uavs.size() - listed);
  return out + fmt::format(" and {})", uavs.back());
}

}  // namespace

std::vector<RunWarning> run_warnings(const Scenario& scenario, const RunResult& result) {
  const RunMetrics& m = result.metrics;
  std::vector<RunWarning> out;
  for (const ObstacleIncursions& o : result.incursions) {
    out.push_back({"obstacle",
                   fmt::format("{} entered {}: {} UAV-steps inside from t = {:g} s, {:.3g} m "
                               "deep at most",
                               uavs_text(o.uavs), obstacle_text(scenario.obstacles, o.obstacle),
                               o.uav_steps, o.first_t, o.deepest)});
  }
  if (m.collisions > 0) {
    out.push_back({"collision",
                   fmt::format("{} pair{} of UAVs came closer than {:g} m (metrics.collision_radius) "
                               "at {} step{}; the closest {:.3g} m apart",
                               m.collisions, m.collisions == 1 ? "" : "s",
                               scenario.metrics.collision_radius, m.collision_steps,
                               m.collision_steps == 1 ? "" : "s", m.min_separation)});
  }
  const double last_t = static_cast<double>(m.steps - 1) * scenario.simulation.dt;
  if (m.steps > 0 && last_t >= settle_time_s && !(m.last_connected_t >= settle_time_s)) {
    out.push_back({"disconnected",
                   std::isnan(m.last_connected_t)
                       ? fmt::format("the swarm was never connected (at most {} components)",
                                     m.max_components)
                       : fmt::format("the swarm was never connected after t = {:g} s (last at "
                                     "t = {:g} s; at most {} components)",
                                     settle_time_s, m.last_connected_t, m.max_components)});
  }
  const VehicleParams& v = scenario.vehicle;
  const auto uav_steps = static_cast<double>(m.uav_steps);
  // The limits on the motion itself. The speed command's clamp is left out: it bounds what the
  // autopilot is asked, the airspeed follows over tau_v, and the paper's own runs have it
  // active in 45-53 % of their UAV-steps.
  const struct {
    std::int64_t count;
    std::string what;
  } clamps[] = {
      {m.clamps.speed_state, fmt::format("the airspeed was held into [{:g}, {:g}] m/s", v.v_min, v.v_max)},
      {m.clamps.turn_rate, fmt::format("the turn rate was limited to n_max g / V ({:g} g)", v.n_max)},
      {m.clamps.climb_rate, fmt::format("the climb rate was limited to [{:g}, {:g}] m/s", v.glide_max, v.climb_max)},
  };
  for (const auto& c : clamps) {
    if (uav_steps > 0.0 && static_cast<double>(c.count) > 0.5 * uav_steps) {
      out.push_back({"clamp", fmt::format("{} in {:.1f} % of the UAV-steps: the law asks for more "
                                          "than the vehicle can do most of the time",
                                          c.what, 100.0 * static_cast<double>(c.count) / uav_steps)});
    }
  }
  return out;
}

}  // namespace wingflock
