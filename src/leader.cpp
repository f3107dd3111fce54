#include "wingflock/leader.hpp"

#include <cmath>

namespace wingflock {

PolylineTrajectory paper_case1_trajectory() {
  PolylineTrajectory t;
  t.waypoints = {{20.0, 0.0}, {270.0, 0.0}, {270.0, 150.0}, {20.0, 150.0}};
  t.closed = true;
  t.speed = 10.0;
  t.altitude = 100.0;
  t.altitude_steps = {{25.0, 120.0}, {40.0, 100.0}, {65.0, 80.0}};
  return t;
}

HarmonicTrajectory paper_case2_trajectory() {
  using Fn = HarmonicTerm::Fn;
  HarmonicTrajectory t;
  t.x = {180.0, 0.0, {{Fn::cos, -160.0, 1.0 / 16.0, 0.0}}};
  t.y = {0.0, 0.0, {{Fn::sin, 80.0, 1.0 / 16.0, 0.0}}};
  t.h = {90.0, 0.0, {{Fn::cos, 10.0, 0.2, 0.0}}};
  return t;
}

namespace {

LeaderSample sample_polyline(const PolylineTrajectory& traj, double t) {
  const auto& w = traj.waypoints;
  const std::size_t legs = traj.closed ? w.size() : w.size() - 1;
  const auto end_of = [&](std::size_t leg) { return w[(leg + 1) % w.size()]; };

  double length = 0.0;
  for (std::size_t k = 0; k < legs; ++k) length += (end_of(k) - w[k]).norm();

  // Arc length flown; a closed polyline repeats lap after lap.
  double s = traj.speed * t;
  if (traj.closed) s = std::fmod(s, length);

  LeaderSample out;
  std::size_t leg = 0;
  double start = 0.0;
  for (; leg + 1 < legs; ++leg) {
    const double len = (end_of(leg) - w[leg]).norm();
    if (s < start + len) break;
    start += len;
  }
  // Past the end of an open polyline, the last leg is extended.
  const Vec2 dir = (end_of(leg) - w[leg]).normalized();
  const Vec2 pos = w[leg] + (s - start) * dir;

  double h = traj.altitude;
  for (const AltitudeStep& step : traj.altitude_steps) {
    if (t >= step.t) h = step.h;
  }
  out.q = {pos.x(), pos.y(), h};
  out.p = {traj.speed * dir.x(), traj.speed * dir.y(), 0.0};
  return out;
}

/// Value and exact time derivative of one harmonic axis at t.
std::pair<double, double> sample_axis(const HarmonicAxis& axis, double t) {
  double value = axis.offset + axis.rate * t;
  double rate = axis.rate;
  for (const HarmonicTerm& term : axis.terms) {
    const double arg = term.omega * t + term.phase;
    if (term.fn == HarmonicTerm::Fn::cos) {
      value += term.amp * std::cos(arg);
      rate -= term.amp * term.omega * std::sin(arg);
    } else {
      value += term.amp * std::sin(arg);
      rate += term.amp * term.omega * std::cos(arg);
    }
  }
  return {value, rate};
}

LeaderSample sample_harmonic(const HarmonicTrajectory& traj, double t) {
  const auto [x, xd] = sample_axis(traj.x, t);
  const auto [y, yd] = sample_axis(traj.y, t);
  const auto [h, hd] = sample_axis(traj.h, t);
  return {{x, y, h}, {xd, yd, hd}};
}

}  // namespace

LeaderSample sample_leader(const Trajectory& trajectory, double t) {
  return std::visit(
      [&](const auto& traj) {
        if constexpr (std::is_same_v<std::decay_t<decltype(traj)>, PolylineTrajectory>) {
          return sample_polyline(traj, t);
        } else {
          return sample_harmonic(traj, t);
        }
      },
      trajectory);
}

}  // namespace wingflock
