#include "perceive.hpp"

#include "failing.hpp"

#include "wingflock/metrics.hpp"

#include "streams.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <utility>

namespace wingflock::detail {

namespace {

/// More steps than any run has; a message this late never arrives.
constexpr double never_steps = std::numeric_limits<std::int32_t>::max();

/// Steps in `seconds`, rounded up (with room for the round-off of a multiple of dt), at most
/// never_steps.
std::int64_t steps_in(double seconds, double dt) {
  return static_cast<std::int64_t>(std::min(std::ceil(seconds / dt - 1e-9), never_steps));
}

/// A message is acted on while its age in steps is below this (comms.timeout).
std::int64_t lifetime(const Scenario& scenario) {
  const CommsParams& cp = links_of(scenario);
  const double dt = scenario.simulation.dt;
  if (cp.timeout) return steps_in(*cp.timeout, dt);
  return std::min(broadcast_every(scenario) + steps_in(cp.delay + cp.jitter, dt),
                  static_cast<std::int64_t>(never_steps));
}

/// The chance that a message between UAVs rho apart arrives.
double delivery(const CommsParams& cp, double r, double rho) {
  const double base = 1.0 - cp.loss;
  if (cp.loss_model == LossModel::independent) return base;
  return base * (1.0 - std::pow(std::min(rho / r, 1.0), cp.loss_exponent));
}

/// Fills ws.outgoing with the broadcast of t_k: every UAV's position fix and velocity, and for
/// each receiver the senders within r (the true graph) with the step each message arrives.
void broadcast(const Scenario& scenario, const SwarmState& state, Workspace& ws) {
  const CommsParams& cp = links_of(scenario);
  const double dt = scenario.simulation.dt;
  const std::size_t n = state.uav.size(), ids = state.initial_size();
  Broadcast& b = ws.outgoing;
  b.step = state.step;
  b.q.resize(3 * ids);
  b.p.resize(3 * ids);
  b.from.offsets.assign(ids + 1, 0);
  b.from.indices.clear();
  b.arrives.clear();
  for (std::size_t s = 0; s < n; ++s) {
    const std::size_t id = state.uav_id(s);
    for (int a = 0; a < 3; ++a) {
      b.q[3 * id + static_cast<std::size_t>(a)] = ws.heard_q[s](a);
      b.p[3 * id + static_cast<std::size_t>(a)] = ws.heard_p[s](a);
    }
  }
  // Receiver by receiver in id order, each row's senders by id.
  std::vector<std::int32_t> row;
  const std::int64_t never = lifetime(scenario);  // past any use
  for (std::size_t i = 0; i < ids; ++i) {
    if (ws.slot_of[i] < 0) {  // lost: hears nothing
      b.from.offsets[i + 1] = b.from.offsets[i];
      continue;
    }
    const auto s = static_cast<std::size_t>(ws.slot_of[i]);
    row.clear();
    for (const std::int32_t t : ws.graph.of(s)) row.push_back(static_cast<std::int32_t>(state.uav_id(static_cast<std::size_t>(t))));
    std::sort(row.begin(), row.end());
    for (const std::int32_t j : row) {
      if (failed(state, static_cast<std::size_t>(j), FailureMode::silent)) continue;  // sends nothing
      const auto w = draw(state.seed, Stream::link, static_cast<std::uint64_t>(state.step),
                          static_cast<std::uint64_t>(j), i);
      const auto sj = static_cast<std::size_t>(ws.slot_of[static_cast<std::size_t>(j)]);
      const double rho = (ws.q[s] - ws.q[sj]).norm();
      std::int32_t arrives = -1;
      if (uniform(w[0]) <= delivery(cp, scenario.control.r, rho)) {
        const double latency = cp.delay + cp.jitter * uniform(w[1]);
        arrives = static_cast<std::int32_t>(std::min(never, steps_in(latency, dt)));
      } else {
        ++ws.links.lost;
      }
      ++ws.links.sent;
      b.from.indices.push_back(j);
      b.arrives.push_back(arrives);
    }
    b.from.offsets[i + 1] = static_cast<std::int64_t>(b.from.indices.size());
  }
}

/// Connectivity and lambda2 of the graph of the links heard (i and j linked if either heard
/// the other) at step k into ws.links: lambda2 as the true graph's is taken, by the dense
/// solver at every step up to metrics.lambda2_max_n UAVs, above by the sparse one every
/// metrics.lambda2_sparse_every-th step (0 where the graph is not connected).
void measure_heard(const Scenario& scenario, Workspace& ws, std::size_t n, std::int64_t k) {
  std::vector<std::pair<std::int32_t, std::int32_t>> pairs;
  pairs.reserve(2 * ws.heard.indices.size());
  for (std::size_t s = 0; s < n; ++s) {
    const auto b = static_cast<std::size_t>(ws.heard.offsets[s]), e = static_cast<std::size_t>(ws.heard.offsets[s + 1]);
    for (std::size_t entry = b; entry < e; ++entry) {
      const std::int32_t t = ws.heard_from[entry];
      pairs.emplace_back(static_cast<std::int32_t>(s), t);
      pairs.emplace_back(t, static_cast<std::int32_t>(s));
    }
  }
  std::sort(pairs.begin(), pairs.end());
  pairs.erase(std::unique(pairs.begin(), pairs.end()), pairs.end());
  NeighborGraph g;
  g.offsets.assign(n + 1, 0);
  g.indices.reserve(pairs.size());
  for (const auto& [a, c] : pairs) {
    ++g.offsets[static_cast<std::size_t>(a) + 1];
    g.indices.push_back(c);
  }
  for (std::size_t s = 0; s < n; ++s) g.offsets[s + 1] += g.offsets[s];
  const bool connected = connected_components(g) <= 1;
  ws.links.connected_steps = connected ? 1 : 0;
  const MetricsParams& mp = scenario.metrics;
  const bool dense = static_cast<std::int64_t>(n) <= mp.lambda2_max_n;
  if (dense || (mp.lambda2_sparse_every > 0 && k % mp.lambda2_sparse_every == 0)) {
    const double l2 = dense ? algebraic_connectivity(g) : connected ? algebraic_connectivity_sparse(g) : 0.0;
    ws.links.lambda2_sum = l2;
    ws.links.lambda2_min = l2;
    ws.links.lambda2_steps = 1;
  }
}

}  // namespace

std::int64_t broadcast_every(const Scenario& scenario) {
  const double dt = scenario.simulation.dt;
  return std::max<std::int64_t>(1, std::llround(std::min(links_of(scenario).period / dt, never_steps)));
}

std::vector<double> initial_gps_bias(const Scenario& scenario, std::uint64_t seed, std::size_t n) {
  if (!scenario.comms || scenario.comms->gps.bias <= 0.0) return {};
  std::vector<double> bias(3 * n);
  for (std::size_t i = 0; i < n; ++i) {
    const auto z = normals(draw(seed, Stream::gps_start, i));
    for (std::size_t a = 0; a < 3; ++a) bias[3 * i + a] = scenario.comms->gps.bias * z[a];
  }
  return bias;
}

void perceive(const Scenario& scenario, const SwarmState& state, Workspace& ws) {
  const CommsParams& cp = links_of(scenario);
  const double dt = scenario.simulation.dt;
  const std::size_t n = state.uav.size(), ids = state.initial_size();
  const std::int64_t k = state.step;
  ws.links = {};
  ws.slot_of.assign(ids, -1);  // -1: lost
  for (std::size_t s = 0; s < n; ++s) ws.slot_of[state.uav_id(s)] = static_cast<std::int32_t>(s);

  // Own position fixes: truth + bias + white noise (the noise only where it is set, so that
  // exact fixes are the true bits).
  ws.heard_q.assign(ws.q.begin(), ws.q.end());
  ws.heard_p.assign(ws.p.begin(), ws.p.end());
  const GpsParams& gps = cp.gps;
  const bool biased = !state.comms.gps_bias.empty();
  if (gps.noise > 0.0 || biased) {
    for (std::size_t s = 0; s < n; ++s) {
      const std::size_t id = state.uav_id(s);
      const auto z = normals(draw(state.seed, Stream::gps, static_cast<std::uint64_t>(k), id, 0));
      for (std::size_t a = 0; a < 3; ++a) {
        double& x = ws.heard_q[s](static_cast<Eigen::Index>(a));
        if (biased) x += state.comms.gps_bias[3 * id + a];
        if (gps.noise > 0.0) x += gps.noise * z[a];
      }
    }
  }

  const bool broadcasting = k % broadcast_every(scenario) == 0;
  if (broadcasting) broadcast(scenario, state, ws);

  // Each receiver's newest message from each sender: the broadcasts newest first, the first
  // message from a sender that has arrived and is not too old is the one acted on.
  std::vector<const Broadcast*> fresh;
  const std::int64_t life = lifetime(scenario);
  if (broadcasting) fresh.push_back(&ws.outgoing);
  for (auto it = state.comms.sent.rbegin(); it != state.comms.sent.rend(); ++it) {
    if (k - it->step >= life) break;
    fresh.push_back(&*it);
  }
  struct Found {
    std::int32_t slot;
    std::int32_t sender;
    const Broadcast* from;
  };
  std::vector<Found> found;
  ws.mark.assign(ids, -1);
  ws.heard.offsets.assign(n + 1, 0);
  ws.heard.indices.clear();
  ws.heard_from.clear();
  for (std::size_t s = 0; s < n; ++s) {
    const auto i = static_cast<std::int32_t>(state.uav_id(s));
    found.clear();
    for (const Broadcast* b : fresh) {
      const std::int64_t age = k - b->step;
      const auto row = b->from.of(static_cast<std::size_t>(i));
      const auto first = static_cast<std::size_t>(b->from.offsets[static_cast<std::size_t>(i)]);
      for (std::size_t e = 0; e < row.size(); ++e) {
        const std::int32_t j = row[e];
        const std::int32_t arrives = b->arrives[first + e];
        if (arrives < 0 || arrives > age || ws.mark[static_cast<std::size_t>(j)] == i) continue;
        if (ws.slot_of[static_cast<std::size_t>(j)] < 0) continue;  // lost since: out of the swarm
        ws.mark[static_cast<std::size_t>(j)] = i;
        found.push_back({ws.slot_of[static_cast<std::size_t>(j)], j, b});
      }
    }
    std::sort(found.begin(), found.end(), [](const Found& a, const Found& b) { return a.slot < b.slot; });
    for (const Found& f : found) {
      const auto j = static_cast<std::size_t>(f.sender);
      Vec3 q(f.from->q[3 * j], f.from->q[3 * j + 1], f.from->q[3 * j + 2]);
      Vec3 p(f.from->p[3 * j], f.from->p[3 * j + 1], f.from->p[3 * j + 2]);
      const double age = static_cast<double>(k - f.from->step) * dt;
      if (cp.extrapolate && age > 0.0) q += age * p;
      if (cp.position_noise > 0.0 || cp.velocity_noise > 0.0) {
        const auto a = normals(draw(state.seed, Stream::link_noise, static_cast<std::uint64_t>(f.from->step), j,
                                    static_cast<std::uint64_t>(i), 0));
        const auto c = normals(draw(state.seed, Stream::link_noise, static_cast<std::uint64_t>(f.from->step), j,
                                    static_cast<std::uint64_t>(i), 1));
        if (cp.position_noise > 0.0) q += cp.position_noise * Vec3(a[0], a[1], a[2]);
        if (cp.velocity_noise > 0.0) p += cp.velocity_noise * Vec3(a[3], c[0], c[1]);
      }
      ws.heard.indices.push_back(static_cast<std::int32_t>(ws.heard_q.size()));
      ws.heard_from.push_back(f.slot);
      ws.heard_q.push_back(q);
      ws.heard_p.push_back(p);
      ws.links.age_sum += age;
    }
    ws.heard.offsets[s + 1] = static_cast<std::int64_t>(ws.heard.indices.size());
  }
  ws.links.heard = static_cast<std::int64_t>(ws.heard.indices.size());
  ws.links.linked = static_cast<std::int64_t>(ws.graph.indices.size());
  measure_heard(scenario, ws, n, k);
}

void commit_links(const Scenario& scenario, SwarmState& state, Workspace& ws) {
  const CommsParams& cp = links_of(scenario);
  const double dt = scenario.simulation.dt;
  // `state.step` is already k + 1.
  const std::int64_t k = state.step - 1;
  std::vector<Broadcast>& sent = state.comms.sent;
  if (ws.outgoing.step == k && !ws.outgoing.q.empty()) {
    sent.push_back(std::move(ws.outgoing));
    ws.outgoing = {};
  }
  const std::int64_t life = lifetime(scenario);
  const auto stale = std::find_if(sent.begin(), sent.end(),
                                  [&](const Broadcast& b) { return state.step - b.step < life; });
  sent.erase(sent.begin(), stale);

  std::vector<double>& bias = state.comms.gps_bias;
  if (bias.empty()) return;
  // b_k+1 = a b_k + sigma sqrt(1 - a^2) w_k: stationary at sigma, correlation time tau.
  const double a = std::exp(-dt / cp.gps.bias_time);
  const double kick = cp.gps.bias * std::sqrt(1.0 - a * a);
  const std::size_t n = bias.size() / 3;
  ws.gps_bias_next.resize(bias.size());
  for (std::size_t i = 0; i < n; ++i) {
    const auto z = normals(draw(state.seed, Stream::gps, static_cast<std::uint64_t>(k), i, 1));
    for (std::size_t c = 0; c < 3; ++c) ws.gps_bias_next[3 * i + c] = a * bias[3 * i + c] + kick * z[c];
  }
  bias.swap(ws.gps_bias_next);
}

}  // namespace wingflock::detail
