#pragma once
/// Communication between the UAVs as it is, not as the paper assumes it (docs/conditions.md):
/// a UAV acts on the last message it received from each neighbour, not on the neighbour's true
/// state. Messages are broadcast every `period`, reach the UAVs within r when sent, each one
/// lost by chance, delivered after a latency, with noise on what they carry; a UAV knows its
/// own position through a GPS with white noise and a drifting bias. A scenario without a
/// `comms:` block has perfect instant links and costs nothing of this.

#include "wingflock/math.hpp"
#include "wingflock/neighbors.hpp"

#include <algorithm>
#include <cstdint>
#include <limits>
#include <optional>
#include <vector>

namespace wingflock {

/// How the chance that a message arrives falls with the distance rho between the UAVs.
enum class LossModel {
  independent,  ///< every message arrives with probability 1 - loss
  range_power,  ///< with probability (1 - loss) (1 - (rho / r)^k), k = loss_exponent
};

/// A UAV's own position fix: truth + bias + white noise, each axis. The bias is a first-order
/// Gauss-Markov process (b' = -b / tau + white), stationary from t = 0 at the given deviation.
struct GpsParams {
  double noise = 0.0;       ///< standard deviation of the white noise, each axis [m]
  double bias = 0.0;        ///< stationary standard deviation of the bias, each axis [m]
  double bias_time = 60.0;  ///< correlation time tau of the bias [s]
};

/// The links (the scenario's `comms:` block). At its defaults every message is sent at every
/// step, arrives at once, exact, and nothing is lost: the same bits as no block at all.
struct CommsParams {
  double period = 0.0;          ///< seconds between broadcasts, a whole number of steps; 0: every step
  double delay = 0.0;           ///< latency of every message [s]
  double jitter = 0.0;          ///< extra latency, uniform in [0, jitter] per message [s]
  /// A message is acted on while younger than this [s]; a neighbour with no such message is
  /// left out. None: period + delay + jitter, so that each message serves until the next
  /// broadcast's would have arrived, and a lost one leaves its neighbour out until then.
  std::optional<double> timeout;
  bool extrapolate = false;     ///< carry a message's position forward by its velocity to now
  double loss = 0.0;            ///< probability that a message is lost, in [0, 1)
  LossModel loss_model = LossModel::independent;
  double loss_exponent = 2.0;   ///< k of LossModel::range_power
  double position_noise = 0.0;  ///< standard deviation on each axis of a received position [m]
  double velocity_noise = 0.0;  ///< standard deviation on each axis of a received velocity [m/s]
  GpsParams gps;                ///< each UAV's own position fix
};

/// One broadcast: what every UAV sent at a step, and to whom it arrived when. By UAV id, so
/// that the slots' order, which the step may change, changes nothing.
struct Broadcast {
  std::int64_t step = 0;           ///< sent at t = step dt
  std::vector<double> q;           ///< (3 n) each sender's position fix [m]
  std::vector<double> p;           ///< (3 n) each sender's velocity [m/s]
  /// Row i: the senders within r of receiver i when sent, ascending (the true graph's row).
  NeighborGraph from;
  /// (per entry of `from`) the steps after `step` at which the message arrived; -1: lost
  std::vector<std::int32_t> arrives;
};

/// What the links keep between steps (part of SwarmState).
struct CommsState {
  std::vector<Broadcast> sent;  ///< the broadcasts not yet older than the timeout, oldest first
  std::vector<double> gps_bias; ///< (3 n, by UAV id; empty: none yet) each UAV's GPS bias [m]
};

/// What the links did over some steps, summed.
struct LinkCounts {
  std::int64_t sent = 0;     ///< messages sent to a UAV within r (one per sender and receiver)
  std::int64_t lost = 0;     ///< of those, lost
  std::int64_t linked = 0;   ///< ordered pairs within r, summed over the steps (the true graph)
  std::int64_t heard = 0;    ///< ordered pairs a UAV acted on (a fresh message), over the steps
  double age_sum = 0.0;      ///< the ages of the messages acted on, summed [s]
  /// Steps whose graph of the links heard (a pair linked if either UAV heard the other) was
  /// connected.
  std::int64_t connected_steps = 0;
  /// lambda2 of that graph, summed over the steps it was computed (as the true graph's: every
  /// step by the dense solver up to metrics.lambda2_max_n UAVs, else sampled), and its smallest
  double lambda2_sum = 0.0;
  double lambda2_min = std::numeric_limits<double>::infinity();
  std::int64_t lambda2_steps = 0;

  LinkCounts& operator+=(const LinkCounts& o) {
    sent += o.sent;
    lost += o.lost;
    linked += o.linked;
    heard += o.heard;
    age_sum += o.age_sum;
    connected_steps += o.connected_steps;
    lambda2_sum += o.lambda2_sum;
    lambda2_min = std::min(lambda2_min, o.lambda2_min);
    lambda2_steps += o.lambda2_steps;
    return *this;
  }
};

}  // namespace wingflock
