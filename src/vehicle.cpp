#include "wingflock/vehicle.hpp"

#include "simd.hpp"

#include <algorithm>
#include <array>
#include <bit>
#include <cmath>
#include <cstdint>
#include <limits>
#include <numbers>
#include <stdexcept>
#include <string>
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
  // stays in the band. std::clamp's value (NaN stays NaN, and is marked), without a branch:
  // with std::clamp and `if` GCC branched on which side clamped, which no predictor guesses
  // where the clamp bites for most UAVs, on either side (the scale family's first seconds).
  const double V_c = s.V + vp.tau_v * (u.x() * c + u.y() * sn);
  cmd.V_c = std::min(std::max(V_c, vp.v_min), vp.v_max);
  clamps |= static_cast<unsigned>(cmd.V_c != V_c) * clamp_speed_command;

  // Heading (eq. 15): the cross-track acceleration sets V psidot. The increment is kept as it
  // is, not wrapped: it is a turn-rate demand in disguise, and under large accelerations it
  // spans many radians; wrapping it would reverse the turn. The turn-rate limit (eq. 3) acts on
  // psidot itself in state_rate, not here.
  cmd.psi_c = s.psi + (vp.tau_psi / s.V) * (u.y() * c - u.x() * sn);

  // Altitude (eq. 16; by default with tau_h / tau_hdot for the paper's tau_h / tau_i, which
  // cancels the rate damping of eq. 1 and leaves hddot = u_h).
  cmd.h_c = s.h + vp.altitude_rate_gain() * s.hdot + vp.tau_h * u.z();
  return cmd;
}

namespace {

// The integrator is written once for a number type T: double, one UAV, or W doubles, W UAVs
// in the W lanes of a SIMD register (GCC's vector extension): 2 in SSE2's, which every x86-64
// has, or 4 in AVX2's, where the CPU has them (simd.hpp). Each lane takes the one-UAV code's
// operations in the same order, and every operation is IEEE's, one rounding each (the build
// forbids contracting a multiply and an add into one FMA), so every width gives the same bits.
// What branches per UAV (a limit that binds, a large turn, a heading to wrap) is a mask of
// lanes. The lanes' helpers are simd.hpp's.
using namespace detail;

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
/// The ClampBit set of a UAV (unsigned), or of each lane (in 64-bit integer lanes).
template <class T>
using ClampsOf = std::conditional_t<std::is_same_v<T, double>, unsigned, decltype(T{} < T{})>;

/// Sets `bit` in the clamps of the lanes where m holds.
template <class T, class Mask>
[[gnu::always_inline]] inline void mark(Mask m, unsigned bit, ClampsOf<T>& clamps) {
  if constexpr (std::is_same_v<T, double>) {
    if (m) clamps |= bit;
  } else {
    clamps |= m & static_cast<std::int64_t>(bit);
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
  // Truncated after the delta^12 and delta^11 terms: at |delta| = 1/4 the next ones are below
  // 5e-20 and 1e-17 relative, a fraction of an ulp. Horner's scheme, in multiplications only.
  // Turns beyond 1/4 take the library's sine and cosine instead. (A stage turns by at most
  // dt n_max g / v_min: 0.245 at the paper's limits, so only other limits or a longer dt reach
  // the library.)
  const T d2 = delta * delta;
  T cos_delta = 1.0 + d2 * (-1.0 / 2 + d2 * (1.0 / 24 + d2 * (-1.0 / 720 + d2 * (1.0 / 40320 +
                d2 * (-1.0 / 3628800 + d2 * (1.0 / 479001600))))));
  T sin_delta = delta + delta * d2 * (-1.0 / 6 + d2 * (1.0 / 120 + d2 * (-1.0 / 5040 +
                d2 * (1.0 / 362880 - d2 * (1.0 / 39916800)))));
  const auto large = !(magnitude(delta) <= 0.25);
  if (any(large)) {
    for (int k = 0; k < lanes<T>; ++k) {
      if (!holds(large, k)) continue;
      set_lane(cos_delta, k, std::cos(lane(delta, k)));
      set_lane(sin_delta, k, std::sin(lane(delta, k)));
    }
  }
  return {heading.cos_psi * cos_delta - heading.sin_psi * sin_delta,
          heading.sin_psi * cos_delta + heading.cos_psi * sin_delta};
}

/// cos psi and sin psi (Heading::of), lane by lane. For |psi| <= 3.5, which holds every wrapped
/// heading (in (-pi, pi]): psi = k pi/2 + r, k = round(psi 2/pi) in -2 .. 2, |r| <= pi/4 (and a
/// hair), with pi/2 in two parts (psi - k P1 is exact: k P1 is, and psi lies within a factor
/// 2 of it); then the Taylor series of sin r up to r^17 and of cos r up to r^16 (the next
/// terms are below 1e-19 and 3e-18 there), Horner's scheme. cos r as w + ((1 - w) - r^2/2 +
/// r^4 Q), w = 1 - r^2/2: the rounding of w comes back exactly. Within an ulp of the exact
/// values (tested). Larger or non-finite angles take the library's sine and cosine.
template <class T>
[[gnu::always_inline]] inline HeadingOf<T> heading_of(T psi) {
  constexpr double two_over_pi = 2.0 / std::numbers::pi;
  constexpr double pi_2_high = std::numbers::pi / 2;  // the double nearest pi/2
  constexpr double pi_2_low = 6.123233995736766e-17;  // the double nearest pi/2 - pi_2_high
  constexpr double round_away = 6755399441055744.0;   // 1.5 2^52: x + it - it rounds x
  const T k = (psi * two_over_pi + round_away) - round_away;
  const T high = psi - k * pi_2_high;  // exact
  const T k_low = k * pi_2_low;        // exact: k is 0, +-1 or +-2
  const T r = high - k_low;
  const T r_low = (high - r) - k_low;  // r + r_low = high - k_low exactly (|high| >= |k_low|)
  const T z = r * r;
  const T half_z = 0.5 * z;
  const T w = 1.0 - half_z;
  // The series past their first terms: sin r = r + r z S(z), cos r = 1 - z/2 + z^2 C(z).
  const T sin_tail = -1.0 / 6 + z * (1.0 / 120 + z * (-1.0 / 5040 + z * (1.0 / 362880 +
                     z * (-1.0 / 39916800 + z * (1.0 / 6227020800 +
                     z * (-1.0 / 1307674368000 + z * (1.0 / 355687428096000)))))));
  const T cos_tail = 1.0 / 24 + z * (-1.0 / 720 + z * (1.0 / 40320 + z * (-1.0 / 3628800 +
                     z * (1.0 / 479001600 + z * (-1.0 / 87178291200 +
                     z * (1.0 / 20922789888000))))));
  // sin(r + r_low) = sin r + r_low cos r, cos(r + r_low) = cos r - r_low sin r, to first order.
  const T sin_series = r + (r * z * sin_tail + r_low * w);
  const T sin_r = pick(r == 0.0, r, sin_series);  // psi = -0: sin -0, which -0 + 0 would lose
  const T cos_r = w + ((((1.0 - w) - half_z) + z * z * cos_tail) - r_low * r);
  // psi = k pi/2 + r: k = 0 gives (cos r, sin r), 1 (-sin r, cos r), -1 (sin r, -cos r),
  // +-2 (-cos r, -sin r).
  const auto odd = magnitude(k) == 1.0;
  const T c = pick(odd, sin_r, cos_r), s = pick(odd, cos_r, sin_r);
  HeadingOf<T> h{pick(k > 0.5 || k < -1.5, -c, c), pick(k < -0.5 || k > 1.5, -s, s)};
  const auto large = !(magnitude(psi) <= 3.5);
  if (any(large)) {
    for (int lane_k = 0; lane_k < lanes<T>; ++lane_k) {
      if (!holds(large, lane_k)) continue;
      set_lane(h.cos_psi, lane_k, std::cos(lane(psi, lane_k)));
      set_lane(h.sin_psi, lane_k, std::sin(lane(psi, lane_k)));
    }
  }
  return h;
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
    r.psi = pick(limited, with_sign_of(k.lateral / s.V, psidot), psidot);
    mark<T>(limited, clamp_turn_rate, clamps);
  }

  // Second-order altitude hold (eq. 1). At the edge of the climb band (eq. 4) the rate cannot
  // grow further outward: hddot is cut to zero there; advance() projects any overshoot.
  r.hdot = -s.hdot * k.hd + (c.h_c - s.h) * k.h;
  const auto at_edge =
      (s.hdot >= vp.climb_max && r.hdot > 0.0) || (s.hdot <= vp.glide_max && r.hdot < 0.0);
  r.hdot = pick(at_edge, T{}, r.hdot);
  mark<T>(at_edge, clamp_climb_rate, clamps);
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
  return of(rate(vp, Gains(vp), of(s), HeadingOf<double>{heading.cos_psi, heading.sin_psi},
                 CommandOf<double>{c.V_c, c.psi_c, c.h_c}, clamps));
}

VehicleState advance(const VehicleParams& vp, Integrator integrator, const VehicleState& s,
                     const Command& c, double dt, unsigned& clamps) {
  return advance(vp, integrator, s, Heading::of(s.psi), c, dt, clamps);
}

VehicleState advance(const VehicleParams& vp, Integrator integrator, const VehicleState& s,
                     const Heading& heading, const Command& c, double dt, unsigned& clamps) {
  const HeadingOf<double> h{heading.cos_psi, heading.sin_psi};
  const CommandOf<double> command{c.V_c, c.psi_c, c.h_c};
  StateOf<double> n;
  switch (integrator) {
    case Integrator::euler:
      n = axpy(of(s), dt, rate(vp, Gains(vp), of(s), h, command, clamps));
      project(vp, n, clamps);
      break;
    case Integrator::rk4:
      n = rk4(vp, of(s), h, command, dt, clamps);
      break;
  }
  return of(n);
}

namespace {

/// RK4 of the UAVs [0, count - count % W) of the arrays, W = lanes<T> at a time.
template <class T>
[[gnu::always_inline]] inline std::size_t rk4_in_lanes(const VehicleParams& vp,
                                                       const VehicleState* s,
                                                       const Heading* heading, const Command* c,
                                                       double dt, std::size_t count,
                                                       VehicleState* next, unsigned* clamps) {
  constexpr int width = lanes<T>;
  const std::size_t whole = count - count % width;
  for (std::size_t first = 0; first < whole; first += width) {
    // One field of the `width` UAVs from `first` on, as lanes.
    const auto gather = [first](const auto& field) {
      std::array<double, static_cast<std::size_t>(width)> v;
      for (std::size_t k = 0; k < v.size(); ++k) v[k] = field(first + k);
      return std::bit_cast<T>(v);
    };
    const StateOf<T> state{gather([s](std::size_t i) { return s[i].x; }),
                           gather([s](std::size_t i) { return s[i].y; }),
                           gather([s](std::size_t i) { return s[i].h; }),
                           gather([s](std::size_t i) { return s[i].V; }),
                           gather([s](std::size_t i) { return s[i].psi; }),
                           gather([s](std::size_t i) { return s[i].hdot; })};
    const HeadingOf<T> h{gather([heading](std::size_t i) { return heading[i].cos_psi; }),
                         gather([heading](std::size_t i) { return heading[i].sin_psi; })};
    const CommandOf<T> command{gather([c](std::size_t i) { return c[i].V_c; }),
                               gather([c](std::size_t i) { return c[i].psi_c; }),
                               gather([c](std::size_t i) { return c[i].h_c; })};
    ClampsOf<T> bits{};
    for (int k = 0; k < width; ++k) bits[k] = clamps[first + static_cast<std::size_t>(k)];
    const StateOf<T> n = rk4(vp, state, h, command, dt, bits);
    for (int k = 0; k < width; ++k) {
      const std::size_t i = first + static_cast<std::size_t>(k);
      next[i] = {lane(n.x, k), lane(n.y, k),   lane(n.h, k),
                 lane(n.V, k), lane(n.psi, k), lane(n.hdot, k)};
      clamps[i] = static_cast<unsigned>(bits[k]);
    }
  }
  return whole;
}

using Rk4Batch = std::size_t (*)(const VehicleParams&, const VehicleState*, const Heading*,
                                 const Command*, double, std::size_t, VehicleState*, unsigned*);

std::size_t rk4_by_2(const VehicleParams& vp, const VehicleState* s, const Heading* heading,
                     const Command* c, double dt, std::size_t count, VehicleState* next,
                     unsigned* clamps) {
  return rk4_in_lanes<Pair>(vp, s, heading, c, dt, count, next, clamps);
}

// The wider lanes, compiled for AVX2 and called only where the CPU has it (simd.hpp).
// Not AVX-512's 8 lanes: they ran slower than these 4 where measured.
#ifdef WINGFLOCK_AVX2_LANES
[[gnu::target("avx2")]] std::size_t rk4_by_4(const VehicleParams& vp, const VehicleState* s,
                                             const Heading* heading, const Command* c, double dt,
                                             std::size_t count, VehicleState* next,
                                             unsigned* clamps) {
  return rk4_in_lanes<Quad>(vp, s, heading, c, dt, count, next, clamps);
}
#else
constexpr Rk4Batch rk4_by_4 = nullptr;  // no AVX2 lanes in this build
#endif

/// Heading::of for the states [0, count - count % W) of s, W = lanes<T> at a time.
template <class T>
[[gnu::always_inline]] inline std::size_t headings_in_lanes(const VehicleState* s,
                                                            std::size_t count, Heading* heading) {
  constexpr int width = lanes<T>;
  const std::size_t whole = count - count % width;
  for (std::size_t first = 0; first < whole; first += width) {
    std::array<double, static_cast<std::size_t>(width)> psi;
    for (std::size_t k = 0; k < psi.size(); ++k) psi[k] = s[first + k].psi;
    const HeadingOf<T> h = heading_of(std::bit_cast<T>(psi));
    for (int k = 0; k < width; ++k) {
      heading[first + static_cast<std::size_t>(k)] = {lane(h.cos_psi, k), lane(h.sin_psi, k)};
    }
  }
  return whole;
}

using HeadingBatch = std::size_t (*)(const VehicleState*, std::size_t, Heading*);

std::size_t headings_by_2(const VehicleState* s, std::size_t count, Heading* heading) {
  return headings_in_lanes<Pair>(s, count, heading);
}

#ifdef WINGFLOCK_AVX2_LANES
[[gnu::target("avx2")]] std::size_t headings_by_4(const VehicleState* s, std::size_t count,
                                                  Heading* heading) {
  return headings_in_lanes<Quad>(s, count, heading);
}
#else
constexpr HeadingBatch headings_by_4 = nullptr;  // no AVX2 lanes in this build
#endif

/// The batch that runs `width` lanes (0: the widest on this CPU), or nullptr for 1, one at a
/// time. Throws std::invalid_argument, naming `caller`, for a width this CPU cannot run.
template <class Batch>
Batch batch_of_width(const char* caller, int width, Batch by_2, Batch by_4) {
  switch (checked_width(caller, width)) {
    case 2:
      return by_2;
    case 4:
      return by_4;
    default:
      return nullptr;
  }
}

}  // namespace

int rk4_lanes() { return widest_lanes(); }

Heading Heading::of(double psi) {
  const HeadingOf<double> h = heading_of(psi);
  return {h.cos_psi, h.sin_psi};
}

void headings_of(std::span<const VehicleState> s, std::span<Heading> heading, int width) {
  const std::size_t count = s.size();
  if (heading.size() != count) {
    throw std::invalid_argument("headings_of: the states and headings differ in length");
  }
  const HeadingBatch batch = batch_of_width("headings_of", width, headings_by_2, headings_by_4);
  const std::size_t done = batch ? batch(s.data(), count, heading.data()) : 0;
  for (std::size_t i = done; i < count; ++i) heading[i] = Heading::of(s[i].psi);
}

void advance_rk4(const VehicleParams& vp, std::span<const VehicleState> s,
                 std::span<const Heading> heading, std::span<const Command> c, double dt,
                 std::span<VehicleState> next, std::span<unsigned> clamps, int width) {
  const std::size_t count = s.size();
  if (heading.size() != count || c.size() != count || next.size() != count ||
      clamps.size() != count) {
    throw std::invalid_argument("advance_rk4: the states, headings, commands, next states and "
                                "clamps differ in length");
  }
  const Rk4Batch batch = batch_of_width("advance_rk4", width, rk4_by_2, rk4_by_4);
  const std::size_t done =
      batch ? batch(vp, s.data(), heading.data(), c.data(), dt, count, next.data(), clamps.data())
            : 0;
  for (std::size_t i = done; i < count; ++i) {  // those that fill no register of lanes
    next[i] = advance(vp, Integrator::rk4, s[i], heading[i], c[i], dt, clamps[i]);
  }
}

}  // namespace wingflock
