#include "failing.hpp"

#include "streams.hpp"

#include <algorithm>
#include <limits>
#include <numeric>

namespace wingflock::detail {

FailureState initial_failures(const Scenario& scenario, std::uint64_t seed, std::size_t n) {
  FailureState f;
  if (!scenario.failures) return f;
  constexpr double never = std::numeric_limits<double>::infinity();
  f.at.assign(n, never);
  f.mode.assign(n, FailureMode::silent);
  f.held.assign(n, Command{std::numeric_limits<double>::quiet_NaN(), 0.0, 0.0});
  const auto fail = [&](std::size_t id, double t, FailureMode mode) {
    if (t < f.at[id]) {
      f.at[id] = t;
      f.mode[id] = mode;
    }
  };
  for (const FailureEvent& e : scenario.failures->events) fail(static_cast<std::size_t>(e.uav), e.t, e.mode);
  const std::vector<RandomFailures>& random = scenario.failures->random;
  for (std::size_t k = 0; k < random.size(); ++k) {
    if (random[k].rate <= 0.0) continue;
    for (std::size_t id = 0; id < n; ++id) {
      const double u = uniform(draw(seed, Stream::failure, id, k)[0]);  // in (0, 1]
      fail(id, -std::log(u) / random[k].rate, random[k].mode);
    }
  }
  return f;
}

bool may_fall_silent(const FailureParams& f) {
  return std::any_of(f.events.begin(), f.events.end(), [](const FailureEvent& e) { return e.mode == FailureMode::silent; }) ||
         std::any_of(f.random.begin(), f.random.end(),
                     [](const RandomFailures& r) { return r.mode == FailureMode::silent && r.rate > 0.0; });
}

const CommsParams& links_of(const Scenario& scenario) {
  static const CommsParams perfect;
  return scenario.comms ? *scenario.comms : perfect;
}

void leave_lost(SwarmState& state) {
  const std::size_t n = state.uav.size();
  const auto lost = [&](std::size_t s) { return failed(state, state.uav_id(s), FailureMode::lost); };
  std::size_t kept = 0;
  while (kept < n && !lost(kept)) ++kept;
  if (kept == n) return;  // most steps
  if (state.id.empty()) {
    state.id.resize(n);
    std::iota(state.id.begin(), state.id.end(), 0);
  }
  for (std::size_t s = kept; s < n; ++s) {
    if (lost(s)) continue;
    state.uav[kept] = state.uav[s];
    state.nu[kept] = state.nu[s];
    state.id[kept] = state.id[s];
    ++kept;
  }
  state.uav.resize(kept);
  state.nu.resize(kept);
  state.id.resize(kept);
  state.anchor.clear();  // the next sense sorts the swarm into cells again
  state.anchor_key = 0;
}

void commit_failures(SwarmState& state, const Workspace& ws) {
  if (ws.freezing.empty()) return;
  for (std::size_t s = 0; s < ws.freezing.size(); ++s) {
    if (std::isnan(ws.freezing[s].V_c)) continue;
    Command& held = state.failures.held[state.uav_id(s)];
    if (std::isnan(held.V_c)) held = ws.freezing[s];
  }
}

}  // namespace wingflock::detail
