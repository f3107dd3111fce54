#include "wingflock/flocking.hpp"

#include "test_support.hpp"
#include "../src/laws.hpp"

#include <array>
#include <bit>
#include <numeric>
#include <random>

namespace wingflock {
namespace {

/// A random, fairly dense swarm with a leader and two obstacles close by.
struct Swarm {
  std::vector<Vec3> q, p;
  LeaderSample leader;
  std::vector<Obstacle> obstacles;
};

Swarm random_swarm(std::size_t n, std::uint64_t seed) {
  std::mt19937_64 gen(seed);
  std::uniform_real_distribution<double> uni(-1.0, 1.0);
  Swarm s;
  for (std::size_t i = 0; i < n; ++i) {
    s.q.emplace_back(30 * uni(gen), 30 * uni(gen), 100 + 10 * uni(gen));
    s.p.emplace_back(10 * uni(gen), 10 * uni(gen), 2 * uni(gen));
  }
  s.leader = {{5, -3, 102}, {8, 2, 0.5}};
  s.obstacles = {Cylinder{{20.0, 25.0}, 8.0, {}, {}}, Sphere{{-25.0, -10.0, 100.0}, 6.0}};
  return s;
}

/// Acceleration of every UAV (flocking + avoidance), each with nu = 1 to start.
std::vector<Vec3> accelerations(const ControlParams& cp, const Swarm& s) {
  NeighborGraph g;
  find_neighbors_brute_force(s.q, cp.r, g);
  const Kinematics kin{s.q, s.p};
  std::vector<Vec3> u;
  for (std::size_t i = 0; i < s.q.size(); ++i) {
    double nu = 1.0;
    u.push_back(flocking_acceleration(cp, kin, g, s.leader, i) +
                avoidance_acceleration(cp, s.obstacles, s.q[i], s.p[i], nu));
  }
  return u;
}

std::vector<ControlParams> every_pairing() {
  std::vector<ControlParams> out;
  for (const auto f : {&flocking_law("normal"), &flocking_law("altitude-consensus")}) {
    for (const auto a : {&avoidance_law("apf"), &avoidance_law("lm-apf")}) {
      ControlParams cp;
      cp.flocking = f;
      cp.avoidance = a;
      out.push_back(cp);
    }
  }
  return out;
}

/// Every flocking law with each APF.
std::vector<ControlParams> every_law() {
  std::vector<ControlParams> out;
  for (const FlockingLaw* f : flocking_laws()) {
    for (const AvoidanceLaw* a : avoidance_laws()) {
      ControlParams cp;
      cp.flocking = f;
      cp.avoidance = a;
      out.push_back(cp);
    }
  }
  return out;
}

/// The bits of a vector's components.
std::array<std::uint64_t, 3> bits_of(const Vec3& v) {
  return {std::bit_cast<std::uint64_t>(v.x()), std::bit_cast<std::uint64_t>(v.y()),
          std::bit_cast<std::uint64_t>(v.z())};
}

TEST(Flocking, ThePassOverPairsGivesTheGraphAndSumsOfTheRowsBitForBit) {
  // Dense and sparse swarms, one of them across two words of the bit matrix, with a
  // coincident pair, a pair inside the guard s_min and pairs exactly at r.
  for (const auto& [n, spread] : {std::pair{40, 1.0}, std::pair{100, 0.4}, std::pair{70, 3.0},
                                  std::pair{3, 1.0}, std::pair{1, 1.0}}) {
    Swarm s = random_swarm(static_cast<std::size_t>(n), 9);
    for (Vec3& q : s.q) q *= spread;
    if (n >= 3) {
      s.q[1] = s.q[0];
      s.q[2] = s.q[0] + Vec3(0.1, -0.2, 0.05);
    }
    if (n >= 6) {
      s.q[4] = {1, 2, 100};
      s.q[5] = {16, 22, 100};  // exactly r = 25 m apart
    }
    for (const ControlParams& cp : every_pairing()) {
      NeighborGraph brute, paired;
      find_neighbors_brute_force(s.q, cp.r, brute);
      const Kinematics kin{s.q, s.p};
      std::vector<NeighbourSums> sums(s.q.size());
      sums[0].degree = 5.0;  // overwritten, not added to
      BitGraph bits;
      std::vector<double> nearest2(s.q.size(), -1.0);  // overwritten
      neighbours_and_sums(cp, kin, sums, bits, nearest2);
      EXPECT_EQ(nearest2, test::nearest_of(s.q, brute)) << n;
      ASSERT_EQ(bits.n, s.q.size());
      graph_from_bits(bits, paired);
      ASSERT_EQ(paired.offsets, brute.offsets) << n;
      ASSERT_EQ(paired.indices, brute.indices) << n;
      for (std::size_t i = 0; i < s.q.size(); ++i) {
        const NeighbourSums row = neighbour_sums(cp, kin, brute, i);
        EXPECT_EQ(bits_of(sums[i].q), bits_of(row.q)) << "UAV " << i << " of " << n;
        EXPECT_EQ(bits_of(sums[i].p), bits_of(row.p)) << "UAV " << i << " of " << n;
        EXPECT_EQ(bits_of(sums[i].potential), bits_of(row.potential)) << "UAV " << i << " of " << n;
        EXPECT_EQ(sums[i].degree, static_cast<double>(brute.degree(i)));
        EXPECT_EQ(bits_of(flocking_acceleration(cp, kin, sums[i], s.leader, i)),
                  bits_of(flocking_acceleration(cp, kin, brute, s.leader, i)));
      }
    }
  }
}

TEST(Flocking, TranslationOfEverythingLeavesControlsUnchanged) {
  const Swarm s = random_swarm(25, 3);
  Swarm moved = s;
  const Vec3 shift(1234.5, -987.25, 321.0);
  for (Vec3& q : moved.q) q += shift;
  moved.leader.q += shift;
  moved.obstacles = {Cylinder{{20.0 + shift.x(), 25.0 + shift.y()}, 8.0, {}, {}},
                     Sphere{Vec3(-25.0, -10.0, 100.0) + shift, 6.0}};
  for (const ControlParams& cp : every_law()) {
    const auto a = accelerations(cp, s);
    const auto b = accelerations(cp, moved);
    for (std::size_t i = 0; i < a.size(); ++i) {
      // Positions lose ~1e-13 m to the shift; forces vary over metres: 1e-8 relative is ample.
      EXPECT_TRUE(test::near_rel(b[i], a[i], 1e-8)) << cp.flocking->name << " " << i;
    }
  }
}

TEST(Flocking, RelabellingPermutesControls) {
  const Swarm s = random_swarm(25, 5);
  std::vector<std::size_t> perm(s.q.size());
  std::iota(perm.begin(), perm.end(), 0);
  std::shuffle(perm.begin(), perm.end(), std::mt19937_64(9));
  Swarm relabelled = s;
  for (std::size_t k = 0; k < perm.size(); ++k) {
    relabelled.q[k] = s.q[perm[k]];
    relabelled.p[k] = s.p[perm[k]];
  }
  for (const ControlParams& cp : every_law()) {
    const auto a = accelerations(cp, s);
    const auto b = accelerations(cp, relabelled);
    for (std::size_t k = 0; k < perm.size(); ++k) {
      // Neighbour sums run in another order: round-off only.
      EXPECT_TRUE(test::near_rel(b[k], a[perm[k]], 1e-12)) << cp.flocking->name << " " << k;
    }
  }
}

TEST(Flocking, PairwiseTermsSumToZero) {
  Swarm s = random_swarm(30, 8);
  s.obstacles.clear();
  ControlParams cp;
  cp.law<NormalFlockingParams>().c4 = cp.law<NormalFlockingParams>().c5 = 0.0;
  AltitudeConsensusParams& ac = cp.law<AltitudeConsensusParams>();
  ac.c_ql = ac.c_pl = ac.c_hdl = ac.c_hl = 0.0;
  for (const auto f : {&flocking_law("normal"), &flocking_law("altitude-consensus")}) {
    cp.flocking = f;
    Vec3 sum = Vec3::Zero();
    for (const Vec3& u : accelerations(cp, s)) sum += u;
    EXPECT_TRUE(sum.isZero(1e-10)) << f->name << ": " << sum.transpose();
  }
}

TEST(Reynolds, AccelerationByHand) {
  // UAV 0 at the origin; UAV 1 6 m east (inside r_s = 10 m), UAV 2 20 m north (beyond r_s, within
  // r); UAV 3 40 m away (no neighbour). Gains c_s 40, c_a 1, c_c 0.1, c_lq 2, c_lp 1.
  Swarm s;
  s.q = {{0, 0, 100}, {6, 0, 100}, {0, 20, 100}, {0, 60, 100}};
  s.p = {{10, 0, 0}, {8, 2, 0}, {12, -2, 1}, {10, 0, 0}};
  s.leader = {{-5, 5, 104}, {10, 1, 0}};
  ControlParams cp;
  cp.flocking = &flocking_law("reynolds");
  cp.law<ReynoldsParams>().separation_radius = 10.0;
  const auto u = accelerations(cp, s);
  // separation 40 (0 - 6, 0, 0) / 36; alignment ((8 + 12) / 2 - 10, 0, 0.5); cohesion
  // 0.1 ((3, 10, 100) - (0, 0, 100)); leader -2 (5, -5, -4) - (0, -1, 0).
  const Vec3 expected = Vec3(-240.0 / 36.0, 0, 0) + Vec3(0, 0, 0.5) + Vec3(0.3, 1.0, 0) +
                        Vec3(-10, 10, 8) + Vec3(0, 1, 0);
  EXPECT_TRUE(test::near_rel(u[0], expected, 1e-14)) << u[0].transpose();
  // UAV 3 alone: the leader feedback only.
  const Vec3 lone = -2.0 * (s.q[3] - s.leader.q) - (s.p[3] - s.leader.p);
  EXPECT_TRUE(test::near_rel(u[3], lone, 1e-15)) << u[3].transpose();
}

TEST(Reynolds, TwoUavsSettleWhereSeparationMeetsCohesion) {
  // Without the leader, two UAVs flying alike are at rest relative to each other at
  // x = sqrt(c_s / c_c) (separation c_s / x against cohesion c_c x); nearer they part, farther
  // they close.
  ControlParams cp;
  cp.flocking = &flocking_law("reynolds");
  cp.law<ReynoldsParams>().leader_position = cp.law<ReynoldsParams>().leader_velocity = 0.0;
  const double x = std::sqrt(cp.law<ReynoldsParams>().separation / cp.law<ReynoldsParams>().cohesion);
  EXPECT_NEAR(x, cp.d, 1e-12) << "the defaults settle at the paper's d";
  const auto pair_at = [&](double distance) {
    Swarm s;
    s.q = {{0, 0, 100}, {distance, 0, 100}};
    s.p = {{10, 1, 0}, {10, 1, 0}};
    return accelerations(cp, s);
  };
  const auto at = pair_at(x);
  EXPECT_NEAR(at[0].norm(), 0.0, 1e-12);
  EXPECT_NEAR(at[1].norm(), 0.0, 1e-12);
  EXPECT_LT(pair_at(0.8 * x)[0].x(), 0.0);  // pushed apart
  EXPECT_GT(pair_at(1.2 * x)[0].x(), 0.0);  // drawn together
}

/// Olfati-Saber's pair terms from his definitions, written out for one pair: the gradient
/// term phi_a(||q_j - q_i||_s) n_ij and the consensus term a_ij (p_j - p_i).
Vec3 olfati_saber_pair(const ControlParams& cp, const Vec3& qi, const Vec3& pi, const Vec3& qj,
                       const Vec3& pj) {
  const OlfatiSaberParams& g = cp.law<OlfatiSaberParams>();
  const auto sigma_norm = [&](const Vec3& z) { return (std::sqrt(1 + g.epsilon * z.dot(z)) - 1) / g.epsilon; };
  const auto bump = [&](double z) {
    if (z < 0 || z > 1) return 0.0;
    return z < g.h ? 1.0 : 0.5 * (1 + std::cos(M_PI * (z - g.h) / (1 - g.h)));
  };
  const auto s1 = [](double z) { return z / std::sqrt(1 + z * z); };
  const double r_a = sigma_norm(Vec3(cp.r, 0, 0)), d_a = sigma_norm(Vec3(cp.d, 0, 0));
  const double c = std::abs(g.a - g.b) / std::sqrt(4 * g.a * g.b);
  const double z = sigma_norm(qj - qi);
  const double phi_a = bump(z / r_a) * 0.5 * ((g.a + g.b) * s1(z - d_a + c) + (g.a - g.b));
  const Vec3 n_ij = (qj - qi) / std::sqrt(1 + g.epsilon * (qj - qi).squaredNorm());
  return g.c1_alpha * phi_a * n_ij + g.c2_alpha * bump(z / r_a) * (pj - pi);
}

TEST(OlfatiSaber, AccelerationFromTheDefinitions) {
  // Three UAVs within r of UAV 0 at 8, 21 and 24.5 m (each part of rho_h's range), one beyond
  // r; a > b's offset c in play; the leader's navigation term saturating.
  Swarm s;
  s.q = {{0, 0, 100}, {8, 0, 101}, {0, 21, 99}, {-17, -17, 103}, {30, 10, 100}};
  s.p = {{10, 0, 0}, {9, 1, 0}, {11, -1, 0.5}, {10, 2, -1}, {0, 0, 0}};
  s.leader = {{40, -30, 90}, {10, 1, 0}};
  ControlParams cp;
  cp.flocking = &flocking_law("olfati-saber");
  cp.law<OlfatiSaberParams>().a = 3.0;
  cp.law<OlfatiSaberParams>().c1_alpha = 1.5;
  const auto u = accelerations(cp, s);
  Vec3 expected = Vec3::Zero();
  for (std::size_t j = 1; j <= 3; ++j) expected += olfati_saber_pair(cp, s.q[0], s.p[0], s.q[j], s.p[j]);
  const OlfatiSaberParams& g = cp.law<OlfatiSaberParams>();
  const Vec3 e = (s.q[0] - s.leader.q) / g.gamma_length;
  expected += -g.c1_gamma * g.gamma_length * e / std::sqrt(1 + e.squaredNorm()) - g.c2_gamma * (s.p[0] - s.leader.p);
  EXPECT_TRUE(test::near_rel(u[0], expected, 1e-12)) << u[0].transpose() << " vs " << expected.transpose();
  // The navigation saturates at c1_gamma L however far the leader.
  Swarm far = s;
  far.q = {{1e5, 0, 100}};
  far.p = {s.leader.p};
  EXPECT_NEAR(accelerations(cp, far)[0].norm(), g.c1_gamma * g.gamma_length, 1e-6);
}

TEST(OlfatiSaber, TwoAgentsSettleAtDAndTheAlphaLatticeIsAnEquilibrium) {
  // Without the leader: at d apart, flying alike, no force; nearer they part, farther (within
  // r) they close, beyond r nothing. An equilateral triangle and a regular tetrahedron of
  // side d, flying alike, are alpha-lattices: every UAV at rest relative to the others.
  ControlParams cp;
  cp.flocking = &flocking_law("olfati-saber");
  cp.law<OlfatiSaberParams>().c1_gamma = cp.law<OlfatiSaberParams>().c2_gamma = 0.0;
  const double d = cp.d;
  const auto pair_at = [&](double distance) {
    Swarm s;
    s.q = {{0, 0, 100}, {distance, 0, 100}};
    s.p = {{10, 1, 0}, {10, 1, 0}};
    return accelerations(cp, s);
  };
  EXPECT_NEAR(pair_at(d)[0].norm(), 0.0, 1e-12);
  EXPECT_LT(pair_at(0.8 * d)[0].x(), 0.0);
  EXPECT_GT(pair_at(1.1 * d)[0].x(), 0.0);
  EXPECT_EQ(pair_at(1.01 * cp.r)[0].norm(), 0.0);
  const double h = d * std::sqrt(3.0) / 2.0;
  Swarm lattice;
  lattice.q = {{0, 0, 100}, {d, 0, 100}, {d / 2, h, 100}, {d / 2, h / 3, 100 + d * std::sqrt(2.0 / 3.0)}};
  lattice.p.assign(4, Vec3(10, 1, 0));
  for (const Vec3& u : accelerations(cp, lattice)) EXPECT_NEAR(u.norm(), 0.0, 1e-11) << u.transpose();
  lattice.q.pop_back();  // the triangle
  lattice.p.pop_back();
  for (const Vec3& u : accelerations(cp, lattice)) EXPECT_NEAR(u.norm(), 0.0, 1e-11) << u.transpose();
}

TEST(BetaAgents, AccelerationFromTheDefinitions) {
  // A UAV 4 m outside a ball of radius 10 and 6 m from a tower of radius 5 (both within r'),
  // flying obliquely at both; a third obstacle beyond r'. The beta-agents written out: the
  // surface point and the velocity less its normal part, both scaled by mu = R / distance.
  const BetaAgentParams b;
  const double eps = OlfatiSaberParams{}.epsilon;
  const Vec3 q(0, 0, 100), p(8, 5, -1);
  const std::vector<Obstacle> obstacles{Sphere{{14, 0, 100}, 10.0}, Cylinder{{0, -11}, 5.0, {}, {}},
                                        Sphere{{-60, 0, 100}, 10.0}};
  const auto bump = [&](double z) {
    if (z < 0 || z > 1) return 0.0;
    return z < b.h ? 1.0 : 0.5 * (1 + std::cos(M_PI * (z - b.h) / (1 - b.h)));
  };
  const auto sigma_norm = [&](const Vec3& z) { return (std::sqrt(1 + eps * z.dot(z)) - 1) / eps; };
  const double d_b = sigma_norm(Vec3(b.d_beta, 0, 0));
  const auto agent = [&](const Vec3& centre, double radius) -> Vec3 {  // not an Eigen expression
    const double mu = radius / (q - centre).norm();
    const Vec3 a = (q - centre).normalized();
    const Vec3 q_k = mu * q + (1 - mu) * centre;
    const Vec3 p_k = mu * (Mat3::Identity() - a * a.transpose()) * p;
    const double z = sigma_norm(q_k - q);
    const double phi = bump(z / d_b) * ((z - d_b) / std::sqrt(1 + (z - d_b) * (z - d_b)) - 1);
    const Vec3 n = (q_k - q) / std::sqrt(1 + eps * (q_k - q).squaredNorm());
    return b.c1_beta * phi * n + b.c2_beta * bump(z / d_b) * (p_k - p);
  };
  const Vec3 expected = agent({14, 0, 100}, 10.0) + agent({0, -11, 100}, 5.0);
  const Vec3 u = beta_agent_acceleration(b, eps, obstacles, q, p);
  EXPECT_TRUE(test::near_rel(u, expected, 1e-13)) << u.transpose() << " vs " << expected.transpose();
  // Through the scenario's avoidance switch, the same.
  ControlParams cp;
  cp.avoidance = &avoidance_law("olfati-saber-beta");
  double nu = 1.0;
  EXPECT_EQ(avoidance_acceleration(cp, obstacles, q, p, nu), u);
  EXPECT_EQ(nu, 1.0) << "no damping to adapt";
}

TEST(BetaAgents, KeepDFromTheSurfaceAndBrakeTowardsIt) {
  const BetaAgentParams b;
  const double eps = OlfatiSaberParams{}.epsilon;
  const std::vector<Obstacle> ball{Sphere{{0, 0, 100}, 10.0}};
  const Vec3 tangent(0, 10, 0);
  // At d' from the surface flying along it: no force; nearer: pushed out; beyond r': nothing.
  EXPECT_NEAR(beta_agent_acceleration(b, eps, ball, {10 + b.d_beta, 0, 100}, tangent).norm(), 0.0, 1e-12);
  EXPECT_GT(beta_agent_acceleration(b, eps, ball, {10 + 0.5 * b.d_beta, 0, 100}, tangent).x(), 0.0);
  EXPECT_EQ(beta_agent_acceleration(b, eps, ball, {10 + 1.01 * b.r_beta, 0, 100}, {-10, 0, 0}).norm(), 0.0);
  // Flying straight at it from d', where the gradient term is nil: the consensus term brakes.
  const Vec3 u = beta_agent_acceleration(b, eps, ball, {10 + 0.99 * b.d_beta, 0, 100}, {-10, 0, 0});
  EXPECT_GT(u.x(), 0.0);
  EXPECT_NEAR(u.y(), 0.0, 1e-12);
  // A tower's beta-agent is at the UAV's own altitude: no vertical push.
  const std::vector<Obstacle> tower{Cylinder{{0, 0}, 10.0, {}, {}}};
  EXPECT_EQ(beta_agent_acceleration(b, eps, tower, {15, 0, 123}, tangent).z(), 0.0);
}

TEST(Vasarhelyi, TheBrakingCurveIsLinearThenTheStoppingSpeedAndC1AtTheJoint) {
  const double a = 4.16, p = 3.2;
  const auto D = [&](double r) { return detail::braking_curve(r, a, p); };
  EXPECT_EQ(D(-1.0), 0.0);
  EXPECT_EQ(D(0.0), 0.0);
  const double joint = a / (p * p);  // where r p = a / p
  EXPECT_DOUBLE_EQ(D(0.5 * joint), 0.5 * joint * p);
  // Beyond, the speed from which deceleration a stops within r - a / (2 p^2): v^2 = 2 a (...).
  for (const double r : {1.0, 7.0, 85.3}) {
    EXPECT_NEAR(D(r) * D(r) / (2 * a), r - a / (2 * p * p), 1e-12 * r) << r;
  }
  // Continuous with a continuous slope at the joint (central differences either side).
  const double h = 1e-6;
  EXPECT_NEAR(D(joint - h), D(joint + h), 3 * p * h);
  EXPECT_NEAR((D(joint) - D(joint - h)) / h, (D(joint + h) - D(joint)) / h, 1e-5);
}

TEST(Vasarhelyi, AccelerationByHand) {
  // UAV 0 at the origin flying east at 10 m/s; UAV 1 8 m east (inside r0_rep = 20 m), 2.83 m/s
  // off in velocity (beyond v_frict = 0.63 m/s); UAV 2 22 m north (beyond r0_rep, within r),
  // 0.3 m/s off (within v_frict); UAV 3 alone. Far below r0_frict = 85.3 m, the allowed
  // difference is v_frict.
  Swarm s;
  s.q = {{0, 0, 100}, {8, 0, 100}, {0, 22, 100}, {0, 80, 100}};
  s.p = {{10, 0, 0}, {8, 2, 0}, {10.3, 0, 0}, {6, 8, 0}};
  s.leader = {{-5, 5, 104}, {10, 1, 0}};
  ControlParams cp;
  cp.flocking = &flocking_law("vasarhelyi");
  cp.law<VasarhelyiParams>().leader_position = 2.0;
  const auto u = accelerations(cp, s);
  // self-propulsion 10 (1, 0, 0); repulsion 0.03 (20 - 8) (-1, 0, 0); alignment
  // 0.05 (sqrt 8 - 0.63) (-2, 2, 0) / sqrt 8; then (v_d - p_0) / 1 and the leader
  // -2 (5, -5, -4) - (0, -1, 0).
  const double v = std::sqrt(8.0);
  const Vec3 wanted = Vec3(10, 0, 0) + Vec3(-0.36, 0, 0) + 0.05 * (v - 0.63) / v * Vec3(-2, 2, 0);
  const Vec3 expected = wanted - s.p[0] + Vec3(-10, 10, 8) + Vec3(0, 1, 0);
  EXPECT_TRUE(test::near_rel(u[0], expected, 1e-14)) << u[0].transpose() << " vs " << expected.transpose();
  // UAV 3 alone at 10 m/s: self-propulsion keeps its velocity, so only the leader's terms.
  const Vec3 lone = -2.0 * (s.q[3] - s.leader.q) - (s.p[3] - s.leader.p);
  EXPECT_TRUE(test::near_rel(u[3], lone, 1e-14)) << u[3].transpose();
  // Nearer r0_frict the braking curve lets UAV 1's difference be: D(8 - 5) = 4.82 m/s > 2.83.
  cp.law<VasarhelyiParams>().r0_frict = 5.0;
  const Vec3 unaligned = Vec3(10, 0, 0) + Vec3(-0.36, 0, 0) - s.p[0] + Vec3(-10, 10, 8) + Vec3(0, 1, 0);
  EXPECT_TRUE(test::near_rel(accelerations(cp, s)[0], unaligned, 1e-14));
  // The wanted velocity is capped at v_max: a lone UAV wanting 20 m/s gets 15.
  cp.law<VasarhelyiParams>().v_flock = 20.0;
  cp.law<VasarhelyiParams>().leader_position = cp.law<VasarhelyiParams>().leader_velocity = 0.0;
  EXPECT_TRUE(test::near_rel(accelerations(cp, s)[3], (15.0 / 10.0 - 1.0) * s.p[3], 1e-14));
}

TEST(Vasarhelyi, AFlockAtRestBeyondRepulsionAndPartedWithin) {
  // Without the leader, UAVs flying alike at v_flock no nearer than r0_rep want the velocity
  // they have: no acceleration. Nearer, they part; and the alignment draws two velocities
  // together.
  ControlParams cp;
  cp.flocking = &flocking_law("vasarhelyi");
  cp.law<VasarhelyiParams>().leader_position = cp.law<VasarhelyiParams>().leader_velocity = 0.0;
  const double r0 = cp.law<VasarhelyiParams>().r0_rep;
  const auto pair_at = [&](double distance, const Vec3& p1) {
    Swarm s;
    s.q = {{0, 0, 100}, {distance, 0, 100}};
    s.p = {{6, 8, 0}, p1};
    return accelerations(cp, s);
  };
  for (const Vec3& u : pair_at(r0, {6, 8, 0})) EXPECT_NEAR(u.norm(), 0.0, 1e-14);
  for (const Vec3& u : pair_at(1.2 * r0, {6, 8, 0})) EXPECT_NEAR(u.norm(), 0.0, 1e-14);
  const auto near = pair_at(0.7 * r0, {6, 8, 0});
  EXPECT_LT(near[0].x(), 0.0);
  EXPECT_GT(near[1].x(), 0.0);
  EXPECT_NEAR(near[0].x(), -near[1].x(), 1e-14);
  // UAV 1 slower in y: the alignment pulls UAV 0's y velocity down and UAV 1's up.
  const auto apart = pair_at(r0, {6, 6, 0});
  EXPECT_LT(apart[0].y(), 0.0);
  EXPECT_GT(apart[1].y(), 0.0);
}

TEST(Shill, AccelerationByHand) {
  // A UAV 4 m from a ball's surface flying straight at it at 8 m/s: the shill flies away at
  // 13.6 m/s, a difference of 21.6 m/s, and the braking curve allows D(4 - 0.3) with
  // a = 3.02, p = 3.55. A tower 55 m off, flown along; a ball 200 m off: their differences
  // are within what their curves allow.
  const ShillParams sp;
  const Vec3 q(0, 0, 100), p(8, 0, 0);
  const std::vector<Obstacle> obstacles{Sphere{{14, 0, 100}, 10.0}, Cylinder{{0, 60}, 5.0, {}, {}},
                                        Sphere{{-210, 0, 100}, 10.0}};
  const double allowed = std::sqrt(2 * 3.02 * 3.7 - 3.02 * 3.02 / (3.55 * 3.55));
  const Vec3 expected = (21.6 - allowed) / 21.6 * Vec3(-21.6, 0, 0);
  const Vec3 u = shill_acceleration(sp, obstacles, q, p);
  EXPECT_TRUE(test::near_rel(u, expected, 1e-14)) << u.transpose() << " vs " << expected.transpose();
  // Through the scenario's avoidance switch, the same.
  ControlParams cp;
  cp.avoidance = &avoidance_law("shill");
  double nu = 1.0;
  EXPECT_EQ(avoidance_acceleration(cp, obstacles, q, p, nu), u);
  // Nearer the tower, flown along: pushed out, horizontally only.
  const std::vector<Obstacle> tower{Cylinder{{0, 0}, 10.0, {}, {}}};
  const Vec3 along = shill_acceleration(sp, tower, {12, 0, 123}, {0, 10, 0});
  EXPECT_GT(along.x(), 0.0);
  EXPECT_EQ(along.z(), 0.0);
  // Flying away at the shill's velocity: nothing to match.
  EXPECT_EQ(shill_acceleration(sp, tower, {12, 0, 123}, {13.6, 0, 0}).norm(), 0.0);
}

TEST(Flocking, AltitudeConsensusSeparatesTheChannels) {
  // Two UAVs stacked 10 m apart: normal flocking pushes them apart vertically; altitude
  // consensus sees no horizontal spacing and pulls their altitudes together.
  Swarm s;
  s.q = {{0, 0, 95}, {0, 0, 105}};
  s.p = {{10, 0, 0}, {10, 0, 0}};
  s.leader = {{0, 0, 100}, {10, 0, 0}};
  ControlParams cp;
  cp.flocking = &flocking_law("normal");
  const auto normal = accelerations(cp, s);
  cp.flocking = &flocking_law("altitude-consensus");
  const auto ac = accelerations(cp, s);
  EXPECT_LT(normal[0].z() - cp.law<NormalFlockingParams>().c5 * 5.0, 0.0);  // repelled downward beyond leader pull
  EXPECT_NEAR(ac[0].x(), 0.0, 1e-12);
  EXPECT_NEAR(ac[0].y(), 0.0, 1e-12);
  // u_z = -c_h (h_0 - h_1) - c_hl (h_0 - h_L) = 2 * 10 + 2 * 5.
  EXPECT_NEAR(ac[0].z(), 30.0, 1e-12);
}

TEST(Flocking, LoneUavTracksTheLeader) {
  Swarm s;
  s.q = {{10, 20, 90}};
  s.p = {{5, 0, 1}};
  s.leader = {{0, 0, 100}, {10, 0, 0}};
  ControlParams cp;
  cp.flocking = &flocking_law("normal");
  // -c4 (p - p_L) - c5 (q - q_L)
  EXPECT_TRUE(test::near_rel(accelerations(cp, s)[0], Vec3(5 - 20, -40, -1 + 20), 1e-15));
  cp.flocking = &flocking_law("altitude-consensus");
  // Local averages of a lone UAV are itself: -c_ql (q - q_L) - c_pl (p - p_L); vertical:
  // -c_hdl hdot - c_hl (h - h_L).
  EXPECT_TRUE(test::near_rel(accelerations(cp, s)[0], Vec3(-20 + 5, -40, -1 + 20), 1e-15));
}

TEST(Flocking, SaturatedLeaderFeedbackIsBoundedAndLinearNearTheLeader) {
  Swarm s;
  s.p = {{0, 0, 0}};
  s.leader = {{0, 0, 100}, {0, 0, 0}};
  ControlParams cp;
  cp.flocking = &flocking_law("normal");
  cp.leader_saturation = 10.0;
  // Far away: -c5 e / sqrt(1 + (|e| / L)^2), about c5 L = 20 m/s^2 in magnitude, never more.
  s.q = {{3000, 4000, 100}};
  const Vec3 far = accelerations(cp, s)[0];
  EXPECT_LT(far.norm(), 2.0 * 10.0);
  EXPECT_GT(far.norm(), 2.0 * 10.0 * 0.999);
  EXPECT_TRUE(test::near_rel(far.normalized(), Vec3(-0.6, -0.8, 0), 1e-12));
  // Close by: within 1e-4 of the linear law.
  s.q = {{0.1, 0, 100}};
  EXPECT_NEAR(accelerations(cp, s)[0].x(), -2.0 * 0.1, 2.0 * 0.1 * 1e-4);
  // Altitude consensus saturates its horizontal local-average error only.
  cp.flocking = &flocking_law("altitude-consensus");
  s.q = {{3000, 4000, 90}};
  const Vec3 u = accelerations(cp, s)[0];
  EXPECT_LT(std::hypot(u.x(), u.y()), 2.0 * 10.0);
  EXPECT_DOUBLE_EQ(u.z(), -2.0 * (90.0 - 100.0));  // -c_hl (h - h_L), linear
  // L = 0 is the paper's linear law.
  cp.leader_saturation = 0.0;
  EXPECT_DOUBLE_EQ(accelerations(cp, s)[0].x(), -2.0 * 3000.0);
}

}  // namespace
}  // namespace wingflock
