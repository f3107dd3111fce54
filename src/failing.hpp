#pragma once
// Internal: failing UAVs in the step (include/wingflock/failures.hpp).

#include "wingflock/simulation.hpp"

#include <cmath>
#include <cstdint>

namespace wingflock::detail {

/// Who fails when and how, drawn from the seed: empty without failures.
[[nodiscard]] FailureState initial_failures(const Scenario& scenario, std::uint64_t seed, std::size_t n);

/// Whether UAV `id` of the state has failed in `mode` by the state's time.
[[nodiscard]] inline bool failed(const SwarmState& state, std::size_t id, FailureMode mode) {
  return !state.failures.at.empty() && state.failures.at[id] <= state.t && state.failures.mode[id] == mode;
}

/// Whether a UAV of the scenario may fall silent.
[[nodiscard]] bool may_fall_silent(const FailureParams& failures);

/// Whether the step perceives (src/perceive.hpp): under comms, or where a UAV may fall silent
/// (with perfect links otherwise). Inline: the step asks at every stage.
[[nodiscard]] inline bool perceives(const Scenario& scenario) {
  return scenario.comms || (scenario.failures && may_fall_silent(*scenario.failures));
}

/// The links the step perceives through: the scenario's, else perfect ones.
[[nodiscard]] const CommsParams& links_of(const Scenario& scenario);

/// Takes the UAVs lost by the state's time out of its slots (they fly no step from t_k on),
/// and drops the anchors where it took any.
void leave_lost(SwarmState& state);

/// The commands of the UAVs whose autopilots froze at this step become the ones they hold.
void commit_failures(SwarmState& state, const Workspace& ws);

}  // namespace wingflock::detail
