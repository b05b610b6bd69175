#include "swarmpc/geometry/downwash_prism.h"

namespace swarmpc {

Polytope DownwashPrism::At(const Vec3& center) const {
  return Polytope::Prism(sides, radius, half_height, center, 0.0);
}

}  // namespace swarmpc
