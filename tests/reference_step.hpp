#pragma once
// The step in its plainest form, for tests to hold the fast one against: every pair tested
// for the graph (eq. 6), each UAV's flocking terms summed over its row in ascending order
// (eq. 8-13 or 18-21), the obstacle term (eq. 12, or eq. 22 with Algorithm 1), the autopilot
// commands (eq. 14-16), and one UAV at a time through the integrator (eq. 1-4), all from the
// snapshot, in UAV order; no grid, no cells, no blocks, no SIMD lanes, no threads.

#include "wingflock/flocking.hpp"
#include "wingflock/leader.hpp"
#include "wingflock/neighbors.hpp"
#include "wingflock/scenario.hpp"
#include "wingflock/simulation.hpp"
#include "wingflock/vehicle.hpp"

#include <vector>

namespace wingflock::test {

/// One synchronous step of `s` (slot k holding UAV k), as the paper writes it.
inline void reference_step(const Scenario& sc, SwarmState& s) {
  const std::size_t n = s.uav.size();
  std::vector<Vec3> q(n), p(n);
  for (std::size_t i = 0; i < n; ++i) {
    q[i] = s.uav[i].position();
    p[i] = s.uav[i].velocity();
  }
  NeighborGraph graph;
  find_neighbors_brute_force(q, sc.control.r, graph);
  const LeaderSample leader = sample_leader(sc.leader, s.t);
  const Kinematics kin{q, p};
  std::vector<VehicleState> next(n);
  std::vector<double> nu = s.nu;
  for (std::size_t i = 0; i < n; ++i) {
    const Vec3 u = flocking_acceleration(sc.control, kin, graph, leader, i) +
                   avoidance_acceleration(sc.control, sc.obstacles, q[i], p[i], nu[i]);
    unsigned clamps = 0;
    const Command c = command_from_acceleration(sc.vehicle, s.uav[i], u, clamps);
    next[i] = advance(sc.vehicle, sc.simulation.integrator, s.uav[i], c, sc.simulation.dt, clamps);
  }
  s.uav = next;
  s.nu = nu;
  ++s.step;
  s.t = static_cast<double>(s.step) * sc.simulation.dt;
}

}  // namespace wingflock::test
