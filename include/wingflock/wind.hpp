#pragma once
/// Wind (docs/conditions.md): a steady wind plus Dryden turbulence (MIL-F-8785C, its
/// low-altitude forms), each UAV flying through a field of its own. The kinematics become
/// ground velocity = air velocity + wind, with V the airspeed the autopilot holds. A scenario
/// without an `environment:` block, or with still air in it, costs nothing of this.

#include "wingflock/math.hpp"

#include <cstdint>
#include <vector>

namespace wingflock {

/// The turbulence's severity: W20, the wind 20 ft above the ground, of MIL-F-8785C
/// (MIL-HDBK-1797): 15, 30 and 45 knots; sigma_w = 0.1 W20.
enum class Turbulence { none, light, moderate, severe };

struct WindParams {
  Vec3 mean = Vec3::Zero();               ///< steady wind [x, y, h] in the inertial frame [m/s]
  Turbulence turbulence = Turbulence::none;
  /// The altitude whose scale lengths and intensities the turbulence takes [m]: the low-altitude
  /// forms hold below 1000 ft (305 m).
  double altitude = 100.0;
  /// The airspeed at which the UAVs fly through the frozen field [m/s]: with a scale length L,
  /// a gust component's time constant is L / airspeed.
  double airspeed = 10.0;
};

/// The scenario's `environment:` block.
struct EnvironmentParams {
  WindParams wind;
};

/// The turbulence's parameters at an altitude: intensities and scale lengths.
struct DrydenScales {
  double sigma_u = 0.0, sigma_v = 0.0, sigma_w = 0.0;  ///< [m/s]
  double L_u = 0.0, L_v = 0.0, L_w = 0.0;              ///< [m]
};
/// MIL-F-8785C's low-altitude Dryden scales at `altitude` [m] for a severity: L_w = h,
/// L_u = L_v = h / (0.177 + 0.000823 h)^1.2, sigma_w = 0.1 W20, sigma_u = sigma_v =
/// sigma_w / (0.177 + 0.000823 h)^0.4 (h in feet there).
[[nodiscard]] DrydenScales dryden_scales(Turbulence severity, double altitude);

/// Each UAV's turbulence filter (5 numbers by UAV id: u's state, v's two, w's two); part of
/// SwarmState, empty without turbulence.
struct WindState {
  std::vector<double> filter;
};

}  // namespace wingflock
