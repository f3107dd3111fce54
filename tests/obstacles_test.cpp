#include "wingflock/obstacles.hpp"
#include "wingflock/rng.hpp"

#include "test_support.hpp"

#include <bit>
#include <limits>

namespace wingflock {
namespace {

struct Case {
  const char* name;
  Obstacle obstacle;
  Vec3 q;
  double rho;  // expected signed distance
};

const Cylinder tower{{200.0, 30.0}, 8.0, {}, {}};
const Cylinder box{{0.0, 0.0}, 5.0, 10.0, 20.0};  // bounded in height
const Sphere ball{{1.0, 2.0, 3.0}, 4.0};

std::vector<Case> cases() {
  return {
      {"sphere outside", ball, {6.0, 4.0, 5.0}, std::sqrt(25.0 + 4.0 + 4.0) - 4.0},
      {"sphere inside", ball, {2.0, 2.5, 3.5}, std::sqrt(1.0 + 0.25 + 0.25) - 4.0},
      {"tower beside", tower, {190.0, 37.0, 100.0}, std::sqrt(100.0 + 49.0) - 8.0},
      {"tower inside", tower, {203.0, 31.0, -5.0}, std::sqrt(10.0) - 8.0},
      {"bounded beside", box, {7.0, 1.0, 15.0}, std::sqrt(50.0) - 5.0},
      {"bounded above the top face", box, {1.0, 2.0, 23.0}, 3.0},
      {"bounded below the bottom face", box, {-1.0, 1.5, 6.0}, 4.0},
      {"bounded beyond the top rim", box, {8.0, 0.0, 24.0}, 5.0},
      {"bounded beyond the bottom rim", box, {0.0, -9.0, 7.0}, 5.0},
      {"bounded inside near the mantle", box, {4.0, 0.5, 15.0}, std::sqrt(16.25) - 5.0},
      {"bounded inside near the top", box, {0.5, 0.5, 19.5}, -0.5},
  };
}

TEST(SurfaceDistance, ValuesOfHandMadeCases) {
  for (const Case& c : cases()) {
    EXPECT_NEAR(surface_distance(c.obstacle, c.q).rho, c.rho, 1e-12) << c.name;
  }
}

TEST(SurfaceDistance, GradientAndHessianMatchFiniteDifferences) {
  // rho is smooth within each case's region (the points sit well inside their regions); h =
  // 1e-6 m gives central-difference errors ~1e-10, far below the 1e-6 tolerance.
  for (const Case& c : cases()) {
    const SurfaceDistance sd = surface_distance(c.obstacle, c.q);
    const auto rho = [&](const Vec3& x) { return surface_distance(c.obstacle, x).rho; };
    const auto grad = [&](const Vec3& x) { return surface_distance(c.obstacle, x).grad; };
    EXPECT_TRUE(test::near_rel(sd.grad, test::fd_gradient(rho, c.q, 1e-6), 1e-6)) << c.name;
    EXPECT_TRUE(test::near_rel(sd.hess, test::fd_jacobian(grad, c.q, 1e-6), 1e-6)) << c.name;
  }
}

TEST(ObstaclePotential, GradientAndHessianMatchFiniteDifferences) {
  const ObstaclePotentialParams params;  // eta 100, rho0 20, rho_min 0.1
  // Points within rho0, including inside the obstacle (linear continuation) and between the
  // surface and rho_min.
  const std::vector<std::pair<Obstacle, Vec3>> points{
      {tower, {190.0, 37.0, 100.0}}, {tower, {212.0, 30.0, 0.0}},  {tower, {200.0, 38.05, 0.0}},
      {tower, {203.0, 31.0, 5.0}},   {ball, {6.0, 4.0, 5.0}},      {box, {8.0, 0.0, 24.0}},
      {box, {1.0, 2.0, 23.0}},       {box, {4.0, 0.5, 15.0}}};
  for (const auto& [obstacle, q] : points) {
    const PotentialValue v = obstacle_potential(params, obstacle, q);
    ASSERT_TRUE(v.active);
    const double rho = surface_distance(obstacle, q).rho;
    // The potential's scale grows as 1/rho^2 near the surface; so does the step it needs.
    const double step = 1e-7 * std::max(0.1, std::abs(rho));
    const auto U = [&](const Vec3& x) { return obstacle_potential(params, obstacle, x).value; };
    const auto g = [&](const Vec3& x) { return obstacle_potential(params, obstacle, x).grad; };
    EXPECT_TRUE(test::near_rel(v.grad, test::fd_gradient(U, q, step), 1e-5)) << q.transpose();
    EXPECT_TRUE(test::near_rel(v.hess, test::fd_jacobian(g, q, step), 1e-5)) << q.transpose();
  }
}

TEST(ObstaclePotential, ZeroBeyondRangeAndRepulsiveWithin) {
  const ObstaclePotentialParams params;
  EXPECT_FALSE(obstacle_potential(params, tower, {200.0, 60.0, 0.0}).active);
  const PotentialValue v = obstacle_potential(params, tower, {200.0, 45.0, 0.0});
  EXPECT_TRUE(v.active);
  EXPECT_LT(v.grad.y(), 0.0);  // U grows towards the tower, so -grad U points away from it
  EXPECT_DOUBLE_EQ(v.grad.z(), 0.0);
  // Inside: finite and still outward.
  const PotentialValue inside = obstacle_potential(params, tower, {200.0, 33.0, 0.0});
  EXPECT_TRUE(std::isfinite(inside.value));
  EXPECT_LT(inside.grad.y(), 0.0);
}

TEST(ObstaclePotential, ActiveExactlyWithinRangeEvenAtItsEdge) {
  // Points at rho0 (1 + k 1e-8) from each obstacle's surface, in many directions: the
  // potential is on exactly where the signed distance is within rho0, so the quick test of
  // the far case never turns off a potential that is on.
  const ObstaclePotentialParams params;
  const auto ring = [](const Vec3& centre, double radius, double theta, double phi) {
    return Vec3(centre + radius * Vec3(std::cos(theta) * std::cos(phi), std::sin(theta) * std::cos(phi),
                                       std::sin(phi)));
  };
  int on = 0, off = 0;
  for (int k = -40; k <= 40; ++k) {
    const double reach = params.rho0 * (1.0 + k * 1e-8);
    for (int a = 0; a < 24; ++a) {
      const double theta = 0.2618 * a + 0.01 * k;
      std::vector<std::pair<Obstacle, Vec3>> points{
          {ball, ring(ball.center, ball.radius + reach, theta, 0.3 * std::sin(a))},
          {tower, Vec3(tower.axis.x() + (tower.radius + reach) * std::cos(theta),
                       tower.axis.y() + (tower.radius + reach) * std::sin(theta), 50.0 * a)},
          {box, Vec3((box.radius + reach) * std::cos(theta), (box.radius + reach) * std::sin(theta), 15.0)},
          {box, Vec3(0.3 * std::cos(theta), 0.3 * std::sin(theta), *box.top + reach)}};
      for (const auto& [obstacle, q] : points) {
        const bool within = signed_distance(obstacle, q) <= params.rho0;
        ASSERT_EQ(obstacle_potential(params, obstacle, q).active, within) << q.transpose() << " " << k;
        ++(within ? on : off);
      }
    }
  }
  EXPECT_GT(on, 1000);  // both sides of the edge are visited
  EXPECT_GT(off, 1000);
}

TEST(ClearanceFold, TheSameBitsAsEachPointsClearance) {
  // Every kind of obstacle, a point exactly on a surface, points a hair inside and outside,
  // points deep inside and far away.
  const std::vector<Obstacle> obstacles{tower, box, ball, Cylinder{{-30.0, 10.0}, 3.0, {}, 40.0},
                                        Sphere{{40.0, -20.0, 90.0}, 6.5}};
  std::vector<Vec3> points{{208.0, 30.0, 5.0}, {1.0, 6.0, 3.0}, {-30.0, 13.0, 41.0}};
  Rng rng(5);
  for (int k = 0; k < 2000; ++k) {
    const Vec3 centre = k % 3 == 0 ? Vec3(200.0, 30.0, 0.0) : k % 3 == 1 ? Vec3(1.0, 2.0, 3.0) : Vec3(40.0, -20.0, 90.0);
    const double radius = k % 3 == 0 ? 8.0 : k % 3 == 1 ? 4.0 : 6.5;
    const Vec3 dir = Vec3(rng.uniform(-1, 1), rng.uniform(-1, 1), k % 3 == 0 ? 0.0 : rng.uniform(-1, 1)).normalized();
    const double scale = k % 4 == 0 ? 1.0 + rng.uniform(-1e-12, 1e-12) : rng.uniform(0.0, 8.0);
    points.push_back(centre + radius * scale * dir + (k % 3 == 0 ? Vec3(0, 0, rng.uniform(-50, 50)) : Vec3::Zero()));
  }
  for (const std::size_t count : {std::size_t{0}, std::size_t{1}, std::size_t{7}, points.size()}) {
    ClearanceFold fold(obstacles);
    double least = std::numeric_limits<double>::infinity();
    std::int64_t inside = 0;
    for (std::size_t i = 0; i < count; ++i) {
      fold.add(points[i]);
      const double rho = obstacle_clearance(obstacles, points[i]);
      least = std::min(least, rho);
      if (rho <= 0.0) ++inside;
    }
    EXPECT_EQ(std::bit_cast<std::uint64_t>(fold.min()), std::bit_cast<std::uint64_t>(least)) << count;
    EXPECT_EQ(fold.inside(), inside) << count;
    if (count == points.size()) {
      EXPECT_GT(inside, 100);
      EXPECT_LT(inside, static_cast<std::int64_t>(count) - 100);
    }
  }
  for (const Vec3& q : points) {  // each point alone: its own clearance, bit for bit
    ClearanceFold alone(obstacles);
    alone.add(q);
    const double rho = obstacle_clearance(obstacles, q);
    ASSERT_EQ(std::bit_cast<std::uint64_t>(alone.min()), std::bit_cast<std::uint64_t>(rho)) << q.transpose();
    ASSERT_EQ(alone.inside(), rho <= 0.0 ? 1 : 0) << q.transpose();
  }
  EXPECT_EQ(obstacle_clearance(obstacles, points[0]), 0.0);  // on the tower's mantle: inside
  ClearanceFold none({});
  none.add({1.0, 2.0, 3.0});
  EXPECT_EQ(none.min(), std::numeric_limits<double>::infinity());
  EXPECT_EQ(none.inside(), 0);
}

TEST(ClearanceFold, ABatchOfStatesIsTheSameBitsAsItsPointsOneAtATime) {
  // Radial obstacles only (the batch's own loops) and with a bounded cylinder (point by point);
  // batches far from every obstacle, and batches with points on, a hair inside and outside, and
  // deep inside a surface.
  const std::vector<std::vector<Obstacle>> sets{
      {tower, ball, Sphere{{40.0, -20.0, 90.0}, 6.5}},
      {tower, box, ball},
  };
  Rng rng(11);
  std::vector<VehicleState> uav;
  for (int k = 0; k < 3000; ++k) {
    const bool near = k >= 2000;  // the first 2000 are far from every obstacle
    const Vec3 centre = k % 2 == 0 ? Vec3(200.0, 30.0, 0.0) : Vec3(1.0, 2.0, 3.0);
    const double radius = k % 2 == 0 ? 8.0 : 4.0;
    const Vec3 dir = Vec3(rng.uniform(-1, 1), rng.uniform(-1, 1), k % 2 == 0 ? 0.0 : rng.uniform(-1, 1)).normalized();
    const double scale = !near ? rng.uniform(3.0, 30.0)
                         : k % 4 < 2 ? 1.0 + rng.uniform(-1e-12, 1e-12)
                                     : rng.uniform(0.0, 2.0);
    const Vec3 q = centre + radius * scale * dir + (k % 2 == 0 ? Vec3(0, 0, rng.uniform(-50, 50)) : Vec3::Zero());
    uav.push_back({q.x(), q.y(), q.z(), 20.0, 0.5, -1.0});
  }
  uav[2000].x = 208.0;  // on the tower's mantle
  uav[2000].y = 30.0;
  for (const std::vector<Obstacle>& obstacles : sets) {
    for (const auto& [begin, count] : {std::pair<std::size_t, std::size_t>{0, 0}, {0, 1}, {5, 7},
                                       {0, 2000}, {1990, 20}, {0, uav.size()}}) {
      const std::span<const VehicleState> batch = std::span(uav).subspan(begin, count);
      ClearanceFold whole(obstacles), each(obstacles);
      whole.add(batch);
      for (const VehicleState& v : batch) each.add(v.position());
      EXPECT_EQ(std::bit_cast<std::uint64_t>(whole.min()), std::bit_cast<std::uint64_t>(each.min()))
          << obstacles.size() << " obstacles, " << count << " from " << begin;
      EXPECT_EQ(whole.inside(), each.inside()) << count << " from " << begin;
      if (count == uav.size()) {
        EXPECT_GT(each.inside(), 100);
        EXPECT_LT(each.min(), 0.0);
      }
    }
    // Batches folded one after the other, as the metrics' chunks do.
    ClearanceFold parts(obstacles), each(obstacles);
    for (std::size_t from = 0; from < uav.size(); from += 700) {
      parts.add(std::span(uav).subspan(from, std::min<std::size_t>(700, uav.size() - from)));
    }
    for (const VehicleState& v : uav) each.add(v.position());
    EXPECT_EQ(std::bit_cast<std::uint64_t>(parts.min()), std::bit_cast<std::uint64_t>(each.min()));
    EXPECT_EQ(parts.inside(), each.inside());
  }
}

TEST(ObstacleField, SumsObstacles) {
  const ObstaclePotentialParams params;
  const std::vector<Obstacle> obstacles{Cylinder{{200.0, 30.0}, 8.0, {}, {}},
                                        Cylinder{{200.0, -30.0}, 8.0, {}, {}}};
  const Vec3 q(200.0, 0.0, 100.0);  // halfway: 22 m from either surface, outside rho0
  EXPECT_FALSE(obstacle_field(params, obstacles, q).active);
  const Vec3 q2(200.0, 10.0, 100.0);
  const PotentialValue sum = obstacle_field(params, obstacles, q2);
  const PotentialValue a = obstacle_potential(params, obstacles[0], q2);
  const PotentialValue b = obstacle_potential(params, obstacles[1], q2);
  EXPECT_TRUE(test::near_rel(sum.grad, a.grad + b.grad, 1e-15));
  EXPECT_EQ(obstacle_clearance(obstacles, q2), 12.0);
  EXPECT_EQ(obstacle_clearance({}, q2), std::numeric_limits<double>::infinity());
}

}  // namespace
}  // namespace wingflock
