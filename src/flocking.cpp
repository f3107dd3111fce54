#include "wingflock/flocking.hpp"

#include "wingflock/potentials.hpp"

#include <cmath>

namespace wingflock {

namespace {

/// The leader's position error as the feedback sees it: e itself, or saturated at L.
Vec3 position_error(const ControlParams& cp, const Vec3& e) {
  if (cp.leader_saturation <= 0.0) return e;
  const double ratio = e.norm() / cp.leader_saturation;
  return e / std::sqrt(1.0 + ratio * ratio);
}

/// Normal 3D flocking (eq. 8-13) without f_o:
/// -c1 sum_j (p_i - p_j) - c2 sum_j grad U_f(||q_i - q_j||) - c4 (p_i - p_L) - c5 (q_i - q_L).
Vec3 normal_flocking(const ControlParams& cp, const Kinematics& kin, const NeighborGraph& graph,
                     const LeaderSample& leader, std::size_t i) {
  const NormalFlockingParams& g = cp.normal;
  Vec3 neighbour_p = Vec3::Zero();  // sum_j p_j
  Vec3 potential = Vec3::Zero();
  for (const std::int32_t jj : graph.of(i)) {
    const auto j = static_cast<std::size_t>(jj);
    neighbour_p += kin.p[j];
    potential += pair_gradient(cp.d, cp.s_min, kin.q[i] - kin.q[j]);
  }
  const Vec3 consensus = static_cast<double>(graph.degree(i)) * kin.p[i] - neighbour_p;
  return -g.c1 * consensus - g.c2 * potential - g.c4 * (kin.p[i] - leader.p) -
         g.c5 * position_error(cp, kin.q[i] - leader.q);
}

/// Altitude-consensus flocking (eq. 18-21) without f_o. Horizontal channel: consensus and
/// pair potential on [x, y], local averages over N_i and i itself (eq. 19-20) tracking the
/// leader. Vertical channel: altitude and climb-rate consensus plus leader feedback.
Vec3 altitude_consensus(const ControlParams& cp, const Kinematics& kin, const NeighborGraph& graph,
                        const LeaderSample& leader, std::size_t i) {
  const AltitudeConsensusParams& g = cp.altitude_consensus;

  Vec3 neighbour_q = Vec3::Zero();  // sum_j q_j
  Vec3 neighbour_p = Vec3::Zero();  // sum_j p_j
  Vec3 potential = Vec3::Zero();    // sum_j grad U_f(||q_h_i - q_h_j||)
  for (const std::int32_t jj : graph.of(i)) {
    const auto j = static_cast<std::size_t>(jj);
    neighbour_q += kin.q[j];
    neighbour_p += kin.p[j];
    const Vec3 delta_h(kin.q[i].x() - kin.q[j].x(), kin.q[i].y() - kin.q[j].y(), 0.0);
    potential += pair_gradient(cp.d, cp.s_min, delta_h);
  }
  const auto degree = static_cast<double>(graph.degree(i));
  const Vec3 consensus = degree * kin.p[i] - neighbour_p;  // sum_j (p_i - p_j): xy for eq. 18, z for eq. 21
  const Vec3 spacing = degree * kin.q[i] - neighbour_q;    // sum_j (q_i - q_j), z used by eq. 21
  const double share = 1.0 / (degree + 1.0);  // the local averages over N_i and i itself
  const Vec3 q_bar = (kin.q[i] + neighbour_q) * share;
  const Vec3 p_bar = (kin.p[i] + neighbour_p) * share;

  // Eq. 18 (horizontal components only).
  const Vec3 e_bar(q_bar.x() - leader.q.x(), q_bar.y() - leader.q.y(), 0.0);
  const Vec3 u_h = -g.c_p * consensus - g.c_q * potential - g.c_ql * position_error(cp, e_bar) -
                   g.c_pl * (p_bar - leader.p);
  // Eq. 21 (vertical component only).
  const double u_z = -g.c_hd * consensus.z() - g.c_h * spacing.z() -
                     g.c_hdl * (kin.p[i].z() - leader.p.z()) -
                     g.c_hl * (kin.q[i].z() - leader.q.z());
  return {u_h.x(), u_h.y(), u_z};
}

}  // namespace

Vec3 flocking_acceleration(const ControlParams& params, const Kinematics& kin,
                           const NeighborGraph& graph, const LeaderSample& leader,
                           std::size_t i) {
  switch (params.flocking) {
    case FlockingMethod::normal:
      return normal_flocking(params, kin, graph, leader, i);
    case FlockingMethod::altitude_consensus:
      return altitude_consensus(params, kin, graph, leader, i);
  }
  return Vec3::Zero();
}

Vec3 avoidance_acceleration(const ControlParams& params, std::span<const Obstacle> obstacles,
                            const Vec3& q, double& nu) {
  if (obstacles.empty()) return Vec3::Zero();
  const PotentialValue field = obstacle_field(params.potential, obstacles, q);
  switch (params.avoidance) {
    case AvoidanceMethod::apf:
      return apf_acceleration(params.apf, field);
    case AvoidanceMethod::lm_apf:
      return lm_apf_acceleration(params.lm_apf, field, nu);
  }
  return Vec3::Zero();
}

}  // namespace wingflock
