#include "environment.hpp"

#include "streams.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace wingflock {

DrydenScales dryden_scales(Turbulence severity, double altitude) {
  constexpr double foot = 0.3048, knot = 1852.0 / 3600.0;
  const double w20 = [&] {
    switch (severity) {
      case Turbulence::none: return 0.0;
      case Turbulence::light: return 15.0 * knot;
      case Turbulence::moderate: return 30.0 * knot;
      case Turbulence::severe: return 45.0 * knot;
    }
    return 0.0;
  }();
  const double h_ft = altitude / foot;
  const double base = 0.177 + 0.000823 * h_ft;
  DrydenScales d;
  d.sigma_w = 0.1 * w20;
  d.sigma_u = d.sigma_v = d.sigma_w / std::pow(base, 0.4);
  d.L_w = altitude;
  d.L_u = d.L_v = h_ft / std::pow(base, 1.2) * foot;
  return d;
}

namespace detail {

namespace {

constexpr std::size_t filter_size = 5;  // u: 1 state, v: 2, w: 2

/// The first-order (Gauss-Markov) form of u: time constant T, deviation sigma.
GustFilter first_order(double sigma, double T, double dt) {
  const double a = std::exp(-dt / T);
  GustFilter f;
  f.phi = {a, 0.0, 0.0, 0.0};
  f.chol = {sigma * std::sqrt(1.0 - a * a), 0.0, 0.0, 0.0};
  f.start = {sigma, 0.0, 0.0, 0.0};
  f.c = {1.0, 0.0};
  return f;
}

/// The second-order form (1 + sqrt(3) T s) / (1 + T s)^2: x1' = x2, x2' = -x1 / T^2 - 2 x2 / T
/// + white, output (x1 / T^2 + sqrt(3) x2 / T) scaled to deviation sigma. Its stationary
/// covariance is diag(T^3 / 4, T / 4) (the Lyapunov equation by hand), the output's variance
/// before scaling 1 / T; the step's noise covariance is P - phi P phi^T.
GustFilter second_order(double sigma, double T, double dt) {
  const double e = std::exp(-dt / T), r = dt / T;
  GustFilter f;
  f.phi = {e * (1.0 + r), e * dt, -e * dt / (T * T), e * (1.0 - r)};
  const double p11 = T * T * T / 4.0, p22 = T / 4.0;
  const auto& m = f.phi;
  const double q11 = p11 - (m[0] * m[0] * p11 + m[1] * m[1] * p22);
  const double q12 = -(m[0] * m[2] * p11 + m[1] * m[3] * p22);
  const double q22 = p22 - (m[2] * m[2] * p11 + m[3] * m[3] * p22);
  const double l11 = std::sqrt(std::max(q11, 0.0));
  const double l21 = l11 > 0.0 ? q12 / l11 : 0.0;
  f.chol = {l11, 0.0, l21, std::sqrt(std::max(q22 - l21 * l21, 0.0))};
  f.start = {std::sqrt(p11), 0.0, 0.0, std::sqrt(p22)};
  const double scale = sigma * std::sqrt(T);
  f.c = {scale / (T * T), scale * std::numbers::sqrt3 / T};
  return f;
}

/// x <- phi x + chol z for a filter's two states.
void advance(const GustFilter& f, double* x, double z0, double z1) {
  const double x0 = f.phi[0] * x[0] + f.phi[1] * x[1] + f.chol[0] * z0;
  const double x1 = f.phi[2] * x[0] + f.phi[3] * x[1] + f.chol[2] * z0 + f.chol[3] * z1;
  x[0] = x0;
  x[1] = x1;
}

bool turbulent(const Scenario& scenario) {
  return scenario.environment && scenario.environment->wind.turbulence != Turbulence::none;
}

}  // namespace

bool blows(const EnvironmentParams& environment) {
  const WindParams& w = environment.wind;
  return w.turbulence != Turbulence::none || w.mean != Vec3::Zero();
}

std::array<GustFilter, 3> gust_filters(const Scenario& scenario) {
  const WindParams& w = scenario.environment->wind;
  const DrydenScales d = dryden_scales(w.turbulence, w.altitude);
  const double dt = scenario.simulation.dt;
  return {first_order(d.sigma_u, d.L_u / w.airspeed, dt), second_order(d.sigma_v, d.L_v / w.airspeed, dt),
          second_order(d.sigma_w, d.L_w / w.airspeed, dt)};
}

std::vector<double> initial_turbulence(const Scenario& scenario, std::uint64_t seed, std::size_t n) {
  if (!turbulent(scenario)) return {};
  const auto filters = gust_filters(scenario);
  std::vector<double> x(filter_size * n);
  for (std::size_t i = 0; i < n; ++i) {
    const auto a = normals(draw(seed, Stream::gust_start, i, 0));
    const auto b = normals(draw(seed, Stream::gust_start, i, 1));
    double* f = x.data() + filter_size * i;
    f[0] = filters[0].start[0] * a[0];
    f[1] = filters[1].start[0] * a[1];
    f[2] = filters[1].start[3] * a[2];
    f[3] = filters[2].start[0] * a[3];
    f[4] = filters[2].start[3] * b[0];
  }
  return x;
}

void sense_wind(const Scenario& scenario, const SwarmState& state, Workspace& ws) {
  const WindParams& w = scenario.environment->wind;
  const std::size_t n = state.uav.size();
  ws.wind.assign(n, w.mean);
  const std::vector<double>& x = state.wind.filter;
  if (!x.empty()) {
    const auto filters = gust_filters(scenario);
    for (std::size_t s = 0; s < n; ++s) {
      const double* f = x.data() + filter_size * state.uav_id(s);
      const double u = filters[0].c[0] * f[0];
      const double v = filters[1].c[0] * f[1] + filters[1].c[1] * f[2];
      const double up = filters[2].c[0] * f[3] + filters[2].c[1] * f[4];
      const Heading& hd = ws.heading[s];
      ws.wind[s] += Vec3(u * hd.cos_psi - v * hd.sin_psi, u * hd.sin_psi + v * hd.cos_psi, up);
    }
  }
  for (std::size_t s = 0; s < n; ++s) ws.p[s] += ws.wind[s];
}

void commit_wind(const Scenario& scenario, SwarmState& state, Workspace&) {
  std::vector<double>& x = state.wind.filter;
  if (x.empty()) return;
  const auto filters = gust_filters(scenario);
  const auto k = static_cast<std::uint64_t>(state.step - 1);
  const std::size_t n = x.size() / filter_size;
  for (std::size_t i = 0; i < n; ++i) {
    const auto a = normals(draw(state.seed, Stream::gust, k, i, 0));
    const auto b = normals(draw(state.seed, Stream::gust, k, i, 1));
    double* f = x.data() + filter_size * i;
    f[0] = filters[0].phi[0] * f[0] + filters[0].chol[0] * a[0];
    advance(filters[1], f + 1, a[1], a[2]);
    advance(filters[2], f + 3, a[3], b[0]);
  }
}

}  // namespace detail
}  // namespace wingflock
