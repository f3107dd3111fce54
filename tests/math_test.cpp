#include "wingflock/math.hpp"

#include "wingflock/rng.hpp"

#include <gtest/gtest.h>

#include <bit>
#include <cmath>
#include <numbers>

namespace wingflock {
namespace {

/// wrap_angle by the library remainder alone, without the shortcut for angles in range.
double wrap_by_remainder(double a) {
  double w = std::remainder(a, 2.0 * std::numbers::pi);
  if (w <= -std::numbers::pi) w += 2.0 * std::numbers::pi;
  return w;
}

TEST(WrapAngle, TheShortcutGivesTheRemainderBitForBit) {
  constexpr double pi = std::numbers::pi;
  std::vector<double> angles{0.0, -0.0, pi, -pi, std::nextafter(pi, 0.0), std::nextafter(-pi, 0.0),
                             std::nextafter(pi, 4.0), std::nextafter(-pi, -4.0), 2.0 * pi, -2.0 * pi,
                             3.0 * pi, -3.0 * pi, 1e-300, 7.5, -7.5, 1e6};
  Rng rng(5);
  for (int k = 0; k < 100000; ++k) angles.push_back(rng.uniform(-12.0, 12.0));
  for (const double a : angles) {
    const double w = wrap_angle(a);
    EXPECT_EQ(std::bit_cast<std::uint64_t>(w), std::bit_cast<std::uint64_t>(wrap_by_remainder(a))) << a;
    EXPECT_GT(w, -pi) << a;
    EXPECT_LE(w, pi) << a;
  }
}

}  // namespace
}  // namespace wingflock
