// Vasarhelyi et al.'s flocking (Vasarhelyi, Viragh, Somorjai, Nepusz, Eiben, Vicsek 2018,
// "Optimized flocking of autonomous drones in confined environments", Science Robotics 3,
// eaat3536; docs/laws.md). Each UAV wants the velocity
//
//   v_d = v_flock p_i / |p_i|                                                 self-propulsion
//       + sum_{j in N_i, r_ij < r0_rep} p_rep (r0_rep - r_ij) (q_i - q_j) / r_ij     repulsion
//       + sum_{j in N_i, v_ij > D_ij} c_frict (v_ij - D_ij) (p_j - p_i) / v_ij       alignment
//
// capped at v_max in magnitude, with r_ij = |q_i - q_j|, v_ij = |p_i - p_j| and the allowed
// velocity difference D_ij = max(v_frict, D(r_ij - r0_frict; a_frict, p_frict)), D the braking
// curve. Their drones fly the wanted velocity; a fixed-wing UAV here is given the acceleration
// towards it, with the leader feedback every law has:
//
//   u_i = (v_d - p_i) / tau - c_lq e(q_i - q_L) - c_lp (p_i - p_L).
//
// Their shill agents for obstacles are the avoidance law `shill` (src/avoidance.cpp). It reads
// the graph's rows: no pass over pairs.

#include "laws.hpp"

#include <algorithm>
#include <array>
#include <cmath>

namespace wingflock::detail {

namespace {

[[gnu::always_inline]] inline Vec3 vasarhelyi(const ControlParams& cp, const VasarhelyiParams& g,
                                              const Kinematics& kin, const NeighborGraph& graph,
                                              const LeaderSample& leader, std::size_t i) {
  const Vec3 qi = kin.q[i], pi = kin.p[i];
  const double speed = pi.norm();
  Vec3 wanted = speed > 0.0 ? Vec3(g.v_flock / speed * pi) : Vec3::Zero();
  for (const std::int32_t jj : graph.of(i)) {
    const auto j = static_cast<std::size_t>(jj);
    const Vec3 qij = qi - kin.q[j];
    const double r = qij.norm();
    if (r < g.r0_rep && r > 0.0) wanted += g.p_rep * (g.r0_rep - r) / r * qij;
    const Vec3 pji = kin.p[j] - pi;
    const double v = pji.norm();
    const double allowed = std::max(g.v_frict, braking_curve(r - g.r0_frict, g.a_frict, g.p_frict));
    if (v > allowed) wanted += g.c_frict * (v - allowed) / v * pji;
  }
  const double wanted_speed = wanted.norm();
  if (wanted_speed > g.v_max) wanted *= g.v_max / wanted_speed;
  return (wanted - pi) / g.tau - g.leader_position * leader_position_error(cp, qi - leader.q) -
         g.leader_velocity * (pi - leader.p);
}

[[gnu::flatten]] void accelerate(const FlockingInputs& in, std::size_t from, std::size_t to,
                                 Vec3* __restrict u) {
  const VasarhelyiParams& g = in.params.law<VasarhelyiParams>();
  for (std::size_t i = from; i < to; ++i) {
    u[i - from] = vasarhelyi(in.params, g, in.kin, in.graph, in.leader, i);
  }
}

}  // namespace

const FlockingLaw& vasarhelyi_law() {
  using P = VasarhelyiParams;
  static constexpr std::array fields{
      param<&P::v_flock>("v_flock", checks::nonnegative, "m/s",
                         "preferred speed v_flock of the self-propulsion term v_flock p_i / |p_i|"),
      param<&P::v_max>("v_max", checks::positive, "m/s", "cap on the wanted velocity's magnitude"),
      param<&P::r0_rep>("r0_rep", checks::nonnegative, "m",
                        "neighbours closer than r0_rep repel (within control.r: no UAV farther is seen)"),
      param<&P::p_rep>("p_rep", checks::nonnegative, "1/s",
                       "repulsion gain p_rep: p_rep (r0_rep - r_ij) away from the neighbour"),
      param<&P::r0_frict>("r0_frict", checks::nonnegative, "m",
                          "the alignment's braking curve starts at r0_frict (below it only v_frict is let be)"),
      param<&P::c_frict>("c_frict", checks::nonnegative, "",
                         "alignment coefficient c_frict, on the velocity difference beyond the allowed one"),
      param<&P::v_frict>("v_frict", checks::nonnegative, "m/s",
                         "velocity difference the alignment always lets be"),
      param<&P::p_frict>("p_frict", checks::positive, "1/s",
                         "slope p_frict of the alignment's braking curve near its start"),
      param<&P::a_frict>("a_frict", checks::positive, "m/s^2",
                         "deceleration a_frict of the alignment's braking curve"),
      param<&P::tau>("tau", checks::positive, "s",
                     "time constant of the acceleration (v_d - p_i) / tau towards the wanted velocity"),
      param<&P::leader_position>("leader_position", checks::nonnegative, "1/s^2",
                                 "leader position feedback c_lq"),
      param<&P::leader_velocity>("leader_velocity", checks::nonnegative, "1/s",
                                 "leader velocity feedback c_lp"),
  };
  static constexpr ParamBlock block = param_block<P>("vasarhelyi", fields);
  static constexpr FlockingLaw law{
      {"vasarhelyi",
       "Vasarhelyi et al. (2018): self-propulsion at a preferred speed, linear repulsion and "
       "alignment under a braking curve, towards a wanted velocity, with leader feedback "
       "(docs/laws.md)",
       &block, {}},
      nullptr,
      accelerate};
  return law;
}

}  // namespace wingflock::detail
