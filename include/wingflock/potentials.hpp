#pragma once
/// The flocking pair potential U_f (eq. 10) and its derivatives.

#include "wingflock/math.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace wingflock {

/// U_f(s) = d^2 / s^2 + ln s^2 (eq. 10): minimum at s = d [m], repulsive below, attractive above.
[[nodiscard]] double pair_potential(double d, double s);

/// dU_f/ds = 2/s - 2 d^2 / s^3.
[[nodiscard]] inline double pair_potential_slope(double d, double s) {
  return 2.0 / s - 2.0 * d * d / (s * s * s);
}

/// Gradient with respect to q_i of U_f(||delta||), delta = q_i - q_j [m] (eq. 9 and 18), for
/// one d and s_min, given s2 = squared_norm(delta) (the neighbour test has it already).
/// Singularity guard (docs/model.md §3): the derivative dU_f/ds is evaluated at max(s, s_min), so the
/// force stays finite for coincident or nearly coincident pairs; its direction is still
/// delta / s. At s = 0 there is no direction and the gradient is zero. For the horizontal
/// channel pass delta with a zero third component. Defined here and built once for a loop
/// over pairs, with its constants: the flocking sums call it for every neighbour.
class PairGradient {
 public:
  PairGradient(double d, double s_min)
      : d_(d), s_min_(s_min), d2_(d * d),
        guard2_(std::max(s_min * s_min, std::numeric_limits<double>::denorm_min())) {}

  [[nodiscard]] Vec3 operator()(const Vec3& delta, double s2) const {
    // The common case first, in one comparison: at least s_min^2 and, through the smallest
    // double above zero, not zero (for any s_min, 0 and below the doubles' range included).
    if (s2 >= guard2_) {
      // U_f'(s) / s = (2 / s^2) (1 - d^2 / s^2): no square root and one division.
      const double inverse = 1.0 / s2;
      return (2.0 * inverse * (1.0 - d2_ * inverse)) * delta;
    }
    if (s2 == 0.0) return Vec3::Zero();
    return (pair_potential_slope(d_, s_min_) / std::sqrt(s2)) * delta;
  }

 private:
  double d_, s_min_;
  double d2_;      ///< d^2
  double guard2_;  ///< s_min^2, or the smallest double above zero if that is smaller
};

/// The same, one pair.
[[nodiscard]] inline Vec3 pair_gradient(double d, double s_min, const Vec3& delta, double s2) {
  return PairGradient(d, s_min)(delta, s2);
}

/// The same, s2 = squared_norm(delta) given: the neighbour test has it already.
[[nodiscard]] inline Vec3 pair_gradient(double d, double s_min, const Vec3& delta) {
  return pair_gradient(d, s_min, delta, squared_norm(delta));
}

/// Hessian with respect to q_i of the guarded U_f(||delta||), consistent with pair_gradient.
[[nodiscard]] Mat3 pair_hessian(double d, double s_min, const Vec3& delta);

}  // namespace wingflock
