#pragma once
/// Metrics (docs/model.md §6): pure functions of snapshots, called outside the step.

#include "wingflock/neighbors.hpp"
#include "wingflock/scenario.hpp"
#include "wingflock/simulation.hpp"

#include <cstdint>
#include <limits>
#include <set>
#include <span>
#include <unordered_map>
#include <utility>
#include <variant>
#include <vector>

namespace wingflock {

/// Second-smallest eigenvalue lambda_2 of the graph Laplacian L = D - A (eq. 23-25), by a
/// dense symmetric eigen-solver; 0 for fewer than two vertices. The same bits from the rows
/// and from the bit matrix of a graph.
[[nodiscard]] double algebraic_connectivity(const NeighborGraph& graph);
[[nodiscard]] double algebraic_connectivity(const BitGraph& graph);

/// lambda_2 of a connected graph's Laplacian for graphs too large for the dense solver: Lanczos
/// (Spectra) on P (L + eps I)^-1 P, P the projection off the constant vector (the eigenvector
/// of eigenvalue 0), with L + eps I factorised once by sparse Cholesky (Eigen, AMD ordering).
/// Its largest eigenvalue is 1 / (lambda_2 + eps). Agrees with the dense solver to about 1e-9
/// relative (tested). Deterministic (fixed start vector). Throws std::runtime_error if the
/// iteration does not converge. Memory: the Cholesky factor, a few times the edges.
[[nodiscard]] double algebraic_connectivity_sparse(const NeighborGraph& graph);

/// The subgraph induced by the largest connected component (the one with the smallest vertex
/// among equals), its vertices renumbered in ascending order.
[[nodiscard]] NeighborGraph largest_component(const NeighborGraph& graph);
[[nodiscard]] BitGraph largest_component(const BitGraph& graph);

/// The working arrays of a component search, and what it found: each vertex's component
/// (numbered in the order of their smallest vertices) and each component's size. Kept from
/// graph to graph, as a run's metrics keep it from step to step, it takes no fresh memory once
/// grown (at 10^6 UAVs, fresh arrays would be 2000 pages faulted in every step).
struct ComponentSearch {
  std::vector<std::int32_t> label;   ///< (vertices) component of each vertex
  std::vector<std::size_t> size;     ///< (components) vertices in each
  std::vector<std::int32_t> parent;  ///< (vertices) the search's union-find forest
  /// (blocks of vertices) the edges from each block to earlier ones, found by the search
  std::vector<std::vector<std::pair<std::int32_t, std::int32_t>>> crossing;
  /// Entries of a row the search takes at a time: 8 (in AVX2's lanes, where the CPU has them),
  /// 1, or 0 for the widest this CPU runs. Every width finds the same components; tests and
  /// benchmarks set it.
  int lanes = 0;
};

/// Number of connected components, by graph search (exact, no tolerance).
[[nodiscard]] std::size_t connected_components(const NeighborGraph& graph);
[[nodiscard]] std::size_t connected_components(const BitGraph& graph);
/// The same in the caller's search, its arrays kept from graph to graph (and its `lanes`).
[[nodiscard]] std::size_t connected_components(const NeighborGraph& graph, ComponentSearch& search);

/// Maneuvering index kappa(t) over one step (docs/model.md §6, eq. 26 with the 1/N):
/// (1/N) sum_i |wrap(psi_i(t+dt) - psi_i(t))| / ((n_max g / V_i(t)) dt)
///           + |h_i(t+dt) - h_i(t)| / (climb_max dt).
[[nodiscard]] double maneuvering_index(const VehicleParams& vehicle, double dt,
                                       std::span<const VehicleState> now,
                                       std::span<const VehicleState> next);

/// Everything measured at one step k (time t_k).
struct StepMetrics {
  double t = 0.0;               ///< t_k [s]
  std::int64_t uavs = 0;        ///< UAVs measured: those that fly the step (none lost)
  double e_q = 0.0;             ///< ||mean_i [x_i, y_i] - [x_L, y_L]|| [m]
  double e_h = 0.0;             ///< |mean_i h_i - h_L| [m]
  double kappa = 0.0;           ///< maneuvering index over [t_k, t_k + dt] [-], as metrics.kappa reads it
  double lambda2 = 0.0;         ///< algebraic connectivity [-]; NaN: not computed at this step
  double lambda2_largest = 0.0; ///< lambda2 of the largest component [-] (= lambda2 when connected); NaN: not computed
  bool connected = false;       ///< the graph is connected (graph search)
  std::int64_t components = 0;  ///< number of connected components
  double min_separation = 0.0;  ///< smallest 3D distance between two UAVs [m]; +inf if N = 1
  /// mean over the UAVs of the distance to the nearest neighbour within r [m] (a UAV without
  /// one is left out); NaN where no UAV has one
  double spacing = 0.0;
  /// the coefficient of variation of those distances (sd / mean): 0 for a perfect lattice
  double spacing_cv = 0.0;
  double min_clearance = 0.0;   ///< smallest signed obstacle distance [m]; +inf, no obstacle
  std::int64_t inside = 0;      ///< UAVs inside an obstacle (rho <= 0)
  std::int64_t degree_sum = 0;  ///< sum of neighbour counts over UAVs (2 x edges)
  Vec3 leader = Vec3::Zero();   ///< q_L(t_k) [m]
  Vec3 leader_velocity = Vec3::Zero();  ///< p_L(t_k) [m/s]
  /// Wall time of this step's sparse lambda2 sample, the largest component's included [s]; 0
  /// where none was taken. Not a metric: the one field two identical runs do not share.
  double lambda2_sample_wall_s = 0.0;
};

/// lambda2 of the graphs seen lately: a graph seen again has the same Laplacian, hence the
/// same lambda2, bit for bit. Under altitude-consensus flocking the edges near r flicker on and
/// off, so a graph often comes back within a few hundred steps (the paper's case 1: 2048 graph
/// changes in 3200 steps, 1252 graphs new to the last 64 and 724 new to the last 1024). The
/// graphs are remembered as bit matrices: n words each at the paper's size.
class Lambda2Memo {
 public:
  static constexpr std::size_t capacity = 1024;  ///< graphs remembered at most
  static constexpr std::size_t max_bytes = std::size_t{8} << 20;  ///< their rows in all (8 MB)

  /// lambda2 of `graph`: the remembered value if the graph is among the last ones solved,
  /// else solve(graph), then remembered (the least recently used graph is forgotten first).
  template <class Solve>
  double lambda2(const BitGraph& graph, Solve&& solve) {
    if (const double* value = find_last(graph)) return *value;  // most steps: no change, no hash
    const std::uint64_t hash = hash_graph(graph);
    if (const double* value = find(hash, graph)) return *value;
    const double value = solve(graph);
    remember(hash, graph, value);
    return value;
  }
  [[nodiscard]] std::int64_t hits() const { return hits_; }      ///< calls that reused a value
  [[nodiscard]] std::int64_t solves() const { return solves_; }  ///< calls that solved

 private:
  static constexpr std::size_t none = std::numeric_limits<std::size_t>::max();
  struct Entry {
    std::uint64_t hash = 0;
    BitGraph graph;         ///< empty: a free slot
    double value = 0.0;
    std::int64_t used = 0;  ///< clock_ at its last use
  };
  static std::uint64_t hash_graph(const BitGraph& graph);
  static std::size_t bytes_of(const BitGraph& graph);
  const double* find_last(const BitGraph& graph);
  const double* find(std::uint64_t hash, const BitGraph& graph);
  void remember(std::uint64_t hash, const BitGraph& graph, double value);
  void forget(std::size_t slot);
  [[nodiscard]] std::size_t least_recently_used() const;

  std::vector<Entry> entries_;                            ///< by slot
  std::unordered_map<std::uint64_t, std::size_t> slots_;  ///< the slot of each remembered hash
  std::vector<std::size_t> free_;                         ///< slots whose graph was forgotten
  std::size_t last_ = none;  ///< the slot used last
  std::size_t bytes_ = 0;    ///< bytes_of over the remembered graphs
  std::int64_t clock_ = 0;
  std::int64_t hits_ = 0;
  std::int64_t solves_ = 0;
};

/// A sparse lambda2 sample that measure_step left to its caller, to be solved later (beside
/// the next steps, on a thread of its own): the graph to solve, and how its value enters the
/// step's metrics.
struct Lambda2Sample {
  bool taken = false;      ///< measure_step left a sample here; its lambda2 fields are NaN until solve_sample
  bool connected = false;  ///< the step's graph is connected: lambda2 is the graph's; else 0, and the value is the largest component's
  std::int64_t dense_max_n = 0;  ///< the scenario's lambda2_max_n: a graph this small is solved densely
  NeighborGraph graph;     ///< the step's graph, or its largest component (renumbered)
  double extract_wall_s = 0.0;   ///< wall time measure_step took to take the sample [s]
};

/// Solves a sample measure_step left: writes lambda2, lambda2_largest and lambda2_sample_wall_s
/// (the extraction's and the solve's) into m, the same values as solved in line.
void solve_sample(const Lambda2Sample& sample, StepMetrics& m);

/// What measure_step reads of one step: the snapshot at t_k and the states at t_k + dt (both
/// by slot), the graph of t_k, the leader's sample at t_k and, where the step's search found
/// them, each UAV's squared distance to its nearest neighbour. The graph is the step's rows or,
/// for a swarm the pass over the pairs searched (Workspace::graph_bits), its bit matrix: the
/// same metrics either way.
struct StepView {
  double t = 0.0;                         ///< t_k [s]
  std::span<const VehicleState> now;      ///< states at t_k
  std::span<const VehicleState> next;     ///< states at t_k + dt
  std::variant<const NeighborGraph*, const BitGraph*> graph;  ///< the graph of t_k
  LeaderSample leader;                    ///< leader at t_k
  /// (empty, or one a UAV) squared distance to the nearest neighbour [m^2] (Workspace::nearest2):
  /// the shortest edge is taken from it, and only the rows of UAVs closer than the collision
  /// radius are walked; empty, every edge is walked.
  std::span<const double> nearest2;
};

/// The StepView of the step `ws` just took from the states it left in ws.next to `next`.
[[nodiscard]] StepView view_of_step(const Workspace& ws, double t, std::span<const VehicleState> next);

/// A UAV inside an obstacle at a step.
struct Incursion {
  std::int32_t uav = 0;       ///< its slot (from measure_step) or its number
  std::int32_t obstacle = 0;  ///< index in scenario.obstacles
  double depth = 0.0;         ///< how far inside, -rho >= 0 [m]
};

/// What measure_step found at a step beside its StepMetrics: the events a run reports UAV by UAV.
struct StepEvents {
  /// the pairs (i, j), i < j, closer than the collision radius at t_k
  std::vector<std::pair<std::int32_t, std::int32_t>> collisions;
  /// the UAVs inside an obstacle at t_k, one entry per UAV and obstacle it is in
  std::vector<Incursion> incursions;
};

/// What measure_step keeps from step to step, and the events it found.
struct MeasureScratch {
  StepEvents events;            ///< (output) the step's events, UAVs by slot
  Lambda2Memo memo;             ///< lambda2 of graphs seen lately (the same values, sooner)
  ComponentSearch components;   ///< the component search's arrays (their contents: scratch)
  /// Where set, a sparse lambda2 sample is not solved but left here (Lambda2Sample).
  Lambda2Sample* defer = nullptr;
  std::vector<double> nearest2;  ///< each UAV's nearest neighbour where the step gave none
};

/// Measures the step: the snapshot at t_k and the step from it to t_k + dt. Pairs closer than
/// the collision radius and UAVs inside obstacles go to scratch.events. lambda2 of a graph (or of a disconnected
/// graph's largest component) seen lately is taken from the memo instead of solved again (the
/// same value).
[[nodiscard]] StepMetrics measure_step(const Scenario& scenario, const StepView& step,
                                       MeasureScratch& scratch);

/// The steady-state spacing is taken from this time on [s], past the random start's transient.
inline constexpr double steady_from_s = 20.0;

/// Run-level metrics (Table 3 and beyond), accumulated step by step.
struct RunMetrics {
  std::int64_t steps = 0;          ///< steps measured
  std::int64_t uav_steps = 0;      ///< UAV-steps measured: each step's UAVs, summed
  double kappa_bar = 0.0;          ///< mean of kappa(t) over the steps (their sum: metrics.kappa time-sum, printed)
  double e_q_bar = 0.0;            ///< mean of e_q(t)
  double e_h_bar = 0.0;            ///< mean of e_h(t)
  double Lambda = 0.0;             ///< fraction of steps with a connected graph, in [0, 1]
  double lambda2_min = 0.0;        ///< smallest lambda2(t) over the steps it was computed; NaN if none
  double lambda2_mean = 0.0;       ///< mean lambda2(t) over those steps; NaN if none
  std::int64_t lambda2_samples = 0;  ///< steps at which lambda2 was computed (all, below lambda2_max_n)
  double lambda2_largest_mean = 0.0; ///< mean lambda2 of the largest component over those steps; NaN if none
  double min_separation = 0.0;     ///< smallest pairwise 3D distance over the run [m]
  /// the steady-state spacing: the time mean of spacing(t) from steady_from_s on [m]; NaN if none
  double spacing = 0.0;
  double spacing_cv = 0.0;         ///< the time mean of spacing_cv(t) over the same steps
  std::int64_t spacing_steps = 0;  ///< the steps these means are over
  std::int64_t collisions = 0;     ///< distinct pairs that ever came closer than the radius
  std::int64_t collision_steps = 0;   ///< steps with at least one such pair
  double min_obstacle_clearance = 0.0;  ///< smallest signed obstacle distance [m]
  std::int64_t steps_inside_obstacles = 0;  ///< UAV-steps with rho <= 0
  std::int64_t max_components = 0; ///< largest number of connected components
  double mean_neighbors = 0.0;     ///< mean number of neighbours per UAV over the run
  ClampCounts clamps;              ///< clamps that bit, per kind, in UAV-steps
  LinkCounts links;                ///< what the links did (scenario.comms; else zero)
  /// the last t_k at which the graph was connected [s]; NaN if it never was
  double last_connected_t = std::numeric_limits<double>::quiet_NaN();
};

/// The UAVs that entered one obstacle over a run.
struct ObstacleIncursions {
  std::int32_t obstacle = 0;       ///< index in scenario.obstacles
  std::int64_t uav_steps = 0;      ///< UAV-steps inside it
  double deepest = 0.0;            ///< the deepest a UAV went inside [m]
  double first_t = 0.0;            ///< the first t_k with a UAV inside [s]
  std::vector<std::int32_t> uavs;  ///< the UAVs that were inside, ascending
};

/// Accumulates StepMetrics into RunMetrics; sums are in step order, so results are exact
/// functions of the run.
class RunMetricsAccumulator {
 public:
  /// What the accumulator holds after some steps: with the run's state, what a resumed run
  /// needs to end with the same metrics.
  struct Sums {
    RunMetrics sum;                  ///< the sums, extremes and counts of the steps so far
    double degree_sum = 0.0;         ///< neighbour counts summed over UAVs and steps
    std::int64_t lambda2_steps = 0;  ///< steps with lambda2
    std::int64_t connected_steps = 0;
    std::vector<std::pair<std::int32_t, std::int32_t>> pairs;  ///< colliding pairs, ascending
    std::vector<ObstacleIncursions> incursions;  ///< by obstacle, ascending; only those entered
  };

  RunMetricsAccumulator() = default;
  /// Goes on from the sums another accumulator of the same run left.
  explicit RunMetricsAccumulator(const Sums& sums);
  /// Folds a step in, with its events (UAVs by number).
  void add(const StepMetrics& m, const StepEvents& events, const ClampCounts& clamps,
           const LinkCounts& links = {});
  /// The run's metrics, kappa_bar over the steps as `kappa` reads it (the steps' kappa are
  /// already over the UAVs as it reads them).
  [[nodiscard]] RunMetrics result(KappaReading kappa = KappaReading::mean) const;
  [[nodiscard]] Sums sums() const;
  /// The obstacles UAVs entered, ascending.
  [[nodiscard]] const std::vector<ObstacleIncursions>& incursions() const { return incursions_; }

 private:
  RunMetrics sum_;
  double degree_sum_ = 0.0;
  std::int64_t lambda2_steps_ = 0;
  std::int64_t connected_steps_ = 0;
  std::set<std::pair<std::int32_t, std::int32_t>> pairs_;
  std::vector<ObstacleIncursions> incursions_;
};

}  // namespace wingflock
