#include "wingflock/avoidance.hpp"

#include "test_support.hpp"

#include <Eigen/Cholesky>
#include <Eigen/Geometry>

namespace wingflock {
namespace {

Mat3 diag(double a, double b, double c) { return Vec3(a, b, c).asDiagonal(); }

/// A symmetric matrix with the given eigenvalues in a rotated basis.
Mat3 rotated(double a, double b, double c) {
  const Mat3 R = Eigen::AngleAxisd(0.7, Vec3(1, 2, 3).normalized()).toRotationMatrix();
  return R * diag(a, b, c) * R.transpose();
}

TEST(AdaptNu, ReturnsPositiveDefiniteWithinBoundsForEveryKindOfG) {
  const LmApfParams params;
  const std::vector<std::pair<const char*, Mat3>> matrices{
      {"indefinite", rotated(-3.0, 1.0, 2.0)},
      {"negative definite", rotated(-50.0, -2.0, -0.1)},
      {"zero", Mat3::Zero()},
      {"positive semidefinite", diag(0.0, 1.0, 2.0)},
      {"positive definite", rotated(1.0, 2.0, 3.0)},
  };
  for (const auto& [name, G] : matrices) {
    for (const double start : {1e-6, 1e-3, 1.0, 37.0, 1e6}) {
      const double nu = adapt_nu(params, G, start);
      EXPECT_GE(nu, params.nu_min) << name << " from " << start;
      EXPECT_LE(nu, params.nu_max) << name << " from " << start;
      EXPECT_TRUE(is_positive_definite(G + nu * Mat3::Identity())) << name << " from " << start;
    }
  }
}

TEST(AdaptNu, IndefiniteGetsADampingNearItsMostNegativeEigenvalue) {
  // Algorithm 1 stops within a factor 4 of the smallest admissible damping (|lambda_min|).
  const LmApfParams params;
  const Mat3 G = rotated(-3.0, 1.0, 2.0);
  for (const double start : {1.0, 100.0, 1e5}) {
    const double nu = adapt_nu(params, G, start);
    EXPECT_GT(nu, 3.0) << start;
    EXPECT_LE(nu, 12.0) << start;
  }
}

TEST(AdaptNu, PositiveDefiniteGEndsAtTheFloor) {
  // The paper's loop would halve forever here; the floor ends it (docs/model.md §4).
  const LmApfParams params;
  EXPECT_EQ(adapt_nu(params, rotated(1.0, 2.0, 3.0), 1.0), params.nu_min);
}

TEST(AdaptNu, IterationCapAndCeilingEndTheLoop) {
  LmApfParams params;
  params.max_iterations = 3;
  const double nu = adapt_nu(params, rotated(1.0, 2.0, 3.0), 1.0);
  EXPECT_GT(nu, params.nu_min);  // stopped by the cap, not the floor
  const LmApfParams defaults;
  EXPECT_EQ(adapt_nu(defaults, diag(-1e7, 1.0, 1.0), 1.0), defaults.nu_max);
}

TEST(LmApf, NewtonDirectionWhenHessianIsPositiveDefinite) {
  const LmApfParams params;
  PotentialValue field;
  field.active = true;
  field.grad = Vec3(1.0, -2.0, 0.5);
  field.hess = rotated(2.0, 3.0, 4.0);
  double nu = 1.0;
  const Vec3 f = lm_apf_acceleration(params, field, nu);
  EXPECT_EQ(nu, params.nu_min);
  const Vec3 newton = -(field.hess + nu * Mat3::Identity()).llt().solve(field.grad);
  EXPECT_TRUE(test::near_rel(f, newton, 1e-14));
  EXPECT_LT(f.dot(field.grad), 0.0);  // a descent direction
}

TEST(LmApf, InactiveFieldGivesNoForceAndKeepsNu) {
  const LmApfParams params;
  double nu = 7.0;
  EXPECT_TRUE(lm_apf_acceleration(params, PotentialValue{}, nu).isZero());
  EXPECT_EQ(nu, 7.0);
}

TEST(LmApf, FallsBackToDampedGradientWhenNuIsPinned) {
  const LmApfParams params;
  PotentialValue field;
  field.active = true;
  field.grad = Vec3(1.0, 0.0, 0.0);
  field.hess = diag(-1e7, 1.0, 1.0);
  double nu = 1.0;
  const Vec3 f = lm_apf_acceleration(params, field, nu);
  EXPECT_TRUE(test::near_rel(f, Vec3(-1e-6, 0.0, 0.0), 1e-12));
}

TEST(Apf, NegativeGradientTimesGain) {
  ApfParams params;
  params.c3 = 2.5;
  PotentialValue field;
  field.grad = Vec3(1.0, -2.0, 3.0);
  EXPECT_EQ(apf_acceleration(params, field), Vec3(-2.5, 5.0, -7.5));
}

}  // namespace
}  // namespace wingflock
