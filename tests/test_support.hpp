#pragma once
// Helpers shared by the tests: central finite differences and hand-made swarms.

#include "wingflock/math.hpp"
#include "wingflock/scenario.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <functional>
#include <random>
#include <string>

namespace wingflock::test {

inline std::filesystem::path source_dir() { return WINGFLOCK_SOURCE_DIR; }
inline std::filesystem::path paper_scenario(const std::string& name) {
  return source_dir() / "scenarios" / "paper" / (name + ".yaml");
}

/// Central-difference gradient of a scalar field.
inline Vec3 fd_gradient(const std::function<double(const Vec3&)>& f, const Vec3& x, double h) {
  Vec3 g;
  for (int k = 0; k < 3; ++k) {
    Vec3 a = x, b = x;
    a(k) += h;
    b(k) -= h;
    g(k) = (f(a) - f(b)) / (2.0 * h);
  }
  return g;
}

/// Central-difference Jacobian of a vector field (the Hessian when it is a gradient).
inline Mat3 fd_jacobian(const std::function<Vec3(const Vec3&)>& f, const Vec3& x, double h) {
  Mat3 J;
  for (int k = 0; k < 3; ++k) {
    Vec3 a = x, b = x;
    a(k) += h;
    b(k) -= h;
    J.col(k) = (f(a) - f(b)) / (2.0 * h);
  }
  return J;
}

/// max |a - b| <= tol * max(1, max |b|): a relative tolerance with an absolute floor.
template <class A, class B>
::testing::AssertionResult near_rel(const A& a, const B& b, double tol) {
  const double scale = std::max(1.0, b.cwiseAbs().maxCoeff());
  const double err = (a - b).cwiseAbs().maxCoeff();
  if (err <= tol * scale) return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure() << "error " << err << " > " << tol << " x " << scale
                                       << "\nactual\n" << a << "\nexpected\n" << b;
}

}  // namespace wingflock::test
