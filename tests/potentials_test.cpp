#include "wingflock/potentials.hpp"

#include "test_support.hpp"

namespace wingflock {
namespace {

constexpr double d = 20.0;
constexpr double s_min = 0.5;

// Central differences with h = 1e-5 m on fields varying over metres: truncation error
// ~h^2 |f'''| ~ 1e-10 and round-off ~1e-16 |f| / h ~ 1e-11; 1e-6 relative leaves a wide margin
// while still catching any wrong term (those are O(1) relative errors).
constexpr double h = 1e-5;
constexpr double tol = 1e-6;

TEST(PairPotential, MinimumAtDesiredDistance) {
  EXPECT_LT(pair_potential(d, d), pair_potential(d, 0.9 * d));
  EXPECT_LT(pair_potential(d, d), pair_potential(d, 1.1 * d));
  EXPECT_TRUE(pair_gradient(d, s_min, Vec3(d, 0, 0)).isZero(1e-12));
}

TEST(PairPotential, GradientMatchesFiniteDifferences) {
  for (const Vec3& delta : {Vec3(3, 4, 0), Vec3(-10, 5, 7), Vec3(15, -12, 3), Vec3(0.3, 0.5, 0.1),
                           Vec3(24, 0.5, -1)}) {
    const auto U = [](const Vec3& x) { return pair_potential(d, x.norm()); };
    EXPECT_TRUE(test::near_rel(pair_gradient(d, s_min, delta), test::fd_gradient(U, delta, h), tol))
        << "delta " << delta.transpose();
  }
}

TEST(PairPotential, HessianMatchesFiniteDifferencesOfGradient) {
  // Also below s_min, where the guarded gradient is no longer that of U_f but the Hessian must
  // still be its Jacobian.
  for (const Vec3& delta : {Vec3(3, 4, 0), Vec3(-10, 5, 7), Vec3(0.2, 0.1, 0.05), Vec3(0.0, 0.3, 0)}) {
    const auto g = [](const Vec3& x) { return pair_gradient(d, s_min, x); };
    EXPECT_TRUE(test::near_rel(pair_hessian(d, s_min, delta), test::fd_jacobian(g, delta, 1e-7),
                               1e-5))
        << "delta " << delta.transpose();
  }
}

TEST(PairPotential, GuardBoundsTheForce) {
  const Vec3 far = pair_gradient(d, s_min, Vec3(s_min, 0, 0));
  const Vec3 near = pair_gradient(d, s_min, Vec3(1e-9, 0, 0));
  EXPECT_TRUE(std::isfinite(near.norm()));
  EXPECT_NEAR(near.norm(), far.norm(), 1e-9 * far.norm());
  EXPECT_LT(near.x(), 0.0);  // repulsive: descending U pushes q_i away along +x
  EXPECT_TRUE(pair_gradient(d, s_min, Vec3::Zero()).isZero());
}

TEST(PairPotential, ZeroAtCoincidenceWhateverTheGuard) {
  // The common case's one comparison must not take s = 0 when s_min^2 is 0 (no guard, or one
  // below the doubles' range): 1 / 0 would make the gradient NaN.
  for (const double guard : {s_min, 1e-200, 0.0}) {
    EXPECT_TRUE(pair_gradient(d, guard, Vec3::Zero()).isZero()) << guard;
    EXPECT_TRUE(pair_gradient(d, guard, Vec3(-0.0, 0.0, -0.0)).isZero()) << guard;
    const Vec3 delta(3, 4, 0);  // s = 5, above every guard: (2 / s^2)(1 - d^2 / s^2) delta
    const double inverse = 1.0 / 25.0;
    EXPECT_EQ(pair_gradient(d, guard, delta), (2.0 * inverse * (1.0 - d * d * inverse)) * delta) << guard;
  }
}

TEST(PairPotential, AntisymmetricInThePair) {
  const Vec3 delta(5, -7, 2);
  EXPECT_EQ(pair_gradient(d, s_min, delta), -pair_gradient(d, s_min, -delta));
}

}  // namespace
}  // namespace wingflock
