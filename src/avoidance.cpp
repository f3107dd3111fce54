#include "wingflock/avoidance.hpp"

#include "laws.hpp"

#include <fmt/format.h>

#include <cmath>
#include <variant>

#include <Eigen/Cholesky>

#include <algorithm>
#include <array>

namespace wingflock {

bool is_positive_definite(const Mat3& m) {
  Eigen::LLT<Mat3> llt(m);
  return llt.info() == Eigen::Success;
}

double adapt_nu(const LmApfParams& params, const Mat3& G, double nu) {
  const auto pd = [&](double v) { return is_positive_definite(G + v * Mat3::Identity()); };
  nu = std::clamp(nu, params.nu_min, params.nu_max);

  // Algorithm 1 as a state machine over its steps 1-3 (step 4 is `return`).
  int step = 1;
  for (int iteration = 0; iteration < params.max_iterations; ++iteration) {
    switch (step) {
      case 1:
        if (!pd(nu)) {
          if (nu == params.nu_max) return nu;  // cannot grow: G + nu I stays indefinite
          nu = std::min(4.0 * nu, params.nu_max);
          step = 2;
        } else {
          if (nu == params.nu_min) return nu;  // the floor ends the halving (docs/model.md §4)
          nu = std::max(0.5 * nu, params.nu_min);
          step = 3;
        }
        break;
      case 2:
        if (pd(nu)) return nu;
        step = 1;
        break;
      default:  // step 3
        // Doubling back from the first damping that failed gives one at least as large as
        // the last one that passed, so the result is positive definite.
        if (!pd(nu)) return std::min(2.0 * nu, params.nu_max);
        step = 1;
        break;
    }
  }
  return nu;
}

Vec3 apf_acceleration(const ApfParams& params, const PotentialValue& field) {
  return -params.c3 * field.grad;
}

Vec3 lm_apf_acceleration(const LmApfParams& params, const PotentialValue& field, double& nu) {
  if (!field.active) return Vec3::Zero();
  nu = adapt_nu(params, field.hess, nu);
  Eigen::LLT<Mat3> llt(field.hess + nu * Mat3::Identity());
  if (llt.info() != Eigen::Success) {
    // Only when nu is pinned at nu_max (or the iteration cap ran out) and G is more negative
    // still: fall back to the damped gradient direction, B = I / nu.
    return -params.c_o * field.grad / nu;
  }
  return -params.c_o * llt.solve(field.grad);
}

namespace {

/// An obstacle as the laws on its surface see it from q: its centre, or the point of its axis
/// at q's altitude (a cylinder taken as unbounded), and its radius.
struct Round {
  Vec3 centre;
  double radius;
};

Round round_of(const Obstacle& obstacle, const Vec3& q) {
  if (const auto* sphere = std::get_if<Sphere>(&obstacle)) return {sphere->center, sphere->radius};
  const auto& cylinder = std::get<Cylinder>(obstacle);
  return {{cylinder.axis.x(), cylinder.axis.y(), q.z()}, cylinder.radius};
}

}  // namespace

Vec3 beta_agent_acceleration(const BetaAgentParams& params, double epsilon,
                             std::span<const Obstacle> obstacles, const Vec3& q, const Vec3& p) {
  using detail::bump, detail::sigma_1, detail::sigma_norm;
  const double d_b = sigma_norm(params.d_beta * params.d_beta, epsilon);
  Vec3 u = Vec3::Zero();
  for (const Obstacle& obstacle : obstacles) {
    const auto [centre, radius] = round_of(obstacle, q);
    const Vec3 out = q - centre;
    const double distance = out.norm();
    if (distance == 0.0) continue;  // no direction to the surface
    const double mu = radius / distance;
    const Vec3 a = out / distance;
    const Vec3 q_k = mu * q + (1.0 - mu) * centre;
    const Vec3 p_k = mu * (p - a * a.dot(p));
    const Vec3 to = q_k - q;
    if (to.norm() >= params.r_beta) continue;
    const double root = std::sqrt(1.0 + epsilon * to.squaredNorm());
    const double z = (root - 1.0) / epsilon;
    const double rho = bump(z / d_b, params.h);
    const double phi = rho * (sigma_1(z - d_b) - 1.0);
    u += params.c1_beta * phi * to / root + params.c2_beta * rho * (p_k - p);
  }
  return u;
}

Vec3 shill_acceleration(const ShillParams& params, std::span<const Obstacle> obstacles,
                        const Vec3& q, const Vec3& p) {
  Vec3 matched = Vec3::Zero();
  for (const Obstacle& obstacle : obstacles) {
    const auto [centre, radius] = round_of(obstacle, q);
    const Vec3 out = q - centre;
    const double distance = out.norm();
    if (distance == 0.0) continue;  // no normal
    const Vec3 shill = params.v_shill / distance * out;
    const Vec3 difference = shill - p;
    const double v = difference.norm();
    const double allowed = detail::braking_curve(distance - radius - params.r0_shill, params.a_shill,
                                                 params.p_shill);
    if (v > allowed) matched += (v - allowed) / v * difference;
  }
  return matched / params.tau;
}

// The avoidance laws' registrations. Each block function is compiled with the obstacle field
// inlined (`flatten`), and reads its parameters into locals once: the stores to u and nu could
// otherwise alias them, and they would be loaded again for every UAV.

namespace detail {

namespace {

[[gnu::flatten]] void apf_block(const ControlParams& cp, std::span<const Obstacle> obstacles,
                                std::span<const Vec3> q, std::span<const Vec3>, std::span<double>,
                                Vec3* __restrict u) {
  const ApfParams g = cp.law<ApfParams>();
  const ObstaclePotentialParams potential = cp.potential;
  for (std::size_t k = 0; k < q.size(); ++k) {
    u[k] += apf_acceleration(g, obstacle_field(potential, obstacles, q[k]));
  }
}

[[gnu::flatten]] void lm_apf_block(const ControlParams& cp, std::span<const Obstacle> obstacles,
                                   std::span<const Vec3> q, std::span<const Vec3>,
                                   std::span<double> nu, Vec3* __restrict u) {
  const LmApfParams g = cp.law<LmApfParams>();
  const ObstaclePotentialParams potential = cp.potential;
  for (std::size_t k = 0; k < q.size(); ++k) {
    u[k] += lm_apf_acceleration(g, obstacle_field(potential, obstacles, q[k]), nu[k]);
  }
}

[[gnu::flatten]] void beta_block(const ControlParams& cp, std::span<const Obstacle> obstacles,
                                 std::span<const Vec3> q, std::span<const Vec3> p, std::span<double>,
                                 Vec3* __restrict u) {
  const BetaAgentParams g = cp.law<BetaAgentParams>();
  const double epsilon = cp.law<OlfatiSaberParams>().epsilon;
  for (std::size_t k = 0; k < q.size(); ++k) {
    u[k] += beta_agent_acceleration(g, epsilon, obstacles, q[k], p[k]);
  }
}

[[gnu::flatten]] void shill_block(const ControlParams& cp, std::span<const Obstacle> obstacles,
                                  std::span<const Vec3> q, std::span<const Vec3> p, std::span<double>,
                                  Vec3* __restrict u) {
  const ShillParams g = cp.law<ShillParams>();
  for (std::size_t k = 0; k < q.size(); ++k) u[k] += shill_acceleration(g, obstacles, q[k], p[k]);
}

BlockProblem lm_apf_relations(const LmApfParams& g) {
  if (g.nu_min <= g.nu_init && g.nu_init <= g.nu_max) return BlockProblem{};
  return BlockProblem{"nu_init",
                      fmt::format("{} is outside [control.lm_apf.nu_min, control.lm_apf.nu_max] = [{}, {}] "
                                  "(expected nu_min <= nu_init <= nu_max)",
                                  g.nu_init, g.nu_min, g.nu_max)};
}

BlockProblem beta_relations(const BetaAgentParams& g) {
  if (g.d_beta < g.r_beta) return BlockProblem{};
  return BlockProblem{"d_beta", fmt::format("{} is not below control.olfati_saber_beta.r_beta = {} "
                                            "(expected d_beta < r_beta) [m]", g.d_beta, g.r_beta)};
}

constexpr std::array<const char*, 1> reads_potential{"control.potential"};
constexpr std::array<const char*, 1> reads_epsilon{"control.olfati_saber.epsilon"};

}  // namespace

const AvoidanceLaw& apf_law() {
  static constexpr std::array fields{
      param<&ApfParams::c3>("c3", checks::nonnegative, "", "gain c_3 of -c_3 grad U_o (eq. 12)"),
  };
  static constexpr ParamBlock block = param_block<ApfParams>("apf", fields);
  static constexpr AvoidanceLaw law{
      {"apf", "basic APF: the gradient of the obstacles' repulsive potential (eq. 11-12)", &block,
       reads_potential},
      apf_block};
  return law;
}

const AvoidanceLaw& lm_apf_law() {
  using P = LmApfParams;
  static constexpr std::array fields{
      param<&P::c_o>("c_o", checks::nonnegative, "1/s^2",
                     "gain c_o of the damped Newton step (eq. 22; the paper gives no value, docs/model.md §4)"),
      param<&P::nu_init>("nu_init", checks::positive, "1/s^2",
                         "damping nu at t = 0 (within [nu_min, nu_max])"),
      param<&P::nu_min>("nu_min", checks::positive, "1/s^2", "lower bound of nu (Algorithm 1)"),
      param<&P::nu_max>("nu_max", checks::positive, "1/s^2", "upper bound of nu (Algorithm 1)"),
      param<&P::max_iterations>("max_iterations", checks::at_least_one, "",
                                "cap on Algorithm 1's steps per call"),
  };
  static constexpr ParamBlock block = param_block<P, lm_apf_relations>("lm_apf", fields);
  static constexpr AvoidanceLaw law{
      {"lm-apf",
       "improved APF: a Levenberg-Marquardt-damped Newton step on the repulsive potential "
       "(eq. 22, Algorithm 1; the paper's method)",
       &block, reads_potential},
      lm_apf_block};
  return law;
}

const AvoidanceLaw& beta_agents_law() {
  using P = BetaAgentParams;
  static constexpr std::array fields{
      param<&P::c1_beta>("c1_beta", checks::nonnegative, "1/s^2",
                         "gain of the beta gradient term c1_beta phi_b n_k"),
      param<&P::c2_beta>("c2_beta", checks::nonnegative, "1/s",
                         "gain of the beta consensus term c2_beta b_k (p_k - p)"),
      param<&P::d_beta>("d_beta", checks::positive, "m",
                        "distance d' kept from an obstacle's surface (below r_beta)"),
      param<&P::r_beta>("r_beta", checks::positive, "m",
                        "range r' within which an obstacle's beta-agent is seen"),
      param<&P::h>("h", checks::open_unit, "", "plateau h of the beta bump function"),
  };
  static constexpr ParamBlock block = param_block<P, beta_relations>("olfati_saber_beta", fields);
  // The beta-agents' sigma-norm is the alpha-lattice's.
  static constexpr AvoidanceLaw law{
      {"olfati-saber-beta",
       "Olfati-Saber (2006), Algorithm 3: each obstacle seen as a beta-agent on its "
       "surface, kept at d' with the velocity towards it taken away (docs/laws.md)",
       &block, reads_epsilon},
      beta_block};
  return law;
}

const AvoidanceLaw& shill_law() {
  using P = ShillParams;
  static constexpr std::array fields{
      param<&P::r0_shill>("r0_shill", checks::nonnegative, "m",
                          "the braking curve starts this far from an obstacle's surface"),
      param<&P::v_shill>("v_shill", checks::nonnegative, "m/s",
                         "the shill's speed, away from the obstacle along the surface's normal"),
      param<&P::p_shill>("p_shill", checks::positive, "1/s",
                         "slope p_shill of the braking curve near its start"),
      param<&P::a_shill>("a_shill", checks::positive, "m/s^2",
                         "deceleration a_shill of the braking curve"),
      param<&P::tau>("tau", checks::positive, "s",
                     "time constant of the acceleration towards the shill's velocity"),
  };
  static constexpr ParamBlock block = param_block<P>("shill", fields);
  static constexpr AvoidanceLaw law{
      {"shill",
       "Vasarhelyi et al. (2018): a shill agent on each obstacle's surface, flying "
       "away from it, whose velocity is matched under a braking curve (docs/laws.md)",
       &block, {}},
      shill_block};
  return law;
}

}  // namespace detail

}  // namespace wingflock
