#include "wingflock/leader.hpp"

#include "test_support.hpp"

namespace wingflock {
namespace {

TEST(Leader, Case1RectangleCornersAndAltitudeSteps) {
  const Trajectory t = paper_case1_trajectory();
  const LeaderSample s0 = sample_leader(t, 0.0);
  EXPECT_EQ(s0.q, Vec3(20, 0, 100));
  EXPECT_EQ(s0.p, Vec3(10, 0, 0));
  const LeaderSample s25 = sample_leader(t, 25.0);  // at the corner (270, 0): next leg
  EXPECT_TRUE(test::near_rel(s25.q, Vec3(270, 0, 120), 1e-12));
  EXPECT_TRUE(test::near_rel(s25.p, Vec3(0, 10, 0), 1e-12));
  EXPECT_TRUE(test::near_rel(sample_leader(t, 32.0).q, Vec3(270, 70, 120), 1e-12));
  EXPECT_TRUE(test::near_rel(sample_leader(t, 50.0).q, Vec3(170, 150, 100), 1e-12));
  EXPECT_TRUE(test::near_rel(sample_leader(t, 70.0).p, Vec3(0, -10, 0), 1e-12));
  EXPECT_EQ(sample_leader(t, 64.999).q.z(), 100.0);
  EXPECT_EQ(sample_leader(t, 65.0).q.z(), 80.0);
  // One lap is 80 s; the next lap starts over.
  EXPECT_TRUE(test::near_rel(sample_leader(t, 80.0).q, Vec3(20, 0, 80), 1e-12));
  EXPECT_TRUE(test::near_rel(sample_leader(t, 81.0).q, Vec3(30, 0, 80), 1e-12));
}

TEST(Leader, OpenPolylineExtendsItsLastLeg) {
  PolylineTrajectory t;
  t.waypoints = {{0, 0}, {30, 40}};  // 50 m long
  t.closed = false;
  t.speed = 5.0;
  t.altitude = 50.0;
  EXPECT_TRUE(test::near_rel(sample_leader(t, 12.0).q, Vec3(36, 48, 50), 1e-12));
  EXPECT_TRUE(test::near_rel(sample_leader(t, 12.0).p, Vec3(3, 4, 0), 1e-12));
}

TEST(Leader, Case2MatchesTheClosedForm) {
  const Trajectory t = paper_case2_trajectory();
  for (const double time : {0.0, 7.3, 25.0, 50.0, 80.0}) {
    const LeaderSample s = sample_leader(t, time);
    const Vec3 q(180 - 160 * std::cos(time / 16), 80 * std::sin(time / 16),
                 90 + 10 * std::cos(time / 5));
    const Vec3 p(10 * std::sin(time / 16), 5 * std::cos(time / 16), -2 * std::sin(time / 5));
    EXPECT_TRUE(test::near_rel(s.q, q, 1e-13)) << time;
    EXPECT_TRUE(test::near_rel(s.p, p, 1e-13)) << time;
  }
  EXPECT_TRUE(test::near_rel(sample_leader(t, 0.0).q, Vec3(20, 0, 100), 1e-15));
}

TEST(Leader, HarmonicVelocityIsTheDerivativeOfPosition) {
  HarmonicTrajectory t;
  t.x = {5.0, 1.5, {{HarmonicTerm::Fn::sin, 30.0, 0.2, 0.3}, {HarmonicTerm::Fn::cos, 4.0, 1.1, -1.0}}};
  t.y = {0.0, 0.0, {{HarmonicTerm::Fn::sin, 20.0, 0.4, 0.0}}};
  t.h = {100.0, -0.5, {}};
  for (const double time : {0.0, 3.0, 17.5}) {
    const double h = 1e-5;  // central difference in time: error ~h^2 |q'''| ~ 1e-10
    const Vec3 fd = (sample_leader(t, time + h).q - sample_leader(t, time - h).q) / (2 * h);
    EXPECT_TRUE(test::near_rel(sample_leader(t, time).p, fd, 1e-8)) << time;
  }
}

}  // namespace
}  // namespace wingflock
