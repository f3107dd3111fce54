#pragma once
/// Obstacles and the repulsive potential around them (eq. 11-12, docs/model.md §4).

#include "wingflock/math.hpp"
#include "wingflock/vehicle.hpp"

#include <cstdint>
#include <optional>
#include <span>
#include <variant>
#include <vector>

namespace wingflock {

/// A solid ball.
struct Sphere {
  Vec3 center = Vec3::Zero();  ///< centre [x, y, h] [m]
  double radius = 1.0;         ///< radius [m], > 0
};

/// A solid vertical cylinder, unbounded in height unless bottom or top is given.
struct Cylinder {
  Vec2 axis = Vec2::Zero();       ///< axis position [x, y] [m]
  double radius = 1.0;            ///< radius [m], > 0
  std::optional<double> bottom;   ///< altitude of the bottom face [m]; none: unbounded below
  std::optional<double> top;      ///< altitude of the top face [m]; none: unbounded above
};

using Obstacle = std::variant<Sphere, Cylinder>;

/// Signed distance rho from a point to an obstacle's surface [m] (negative inside), with its
/// gradient and Hessian with respect to the point.
struct SurfaceDistance {
  double rho = 0.0;           ///< signed distance to the surface [m]
  Vec3 grad = Vec3::Zero();   ///< d rho / d q (unit outward direction outside) [-]
  Mat3 hess = Mat3::Zero();   ///< d^2 rho / d q^2 [1/m]
};

[[nodiscard]] SurfaceDistance surface_distance(const Obstacle& obstacle, const Vec3& q);

/// The rho of surface_distance alone, bit for bit, without the derivatives.
[[nodiscard]] double signed_distance(const Obstacle& obstacle, const Vec3& q);

/// Parameters of the repulsive potential U_o (eq. 11). Defaults are Table 2.
struct ObstaclePotentialParams {
  double eta = 100.0;    ///< scaling factor eta [m^4/s^2] (eq. 11)
  double rho0 = 20.0;    ///< detection range rho_0 [m]: U_o = 0 beyond it (eq. 11)
  double rho_min = 0.1;  ///< guard [m]: below it U_o continues linearly (never infinite)
};

/// Value, gradient and Hessian of a potential at a point.
struct PotentialValue {
  double value = 0.0;        ///< U [m^2/s^2]
  Vec3 grad = Vec3::Zero();  ///< dU/dq [m/s^2]
  Mat3 hess = Mat3::Zero();  ///< d^2U/dq^2 [1/s^2]
  bool active = false;       ///< some obstacle is within rho_0, so the field is nonzero here
};

/// U_o of one obstacle at q (eq. 11). Below rho_min (and inside the obstacle) U_o continues
/// along its tangent at rho_min, so the push outward stays finite and the derivatives stay
/// consistent; the UAV still counts as inside when rho <= 0.
[[nodiscard]] PotentialValue obstacle_potential(const ObstaclePotentialParams& params,
                                                const Obstacle& obstacle, const Vec3& q);

/// U_o = sum over obstacles of U_o_k at q, with its analytic gradient and Hessian G (docs/model.md §4).
[[nodiscard]] PotentialValue obstacle_field(const ObstaclePotentialParams& params,
                                            std::span<const Obstacle> obstacles, const Vec3& q);

/// Smallest signed surface distance from q to any obstacle [m]; +inf without obstacles.
[[nodiscard]] double obstacle_clearance(std::span<const Obstacle> obstacles, const Vec3& q);

/// Folds points into the smallest obstacle_clearance among them and the number of them inside
/// an obstacle (clearance <= 0), the same bits as taking obstacle_clearance of each. Where the
/// signed distance grows with a squared distance (a sphere, a cylinder unbounded in height), the
/// fold keeps the smallest squared distance and takes one square root at the end, instead of
/// one per point; a point's square root is needed only when it may be inside.
class ClearanceFold {
 public:
  explicit ClearanceFold(std::span<const Obstacle> obstacles);
  void add(const Vec3& q);
  /// The same for the positions of `uav`, in any order. Where every obstacle is radial, each
  /// folds the squared distances of all of them in one loop with no branch; the points go one
  /// at a time only where one of them may be inside (a millionth beyond the surface or less).
  void add(std::span<const VehicleState> uav);
  /// The smallest clearance of the points added [m]; +inf without points or obstacles.
  [[nodiscard]] double min() const;
  /// The points added that lie inside an obstacle.
  [[nodiscard]] std::int64_t inside() const { return inside_; }

 private:
  /// An obstacle as the fold sees it. A radial one's signed distance is sqrt(s2) - radius,
  /// s2 the squared distance to `centre` (or, `horizontal`, to the vertical axis through it).
  struct Part {
    const Obstacle* obstacle = nullptr;
    bool radial = false;
    bool horizontal = false;
    double radius = 0.0;
    Vec3 centre = Vec3::Zero();
    double least = 0.0;  ///< the smallest s2 (radial) or clearance of the points added
    /// (radial) above this s2 a point is surely outside: a millionth beyond radius^2, against
    /// an ulp of the square root
    double near2 = 0.0;

    /// (radial) q's s2, by the expression of signed_distance, so the same bits.
    [[nodiscard]] double squared_distance(const Vec3& q) const {
      return horizontal ? Vec3{q.x() - centre.x(), q.y() - centre.y(), 0.0}.squaredNorm()
                        : (q - centre).squaredNorm();
    }
  };
  std::vector<Part> parts_;
  bool radial_ = true;  ///< every part is radial
  std::int64_t inside_ = 0;
};

}  // namespace wingflock
