#pragma once
/// Flocking control laws: normal 3D flocking (eq. 8-13, docs/model.md §2) and altitude-consensus
/// flocking (eq. 17-21, docs/model.md §3), with the obstacle-avoidance term of either APF.

#include "wingflock/avoidance.hpp"
#include "wingflock/law.hpp"
#include "wingflock/leader.hpp"
#include "wingflock/neighbors.hpp"

#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace wingflock {

/// Gains of normal 3D flocking (eq. 9 and 13). Defaults are Table 2.
struct NormalFlockingParams {
  double c1 = 1.0;  ///< velocity-consensus gain c_1 [1/s] (eq. 9)
  double c2 = 4.0;  ///< pair-potential gain c_2 [m^2/s^2] (eq. 9)
  double c4 = 1.0;  ///< leader velocity gain c_4 [1/s] (eq. 13)
  double c5 = 2.0;  ///< leader position gain c_5 [1/s^2] (eq. 13)
};

/// Gains of altitude-consensus flocking (eq. 18 and 21). Defaults follow docs/model.md §3: Table 2
/// prints c_q^l and c_p^l with the same symbol; position gain 2 and velocity gain 1 as in eq. 13.
struct AltitudeConsensusParams {
  double c_p = 1.0;    ///< horizontal velocity-consensus gain c_p [1/s] (eq. 18)
  double c_q = 4.0;    ///< horizontal pair-potential gain c_q [m^2/s^2] (eq. 18)
  double c_ql = 2.0;   ///< local-average position tracking gain c_q^l [1/s^2] (eq. 18)
  double c_pl = 1.0;   ///< local-average velocity tracking gain c_p^l [1/s] (eq. 18)
  double c_hd = 1.0;   ///< climb-rate consensus gain c_hdot [1/s] (eq. 21)
  double c_h = 2.0;    ///< altitude consensus gain c_h [1/s^2] (eq. 21)
  double c_hdl = 1.0;  ///< leader climb-rate gain c_hdot^l [1/s] (eq. 21)
  double c_hl = 2.0;   ///< leader altitude gain c_h^l [1/s^2] (eq. 21)
};

/// Gains of Reynolds' boids (docs/laws.md). Reynolds gives no numbers: these make two UAVs
/// settle at sqrt(separation / cohesion) = 20 m, the paper's d, and track the leader as the
/// paper's gains do.
struct ReynoldsParams {
  double separation = 40.0;         ///< separation gain c_s [m^2/s^2]
  double separation_radius = 25.0;  ///< neighbours closer than r_s push apart [m] (above r: as r)
  double alignment = 1.0;           ///< alignment gain c_a [1/s]
  double cohesion = 0.1;            ///< cohesion gain c_c [1/s^2]
  double leader_position = 2.0;     ///< leader position feedback c_lq [1/s^2]
  double leader_velocity = 1.0;     ///< leader velocity feedback c_lp [1/s]
};

/// Parameters of Olfati-Saber's Algorithm 2 (docs/laws.md); the alpha-lattice's r and d are
/// control.r and control.d. Defaults: his simulations' a, b, h and epsilon, unit gains on the
/// alpha terms, and navigation gains with his c2 = 2 sqrt(c1) (docs/laws.md says why not
/// stronger).
struct OlfatiSaberParams {
  double c1_alpha = 1.0;      ///< gain of the gradient (lattice) term [1/s^2]
  double c2_alpha = 1.0;      ///< gain of the consensus term [1/s]
  double a = 5.0;             ///< action function phi's a, 0 < a <= b [m/s^2]
  double b = 5.0;             ///< action function phi's b [m/s^2]
  double h = 0.2;             ///< bump function's plateau h of rho_h, in (0, 1)
  double epsilon = 0.1;       ///< sigma-norm's epsilon, in (0, 1) [1/m]
  double c1_gamma = 1.0;      ///< navigation position gain [1/s^2]
  double c2_gamma = 2.0;      ///< navigation velocity gain [1/s]
  double gamma_length = 10.0; ///< the navigation's sigma_1 saturates at this distance [m]
};

/// Parameters of Vasarhelyi et al.'s (2018) flocking (docs/laws.md). The law wants a velocity
/// v_d and accelerates towards it in tau, with the leader feedback of every law here. Defaults:
/// the optimised set as SwarmLab carries it (param_vasarhelyi.m, r0_rep = d), at the paper
/// cases' leader speed; a leader position gain weak enough for that repulsion (docs/laws.md).
struct VasarhelyiParams {
  double v_flock = 10.0;   ///< preferred speed of the self-propulsion term [m/s]
  double v_max = 15.0;     ///< cap on the wanted velocity's magnitude [m/s]
  double r0_rep = 20.0;    ///< neighbours closer than this repel [m]
  double p_rep = 0.03;     ///< repulsion gain [1/s]
  double r0_frict = 85.3;  ///< the alignment's braking curve starts this far [m]
  double c_frict = 0.05;   ///< alignment (friction) coefficient [-]
  double v_frict = 0.63;   ///< velocity difference the alignment lets be [m/s]
  double p_frict = 3.2;    ///< gain (slope) of the alignment's braking curve [1/s]
  double a_frict = 4.16;   ///< deceleration of the alignment's braking curve [m/s^2]
  double tau = 1.0;        ///< time constant of the acceleration towards v_d [s]
  double leader_position = 0.3;  ///< leader position feedback c_lq [1/s^2]
  double leader_velocity = 1.0;  ///< leader velocity feedback c_lp [1/s]
};

class SwarmLaw;
struct FlockingLaw;
struct AvoidanceLaw;

/// The flocking law a file or program names (flocking_laws(), and `external`); throws
/// std::invalid_argument for another name.
[[nodiscard]] const FlockingLaw& flocking_law(std::string_view name);
/// The avoidance law a file or program names (avoidance_laws()); throws std::invalid_argument
/// for another name.
[[nodiscard]] const AvoidanceLaw& avoidance_law(std::string_view name);

/// Everything the controller of one UAV needs besides the snapshot: the active laws, what they
/// share, and every law's parameters, so a scenario holds all of Table 2 and a law switch
/// needs no other edit.
struct ControlParams {
  const FlockingLaw* flocking = &flocking_law("altitude-consensus");  ///< active flocking law
  const AvoidanceLaw* avoidance = &avoidance_law("lm-apf");           ///< active avoidance law
  double r = 25.0;     ///< interaction (communication) radius r [m] (eq. 6)
  double d = 20.0;     ///< desired inter-UAV distance d [m] (eq. 7, 10)
  double s_min = 0.5;  ///< pair-potential singularity guard s_min [m] (docs/model.md §3)
  /// Saturation length L of the leader's position feedback [m]; 0: linear, as the paper.
  /// With L > 0 the position error e enters as e / sqrt(1 + (|e| / L)^2) (the sigma_1 of
  /// Olfati-Saber 2006, scaled): linear near the leader, at most L in magnitude far from it.
  double leader_saturation = 0.0;
  ObstaclePotentialParams potential;  ///< U_o of eq. 11 (both APFs)
  LawParams laws;                     ///< every law's parameter block
  /// The law `external` names (null otherwise): given by the program that runs the scenario,
  /// never by a file.
  std::shared_ptr<const SwarmLaw> external;

  /// The parameters of a law, by their struct: `control.law<ReynoldsParams>().cohesion`.
  template <class P>
  [[nodiscard]] const P& law() const { return laws.get<P>(); }
  template <class P>
  [[nodiscard]] P& law() { return laws.get<P>(); }
};

/// Read-only kinematic snapshot of the swarm at time t in double-integrator form (docs/model.md §2).
struct Kinematics {
  std::span<const Vec3> q;  ///< (n_uav) positions [x, y, h] [m]
  std::span<const Vec3> p;  ///< (n_uav) velocities [V cos psi, V sin psi, hdot] [m/s]
};

/// What the flocking laws need of UAV i's neighbours N_i: sums over them, each taken in
/// ascending j from zero.
struct NeighbourSums {
  Vec3 q = Vec3::Zero();          ///< sum_j q_j [m] (altitude consensus; normal flocking: zero)
  Vec3 p = Vec3::Zero();          ///< sum_j p_j [m/s]
  /// sum_j grad U_f(||q_i - q_j||) [1/m]: in 3D for normal flocking, of the horizontal
  /// separation (third component zero) for altitude consensus.
  Vec3 potential = Vec3::Zero();
  double degree = 0.0;            ///< |N_i|
};

/// UAV i's sums, from its row of the graph (the paper's two laws: those with a pass over
/// pairs; zero for the others).
[[nodiscard]] NeighbourSums neighbour_sums(const ControlParams& params, const Kinematics& kin,
                                           const NeighborGraph& graph, std::size_t i);

/// The graph of find_neighbors_brute_force (radius params.r) as a bit matrix in `graph`
/// (graph_from_bits turns it into the same rows, bit for bit), and every UAV's
/// neighbour_sums, in one pass over the pairs that visits each pair once: a pair within r adds
/// to the sums of both UAVs (the pair gradient is odd in q_i - q_j bit for bit, and each sum
/// still runs over ascending j), and each UAV's squared distance to its nearest neighbour
/// within r (infinity for none) into `nearest2`, as the grid's search leaves it. O(n^2),
/// serial: for swarms that step on one thread. Only for a law with a pass over pairs
/// (FlockingLaw::pairs).
void neighbours_and_sums(const ControlParams& params, const Kinematics& kin,
                         std::span<NeighbourSums> sums, BitGraph& graph, std::span<double> nearest2);

/// Flocking part of UAV i's acceleration (everything but the obstacle term) [m/s^2] from the
/// sums of a law with a pass over pairs: f_f + f_n of eq. 8 for normal flocking, eq. 18 and 21
/// without f_o for altitude consensus.
[[nodiscard]] Vec3 flocking_acceleration(const ControlParams& params, const Kinematics& kin,
                                         const NeighbourSums& sums, const LeaderSample& leader,
                                         std::size_t i);

/// The same for any law, from the graph's rows (the step's own code for one UAV).
[[nodiscard]] Vec3 flocking_acceleration(const ControlParams& params, const Kinematics& kin,
                                         const NeighborGraph& graph, const LeaderSample& leader,
                                         std::size_t i);

/// What a flocking law reads at a step: the snapshot in double-integrator form, the leader,
/// and the neighbours: each UAV's sums from the law's pass over the pairs where the step took
/// one (a small swarm, a law with a pass), else the graph's rows.
struct FlockingInputs {
  const ControlParams& params;
  Kinematics kin;
  const NeighborGraph& graph;            ///< the step's graph as rows (unused where sums are given)
  std::span<const NeighbourSums> sums;   ///< (empty, or one a UAV) the pass over pairs' sums
  LeaderSample leader;
  std::span<const Vec3> given;           ///< (n_uav) an external law's accelerations; else empty
};

/// What every law declares: its name, one line on it, its parameters, and the keys of others'
/// it reads as well (listed with it by `wingflock laws`).
struct LawDeclaration {
  const char* name;               ///< as a scenario names it, e.g. "reynolds"
  const char* summary;            ///< one line
  const ParamBlock* block;        ///< its parameters; null: none
  std::span<const char* const> also;  ///< e.g. "control.potential" (a section) or one key
};

/// How the step computes a flocking law, a block of UAVs at a time.
struct FlockingLaw : LawDeclaration {
  /// The graph as bits, every UAV's sums and nearest neighbour in one pass over the pairs (as
  /// neighbours_and_sums), for swarms that step on one thread; nullptr: the law reads rows.
  void (*pairs)(const ControlParams&, const Kinematics&, std::span<NeighbourSums>, BitGraph&,
                std::span<double> nearest2);
  /// The accelerations of UAVs [from, to) into u[0 .. to - from).
  void (*accelerate)(const FlockingInputs& in, std::size_t from, std::size_t to, Vec3* u);
};

/// The flocking laws a scenario file can name, in the order docs list them.
[[nodiscard]] std::span<const FlockingLaw* const> flocking_laws();

/// The law of a program's own SwarmLaw (ControlParams::external), named `external`: a file can
/// name it but not give it.
[[nodiscard]] const FlockingLaw& external_law();

/// What a law given in code reads at a step: the snapshot by slot, as the built-in laws see it.
struct SwarmInputs {
  double t = 0.0;                        ///< t_k [s]
  std::int64_t step = 0;                 ///< k
  std::span<const std::int32_t> id;      ///< (n_uav; empty: slot k holds UAV k) the UAV in each slot
  Kinematics kin;                        ///< positions and velocities, by slot
  const NeighborGraph& graph;            ///< the graph of t_k as rows, by slot
  LeaderSample leader;                   ///< the leader at t_k
  std::span<const Obstacle> obstacles;   ///< the scenario's obstacles
};

/// A flocking law given in code (`external`): asked once a step for every UAV's
/// flocking acceleration, to which the step adds the avoidance law's term, then commands the
/// autopilot under the vehicle's limits as for any law. The Python package's controllers are
/// such laws. An exception it throws ends the step, and the run, unchanged.
class SwarmLaw {
 public:
  virtual ~SwarmLaw() = default;
  /// How runs of it are named (variant_name): `<name>+<avoidance>`.
  [[nodiscard]] virtual std::string name() const = 0;
  /// Every UAV's flocking acceleration [m/s^2] into u (n_uav, by slot).
  virtual void accelerate(const SwarmInputs& in, std::span<Vec3> u) const = 0;
};

/// How the step computes an avoidance law, a block of UAVs at a time.
struct AvoidanceLaw : LawDeclaration {
  /// Adds the obstacle terms of the UAVs at q with velocities p to u (all of one length);
  /// nu holds each UAV's Levenberg-Marquardt damping, updated in place by the improved APF.
  /// Not called without obstacles.
  void (*accelerate)(const ControlParams&, std::span<const Obstacle> obstacles,
                     std::span<const Vec3> q, std::span<const Vec3> p, std::span<double> nu, Vec3* u);
};

/// The avoidance laws a scenario file can name, in the order docs list them.
[[nodiscard]] std::span<const AvoidanceLaw* const> avoidance_laws();

/// Obstacle-avoidance part f_o of the acceleration of a UAV at q with velocity p [m/s^2], by
/// the active avoidance law. nu is the UAV's Levenberg-Marquardt damping (controller memory),
/// updated in place by the improved APF.
[[nodiscard]] Vec3 avoidance_acceleration(const ControlParams& params,
                                          std::span<const Obstacle> obstacles, const Vec3& q,
                                          const Vec3& p, double& nu);

}  // namespace wingflock
