#include "wingflock/avoidance.hpp"

#include <Eigen/Cholesky>

#include <algorithm>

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

}  // namespace wingflock
