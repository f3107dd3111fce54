// Reynolds' boids (Reynolds 1987, "Flocks, herds and schools: a distributed behavioral model"),
// with the leader feedback every law here has (docs/laws.md):
//
//   u_i = c_s sum_{j in N_i, |q_ij| < r_s} q_ij / max(|q_ij|, s_min)^2      separation
//       + c_a (mean_{j in N_i} p_j - p_i)                                    alignment
//       + c_c (mean_{j in N_i} q_j - q_i)                                    cohesion
//       - c_lq e(q_i - q_L) - c_lp (p_i - p_L)                               leader
//
// q_ij = q_i - q_j, N_i the UAVs within control.r, e the leader_position_error. Alignment and
// cohesion vanish for a UAV without neighbours. It reads the graph's rows: no pass over pairs.

#include "laws.hpp"

#include <algorithm>
#include <cmath>

namespace wingflock::detail {

namespace {

[[gnu::always_inline]] inline Vec3 reynolds(const ControlParams& cp, const Kinematics& kin,
                                            const NeighborGraph& graph, const LeaderSample& leader,
                                            std::size_t i) {
  const ReynoldsParams& g = cp.reynolds;
  const double rs2 = g.separation_radius * g.separation_radius;
  const double floor2 = cp.s_min * cp.s_min;
  const Vec3 qi = kin.q[i], pi = kin.p[i];
  Vec3 separation = Vec3::Zero(), q_sum = Vec3::Zero(), p_sum = Vec3::Zero();
  for (const std::int32_t jj : graph.of(i)) {
    const auto j = static_cast<std::size_t>(jj);
    const Vec3 qij = qi - kin.q[j];
    const double s2 = qij.squaredNorm();
    if (s2 < rs2) separation += qij / std::max(s2, floor2);
    q_sum += kin.q[j];
    p_sum += kin.p[j];
  }
  Vec3 u = g.separation * separation - g.leader_position * leader_position_error(cp, qi - leader.q) -
           g.leader_velocity * (pi - leader.p);
  const std::size_t degree = graph.degree(i);
  if (degree > 0) {
    const double share = 1.0 / static_cast<double>(degree);
    u += g.alignment * (p_sum * share - pi) + g.cohesion * (q_sum * share - qi);
  }
  return u;
}

[[gnu::flatten]] void accelerate(const FlockingInputs& in, std::size_t from, std::size_t to,
                                 Vec3* __restrict u) {
  for (std::size_t i = from; i < to; ++i) u[i - from] = reynolds(in.params, in.kin, in.graph, in.leader, i);
}

}  // namespace

const FlockingLaw& reynolds_law() {
  static constexpr FlockingLaw law{nullptr, accelerate};
  return law;
}

}  // namespace wingflock::detail
