#pragma once
/// Virtual-leader trajectories (docs/model.md §5): a polyline flown at constant speed with an altitude
/// schedule (case 1), and an analytic harmonic profile (case 2).

#include "wingflock/math.hpp"

#include <variant>
#include <vector>

namespace wingflock {

/// Where the leader is and how it moves at one instant.
struct LeaderSample {
  Vec3 q = Vec3::Zero();  ///< position q_L = [x_L, y_L, h_L] [m]
  Vec3 p = Vec3::Zero();  ///< velocity p_L = [xdot_L, ydot_L, hdot_L] [m/s]
};

/// From time t on, the leader's altitude is h.
struct AltitudeStep {
  double t = 0.0;  ///< switching time [s]
  double h = 0.0;  ///< altitude from t on [m]
};

/// Horizontal polyline flown at constant speed; velocity piecewise constant along each leg.
/// A closed polyline is flown lap after lap; past the end of an open one the leader keeps
/// flying straight along its last leg. The altitude is a step schedule, hdot_L = 0.
struct PolylineTrajectory {
  std::vector<Vec2> waypoints;               ///< (>= 2) waypoints [x, y] [m], flown in order
  bool closed = true;                        ///< the last waypoint connects back to the first
  double speed = 10.0;                       ///< ground speed along the legs [m/s]
  double altitude = 100.0;                   ///< altitude before the first step [m]
  std::vector<AltitudeStep> altitude_steps;  ///< (any) steps, strictly increasing in t
};

/// One term amp * fn(omega t + phase) of a harmonic axis.
struct HarmonicTerm {
  enum class Fn { sin, cos };
  Fn fn = Fn::cos;     ///< sin or cos
  double amp = 0.0;    ///< amplitude [m]
  double omega = 0.0;  ///< angular frequency [rad/s]
  double phase = 0.0;  ///< phase [rad]
};

/// One coordinate: offset + rate t + sum of terms; its velocity is the exact derivative.
struct HarmonicAxis {
  double offset = 0.0;              ///< constant part [m]
  double rate = 0.0;                ///< linear drift [m/s]
  std::vector<HarmonicTerm> terms;  ///< (any) harmonic terms
};

/// q_L(t) given axis by axis as a sum of harmonics: ellipses, figure-eights, Lissajous
/// curves, helices (with a rate) without writing C++.
struct HarmonicTrajectory {
  HarmonicAxis x;  ///< x_L(t)
  HarmonicAxis y;  ///< y_L(t)
  HarmonicAxis h;  ///< h_L(t)
};

using Trajectory = std::variant<PolylineTrajectory, HarmonicTrajectory>;

/// The paper's case 1 leader: the closed rectangle (20,0) (270,0) (270,150) (20,150) at 10 m/s,
/// altitude 100 / 120 / 100 / 80 m switching at 25, 40 and 65 s (docs/model.md §5).
[[nodiscard]] PolylineTrajectory paper_case1_trajectory();

/// The paper's case 2 leader: q_L(t) = [180 - 160 cos(t/16), 80 sin(t/16), 90 + 10 cos(t/5)].
[[nodiscard]] HarmonicTrajectory paper_case2_trajectory();

[[nodiscard]] LeaderSample sample_leader(const Trajectory& trajectory, double t);

}  // namespace wingflock
