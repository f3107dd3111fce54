#pragma once
// Internal: the step's perceive stage under scenario.comms (include/wingflock/comms.hpp).

#include "wingflock/simulation.hpp"

#include <cstdint>
#include <vector>

namespace wingflock::detail {

/// Steps between broadcasts: comms.period / dt, at least 1.
[[nodiscard]] std::int64_t broadcast_every(const Scenario& scenario);

/// The GPS biases at t = 0 (3 n, by UAV id), drawn from the stationary distribution; empty
/// where the scenario has no comms or no GPS bias.
[[nodiscard]] std::vector<double> initial_gps_bias(const Scenario& scenario, std::uint64_t seed,
                                                   std::size_t n);

/// What each UAV acts on at t_k, after sense: its own position fix, and the newest message it
/// has from each neighbour that is not older than the timeout (ws.heard_q, ws.heard_p,
/// ws.heard); the broadcast of t_k, if one is sent, in ws.outgoing; the step's link counts in
/// ws.links. Reads the state only.
void perceive(const Scenario& scenario, const SwarmState& state, Workspace& ws);

/// The links' part of the commit to t_k+1: the broadcast of t_k joins the state's, those too
/// old to be acted on at t_k+1 leave, and the GPS biases step on.
void commit_links(const Scenario& scenario, SwarmState& state, Workspace& ws);

}  // namespace wingflock::detail
