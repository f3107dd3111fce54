#pragma once
/// UAVs that fail (docs/conditions.md): one that falls silent keeps flying and sends nothing;
/// one whose autopilot freezes holds the command of the step it failed at from then on; one
/// that is lost leaves the swarm. By a list, or drawn at random at a rate. A scenario without
/// a `failures:` block costs nothing of this.

#include "wingflock/vehicle.hpp"

#include <cstdint>
#include <limits>
#include <vector>

namespace wingflock {

enum class FailureMode : std::uint8_t {
  silent,  ///< keeps flying on its own law, sends nothing: its neighbours lose it
  frozen,  ///< its autopilot holds its last command; it still sends
  lost,    ///< leaves the swarm: flies no further step, is in no metric from then on
};

/// One UAV failing at a time.
struct FailureEvent {
  std::int64_t uav = 0;  ///< the UAV (its index in the initial draw)
  double t = 0.0;        ///< when [s]
  FailureMode mode = FailureMode::silent;
};

/// Failures drawn at random: each UAV fails in this mode after an exponential time of this
/// rate (memoryless), independently.
struct RandomFailures {
  FailureMode mode = FailureMode::silent;
  double rate = 0.0;  ///< per UAV and second [1/s]
};

/// The scenario's `failures:` block. A UAV fails at most once: at the earliest of its events
/// and random draws.
struct FailureParams {
  std::vector<FailureEvent> events;
  std::vector<RandomFailures> random;
};

/// Who fails when (by UAV id; drawn at t = 0 from the run's seed), and the commands frozen
/// autopilots hold (part of SwarmState; empty without failures). Its size is the swarm's at
/// the start, whatever UAVs were lost since.
struct FailureState {
  std::vector<double> at;                 ///< (n) when each UAV fails [s]; infinity: never
  std::vector<FailureMode> mode;          ///< (n) how
  std::vector<Command> held;              ///< (n) a frozen autopilot's command; NaN V_c: none yet
};

}  // namespace wingflock
