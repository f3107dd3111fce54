#include "wingflock/vehicle.hpp"

#include <algorithm>
#include <array>
#include <bit>
#include <cmath>
#include <cstdint>
#include <numbers>
#include <type_traits>

namespace wingflock {

Command command_from_acceleration(const VehicleParams& vp, const VehicleState& s, const Vec3& u,
                                  unsigned& clamps) {
  return command_from_acceleration(vp, s, Heading::of(s.psi), u, clamps);
}

Command command_from_acceleration(const VehicleParams& vp, const VehicleState& s,
                                  const Heading& heading, const Vec3& u, unsigned& clamps) {
  const double c = heading.cos_psi;
  const double sn = heading.sin_psi;
  Command cmd;

  // Airspeed (eq. 14): the along-track acceleration sets Vdot = (V_c - V) / tau_v; the
  // command is clamped into the speed band (eq. 2), so V, a first-order lag towards it,
  // stays in the band.
  const double V_c = s.V + vp.tau_v * (u.x() * c + u.y() * sn);
  cmd.V_c = std::clamp(V_c, vp.v_min, vp.v_max);
  if (cmd.V_c != V_c) clamps |= clamp_speed_command;

  // Heading (eq. 15): the cross-track acceleration sets V psidot. The increment is kept as it
  // is, not wrapped: it is a turn-rate demand in disguise, and under large accelerations it
  // spans many radians; wrapping it would reverse the turn. The turn-rate limit (eq. 3) acts on
  // psidot itself in state_rate, not here.
  cmd.psi_c = s.psi + (vp.tau_psi / s.V) * (u.y() * c - u.x() * sn);

  // Altitude (eq. 16, with SPEC's tau_h / tau_hdot): cancels the rate damping of eq. 1 and
  // leaves hddot = u_h.
  cmd.h_c = s.h + (vp.tau_h / vp.tau_hd) * s.hdot + vp.tau_h * u.z();
  return cmd;
}

namespace {

// The integrator is written once for a number type T: double, one UAV, or Pair, two UAVs in
// the two lanes of a SIMD register (GCC's vector extension; SSE2 on x86-64). Each lane takes
// the one-UAV code's operations in the same order, so both give the same bits. What branches
// per UAV (a limit that binds, a large turn, a heading to wrap) is a mask of lanes.
using Pair = double __attribute__((vector_size(16)));

template <class T>
constexpr int lanes = std::is_same_v<T, double> ? 1 : 2;

template <class T>
struct StateOf {
  T x, y, h, V, psi, hdot;
};
template <class T>
struct HeadingOf {
  T cos_psi, sin_psi;
};
template <class T>
struct CommandOf {
  T V_c, psi_c, h_c;
};
/// The ClampBit sets of a UAV, one per lane.
template <class T>
using ClampsOf = std::array<unsigned, lanes<T>>;

// Lane k of a value or a mask (a bool for one UAV; for a pair, what its comparisons give).
[[gnu::always_inline]] inline double lane(double x, int) { return x; }
[[gnu::always_inline]] inline double lane(Pair x, int k) { return x[k]; }
[[gnu::always_inline]] inline bool lane(bool m, int) { return m; }
template <class Mask>
[[gnu::always_inline]] inline bool lane(Mask m, int k) {
  return m[k] != 0;
}
[[gnu::always_inline]] inline void set_lane(double& x, int, double v) { x = v; }
[[gnu::always_inline]] inline void set_lane(Pair& x, int k, double v) { x[k] = v; }

[[gnu::always_inline]] inline double magnitude(double x) { return std::abs(x); }
[[gnu::always_inline]] inline Pair magnitude(Pair x) {
  // The sign bits cleared, as std::abs does.
  using Bits = std::uint64_t __attribute__((vector_size(16)));
  return std::bit_cast<Pair>(std::bit_cast<Bits>(x) & ~(Bits{} + (std::uint64_t{1} << 63)));
}
template <class Mask>
[[gnu::always_inline]] inline bool any(Mask m) {
  bool some = false;
  for (int k = 0; k < lanes<Pair>; ++k) some = some || lane(m, k);
  return some;
}
[[gnu::always_inline]] inline bool any(bool m) { return m; }
/// a where m holds, else b.
[[gnu::always_inline]] inline double pick(bool m, double a, double b) { return m ? a : b; }
template <class Mask>
[[gnu::always_inline]] inline Pair pick(Mask m, Pair a, Pair b) {
  return m ? a : b;
}
/// Sets `bit` in the clamps of the lanes where m holds.
template <class T, class Mask>
[[gnu::always_inline]] inline void mark(Mask m, unsigned bit, ClampsOf<T>& clamps) {
  if (!any(m)) return;
  for (int k = 0; k < lanes<T>; ++k) {
    if (lane(m, k)) clamps[static_cast<std::size_t>(k)] |= bit;
  }
}
/// std::clamp lane by lane: lo below it, hi above it, else x (NaN stays NaN).
template <class T>
[[gnu::always_inline]] inline T clamped(T x, double lo, double hi) {
  return pick(x < lo, T{} + lo, pick(hi < x, T{} + hi, x));
}

/// Heading::turned, inlined into the integrator's stages.
template <class T>
[[gnu::always_inline]] inline HeadingOf<T> turn(const HeadingOf<T>& heading, T delta) {
  // Truncated after the delta^10 and delta^9 terms: the next ones are below 3e-20 and 3e-17
  // relative, a fraction of an ulp. Horner's scheme, in multiplications only. Turns beyond
  // 1/8 take the library's sine and cosine instead.
  const T d2 = delta * delta;
  T cos_delta = 1.0 + d2 * (-1.0 / 2 + d2 * (1.0 / 24 + d2 * (-1.0 / 720 + d2 * (1.0 / 40320 - d2 * (1.0 / 3628800)))));
  T sin_delta = delta + delta * d2 * (-1.0 / 6 + d2 * (1.0 / 120 + d2 * (-1.0 / 5040 + d2 * (1.0 / 362880))));
  const auto large = !(magnitude(delta) <= 0.125);
  if (any(large)) {
    for (int k = 0; k < lanes<T>; ++k) {
      if (!lane(large, k)) continue;
      set_lane(cos_delta, k, std::cos(lane(delta, k)));
      set_lane(sin_delta, k, std::sin(lane(delta, k)));
    }
  }
  return {heading.cos_psi * cos_delta - heading.sin_psi * sin_delta,
          heading.sin_psi * cos_delta + heading.cos_psi * sin_delta};
}

/// The model's rates per unit of error: the reciprocals of its time constants, taken once for
/// the four stages of a step (multiplications instead of divisions in every stage).
struct Gains {
  explicit Gains(const VehicleParams& vp)
      : v(1.0 / vp.tau_v), psi(1.0 / vp.tau_psi), hd(1.0 / vp.tau_hd), h(1.0 / vp.tau_h),
        lateral(vp.n_max * vp.g) {}
  double v, psi, hd, h;
  double lateral;  ///< n_max g [m/s^2]: the turn rate is at most lateral / V (eq. 3)
};

/// state_rate given the heading of s; inlined into the integrator's stages.
template <class T>
[[gnu::always_inline]] inline StateOf<T> rate(const VehicleParams& vp, const Gains& k,
                                              const StateOf<T>& s, const HeadingOf<T>& heading,
                                              const CommandOf<T>& c, ClampsOf<T>& clamps) {
  StateOf<T> r;
  r.x = s.V * heading.cos_psi;
  r.y = s.V * heading.sin_psi;
  r.h = s.hdot;
  r.V = (c.V_c - s.V) * k.v;

  // The heading autopilot (eq. 1), no faster than n_max g / V (eq. 3), compared as
  // |psidot| V <= n_max g: the limit's division only where it binds. psi_c - psi is the
  // commanded turn, deliberately not wrapped (see command_from_acceleration); psi is unwrapped
  // within a step, so the difference stays consistent across the integrator's stages.
  const T psidot = (c.psi_c - s.psi) * k.psi;
  r.psi = psidot;
  const auto limited = magnitude(psidot) * s.V > k.lateral;
  if (any(limited)) {
    for (int i = 0; i < lanes<T>; ++i) {
      if (!lane(limited, i)) continue;
      set_lane(r.psi, i, std::copysign(k.lateral / lane(s.V, i), lane(psidot, i)));
    }
    mark<T>(limited, clamp_turn_rate, clamps);
  }

  // Second-order altitude hold (eq. 1). At the edge of the climb band (eq. 4) the rate cannot
  // grow further outward: hddot is cut to zero there; advance() projects any overshoot.
  r.hdot = -s.hdot * k.hd + (c.h_c - s.h) * k.h;
  const auto at_edge =
      (s.hdot >= vp.climb_max && r.hdot > 0.0) || (s.hdot <= vp.glide_max && r.hdot < 0.0);
  if (any(at_edge)) {
    r.hdot = pick(at_edge, T{}, r.hdot);
    mark<T>(at_edge, clamp_climb_rate, clamps);
  }
  return r;
}

template <class T>
[[gnu::always_inline]] inline StateOf<T> axpy(const StateOf<T>& s, double a, const StateOf<T>& r) {
  return {s.x + a * r.x, s.y + a * r.y, s.h + a * r.h,
          s.V + a * r.V, s.psi + a * r.psi, s.hdot + a * r.hdot};
}

/// The end of a step: V and hdot projected into their bands, psi wrapped. Constraints (2) and
/// (4) are invariants of the state, not only of the rates: a stage of the integrator may
/// overshoot a band edge by O(dt^2), so project back and count it.
template <class T>
[[gnu::always_inline]] inline void project(const VehicleParams& vp, StateOf<T>& n,
                                           ClampsOf<T>& clamps) {
  const T V = clamped(n.V, vp.v_min, vp.v_max);
  mark<T>(V != n.V, clamp_speed_state, clamps);
  n.V = V;
  const T hdot = clamped(n.hdot, vp.glide_max, vp.climb_max);
  mark<T>(hdot != n.hdot, clamp_climb_rate, clamps);
  n.hdot = hdot;
  if (any(!(n.psi > -std::numbers::pi && n.psi <= std::numbers::pi))) {  // else wrapped already
    for (int k = 0; k < lanes<T>; ++k) set_lane(n.psi, k, wrap_angle(lane(n.psi, k)));
  }
}

/// One step of classic RK4 from s, then project().
template <class T>
[[gnu::always_inline]] inline StateOf<T> rk4(const VehicleParams& vp, const StateOf<T>& s,
                                             const HeadingOf<T>& heading, const CommandOf<T>& c,
                                             double dt, ClampsOf<T>& clamps) {
  const Gains gains(vp);
  // Each stage's heading turns the step's own by that stage's increment of psi.
  const StateOf<T> k1 = rate(vp, gains, s, heading, c, clamps);
  const StateOf<T> k2 = rate(vp, gains, axpy(s, 0.5 * dt, k1), turn(heading, 0.5 * dt * k1.psi), c, clamps);
  const StateOf<T> k3 = rate(vp, gains, axpy(s, 0.5 * dt, k2), turn(heading, 0.5 * dt * k2.psi), c, clamps);
  const StateOf<T> k4 = rate(vp, gains, axpy(s, dt, k3), turn(heading, dt * k3.psi), c, clamps);
  const double w = dt / 6.0;
  StateOf<T> n{s.x + w * (k1.x + 2.0 * k2.x + 2.0 * k3.x + k4.x),
               s.y + w * (k1.y + 2.0 * k2.y + 2.0 * k3.y + k4.y),
               s.h + w * (k1.h + 2.0 * k2.h + 2.0 * k3.h + k4.h),
               s.V + w * (k1.V + 2.0 * k2.V + 2.0 * k3.V + k4.V),
               s.psi + w * (k1.psi + 2.0 * k2.psi + 2.0 * k3.psi + k4.psi),
               s.hdot + w * (k1.hdot + 2.0 * k2.hdot + 2.0 * k3.hdot + k4.hdot)};
  project(vp, n, clamps);
  return n;
}

StateOf<double> of(const VehicleState& s) { return {s.x, s.y, s.h, s.V, s.psi, s.hdot}; }
VehicleState of(const StateOf<double>& s) { return {s.x, s.y, s.h, s.V, s.psi, s.hdot}; }

}  // namespace

Heading Heading::turned(double delta) const {
  const HeadingOf<double> h = turn(HeadingOf<double>{cos_psi, sin_psi}, delta);
  return {h.cos_psi, h.sin_psi};
}

VehicleState state_rate(const VehicleParams& vp, const VehicleState& s, const Command& c,
                        unsigned& clamps) {
  const Heading heading = Heading::of(s.psi);
  ClampsOf<double> bits{clamps};
  const StateOf<double> r =
      rate(vp, Gains(vp), of(s), HeadingOf<double>{heading.cos_psi, heading.sin_psi},
           CommandOf<double>{c.V_c, c.psi_c, c.h_c}, bits);
  clamps = bits[0];
  return of(r);
}

VehicleState advance(const VehicleParams& vp, Integrator integrator, const VehicleState& s,
                     const Command& c, double dt, unsigned& clamps) {
  return advance(vp, integrator, s, Heading::of(s.psi), c, dt, clamps);
}

VehicleState advance(const VehicleParams& vp, Integrator integrator, const VehicleState& s,
                     const Heading& heading, const Command& c, double dt, unsigned& clamps) {
  ClampsOf<double> bits{clamps};
  const HeadingOf<double> h{heading.cos_psi, heading.sin_psi};
  const CommandOf<double> command{c.V_c, c.psi_c, c.h_c};
  StateOf<double> n;
  switch (integrator) {
    case Integrator::euler:
      n = axpy(of(s), dt, rate(vp, Gains(vp), of(s), h, command, bits));
      project(vp, n, bits);
      break;
    case Integrator::rk4:
      n = rk4(vp, of(s), h, command, dt, bits);
      break;
  }
  clamps = bits[0];
  return of(n);
}

void advance_rk4(const VehicleParams& vp, std::span<const VehicleState, 2> s,
                 std::span<const Heading, 2> heading, std::span<const Command, 2> c, double dt,
                 std::span<VehicleState, 2> next, std::span<unsigned, 2> clamps) {
  const StateOf<Pair> pair{{s[0].x, s[1].x}, {s[0].y, s[1].y}, {s[0].h, s[1].h},
                           {s[0].V, s[1].V}, {s[0].psi, s[1].psi}, {s[0].hdot, s[1].hdot}};
  const HeadingOf<Pair> h{{heading[0].cos_psi, heading[1].cos_psi},
                          {heading[0].sin_psi, heading[1].sin_psi}};
  const CommandOf<Pair> command{
      {c[0].V_c, c[1].V_c}, {c[0].psi_c, c[1].psi_c}, {c[0].h_c, c[1].h_c}};
  ClampsOf<Pair> bits{clamps[0], clamps[1]};
  const StateOf<Pair> n = rk4(vp, pair, h, command, dt, bits);
  for (std::size_t k = 0; k < 2; ++k) {
    const int i = static_cast<int>(k);
    next[k] = {lane(n.x, i), lane(n.y, i),   lane(n.h, i),
               lane(n.V, i), lane(n.psi, i), lane(n.hdot, i)};
    clamps[k] = bits[k];
  }
}

}  // namespace wingflock
