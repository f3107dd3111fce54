#include "wingflock/vehicle.hpp"

#include "test_support.hpp"

#include <algorithm>
#include <array>
#include <bit>
#include <cstdint>
#include <cmath>
#include <limits>
#include <numbers>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

namespace wingflock {
namespace {

/// d/dt [V cos psi, V sin psi, hdot] from the model's rates: the acceleration it flies.
Vec3 flown_acceleration(const VehicleState& s, const VehicleState& rate) {
  return {rate.V * std::cos(s.psi) - s.V * std::sin(s.psi) * rate.psi,
          rate.V * std::sin(s.psi) + s.V * std::cos(s.psi) * rate.psi, rate.hdot};
}

TEST(Vehicle, CommandsInvertTheModelWhenNoClampBites) {
  // Eq. 14-16 are eq. 1 solved for the commands: the rates under them reproduce u exactly
  // (up to round-off) at the instant they are computed.
  const VehicleParams vp;
  std::mt19937_64 gen(7);
  std::uniform_real_distribution<double> uni(-1.0, 1.0);
  for (int k = 0; k < 1000; ++k) {
    const VehicleState s{100 * uni(gen), 100 * uni(gen), 100 + 10 * uni(gen),
                         10 + 3 * uni(gen), 3 * uni(gen),    3 * uni(gen)};
    const Vec3 u(0.3 * uni(gen), 0.3 * uni(gen), 2 * uni(gen));
    unsigned clamps = 0;
    const Command c = command_from_acceleration(vp, s, u, clamps);
    const VehicleState rate = state_rate(vp, s, c, clamps);
    ASSERT_EQ(clamps, 0u);
    EXPECT_TRUE(test::near_rel(flown_acceleration(s, rate), u, 1e-12)) << k;
  }
}

TEST(Vehicle, Eq16sOtherReadingsDampTheClimbByTheirRateTerm) {
  // With tau_h / tau_i = 1 or no rate term, hddot = u_h - (1 / tau_hd - k / tau_h) hdot for the
  // reading's coefficient k: u_h flown only where hdot = 0.
  std::mt19937_64 gen(8);
  std::uniform_real_distribution<double> uni(-1.0, 1.0);
  for (const auto& [reading, k] : {std::pair{RateTermReading::one, 1.0}, {RateTermReading::none, 0.0}}) {
    VehicleParams vp;
    vp.eq16_rate_term = reading;
    EXPECT_EQ(vp.altitude_rate_gain(), k);
    for (int n = 0; n < 200; ++n) {
      const VehicleState s{0.0, 0.0, 100 + 10 * uni(gen), 10 + 3 * uni(gen), 3 * uni(gen), 2 * uni(gen)};
      const Vec3 u(0.0, 0.0, 2 * uni(gen));
      unsigned clamps = 0;
      const VehicleState rate = state_rate(vp, s, command_from_acceleration(vp, s, u, clamps), clamps);
      const double expected = u.z() - (1.0 / vp.tau_hd - k / vp.tau_h) * s.hdot;
      EXPECT_NEAR(rate.hdot, expected, 1e-12 * (1.0 + std::abs(expected))) << n;
    }
  }
  EXPECT_EQ(VehicleParams{}.altitude_rate_gain(), VehicleParams{}.tau_h / VehicleParams{}.tau_hd);
}

TEST(Vehicle, SpeedCommandIsClampedAndCounted) {
  const VehicleParams vp;
  const VehicleState s{0, 0, 100, 14, 0, 0};
  unsigned clamps = 0;
  EXPECT_EQ(command_from_acceleration(vp, s, Vec3(10, 0, 0), clamps).V_c, vp.v_max);
  EXPECT_EQ(clamps, unsigned{clamp_speed_command});
  clamps = 0;
  EXPECT_EQ(command_from_acceleration(vp, s, Vec3(-10, 0, 0), clamps).V_c, vp.v_min);
  EXPECT_EQ(clamps, unsigned{clamp_speed_command});

  // On the band's edges the command is not clamped, and not marked.
  for (const double edge : {vp.v_min, vp.v_max}) {
    clamps = 0;
    const VehicleState at{0, 0, 100, edge, 0, 0};
    EXPECT_EQ(command_from_acceleration(vp, at, Vec3::Zero(), clamps).V_c, edge);
    EXPECT_EQ(clamps, 0u) << edge;
  }
  // The mark adds to the bits already set; a NaN command stays NaN and is marked.
  clamps = clamp_turn_rate;
  EXPECT_EQ(command_from_acceleration(vp, s, Vec3(10, 0, 0), clamps).V_c, vp.v_max);
  EXPECT_EQ(clamps, unsigned{clamp_turn_rate | clamp_speed_command});
  clamps = 0;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  EXPECT_TRUE(std::isnan(command_from_acceleration(vp, s, Vec3(nan, 0, 0), clamps).V_c));
  EXPECT_EQ(clamps, unsigned{clamp_speed_command});
}

TEST(Vehicle, TurnRateIsLimitedInTheCommandedDirection) {
  const VehicleParams vp;
  const VehicleState s{0, 0, 100, 10, 0, 0};
  for (const double side : {1.0, -1.0}) {
    // A lateral acceleration of 500 m/s^2 asks for a turn of 37.5 rad: no wrap may reverse it.
    unsigned clamps = 0;
    const Command c = command_from_acceleration(vp, s, Vec3(0, side * 500, 0), clamps);
    const VehicleState rate = state_rate(vp, s, c, clamps);
    EXPECT_DOUBLE_EQ(rate.psi, side * vp.max_turn_rate(s.V));
    EXPECT_EQ(clamps, unsigned{clamp_turn_rate});
  }
}

TEST(Vehicle, ClimbRateHoldsAtTheBandEdge) {
  const VehicleParams vp;
  VehicleState s{0, 0, 100, 10, 0, vp.climb_max};
  const Command up{10, 0, 200};
  unsigned clamps = 0;
  EXPECT_EQ(state_rate(vp, s, up, clamps).hdot, 0.0);
  EXPECT_EQ(clamps, unsigned{clamp_climb_rate});
  s.hdot = vp.glide_max;
  clamps = 0;
  EXPECT_EQ(state_rate(vp, s, Command{10, 0, 0}, clamps).hdot, 0.0);
  // Moving back into the band is free.
  clamps = 0;
  EXPECT_GT(state_rate(vp, s, up, clamps).hdot, 0.0);
  EXPECT_EQ(clamps, 0u);
}

TEST(Vehicle, AdvanceKeepsEveryConstraintUnderExtremeCommands) {
  const VehicleParams vp;
  std::mt19937_64 gen(11);
  std::uniform_real_distribution<double> uni(-1.0, 1.0);
  for (const Integrator integrator : {Integrator::rk4, Integrator::euler}) {
    VehicleState s{0, 0, 100, 10, 0, 0};
    for (int k = 0; k < 5000; ++k) {
      const Vec3 u(1e3 * uni(gen), 1e3 * uni(gen), 1e3 * uni(gen));
      unsigned clamps = 0;
      const Command c = command_from_acceleration(vp, s, u, clamps);
      const VehicleState n = advance(vp, integrator, s, c, 0.025, clamps);
      ASSERT_TRUE(test::within_bands(vp, n)) << "step " << k;
      ASSERT_LE(std::abs(wrap_angle(n.psi - s.psi)),
                vp.max_turn_rate(std::min(s.V, n.V)) * 0.025 * (1 + 1e-6));  // the RK4 stages see airspeeds within ~1e-8 of the step's ends
      s = n;
    }
  }
}

TEST(Vehicle, Rk4InLanesIsTheSameBitsAsOneAtATime) {
  // States and commands that make every limit bind in some lanes or all: the turn rate, the
  // climb band, the speed band, headings to wrap and, in the batches of the longer step,
  // turns beyond the Taylor series' 1/4 (at 0.025 s a stage turns by at most 0.245). Every
  // width this CPU runs, over batches whose lengths leave UAVs over.
  const VehicleParams vp;
  std::mt19937_64 gen(23);
  std::uniform_real_distribution<double> uni(-1.0, 1.0);
  const auto bits = [](const VehicleState& v) {
    return std::array<std::uint64_t, 6>{std::bit_cast<std::uint64_t>(v.x), std::bit_cast<std::uint64_t>(v.y),
                                        std::bit_cast<std::uint64_t>(v.h), std::bit_cast<std::uint64_t>(v.V),
                                        std::bit_cast<std::uint64_t>(v.psi), std::bit_cast<std::uint64_t>(v.hdot)};
  };
  std::vector<int> widths{1, 2};
  if (rk4_lanes() >= 4) widths.push_back(4);
  ASSERT_EQ(widths.back(), rk4_lanes());
  // UAV-steps with the turn, climb and speed clamps, wraps, and turns for the library.
  std::array<int, 5> seen{};
  for (int k = 0; k < 4000; ++k) {
    const std::size_t count = 1 + static_cast<std::size_t>(k % 11);
    const double dt = k % 4 == 3 ? 0.1 : 0.025;  // at 0.1 s a turn at the limit exceeds 1/4
    std::vector<VehicleState> s(count);
    std::vector<Heading> heading(count);
    std::vector<Command> c(count);
    std::vector<unsigned> before(count);
    for (std::size_t i = 0; i < count; ++i) {
      const double scale = k % 3 == 0 ? 1e-2 : k % 3 == 1 ? 1.0 : 30.0;  // gentle to violent
      s[i] = {100 * uni(gen), 100 * uni(gen), 100 + 20 * uni(gen), 10 + 5.5 * uni(gen),  // V a hair beyond the band at times
              std::numbers::pi * uni(gen), 5 * uni(gen)};
      heading[i] = Heading::of(s[i].psi);
      c[i] = {std::clamp(s[i].V + 10 * scale * uni(gen), vp.v_min, vp.v_max), s[i].psi + scale * uni(gen),
              s[i].h + 10 * scale * uni(gen)};
      before[i] = i % 2 == 0 ? 1u << 7 : 0;  // bits already set stay set
    }
    std::vector<VehicleState> one(count);
    std::vector<unsigned> one_clamps = before;
    for (std::size_t i = 0; i < count; ++i) {
      one[i] = advance(vp, Integrator::rk4, s[i], heading[i], c[i], dt, one_clamps[i]);
      seen[0] += (one_clamps[i] & clamp_turn_rate) ? 1 : 0;
      seen[1] += (one_clamps[i] & clamp_climb_rate) ? 1 : 0;
      seen[2] += (one_clamps[i] & clamp_speed_state) ? 1 : 0;
      seen[3] += std::abs(one[i].psi - s[i].psi) > std::numbers::pi ? 1 : 0;  // wrapped across +-pi
      seen[4] += dt > 0.05 && (one_clamps[i] & clamp_turn_rate) ? 1 : 0;
    }
    for (const int width : widths) {
      std::vector<VehicleState> next(count);
      std::vector<unsigned> clamps = before;
      advance_rk4(vp, s, heading, c, dt, next, clamps, width);
      for (std::size_t i = 0; i < count; ++i) {
        const auto where = [&] {
          return "batch " + std::to_string(k) + ", UAV " + std::to_string(i) + ", width " +
                 std::to_string(width);
        };
        ASSERT_EQ(bits(next[i]), bits(one[i])) << where();
        ASSERT_EQ(clamps[i], one_clamps[i]) << where();
      }
    }
  }
  for (const int count : seen) EXPECT_GT(count, 10);
}

TEST(Vehicle, Rk4InLanesRejectsArraysOfOtherLengthsAndWidthsItCannotRun) {
  const VehicleParams vp;
  const std::vector<VehicleState> s(3, VehicleState{0, 0, 100, 10, 0, 0});
  const std::vector<Heading> heading(3);
  const std::vector<Command> c(3, Command{10, 0, 100});
  std::vector<VehicleState> next(3);
  std::vector<unsigned> clamps(3);
  std::vector<VehicleState> short_next(2);
  EXPECT_THROW(advance_rk4(vp, s, heading, c, 0.025, short_next, clamps), std::invalid_argument);
  EXPECT_THROW(advance_rk4(vp, s, heading, c, 0.025, next, clamps, 3), std::invalid_argument);
  EXPECT_THROW(advance_rk4(vp, s, heading, c, 0.025, next, clamps, 2 * rk4_lanes()),
               std::invalid_argument);
  EXPECT_NO_THROW(advance_rk4(vp, s, heading, c, 0.025, next, clamps, rk4_lanes()));
}

TEST(Vehicle, Rk4FollowsTheExactAirspeedLag) {
  // V(t) = V_c + (V0 - V_c) exp(-t / tau_v) under a held V_c.
  const VehicleParams vp;
  const Command c{14.0, 0.0, 100.0};
  VehicleState rk4{0, 0, 100, 6, 0, 0};
  VehicleState euler = rk4;
  const double dt = 0.025;
  for (int k = 0; k < 400; ++k) {
    unsigned clamps = 0;
    rk4 = advance(vp, Integrator::rk4, rk4, c, dt, clamps);
    euler = advance(vp, Integrator::euler, euler, c, dt, clamps);
  }
  const double exact = 14.0 + (6.0 - 14.0) * std::exp(-10.0 / vp.tau_v);
  EXPECT_NEAR(rk4.V, exact, 1e-10);
  EXPECT_GT(std::abs(euler.V - exact), 1e-4);  // first order: visibly less accurate
  EXPECT_LT(std::abs(euler.V - exact), 1e-2);
}

TEST(Vehicle, StraightLevelFlightIsExact) {
  const VehicleParams vp;
  VehicleState s{0, 0, 100, 10, 0.5, 0};
  const Command hold{10, 0.5, 100};
  unsigned clamps = 0;
  for (int k = 0; k < 40; ++k) s = advance(vp, Integrator::rk4, s, hold, 0.025, clamps);
  EXPECT_NEAR(s.x, 10 * std::cos(0.5), 1e-12);
  EXPECT_NEAR(s.y, 10 * std::sin(0.5), 1e-12);
  EXPECT_DOUBLE_EQ(s.h, 100.0);
  EXPECT_EQ(clamps, 0u);
}

TEST(Heading, TurnedIsWithinAnUlpOfTheExactSineAndCosine) {
  // Against sin and cos of the exact sum (long double). The series of small turns is within
  // 3e-16 (a term short, 3.2e-16 at |delta| near 1/4); larger turns take the library's.
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> angle(-std::numbers::pi, std::numbers::pi);
  std::uniform_real_distribution<double> small(-0.25, 0.25);
  const auto expect_near_exact = [](double psi, double delta, double tolerance) {
    const Heading h = Heading::of(psi).turned(delta);
    const long double sum = static_cast<long double>(psi) + static_cast<long double>(delta);
    ASSERT_LE(std::abs(static_cast<long double>(h.cos_psi) - std::cos(sum)), tolerance) << psi << " " << delta;
    ASSERT_LE(std::abs(static_cast<long double>(h.sin_psi) - std::sin(sum)), tolerance) << psi << " " << delta;
  };
  for (int k = 0; k < 200000; ++k) {
    const double psi = angle(rng);
    for (const double delta : {small(rng), 0.25, -0.25, 0.0}) expect_near_exact(psi, delta, 3e-16);
    expect_near_exact(psi, angle(rng), 1e-15);
  }
  EXPECT_EQ(Heading::of(0.3).turned(0.0).sin_psi, Heading::of(0.3).sin_psi);  // no turn, no change
}

/// |got - exact| in ulps of the double nearest `exact`.
double ulps_from(double got, long double exact) {
  const double nearest = static_cast<double>(exact);
  const double ulp = std::nextafter(std::abs(nearest), INFINITY) - std::abs(nearest);
  return static_cast<double>(std::abs(static_cast<long double>(got) - exact) / ulp);
}

TEST(Heading, OfIsWithinAnUlpOfTheExactValues) {
  // Against long double's sin and cos, over the reduced range (|psi| <= 3.5) and its edges:
  // at most 0.797 ulp in 2 x 10^7 random angles when written; a Taylor term short, or the
  // reduction's low part dropped, gives more than 1 ulp.
  if (std::numeric_limits<long double>::digits <= 53) GTEST_SKIP() << "no long double beyond double";
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> angle(-3.5, 3.5);
  std::vector<double> psi;
  for (int k = 0; k < 1000000; ++k) psi.push_back(angle(rng));
  for (const double edge : {0.0, std::numbers::pi / 4, std::numbers::pi / 2, 3 * std::numbers::pi / 4,
                            std::numbers::pi, 3.5}) {
    for (const double sign : {1.0, -1.0}) {
      psi.push_back(sign * edge);
      psi.push_back(std::nextafter(sign * edge, 0.0));
      psi.push_back(std::nextafter(sign * edge, sign * 4.0));
    }
  }
  double worst = 0.0;
  std::size_t rounded = 0;  // results equal to the double nearest the exact value
  for (const double x : psi) {
    if (std::abs(x) > 3.5) continue;  // the library's (below)
    const Heading h = Heading::of(x);
    const long double c = std::cos(static_cast<long double>(x)), s = std::sin(static_cast<long double>(x));
    worst = std::max({worst, ulps_from(h.cos_psi, c), ulps_from(h.sin_psi, s)});
    rounded += static_cast<std::size_t>(h.cos_psi == static_cast<double>(c)) +
               static_cast<std::size_t>(h.sin_psi == static_cast<double>(s));
  }
  EXPECT_LE(worst, 0.85);
  EXPECT_GT(static_cast<double>(rounded), 0.95 * 2 * static_cast<double>(psi.size()));
  EXPECT_TRUE(std::signbit(Heading::of(-0.0).sin_psi));
  EXPECT_EQ(Heading::of(-0.0).cos_psi, 1.0);
  EXPECT_EQ(Heading::of(0.0).sin_psi, 0.0);
  // Beyond 3.5, and angles that are not finite: the library's, bit for bit.
  for (const double x : {std::nextafter(3.5, 4.0), -4.0, 10.0, 1e6, -1e300}) {
    EXPECT_EQ(Heading::of(x).cos_psi, std::cos(x)) << x;
    EXPECT_EQ(Heading::of(x).sin_psi, std::sin(x)) << x;
  }
  for (const double x : {INFINITY, -INFINITY, NAN}) {
    EXPECT_TRUE(std::isnan(Heading::of(x).cos_psi)) << x;
    EXPECT_TRUE(std::isnan(Heading::of(x).sin_psi)) << x;
  }
}

TEST(Heading, OfManyGivesTheBitsOfOneAtATimeAtEveryWidth) {
  std::vector<int> widths{0, 1, 2};
  if (rk4_lanes() >= 4) widths.push_back(4);
  std::mt19937_64 rng(8);
  std::uniform_real_distribution<double> angle(-3.6, 3.6);
  for (std::size_t count = 0; count < 12; ++count) {
    std::vector<VehicleState> s(count);
    for (std::size_t i = 0; i < count; ++i) {
      // Now and then a lane for the library, or not finite, beside lanes of the series.
      s[i].psi = i % 5 == 3 ? 40.0 * angle(rng) : i % 7 == 6 ? NAN : angle(rng);
    }
    for (const int width : widths) {
      std::vector<Heading> h(count);
      headings_of(s, h, width);
      for (std::size_t i = 0; i < count; ++i) {
        const Heading one = Heading::of(s[i].psi);
        EXPECT_EQ(std::bit_cast<std::uint64_t>(h[i].cos_psi), std::bit_cast<std::uint64_t>(one.cos_psi))
            << "UAV " << i << " of " << count << ", width " << width;
        EXPECT_EQ(std::bit_cast<std::uint64_t>(h[i].sin_psi), std::bit_cast<std::uint64_t>(one.sin_psi))
            << "UAV " << i << " of " << count << ", width " << width;
      }
    }
  }
  std::vector<VehicleState> s(3);
  std::vector<Heading> two(2), three(3);
  EXPECT_THROW(headings_of(s, two), std::invalid_argument);
  EXPECT_THROW(headings_of(s, three, 3), std::invalid_argument);
  EXPECT_THROW(headings_of(s, three, 8), std::invalid_argument);
}

}  // namespace
}  // namespace wingflock
