#include "swarmpc/geometry/world.h"

namespace swarmpc {

double SignedDistance(const MovingObstacleSpec& spec, const Vec3& center, const Vec3& p) {
  if (spec.shape == MovingObstacleSpec::Shape::kSphere) return (p - center).norm() - spec.radius;
  return spec.body.SignedDistance(p - center);
}

}  // namespace swarmpc
