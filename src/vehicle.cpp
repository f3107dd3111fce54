#include "wingflock/vehicle.hpp"

#include <algorithm>
#include <cmath>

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

/// Heading::turned, inlined into the integrator's stages.
[[gnu::always_inline]] inline Heading turn(const Heading& heading, double delta) {
  const double cos_psi = heading.cos_psi, sin_psi = heading.sin_psi;
  double cos_delta, sin_delta;
  if (std::abs(delta) <= 0.125) {
    // Truncated after the delta^10 and delta^9 terms: the next ones are below 3e-20 and 3e-17
    // relative, a fraction of an ulp. Horner's scheme, in multiplications only.
    const double d2 = delta * delta;
    cos_delta = 1.0 + d2 * (-1.0 / 2 + d2 * (1.0 / 24 + d2 * (-1.0 / 720 + d2 * (1.0 / 40320 - d2 * (1.0 / 3628800)))));
    sin_delta = delta + delta * d2 * (-1.0 / 6 + d2 * (1.0 / 120 + d2 * (-1.0 / 5040 + d2 * (1.0 / 362880))));
  } else {
    cos_delta = std::cos(delta);
    sin_delta = std::sin(delta);
  }
  return {cos_psi * cos_delta - sin_psi * sin_delta, sin_psi * cos_delta + cos_psi * sin_delta};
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
[[gnu::always_inline]] inline VehicleState rate(const VehicleParams& vp, const Gains& k, const VehicleState& s,
                  const Heading& heading, const Command& c, unsigned& clamps) {
  VehicleState r;
  r.x = s.V * heading.cos_psi;
  r.y = s.V * heading.sin_psi;
  r.h = s.hdot;
  r.V = (c.V_c - s.V) * k.v;

  // The heading autopilot (eq. 1), no faster than n_max g / V (eq. 3), compared as
  // |psidot| V <= n_max g: the limit's division only where it binds. psi_c - psi is the
  // commanded turn, deliberately not wrapped (see command_from_acceleration); psi is unwrapped
  // within a step, so the difference stays consistent across the integrator's stages.
  const double psidot = (c.psi_c - s.psi) * k.psi;
  r.psi = psidot;
  if (std::abs(psidot) * s.V > k.lateral) {
    r.psi = std::copysign(k.lateral / s.V, psidot);
    clamps |= clamp_turn_rate;
  }

  // Second-order altitude hold (eq. 1). At the edge of the climb band (eq. 4) the rate cannot
  // grow further outward: hddot is cut to zero there; advance() projects any overshoot.
  r.hdot = -s.hdot * k.hd + (c.h_c - s.h) * k.h;
  if ((s.hdot >= vp.climb_max && r.hdot > 0.0) || (s.hdot <= vp.glide_max && r.hdot < 0.0)) {
    r.hdot = 0.0;
    clamps |= clamp_climb_rate;
  }
  return r;
}

}  // namespace

Heading Heading::turned(double delta) const { return turn(*this, delta); }

VehicleState state_rate(const VehicleParams& vp, const VehicleState& s, const Command& c,
                        unsigned& clamps) {
  return rate(vp, Gains(vp), s, Heading::of(s.psi), c, clamps);
}

namespace {

VehicleState axpy(const VehicleState& s, double a, const VehicleState& r) {
  return {s.x + a * r.x, s.y + a * r.y, s.h + a * r.h,
          s.V + a * r.V, s.psi + a * r.psi, s.hdot + a * r.hdot};
}

}  // namespace

VehicleState advance(const VehicleParams& vp, Integrator integrator, const VehicleState& s,
                     const Command& c, double dt, unsigned& clamps) {
  return advance(vp, integrator, s, Heading::of(s.psi), c, dt, clamps);
}

VehicleState advance(const VehicleParams& vp, Integrator integrator, const VehicleState& s,
                     const Heading& heading, const Command& c, double dt, unsigned& clamps) {
  const Gains gains(vp);
  VehicleState n;
  switch (integrator) {
    case Integrator::euler:
      n = axpy(s, dt, rate(vp, gains, s, heading, c, clamps));
      break;
    case Integrator::rk4: {
      // Each stage's heading turns the step's own by that stage's increment of psi.
      const VehicleState k1 = rate(vp, gains, s, heading, c, clamps);
      const VehicleState k2 = rate(vp, gains, axpy(s, 0.5 * dt, k1), turn(heading, 0.5 * dt * k1.psi), c, clamps);
      const VehicleState k3 = rate(vp, gains, axpy(s, 0.5 * dt, k2), turn(heading, 0.5 * dt * k2.psi), c, clamps);
      const VehicleState k4 = rate(vp, gains, axpy(s, dt, k3), turn(heading, dt * k3.psi), c, clamps);
      const double w = dt / 6.0;
      n = {s.x + w * (k1.x + 2.0 * k2.x + 2.0 * k3.x + k4.x),
           s.y + w * (k1.y + 2.0 * k2.y + 2.0 * k3.y + k4.y),
           s.h + w * (k1.h + 2.0 * k2.h + 2.0 * k3.h + k4.h),
           s.V + w * (k1.V + 2.0 * k2.V + 2.0 * k3.V + k4.V),
           s.psi + w * (k1.psi + 2.0 * k2.psi + 2.0 * k3.psi + k4.psi),
           s.hdot + w * (k1.hdot + 2.0 * k2.hdot + 2.0 * k3.hdot + k4.hdot)};
      break;
    }
  }

  // Constraints (2) and (4) are invariants of the state, not only of the rates: a stage of the
  // integrator may overshoot a band edge by O(dt^2), so project back and count it.
  const double V = std::clamp(n.V, vp.v_min, vp.v_max);
  if (V != n.V) clamps |= clamp_speed_state;
  n.V = V;
  const double hdot = std::clamp(n.hdot, vp.glide_max, vp.climb_max);
  if (hdot != n.hdot) clamps |= clamp_climb_rate;
  n.hdot = hdot;
  n.psi = wrap_angle(n.psi);
  return n;
}

}  // namespace wingflock
