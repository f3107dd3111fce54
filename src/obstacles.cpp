#include "wingflock/obstacles.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace wingflock {

namespace {

// Each distance comes in two forms: with its derivatives, or (Derivatives = false) the signed
// distance alone, computed by the same operations, hence the same bits, and cheaper.

template <bool Derivatives>
SurfaceDistance sphere_distance(const Sphere& sphere, const Vec3& q) {
  SurfaceDistance out;
  const Vec3 delta = q - sphere.center;
  const double dist = delta.norm();
  out.rho = dist - sphere.radius;
  if constexpr (!Derivatives) return out;
  if (dist == 0.0) {
    // At the centre every direction is outward; pick +x (the Hessian has no meaning there).
    out.grad = Vec3::UnitX();
    return out;
  }
  out.grad = delta / dist;
  out.hess = (Mat3::Identity() - out.grad * out.grad.transpose()) / dist;
  return out;
}

/// Horizontal distance s to the axis with its gradient and Hessian (zero third row/column).
struct AxisDistance {
  double s;
  Vec3 grad;
  Mat3 hess;
};

template <bool Derivatives>
AxisDistance axis_distance(const Cylinder& c, const Vec3& q) {
  AxisDistance a{0.0, Vec3::UnitX(), Mat3::Zero()};
  const Vec3 delta{q.x() - c.axis.x(), q.y() - c.axis.y(), 0.0};
  a.s = delta.norm();
  if (!Derivatives || a.s == 0.0) return a;  // on the axis: deep inside, direction arbitrary
  a.grad = delta / a.s;
  Mat3 horizontal = Mat3::Zero();
  horizontal(0, 0) = 1.0;
  horizontal(1, 1) = 1.0;
  a.hess = (horizontal - a.grad * a.grad.transpose()) / a.s;
  return a;
}

template <bool Derivatives>
SurfaceDistance cylinder_distance(const Cylinder& c, const Vec3& q) {
  constexpr double none = -std::numeric_limits<double>::infinity();
  const AxisDistance a = axis_distance<Derivatives>(c, q);
  const double dr = a.s - c.radius;  // > 0 outside the mantle
  const double below = c.bottom ? *c.bottom - q.z() : none;
  const double above = c.top ? q.z() - *c.top : none;
  const double dz = std::max(below, above);  // > 0 beyond a face
  const Vec3 dz_grad = above >= below ? Vec3::UnitZ() : Vec3(-Vec3::UnitZ());

  SurfaceDistance out;
  if constexpr (!Derivatives) {
    // The same cases as below, rho only.
    out.rho = dr > 0.0 && dz > 0.0 ? std::hypot(dr, dz) : std::max(dr, dz);
    return out;
  }
  if (dr > 0.0 && dz > 0.0) {
    // Beyond the rim: distance to the edge circle, rho = ||(dr, dz)||. From
    // rho grad rho = dr grad dr + dz grad dz, differentiate once more.
    out.rho = std::hypot(dr, dz);
    out.grad = (dr * a.grad + dz * dz_grad) / out.rho;
    out.hess = (a.grad * a.grad.transpose() + dz_grad * dz_grad.transpose() -
                out.grad * out.grad.transpose()) / out.rho +
               (dr / out.rho) * a.hess;
  } else if (dr > 0.0) {
    out.rho = dr;  // beside the mantle
    out.grad = a.grad;
    out.hess = a.hess;
  } else if (dz > 0.0) {
    out.rho = dz;  // above the top or below the bottom face
    out.grad = dz_grad;
  } else if (dr >= dz) {
    out.rho = dr;  // inside, nearest the mantle: the signed distance of a convex solid is
    out.grad = a.grad;  // the largest of its faces' signed distances
    out.hess = a.hess;
  } else {
    out.rho = dz;  // inside, nearest a face
    out.grad = dz_grad;
  }
  return out;
}

template <bool Derivatives>
SurfaceDistance distance(const Obstacle& obstacle, const Vec3& q) {
  return std::visit(
      [&](const auto& o) {
        if constexpr (std::is_same_v<std::decay_t<decltype(o)>, Sphere>) {
          return sphere_distance<Derivatives>(o, q);
        } else {
          return cylinder_distance<Derivatives>(o, q);
        }
      },
      obstacle);
}

/// Whether q lies so far beyond `range` of the obstacle's surface that signed_distance(obstacle,
/// q) > range for certain, decided from squared distances, without a square root. The test
/// needs a margin of a millionth of the distance to the centre or axis, against a few ulps of
/// rounding in signed_distance; a cylinder's faces only add to its distance (rho >= the
/// distance to the mantle wherever that is positive), so its axis alone decides.
bool surely_beyond(const Obstacle& obstacle, const Vec3& q, double range) {
  constexpr double margin = 1.0 + 1e-6;
  return std::visit(
      [&](const auto& o) {
        double d2 = 0.0;  // to the centre, or to the axis
        if constexpr (std::is_same_v<std::decay_t<decltype(o)>, Sphere>) {
          d2 = (q - o.center).squaredNorm();
        } else {
          const double dx = q.x() - o.axis.x(), dy = q.y() - o.axis.y();
          d2 = dx * dx + dy * dy;
        }
        const double reach = (o.radius + range) * margin;
        return reach > 0.0 && d2 > reach * reach;
      },
      obstacle);
}

}  // namespace

SurfaceDistance surface_distance(const Obstacle& obstacle, const Vec3& q) {
  return distance<true>(obstacle, q);
}

double signed_distance(const Obstacle& obstacle, const Vec3& q) {
  return distance<false>(obstacle, q).rho;
}

PotentialValue obstacle_potential(const ObstaclePotentialParams& params, const Obstacle& obstacle,
                                  const Vec3& q) {
  PotentialValue out;
  // The common case, far away: most often told without a square root.
  if (surely_beyond(obstacle, q, params.rho0) || signed_distance(obstacle, q) > params.rho0) return out;
  const SurfaceDistance sd = surface_distance(obstacle, q);

  // U(rho) = eta/2 (1/rho - 1/rho0)^2 (eq. 11), U' = -eta (1/rho - 1/rho0) / rho^2,
  // U'' = eta (3/rho^4 - 2/(rho0 rho^3)). Below rho_min U continues along its tangent:
  // finite inside the obstacle, still pushing outward, C^1 at rho_min.
  const double rho = std::max(sd.rho, params.rho_min);
  const double inv = 1.0 / rho - 1.0 / params.rho0;
  const double slope = -params.eta * inv / (rho * rho);
  const double curvature =
      sd.rho < params.rho_min
          ? 0.0
          : params.eta * (3.0 / (rho * rho * rho * rho) - 2.0 / (params.rho0 * rho * rho * rho));
  out.value = 0.5 * params.eta * inv * inv + slope * (sd.rho - rho);
  out.grad = slope * sd.grad;
  out.hess = curvature * (sd.grad * sd.grad.transpose()) + slope * sd.hess;
  out.active = true;
  return out;
}

PotentialValue obstacle_field(const ObstaclePotentialParams& params,
                              std::span<const Obstacle> obstacles, const Vec3& q) {
  PotentialValue sum;
  for (const Obstacle& o : obstacles) {
    if (surely_beyond(o, q, params.rho0)) continue;  // most obstacles, most of the time
    const PotentialValue v = obstacle_potential(params, o, q);
    if (!v.active) continue;
    sum.value += v.value;
    sum.grad += v.grad;
    sum.hess += v.hess;
    sum.active = true;
  }
  return sum;
}

double obstacle_clearance(std::span<const Obstacle> obstacles, const Vec3& q) {
  double best = std::numeric_limits<double>::infinity();
  for (const Obstacle& o : obstacles) best = std::min(best, signed_distance(o, q));
  return best;
}

ClearanceFold::ClearanceFold(std::span<const Obstacle> obstacles) {
  constexpr double inf = std::numeric_limits<double>::infinity();
  for (const Obstacle& o : obstacles) {
    Part part{&o, false, false, 0.0, Vec3::Zero(), inf};
    if (const auto* s = std::get_if<Sphere>(&o)) {
      part = {&o, true, false, s->radius, s->center, inf};
    } else if (const auto& c = std::get<Cylinder>(o); !c.bottom && !c.top) {
      part = {&o, true, true, c.radius, {c.axis.x(), c.axis.y(), 0.0}, inf};
    }
    part.near2 = part.radius * part.radius * (1.0 + 1e-6);
    radial_ = radial_ && part.radial;
    parts_.push_back(part);
  }
}

void ClearanceFold::add(const Vec3& q) {
  bool inside = false;
  for (Part& part : parts_) {
    if (!part.radial) {
      const double rho = signed_distance(*part.obstacle, q);
      part.least = std::min(part.least, rho);
      inside = inside || rho <= 0.0;
      continue;
    }
    // Square root and subtraction do not decrease with their argument: the smallest s2 gives
    // the smallest clearance.
    const double s2 = part.squared_distance(q);
    part.least = std::min(part.least, s2);
    // Inside when sqrt(s2) <= radius; only near enough for it is the square root taken.
    if (!inside && !(s2 > part.near2)) inside = std::sqrt(s2) - part.radius <= 0.0;
  }
  if (inside) ++inside_;
}

void ClearanceFold::add(std::span<const VehicleState> uav) {
  if (!radial_) {
    for (const VehicleState& v : uav) add(v.position());
    return;
  }
  // Each part's smallest s2, as add(q) takes it, and whether some point lies near enough to
  // be inside (the test of add(q), without its square root).
  bool near = false;
  for (Part& part : parts_) {
    const Part at = part;  // a copy: its fields in registers through the loop
    double least = part.least;
    bool close = false;
    for (const VehicleState& v : uav) {
      const double s2 = at.squared_distance(v.position());
      least = std::min(least, s2);
      close |= !(s2 > at.near2);
    }
    part.least = least;
    near |= close;
  }
  // Point by point, for the count: folding a point's s2 again changes no minimum.
  if (near) {
    for (const VehicleState& v : uav) add(v.position());
  }
}

double ClearanceFold::min() const {
  double best = std::numeric_limits<double>::infinity();
  for (const Part& part : parts_) {
    best = std::min(best, part.radial ? std::sqrt(part.least) - part.radius : part.least);
  }
  return best;
}

}  // namespace wingflock
