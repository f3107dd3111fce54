#include "wingflock/flocking.hpp"

#include "wingflock/potentials.hpp"

#include "laws.hpp"

#include <algorithm>
#include <array>
#include <bit>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace wingflock {

namespace {

using detail::leader_position_error;

/// The paper's two laws, which share their sums and their pass over the pairs.
enum class Paper { normal, altitude_consensus };

template <Paper method>
using Gains =
    std::conditional_t<method == Paper::normal, NormalFlockingParams, AltitudeConsensusParams>;

/// q_i - q_j as the pair potential of the flocking law sees it: in 3D for normal flocking,
/// horizontal (third component zero) for altitude consensus.
template <Paper method>
Vec3 potential_delta(const Vec3& delta) {
  if constexpr (method == Paper::normal) {
    return delta;
  } else {
    return {delta.x(), delta.y(), 0.0};
  }
}

/// grad U_f of q_i - q_j as the flocking law sees it (potential_delta), from the squares the
/// neighbour test forms: horizontal2 = dx^2 + dy^2 and s2 = horizontal2 + dz^2, the squared
/// norms of the horizontal and the 3D delta (squared_norm's order; + 0^2 changes no bit).
template <Paper method>
[[gnu::always_inline]] inline Vec3 potential_gradient(const PairGradient& gradient_of,
                                                      const Vec3& delta, double horizontal2,
                                                      double s2) {
  if constexpr (method == Paper::normal) {
    return gradient_of(delta, s2);
  } else {
    return gradient_of(potential_delta<method>(delta), horizontal2);
  }
}

/// UAV i's sums from its row. The sums and the laws are inlined into their callers (once per
/// UAV and step), so the sums pass to the law in registers.
template <Paper method>
[[gnu::always_inline]] inline NeighbourSums sums_of_row(const ControlParams& cp, const Kinematics& kin,
                                                       const NeighborGraph& graph, std::size_t i) {
  // Local sums, not the returned object's: those the compiler keeps in registers.
  Vec3 q = Vec3::Zero(), p = Vec3::Zero(), potential = Vec3::Zero();
  const Vec3 qi = kin.q[i];
  const PairGradient gradient_of(cp.d, cp.s_min);
  for (const std::int32_t jj : graph.of(i)) {
    const auto j = static_cast<std::size_t>(jj);
    if constexpr (method == Paper::altitude_consensus) q += kin.q[j];
    p += kin.p[j];
    const Vec3 delta = qi - kin.q[j];
    const double horizontal2 = delta.x() * delta.x() + delta.y() * delta.y();
    potential += potential_gradient<method>(gradient_of, delta, horizontal2,
                                            horizontal2 + delta.z() * delta.z());
  }
  return {q, p, potential, static_cast<double>(graph.degree(i))};
}

/// Never inlined: inlined by the link-time optimiser into the step's sense pass, it shares that
/// pass's registers, and the paper-size steps slow down. With `nearest` it also keeps each
/// UAV's nearest neighbour in nearest2; without, nearest2 is not touched.
template <Paper method, bool nearest>
[[gnu::noinline]] void pass_over_pairs(const ControlParams& cp, const Kinematics& kin,
                                       std::span<NeighbourSums> sums, BitGraph& graph,
                                       std::span<double> nearest2) {
  const std::size_t n = kin.q.size();
  graph.n = n;
  const std::size_t words = graph.words();
  graph.bits.assign(n * words, 0);
  std::fill(sums.begin(), sums.end(), NeighbourSums{});
  if constexpr (nearest) std::fill(nearest2.begin(), nearest2.end(), std::numeric_limits<double>::infinity());
  // Locals: the stores to the sums could otherwise alias the parameters and the arrays.
  const double r2 = cp.r * cp.r;
  const PairGradient gradient_of(cp.d, cp.s_min);
  const Vec3* const q = kin.q.data();
  const Vec3* const p = kin.p.data();
  NeighbourSums* const out = sums.data();
  double* const near = nearest2.data();
  std::uint64_t* const bit = graph.bits.data();

  // Row i adds its pairs (i, j > i) to both sums. Sum v gets its j < v in ascending j from
  // their rows, before its own row adds its j > v: ascending j throughout, from zero, as
  // sums_of_row. grad U_f(q_j - q_i) = -grad U_f(q_i - q_j) exactly, and s - g = s + (-g).
  // Normal flocking needs no sum of positions.
  constexpr bool sum_q = method == Paper::altitude_consensus;
  for (std::size_t i = 0; i < n; ++i) {
    const Vec3 qi = q[i], pi = p[i];
    NeighbourSums si = out[i];
    double near_i = nearest ? near[i] : 0.0;  // its pairs with j < i are in already
    const std::uint64_t bit_i = std::uint64_t{1} << (i % 64);
    for (std::size_t w = (i + 1) / 64; w < words; ++w) {
      std::uint64_t word = 0;  // row i's bits of this word, in a register
      for (std::size_t j = std::max(i + 1, 64 * w); j < std::min(n, 64 * w + 64); ++j) {
        const Vec3 delta = qi - q[j];
        const double horizontal2 = delta.x() * delta.x() + delta.y() * delta.y();
        const double s2 = horizontal2 + delta.z() * delta.z();  // squared_distance(qi, q[j])
        if (!(s2 <= r2)) continue;  // the test of find_neighbors_brute_force
        word |= std::uint64_t{1} << (j % 64);
        bit[j * words + i / 64] |= bit_i;
        const Vec3 gradient = potential_gradient<method>(gradient_of, delta, horizontal2, s2);
        NeighbourSums& sj = out[j];
        if constexpr (nearest) {
          near_i = std::min(near_i, s2);
          near[j] = std::min(near[j], s2);
        }
        if constexpr (sum_q) {
          si.q += q[j];
          sj.q += qi;
        }
        si.p += p[j];
        si.potential += gradient;
        sj.p += pi;
        sj.potential -= gradient;
      }
      bit[i * words + w] |= word;
    }
    out[i] = si;
    if constexpr (nearest) near[i] = near_i;
  }

  for (std::size_t i = 0; i < n; ++i) {
    int degree = 0;
    for (std::size_t w = 0; w < words; ++w) degree += std::popcount(bit[i * words + w]);
    out[i].degree = degree;
  }
}

/// Normal 3D flocking (eq. 8-13) without f_o:
/// -c1 sum_j (p_i - p_j) - c2 sum_j grad U_f(||q_i - q_j||) - c4 (p_i - p_L) - c5 (q_i - q_L).
[[gnu::always_inline]] inline Vec3 normal_flocking(const ControlParams& cp,
                                                   const NormalFlockingParams& g, const Kinematics& kin,
                                                   const NeighbourSums& sums, const LeaderSample& leader,
                                                   std::size_t i) {
  const Vec3 consensus = sums.degree * kin.p[i] - sums.p;  // sum_j (p_i - p_j)
  return -g.c1 * consensus - g.c2 * sums.potential - g.c4 * (kin.p[i] - leader.p) -
         g.c5 * leader_position_error(cp, kin.q[i] - leader.q);
}

/// Altitude-consensus flocking (eq. 18-21) without f_o. Horizontal channel: consensus and
/// pair potential on [x, y], local averages over N_i and i itself (eq. 19-20) tracking the
/// leader. Vertical channel: altitude and climb-rate consensus plus leader feedback.
[[gnu::always_inline]] inline Vec3 altitude_consensus(const ControlParams& cp,
                                                      const AltitudeConsensusParams& g,
                                                      const Kinematics& kin, const NeighbourSums& sums,
                                                      const LeaderSample& leader, std::size_t i) {
  const Vec3 consensus = sums.degree * kin.p[i] - sums.p;  // sum_j (p_i - p_j): xy for eq. 18, z for eq. 21
  const Vec3 spacing = sums.degree * kin.q[i] - sums.q;    // sum_j (q_i - q_j), z used by eq. 21
  const double share = 1.0 / (sums.degree + 1.0);  // the local averages over N_i and i itself
  const Vec3 q_bar = (kin.q[i] + sums.q) * share;
  const Vec3 p_bar = (kin.p[i] + sums.p) * share;

  // Eq. 18 (horizontal components only).
  const Vec3 e_bar(q_bar.x() - leader.q.x(), q_bar.y() - leader.q.y(), 0.0);
  const Vec3 u_h = -g.c_p * consensus - g.c_q * sums.potential -
                   g.c_ql * leader_position_error(cp, e_bar) - g.c_pl * (p_bar - leader.p);
  // Eq. 21 (vertical component only).
  const double u_z = -g.c_hd * consensus.z() - g.c_h * spacing.z() -
                     g.c_hdl * (kin.p[i].z() - leader.p.z()) -
                     g.c_hl * (kin.q[i].z() - leader.q.z());
  return {u_h.x(), u_h.y(), u_z};
}

/// A paper law's accelerations of a block: its sums from the pass over pairs where given,
/// else from the rows; the sums and the law inlined, so the sums pass to the law in registers.
/// Everything it calls is inlined (`flatten`: the pair gradient too); u is restrict, since a
/// store to it could otherwise alias the gains and the snapshot, loaded again for every UAV.
template <Paper method>
[[gnu::flatten]] void accelerate(const FlockingInputs& in, std::size_t from, std::size_t to,
                                 Vec3* __restrict u) {
  const auto& gains = in.params.law<Gains<method>>();
  const auto law = [&](const NeighbourSums& sums, std::size_t i) {
    if constexpr (method == Paper::normal) {
      return normal_flocking(in.params, gains, in.kin, sums, in.leader, i);
    } else {
      return altitude_consensus(in.params, gains, in.kin, sums, in.leader, i);
    }
  };
  if (!in.sums.empty()) {
    for (std::size_t i = from; i < to; ++i) u[i - from] = law(in.sums[i], i);
  } else {
    for (std::size_t i = from; i < to; ++i) {
      u[i - from] = law(sums_of_row<method>(in.params, in.kin, in.graph, i), i);
    }
  }
}

/// A law given in code has answered for the whole swarm before the blocks (the step's
/// Commander asks it): its block is a copy.
void accelerate_given(const FlockingInputs& in, std::size_t from, std::size_t to, Vec3* u) {
  if (in.given.size() < to) {
    throw std::invalid_argument("an external flocking law is asked for the whole swarm at once");
  }
  std::copy(in.given.begin() + static_cast<std::ptrdiff_t>(from),
            in.given.begin() + static_cast<std::ptrdiff_t>(to), u);
}

/// The pass with the nearest neighbours where nearest2 is given, without where it is empty.
template <Paper method>
void pairs(const ControlParams& cp, const Kinematics& kin, std::span<NeighbourSums> sums,
           BitGraph& graph, std::span<double> nearest2) {
  if (nearest2.empty()) {
    pass_over_pairs<method, false>(cp, kin, sums, graph, nearest2);
  } else {
    pass_over_pairs<method, true>(cp, kin, sums, graph, nearest2);
  }
}

}  // namespace

namespace detail {

const FlockingLaw& normal_law() {
  using P = NormalFlockingParams;
  static constexpr std::array fields{
      param<&P::c1>("c1", checks::nonnegative, "1/s", "velocity consensus c_1 (eq. 9)"),
      param<&P::c2>("c2", checks::nonnegative, "m^2/s^2", "pair potential c_2 (eq. 9)"),
      param<&P::c4>("c4", checks::nonnegative, "1/s", "leader velocity feedback c_4 (eq. 13)"),
      param<&P::c5>("c5", checks::nonnegative, "1/s^2", "leader position feedback c_5 (eq. 13)"),
  };
  static constexpr ParamBlock block = param_block<P>("normal", fields);
  static constexpr FlockingLaw law{
      {"normal",
       "Olfati-Saber-style 3D flocking: velocity consensus, pair potential and leader feedback "
       "in 3D (eq. 8-13; the paper's baseline)",
       &block, {}},
      pairs<Paper::normal>,
      accelerate<Paper::normal>};
  return law;
}

const FlockingLaw& altitude_consensus_law() {
  using P = AltitudeConsensusParams;
  static constexpr std::array fields{
      param<&P::c_p>("c_p", checks::nonnegative, "1/s", "horizontal velocity consensus c_p (eq. 18)"),
      param<&P::c_q>("c_q", checks::nonnegative, "m^2/s^2", "horizontal pair potential c_q (eq. 18)"),
      param<&P::c_ql>("c_ql", checks::nonnegative, "1/s^2",
                      "local-average position tracking c_q^l (eq. 18; Table 2 is ambiguous, docs/model.md §3)"),
      param<&P::c_pl>("c_pl", checks::nonnegative, "1/s",
                      "local-average velocity tracking c_p^l (eq. 18)"),
      param<&P::c_hd>("c_hd", checks::nonnegative, "1/s", "climb-rate consensus c_hdot (eq. 21)"),
      param<&P::c_h>("c_h", checks::nonnegative, "1/s^2", "altitude consensus c_h (eq. 21)"),
      param<&P::c_hdl>("c_hdl", checks::nonnegative, "1/s",
                       "leader climb-rate feedback c_hdot^l (eq. 21)"),
      param<&P::c_hl>("c_hl", checks::nonnegative, "1/s^2", "leader altitude feedback c_h^l (eq. 21)"),
  };
  static constexpr ParamBlock block = param_block<P>("altitude_consensus", fields);
  static constexpr FlockingLaw law{
      {"altitude-consensus",
       "horizontal flocking tracking the local average, with altitude and climb-rate consensus "
       "(eq. 17-21; the paper's method)",
       &block, {}},
      pairs<Paper::altitude_consensus>,
      accelerate<Paper::altitude_consensus>};
  return law;
}

}  // namespace detail

const FlockingLaw& external_law() {
  static constexpr FlockingLaw law{
      {"external", "a law given in code (ControlParams::external; the Python package's controllers)",
       nullptr, {}},
      nullptr,
      accelerate_given};
  return law;
}

NeighbourSums neighbour_sums(const ControlParams& params, const Kinematics& kin,
                             const NeighborGraph& graph, std::size_t i) {
  if (params.flocking == &detail::normal_law()) {
    return sums_of_row<Paper::normal>(params, kin, graph, i);
  }
  if (params.flocking == &detail::altitude_consensus_law()) {
    return sums_of_row<Paper::altitude_consensus>(params, kin, graph, i);
  }
  return {};  // no sums
}

void neighbours_and_sums(const ControlParams& params, const Kinematics& kin,
                         std::span<NeighbourSums> sums, BitGraph& graph, std::span<double> nearest2) {
  params.flocking->pairs(params, kin, sums, graph, nearest2);
}

Vec3 flocking_acceleration(const ControlParams& params, const Kinematics& kin,
                           const NeighbourSums& sums, const LeaderSample& leader, std::size_t i) {
  if (params.flocking == &detail::normal_law()) {
    return normal_flocking(params, params.law<NormalFlockingParams>(), kin, sums, leader, i);
  }
  if (params.flocking == &detail::altitude_consensus_law()) {
    return altitude_consensus(params, params.law<AltitudeConsensusParams>(), kin, sums, leader, i);
  }
  return Vec3::Zero();  // no sums
}

Vec3 flocking_acceleration(const ControlParams& params, const Kinematics& kin,
                           const NeighborGraph& graph, const LeaderSample& leader,
                           std::size_t i) {
  Vec3 u;
  params.flocking->accelerate(FlockingInputs{params, kin, graph, {}, leader, {}}, i, i + 1, &u);
  return u;
}

Vec3 avoidance_acceleration(const ControlParams& params, std::span<const Obstacle> obstacles,
                            const Vec3& q, const Vec3& p, double& nu) {
  Vec3 u = Vec3::Zero();
  if (!obstacles.empty()) {
    params.avoidance->accelerate(params, obstacles, {&q, 1}, {&p, 1}, {&nu, 1}, &u);
  }
  return u;
}

}  // namespace wingflock
