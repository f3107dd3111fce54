// Olfati-Saber's flocking, Algorithm 2 (Olfati-Saber 2006, "Flocking for multi-agent dynamic
// systems: algorithms and theory", IEEE TAC 51(3), eq. 8-11, 21-24, 59; docs/laws.md):
//
//   u_i = c1_a sum_{j in N_i} phi_a(||q_j - q_i||_s) n_ij        gradient (alpha-lattice)
//       + c2_a sum_{j in N_i} a_ij(q) (p_j - p_i)                 consensus
//       - c1_g L sigma_1((q_i - q_L) / L) - c2_g (p_i - p_L)      navigation (gamma agent)
//
// with the sigma-norm ||z||_s = (sqrt(1 + eps ||z||^2) - 1) / eps, n_ij = (q_j - q_i) /
// sqrt(1 + eps ||q_j - q_i||^2), the bump rho_h, the adjacency a_ij = rho_h(||q_j - q_i||_s / r_a),
// the action phi_a(z) = rho_h(z / r_a) phi(z - d_a), phi(z) = ((a + b) sigma_1(z + c) + a - b) / 2,
// c = |a - b| / sqrt(4 a b), sigma_1(z) = z / sqrt(1 + z^2), r_a = ||r||_s, d_a = ||d||_s; r and
// d are control.r and control.d. L scales the navigation's saturation: Olfati-Saber's sigma_1
// is L = 1 in his units. It reads the graph's rows: no pass over pairs.

#include "laws.hpp"

#include <fmt/format.h>

#include <array>
#include <cmath>

namespace wingflock::detail {

namespace {

/// What the law computes once a step, not once a pair.
struct Constants {
  double r_a, d_a, c;
  Constants(const ControlParams& cp, const OlfatiSaberParams& g)
      : r_a(sigma_norm(cp.r * cp.r, g.epsilon)),
        d_a(sigma_norm(cp.d * cp.d, g.epsilon)),
        c(std::abs(g.a - g.b) / std::sqrt(4.0 * g.a * g.b)) {}
};

[[gnu::always_inline]] inline Vec3 olfati_saber(const OlfatiSaberParams& g, const Constants& k,
                                                const Kinematics& kin, const NeighborGraph& graph,
                                                const LeaderSample& leader, std::size_t i) {
  const Vec3 qi = kin.q[i], pi = kin.p[i];
  Vec3 gradient = Vec3::Zero(), consensus = Vec3::Zero();
  for (const std::int32_t jj : graph.of(i)) {
    const auto j = static_cast<std::size_t>(jj);
    const Vec3 qij = kin.q[j] - qi;
    const double root = std::sqrt(1.0 + g.epsilon * qij.squaredNorm());
    const double z = (root - 1.0) / g.epsilon;  // ||q_j - q_i||_sigma
    const double phi = 0.5 * ((g.a + g.b) * sigma_1(z - k.d_a + k.c) + (g.a - g.b));
    gradient += (bump(z / k.r_a, g.h) * phi / root) * qij;
    consensus += bump(z / k.r_a, g.h) * (kin.p[j] - pi);
  }
  const Vec3 e = (qi - leader.q) / g.gamma_length;
  const Vec3 navigation = -g.c1_gamma * g.gamma_length * e / std::sqrt(1.0 + e.squaredNorm()) -
                          g.c2_gamma * (pi - leader.p);
  return g.c1_alpha * gradient + g.c2_alpha * consensus + navigation;
}

[[gnu::flatten]] void accelerate(const FlockingInputs& in, std::size_t from, std::size_t to,
                                 Vec3* __restrict u) {
  const OlfatiSaberParams& g = in.params.law<OlfatiSaberParams>();
  const Constants k(in.params, g);
  for (std::size_t i = from; i < to; ++i) {
    u[i - from] = olfati_saber(g, k, in.kin, in.graph, in.leader, i);
  }
}

BlockProblem olfati_saber_relations(const OlfatiSaberParams& g) {
  if (g.a <= g.b) return BlockProblem{};
  return BlockProblem{
      "a", fmt::format("{} exceeds control.olfati_saber.b = {} (expected 0 < a <= b) [m/s^2]", g.a, g.b)};
}

}  // namespace

const FlockingLaw& olfati_saber_law() {
  using P = OlfatiSaberParams;
  static constexpr std::array fields{
      param<&P::c1_alpha>("c1_alpha", checks::nonnegative, "1/s^2",
                          "gain of the gradient term sum phi_a(||q_j - q_i||_sigma) n_ij"),
      param<&P::c2_alpha>("c2_alpha", checks::nonnegative, "1/s",
                          "gain of the consensus term sum a_ij (p_j - p_i)"),
      param<&P::a>("a", checks::positive, "m/s^2", "action function phi's a (0 < a <= b)"),
      param<&P::b>("b", checks::positive, "m/s^2", "action function phi's b"),
      param<&P::h>("h", checks::open_unit, "", "plateau h of the bump function rho_h"),
      param<&P::epsilon>("epsilon", checks::open_unit, "1/m", "epsilon of the sigma-norm"),
      param<&P::c1_gamma>("c1_gamma", checks::nonnegative, "1/s^2", "navigation position gain"),
      param<&P::c2_gamma>("c2_gamma", checks::nonnegative, "1/s", "navigation velocity gain"),
      param<&P::gamma_length>("gamma_length", checks::positive, "m",
                              "the navigation's sigma_1 saturates at this distance (Olfati-Saber's: 1 in his units)"),
  };
  static constexpr ParamBlock block = param_block<P, olfati_saber_relations>("olfati_saber", fields);
  static constexpr FlockingLaw law{
      {"olfati-saber",
       "Olfati-Saber (2006), Algorithm 2: the alpha-lattice's gradient and consensus terms "
       "over the sigma-norm, with gamma-agent navigation to the leader (docs/laws.md)",
       &block, {}},
      nullptr,
      accelerate};
  return law;
}

}  // namespace wingflock::detail
