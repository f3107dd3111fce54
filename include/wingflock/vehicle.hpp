#pragma once
/// The fixed-wing UAV with airspeed, heading and altitude autopilots (paper eq. 1-4, docs/model.md §1).

#include "wingflock/math.hpp"

#include <cstdint>
#include <span>

namespace wingflock {

/// Model parameters of one UAV type. Defaults are Table 1 of the paper.
/// How eq. 16's rate term is read: the paper prints h_c = h + (tau_h / tau_i) hdot + tau_h u_h
/// with a tau_i it never defines (docs/model.md §2).
enum class RateTermReading {
  exact,  ///< tau_i = tau_hdot: the exact inversion of eq. 1, hddot = u_h (the default)
  one,    ///< tau_h / tau_i = 1
  none,   ///< no rate term: h_c = h + tau_h u_h
};

struct VehicleParams {
  double tau_v = 5.0;       ///< airspeed-hold time constant tau_v [s] (eq. 1)
  double tau_psi = 0.75;    ///< heading-hold time constant tau_psi [s] (eq. 1)
  double tau_hd = 0.3;      ///< altitude-rate time constant tau_hdot [s] (eq. 1)
  double tau_h = 1.0;       ///< altitude-hold time constant tau_h [s] (eq. 1)
  double v_min = 5.0;       ///< minimum airspeed v_min [m/s] (eq. 2)
  double v_max = 15.0;      ///< maximum airspeed v_max [m/s] (eq. 2)
  double n_max = 5.0;       ///< maximum lateral load factor n_max [g] (eq. 3)
  double climb_max = 5.0;   ///< maximum climb rate lambda_climb [m/s], > 0 (eq. 4)
  double glide_max = -5.0;  ///< maximum glide rate lambda_glide [m/s], < 0 (eq. 4)
  double g = 9.81;          ///< gravitational acceleration g [m/s^2]
  RateTermReading eq16_rate_term = RateTermReading::exact;  ///< eq. 16's hdot coefficient

  /// The coefficient of hdot in eq. 16's h_c under eq16_rate_term [s].
  [[nodiscard]] double altitude_rate_gain() const {
    switch (eq16_rate_term) {
      case RateTermReading::one: return 1.0;
      case RateTermReading::none: return 0.0;
      case RateTermReading::exact: break;
    }
    return tau_h / tau_hd;
  }

  /// Largest admissible heading rate at airspeed V: n_max g / V [rad/s] (eq. 3).
  [[nodiscard]] double max_turn_rate(double V) const { return n_max * g / V; }
};

/// State of one UAV (six numbers, docs/model.md §1).
struct VehicleState {
  double x = 0.0;     ///< north position x [m] (inertial)
  double y = 0.0;     ///< east position y [m] (inertial)
  double h = 0.0;     ///< altitude h [m]
  double V = 0.0;     ///< airspeed V [m/s]
  double psi = 0.0;   ///< heading psi [rad], in (-pi, pi]
  double hdot = 0.0;  ///< climb rate hdot [m/s]

  /// Position q = [x, y, h] [m] of the double-integrator view (docs/model.md §2).
  [[nodiscard]] Vec3 position() const { return {x, y, h}; }
  /// Velocity p = [V cos psi, V sin psi, hdot] [m/s] of the double-integrator view (docs/model.md §2).
  [[nodiscard]] Vec3 velocity() const;
};

/// cos psi and sin psi of one state, computed once for the stages that all need them (the
/// velocity, the commands, the first rate of the integrator): the same bits as computing
/// them in each.
struct Heading {
  double cos_psi = 1.0;
  double sin_psi = 0.0;
  /// The heading of psi: for |psi| <= 3.5 (every wrapped heading) by a reduction to
  /// [-pi/4, pi/4] and Taylor series, within an ulp of the exact values and the same bits on
  /// every CPU and library; larger or non-finite angles by the library's cos and sin.
  [[nodiscard]] static Heading of(double psi);
  /// The heading psi + delta, by the angle-sum formulas. The small turns of an integrator
  /// stage (|delta| <= 1/4) take the sine and cosine of delta from their Taylor series, within
  /// an ulp of the library's at a fraction of its cost; larger ones from the library.
  [[nodiscard]] Heading turned(double delta) const;
  /// The velocity p of `s`, whose heading this is.
  [[nodiscard]] Vec3 velocity(const VehicleState& s) const {
    return {s.V * cos_psi, s.V * sin_psi, s.hdot};
  }
};

inline Vec3 VehicleState::velocity() const { return Heading::of(psi).velocity(*this); }

/// Commands to the three autopilots, held constant over a step (zero-order hold).
struct Command {
  double V_c = 0.0;    ///< airspeed command V_c [m/s], in [v_min, v_max]
  double psi_c = 0.0;  ///< heading command psi_c [rad], psi + the commanded turn (not wrapped)
  double h_c = 0.0;    ///< altitude command h_c [m]
};

/// Integration scheme of the vehicle ODE over one step (docs/model.md §1).
enum class Integrator {
  rk4,    ///< classic fourth-order Runge-Kutta (default)
  euler,  ///< forward Euler
};

/// Bit set of the constraint clamps that bit for one UAV in one step.
enum ClampBit : unsigned {
  clamp_speed_command = 1u << 0,  ///< V_c clamped into [v_min, v_max] (eq. 2)
  clamp_speed_state = 1u << 1,    ///< V projected back into [v_min, v_max] after the step
  clamp_turn_rate = 1u << 2,      ///< |psidot| limited to n_max g / V (eq. 3)
  clamp_climb_rate = 1u << 3,     ///< hdot held in [glide, climb] (eq. 4)
};

/// How many UAV-steps each clamp bit in (a clamp that bites counts once per UAV and step).
struct ClampCounts {
  std::int64_t speed_command = 0;  ///< UAV-steps whose V_c was clamped
  std::int64_t speed_state = 0;    ///< UAV-steps whose V was projected into the band
  std::int64_t turn_rate = 0;      ///< UAV-steps whose heading rate was limited
  std::int64_t climb_rate = 0;     ///< UAV-steps whose climb rate was limited

  void add(unsigned bits) {
    speed_command += (bits & clamp_speed_command) ? 1 : 0;
    speed_state += (bits & clamp_speed_state) ? 1 : 0;
    turn_rate += (bits & clamp_turn_rate) ? 1 : 0;
    climb_rate += (bits & clamp_climb_rate) ? 1 : 0;
  }
  ClampCounts& operator+=(const ClampCounts& o) {
    speed_command += o.speed_command;
    speed_state += o.speed_state;
    turn_rate += o.turn_rate;
    climb_rate += o.climb_rate;
    return *this;
  }
};

/// Autopilot commands that make the UAV's instantaneous acceleration equal u = [u_x, u_y, u_h]
/// [m/s^2] (eq. 14-16, derived by inverting eq. 1); V_c is then clamped into the speed band.
/// psi_c - psi is the commanded turn and is not wrapped (docs/design.md). Sets
/// clamp_speed_command in `clamps` when the clamp bites.
[[nodiscard]] Command command_from_acceleration(const VehicleParams& vp, const VehicleState& s,
                                                const Vec3& u, unsigned& clamps);
/// The same, given the heading of s.
[[nodiscard]] Command command_from_acceleration(const VehicleParams& vp, const VehicleState& s,
                                                const Heading& heading, const Vec3& u,
                                                unsigned& clamps);

/// Time derivative of the state under a held command (eq. 1), with the turn-rate limit (eq. 3)
/// applied to psidot and the climb-rate band (eq. 4) to hddot at the band's edge. The result's
/// fields are the rates of the corresponding state fields.
[[nodiscard]] VehicleState state_rate(const VehicleParams& vp, const VehicleState& s,
                                      const Command& c, unsigned& clamps);

/// Advances one UAV by dt [s] under a held command, then projects V and hdot into their bands
/// and wraps psi.
[[nodiscard]] VehicleState advance(const VehicleParams& vp, Integrator integrator,
                                   const VehicleState& s, const Command& c, double dt,
                                   unsigned& clamps);
/// The same, given the heading of s.
[[nodiscard]] VehicleState advance(const VehicleParams& vp, Integrator integrator,
                                   const VehicleState& s, const Heading& heading,
                                   const Command& c, double dt, unsigned& clamps);

/// advance() by RK4 for every UAV of the arrays (of one length), several at once in the lanes
/// of SIMD registers: `width` UAVs at a time (1, 2 or 4; 0: rk4_lanes()), those left over
/// one at a time. The same bits as one call of advance() per UAV, at every width. Writes
/// next[k] and sets bits in clamps[k]. Throws std::invalid_argument for arrays of different
/// lengths, or a width this CPU cannot run.
void advance_rk4(const VehicleParams& vp, std::span<const VehicleState> s,
                 std::span<const Heading> heading, std::span<const Command> c, double dt,
                 std::span<VehicleState> next, std::span<unsigned> clamps, int width = 0);

/// Heading::of(s[k].psi) to heading[k] for every state of s, several at once in the lanes of
/// SIMD registers as advance_rk4: `width` at a time (1, 2 or 4; 0: rk4_lanes()), the same bits
/// at every width. Throws std::invalid_argument for spans of different lengths, or a width this
/// CPU cannot run.
void headings_of(std::span<const VehicleState> s, std::span<Heading> heading, int width = 0);

/// The widest lanes advance_rk4 runs on this CPU: 4 with AVX2 (in GCC's x86-64 builds), else 2
/// (SSE2's, which every x86-64 has; GCC's vector extension elsewhere).
[[nodiscard]] int rk4_lanes();

}  // namespace wingflock
