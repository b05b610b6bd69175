// The world a mission flies in, as the drones are told it: the flight volume, the static
// obstacles (convex polytopes) and the non-cooperative moving obstacles (shape and nominal path).
#pragma once

#include <string>
#include <vector>

#include "swarmpc/common/types.h"
#include "swarmpc/geometry/polytope.h"

namespace swarmpc {

/// A static obstacle: a convex polytope plus the kind it was written as (for reports).
struct ObstacleSpec {
  enum class Kind { kBox, kPolytope, kHull };
  Kind kind = Kind::kPolytope;
  Polytope shape = Polytope::Box(Vec3::Zero(), Vec3::Ones());
};

/// A non-cooperative moving obstacle (docs/risk.md): a sphere or a convex polytope that heads
/// for the waypoints of its path in turn at a nominal speed, plus a random velocity deviation,
/// and ignores the drones. Drones know its shape; they see its position and velocity only
/// through their sensors (`SimulationSpec::observation_noise`).
struct MovingObstacleSpec {
  enum class Shape { kSphere, kPolytope };
  enum class Deviation { kNone, kRandomWalk, kOrnsteinUhlenbeck };
  std::string name;
  Shape shape = Shape::kSphere;
  double radius = 0.5;  ///< sphere radius [m] > 0
  /// Polytope body about the obstacle's reference point (the origin of its frame); for
  /// `kSphere` its bounding box (reports).
  Polytope body = Polytope::Box(Vec3::Zero(), Vec3::Constant(0.5));
  /// Waypoints [m], ≥ 1; visited in order, then back (ping-pong). The first is the start.
  std::vector<Vec3> path;
  double speed = 0.5;  ///< nominal speed toward the next waypoint [m/s] ≥ 0
  /// Velocity deviation: a random walk (Brownian, σ [m/s per √s], capped at 3σ√τ) or an
  /// Ornstein–Uhlenbeck process (stationary σ [m/s], correlation time τ [s]) per axis.
  Deviation deviation = Deviation::kOrnsteinUhlenbeck;
  double sigma = 0.3;
  double time_constant = 2.0;  ///< τ [s] > 0
  /// Motion stays in the horizontal plane (z deviation off).
  bool planar = true;
};

/// Signed distance [m] from `p` to moving obstacle `spec` whose reference point is at `center`
/// (negative inside): exact for a sphere and for a polytope body.
double SignedDistance(const MovingObstacleSpec& spec, const Vec3& center, const Vec3& p);

struct WorldSpec {
  Vec3 bounds_min = Vec3(-10, -10, 0);  ///< axis-aligned flight volume [m]
  Vec3 bounds_max = Vec3(10, 10, 10);
  std::vector<ObstacleSpec> obstacles;
  std::vector<MovingObstacleSpec> moving_obstacles;

  /// The obstacles' polytopes, in order.
  std::vector<Polytope> ObstacleShapes() const {
    std::vector<Polytope> shapes;
    shapes.reserve(obstacles.size());
    for (const ObstacleSpec& o : obstacles) shapes.push_back(o.shape);
    return shapes;
  }
};

}  // namespace swarmpc
