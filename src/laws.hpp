#pragma once
// Internal: the functions several laws share. Each law is declared in its own file and
// registered in src/laws.cpp (docs/laws.md: adding a law).

#include "wingflock/flocking.hpp"

#include <cmath>
#include <numbers>

namespace wingflock::detail {

/// The leader's position error e = q - q_L as every law's leader feedback sees it: e itself,
/// or saturated at control.leader_saturation (e / sqrt(1 + (|e| / L)^2)).
[[gnu::always_inline]] inline Vec3 leader_position_error(const ControlParams& cp, const Vec3& e) {
  if (cp.leader_saturation <= 0.0) return e;
  const double ratio = e.norm() / cp.leader_saturation;
  return e / std::sqrt(1.0 + ratio * ratio);
}

// Olfati-Saber's (2006) functions, shared by his flocking law and his obstacle beta-agents.

/// The sigma-norm (sqrt(1 + eps ||z||^2) - 1) / eps of a vector of squared norm z2.
[[gnu::always_inline]] inline double sigma_norm(double z2, double eps) {
  return (std::sqrt(1.0 + eps * z2) - 1.0) / eps;
}

/// The bump function rho_h: 1 on [0, h), a half cosine down to 0 on [h, 1], 0 beyond.
[[gnu::always_inline]] inline double bump(double z, double h) {
  if (z < h) return z >= 0.0 ? 1.0 : 0.0;
  if (z > 1.0) return 0.0;
  return 0.5 * (1.0 + std::cos(std::numbers::pi * (z - h) / (1.0 - h)));
}

/// sigma_1(z) = z / sqrt(1 + z^2).
[[gnu::always_inline]] inline double sigma_1(double z) { return z / std::sqrt(1.0 + z * z); }

/// Vasarhelyi et al.'s (2018) braking curve D(r; a, p): the largest velocity difference that
/// a deceleration a can still take away within the distance r, linear with slope p near 0
/// (where the constant deceleration would be too stiff):
///   0 for r <= 0,  r p for r p <= a / p,  sqrt(2 a r - a^2 / p^2) beyond (C1 at the joint).
[[gnu::always_inline]] inline double braking_curve(double r, double a, double p) {
  if (r <= 0.0) return 0.0;
  if (r * p <= a / p) return r * p;
  return std::sqrt(2.0 * a * r - a * a / (p * p));
}

}  // namespace wingflock::detail
