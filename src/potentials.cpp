#include "wingflock/potentials.hpp"

#include <cmath>

namespace wingflock {

double pair_potential(double d, double s) { return d * d / (s * s) + std::log(s * s); }

namespace {

/// d^2U_f/ds^2 = -2/s^2 + 6 d^2 / s^4.
double pair_potential_curvature(double d, double s) {
  return -2.0 / (s * s) + 6.0 * d * d / (s * s * s * s);
}

}  // namespace

Mat3 pair_hessian(double d, double s_min, const Vec3& delta) {
  const double s = delta.norm();
  if (s == 0.0) return Mat3::Zero();
  const Vec3 n = delta / s;
  const Mat3 tangential = (Mat3::Identity() - n * n.transpose()) / s;
  if (s < s_min) {
    // Constant slope below the guard: only the direction turns.
    return pair_potential_slope(d, s_min) * tangential;
  }
  return pair_potential_curvature(d, s) * (n * n.transpose()) +
         pair_potential_slope(d, s) * tangential;
}

}  // namespace wingflock
