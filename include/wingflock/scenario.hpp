#pragma once
/// A scenario: every parameter of a run, immutable while it runs. A default-constructed
/// Scenario is the paper's case 1 with the paper's method (docs/model.md §5).

#include "wingflock/comms.hpp"
#include "wingflock/failures.hpp"
#include "wingflock/flocking.hpp"
#include "wingflock/leader.hpp"
#include "wingflock/obstacles.hpp"
#include "wingflock/vehicle.hpp"
#include "wingflock/wind.hpp"

#include <cstdint>
#include <numbers>
#include <optional>
#include <string>
#include <vector>

namespace wingflock {

/// Time grid and randomness of a run.
struct SimulationParams {
  double dt = 0.025;                       ///< step dt [s]
  double duration = 80.0;                  ///< simulated time T [s], a whole number of steps
  Integrator integrator = Integrator::rk4; ///< scheme of the vehicle ODE over one step
  std::uint64_t seed = 1;                  ///< seed of the initial-state draw
  double max_distance = 1e7;               ///< envelope: |x|, |y|, |h| beyond it stop the run [m]
  /// Swarms sorted by cell (256 UAVs and more): the neighbour grid's cells are this much of
  /// r wider than r, so that they, and the UAVs' order, hold until a UAV has moved half of
  /// that from where the last sort saw it (NeighborGrid::skin). 0: a sort before every step.
  /// The graph is exact either way; the order of the neighbour sums follows the slots.
  double grid_skin = 0.4;

  /// Number of steps, round(duration / dt); validation ensures it is exact to 1e-9.
  [[nodiscard]] std::int64_t steps() const;
};

/// Uniform initial draw of the swarm (docs/model.md §5): each UAV independently.
struct InitialDraw {
  Vec3 box_min{-40.0, -40.0, 90.0};  ///< lower corner of the position box [x, y, h] [m]
  Vec3 box_max{40.0, 40.0, 110.0};   ///< upper corner of the position box [x, y, h] [m]
  double speed_min = 5.0;            ///< lower bound of V_i(0) [m/s]
  double speed_max = 15.0;           ///< upper bound of V_i(0) [m/s]
  double heading_min = -std::numbers::pi;  ///< lower bound of psi_i(0) [rad]
  double heading_max = std::numbers::pi;   ///< upper bound of psi_i(0) [rad]
  double climb_rate = 0.0;           ///< hdot_i(0) of every UAV [m/s]
};

struct SwarmParams {
  std::int64_t n_uav = 20;  ///< number of UAVs N
  InitialDraw init;         ///< initial-state distribution
  /// Density scaling: when > 0, the file's geometry (initial box, leader path, obstacles) is
  /// drawn for this many UAVs, and loading scales it to n_uav by scale_geometry with factor
  /// sqrt(n_uav / scale_from_n_uav), so the swarm keeps the file's density. The resolved
  /// scenario holds the scaled geometry and 0 here, so it never scales twice.
  std::int64_t scale_from_n_uav = 0;
};

/// Parameters of the metrics that are not the paper's (docs/model.md §6).
/// How eq. 26's maneuvering index is normalised (docs/model.md §6). The paper prints sums over
/// the UAVs and over t, and reports values near 0.3, which only means over both give.
enum class KappaReading {
  mean,      ///< (1/N) sum_i at each step, mean over the steps (the default)
  uav_sum,   ///< sum_i at each step, as eq. 26 prints it; mean over the steps
  time_sum,  ///< (1/N) sum_i at each step; sum over the steps, as the text prints kappa_bar
  printed,   ///< sum_i and sum over the steps: eq. 26 and the text as printed
};

struct MetricsParams {
  KappaReading kappa = KappaReading::mean;  ///< eq. 26's normalisation
  double collision_radius = 1.0;  ///< two UAVs closer than this collide [m], <= r
  /// lambda2 at every step, by the dense solver (O(N^3)), up to this many UAVs: the paper's 20
  /// and up to 50, where it costs at most a third of a step; above, it would dominate.
  std::int64_t lambda2_max_n = 50;
  std::int64_t lambda2_sparse_every = 40;  ///< above lambda2_max_n: sparse lambda2 every k-th step; 0: never
};

/// What a run folder records.
struct OutputParams {
  /// states.csv keeps every k-th step (and the last): 4 is every 0.1 s at the paper's dt, what
  /// the figures and the replay draw; 1 keeps every step; 0: no states.csv
  std::int64_t states_every = 4;
  std::int64_t states_max_uav = 1000;  ///< states.csv is written only up to this many UAVs
};

struct Scenario {
  std::string name = "case1";              ///< short name, used in run-folder names
  std::string description;                 ///< free text
  SimulationParams simulation;             ///< time grid, integrator, seed
  SwarmParams swarm;                       ///< size and initial draw
  VehicleParams vehicle;                   ///< UAV model (Table 1)
  ControlParams control;                   ///< flocking and avoidance (Table 2)
  Trajectory leader = paper_case1_trajectory();  ///< virtual leader
  std::vector<Obstacle> obstacles = paper_case1_obstacles();  ///< (any) obstacles
  MetricsParams metrics;                   ///< extra metrics
  std::optional<CommsParams> comms;        ///< the links as they are (docs/conditions.md); none: perfect
  std::optional<EnvironmentParams> environment;  ///< wind (docs/conditions.md); none: still air
  std::optional<FailureParams> failures;   ///< UAVs that fail (docs/conditions.md); none: none do
  OutputParams output;                     ///< run-folder contents

  /// Two cylinders of radius 8 m, unbounded in height, axes at (200, +-30) (docs/model.md §5, case 1).
  static std::vector<Obstacle> paper_case1_obstacles();
};

/// Scales the horizontal geometry by `factor` about the origin: x and y of the initial box, of
/// the leader's path (polyline waypoints; harmonic offsets, rates and amplitudes) and of the
/// obstacles (positions and radii). Speeds stay, so the leader's timing stretches by `factor`
/// (harmonic frequencies and altitude-step times); altitudes, dt and the duration stay.
void scale_geometry(Scenario& scenario, double factor);

/// Names of the settings and the paper's two pairings (docs/model.md §5).
[[nodiscard]] const char* to_string(Integrator m);       ///< "rk4" or "euler"
[[nodiscard]] const char* to_string(FailureMode m);      ///< "silent" or "frozen"

/// The paper's method whose pairing this is: "normal" (normal flocking + basic APF) or
/// "proposed" (altitude consensus + improved APF); nullptr for the two other pairings.
[[nodiscard]] const char* method_preset(const FlockingLaw& flocking, const AvoidanceLaw& avoidance);

/// The name of a pairing wherever one is shown or becomes a path (run folders, summary.json's
/// `variant`, reproduce's rows, the replay): its preset where it is one, else
/// "<flocking>+<avoidance>", e.g. "altitude-consensus+apf".
[[nodiscard]] std::string variant_name(const FlockingLaw& flocking, const AvoidanceLaw& avoidance);
[[nodiscard]] std::string variant_name(const ControlParams& control);

}  // namespace wingflock
