#pragma once
// Internal: the wind of the step (include/wingflock/wind.hpp): sensed as part of each UAV's
// ground velocity, drifting it in the advance, its turbulence filters stepped in the commit.

#include "wingflock/simulation.hpp"

#include <array>
#include <cstdint>
#include <vector>

namespace wingflock::detail {

/// Whether the wind of an environment is not still air: a non-zero mean or turbulence.
[[nodiscard]] bool blows(const EnvironmentParams& environment);
/// Whether the scenario has any wind. Inline: the step asks at every sense.
[[nodiscard]] inline bool blows(const Scenario& scenario) {
  return scenario.environment && blows(*scenario.environment);
}

/// One Dryden component as an exact discrete-time linear filter of two states driven by unit
/// normals (u's first-order form uses the first state only): x_k+1 = phi x_k + chol w_k,
/// gust = c . x, stationary at variance sigma^2 from x_0 = start w_0.
struct GustFilter {
  std::array<double, 4> phi{};    ///< row-major 2 x 2
  std::array<double, 4> chol{};   ///< lower triangle of the step noise's covariance, row-major
  std::array<double, 4> start{};  ///< lower triangle of the stationary covariance, row-major
  std::array<double, 2> c{};      ///< output weights
};
/// The filters of u (first order: time constant L_u / V), v and w (the second-order Dryden
/// form (1 + sqrt(3) T s) / (1 + T s)^2, T = L / V), for the scenario's wind and dt.
[[nodiscard]] std::array<GustFilter, 3> gust_filters(const Scenario& scenario);

/// The turbulence filters at t = 0 (5 a UAV, by id), drawn from their stationary
/// distribution; empty without turbulence.
[[nodiscard]] std::vector<double> initial_turbulence(const Scenario& scenario, std::uint64_t seed,
                                                     std::size_t n);

/// The wind at each slot's UAV at t_k into ws.wind, added to ws.p (the sensed velocity becomes
/// the ground velocity). The gusts are along the UAV's heading (u), across it (v) and up (w).
void sense_wind(const Scenario& scenario, const SwarmState& state, Workspace& ws);

/// The turbulence filters of t_k+1 (`state.step` already k + 1).
void commit_wind(const Scenario& scenario, SwarmState& state, Workspace& ws);

}  // namespace wingflock::detail
