#pragma once
/// Obstacle-avoidance accelerations: the basic APF (eq. 12) and the Levenberg-Marquardt-damped
/// Newton APF of the paper (eq. 22, Algorithm 1).

#include "wingflock/obstacles.hpp"

namespace wingflock {

/// Basic artificial potential field: f_o = -c3 grad U_o (eq. 12).
struct ApfParams {
  double c3 = 1.0;  ///< gain c_3 [-] (eq. 12, Table 2)
};

/// Improved APF: f_o = -c_o (G + nu I)^-1 grad U_o (eq. 22) with nu adapted by Algorithm 1.
struct LmApfParams {
  double c_o = 1.0;         ///< gain c_o [1/s^2] (eq. 22; the paper gives no value)
  double nu_init = 1.0;     ///< damping nu of every UAV at t = 0 [1/s^2]
  double nu_min = 1e-6;     ///< lower bound of nu [1/s^2]: ends Algorithm 1 when G > 0
  double nu_max = 1e6;      ///< upper bound of nu [1/s^2]
  int max_iterations = 200; ///< cap on the steps of Algorithm 1 per call
};

/// True when the symmetric matrix m is positive definite (tested by Cholesky, docs/model.md §4).
[[nodiscard]] bool is_positive_definite(const Mat3& m);

/// Algorithm 1: from the previous nu, quadruples nu until G + nu I is positive definite, or,
/// when it already is, halves nu until it is not and then doubles it back once. nu stays in
/// [nu_min, nu_max]; reaching nu_min with G + nu I still positive definite ends the loop (the
/// paper's loop would halve forever), as does the iteration cap.
[[nodiscard]] double adapt_nu(const LmApfParams& params, const Mat3& G, double nu);

/// f_o = -c3 grad U_o (eq. 12).
[[nodiscard]] Vec3 apf_acceleration(const ApfParams& params, const PotentialValue& field);

/// f_o = -c_o (G + nu I)^-1 grad U_o (eq. 22). Updates nu (controller memory) by Algorithm 1
/// when the field is active and leaves it untouched otherwise (f_o = 0 there).
[[nodiscard]] Vec3 lm_apf_acceleration(const LmApfParams& params, const PotentialValue& field,
                                       double& nu);

}  // namespace wingflock
