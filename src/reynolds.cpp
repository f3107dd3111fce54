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
#include <array>
#include <cmath>

namespace wingflock::detail {

namespace {

[[gnu::always_inline]] inline Vec3 reynolds(const ControlParams& cp, const ReynoldsParams& g,
                                            const Kinematics& kin, const NeighborGraph& graph,
                                            const LeaderSample& leader, std::size_t i) {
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
  const ReynoldsParams& g = in.params.law<ReynoldsParams>();
  for (std::size_t i = from; i < to; ++i) {
    u[i - from] = reynolds(in.params, g, in.kin, in.graph, in.leader, i);
  }
}

}  // namespace

// What the loader, `wingflock laws`, the docs and the step know of the law: its name, one
// line, its parameters and its functions. src/laws.cpp registers it.
const FlockingLaw& reynolds_law() {
  using P = ReynoldsParams;
  static constexpr std::array fields{
      param<&P::separation>("separation", checks::nonnegative, "m^2/s^2",
                            "separation c_s: sum of q_ij / |q_ij|^2 over neighbours closer than r_s"),
      param<&P::separation_radius>("separation_radius", checks::positive, "m",
                                   "separation radius r_s; beyond control.r it acts as r, since no UAV farther is seen"),
      param<&P::alignment>("alignment", checks::nonnegative, "1/s",
                           "alignment c_a: towards the neighbours' mean velocity"),
      param<&P::cohesion>("cohesion", checks::nonnegative, "1/s^2",
                          "cohesion c_c: towards the neighbours' mean position"),
      param<&P::leader_position>("leader_position", checks::nonnegative, "1/s^2",
                                 "leader position feedback c_lq"),
      param<&P::leader_velocity>("leader_velocity", checks::nonnegative, "1/s",
                                 "leader velocity feedback c_lp"),
  };
  static constexpr ParamBlock block = param_block<P>("reynolds", fields);
  static constexpr FlockingLaw law{
      {"reynolds",
       "Reynolds' boids (1987): separation, alignment and cohesion within the interaction "
       "radius, with leader feedback (docs/laws.md)",
       &block, {}},
      nullptr,
      accelerate};
  return law;
}

}  // namespace wingflock::detail
