#pragma once
/// Small vector types and angle helpers shared by every stage.

#include <Eigen/Core>

#include <cmath>
#include <numbers>

namespace wingflock {

using Vec2 = Eigen::Vector2d;  ///< horizontal vector [x, y] (inertial frame)
using Vec3 = Eigen::Vector3d;  ///< 3D vector [x, y, h] (inertial frame, h up)
using Mat3 = Eigen::Matrix3d;  ///< 3x3 matrix in the [x, y, h] frame

/// ||v||^2 as (x^2 + y^2) + z^2, the order of Eigen's squaredNorm of a Vec3, in one place.
inline double squared_norm(const Vec3& v) {
  return (v.x() * v.x() + v.y() * v.y()) + v.z() * v.z();
}

/// ||a - b||^2 as squared_norm(a - b): the neighbour test of eq. 6 in one order of operations
/// for every search (brute force, the grid, the pass over the pairs), which then agree bit for
/// bit; symmetric in a and b, bit for bit.
inline double squared_distance(const Vec3& a, const Vec3& b) { return squared_norm(a - b); }

/// Wraps an angle to (-pi, pi] [rad]. Headings are wrapped wherever they are compared or
/// differenced (docs/model.md §1).
inline double wrap_angle(double a) {
  // Within (-pi, pi] the remainder below is a itself, exactly (quotient below 1/2, or 1/2
  // rounded to the even 0): the common case skips the slow library call.
  if (a > -std::numbers::pi && a <= std::numbers::pi) return a;
  constexpr double two_pi = 2.0 * std::numbers::pi;
  double w = std::remainder(a, two_pi);  // in [-pi, pi]
  if (w <= -std::numbers::pi) w += two_pi;
  return w;
}

}  // namespace wingflock
