// The keep-out set of a neighbouring drone for the polyhedral (OBCA) controllers.
#pragma once

#include "swarmpc/common/types.h"
#include "swarmpc/geometry/polytope.h"

namespace swarmpc {

/// The keep-out set of a neighbour: a right prism around its position modelling the downwash
/// column below it (and the body and wake above). Default: an octagon of circumradius 0.5 m
/// (inradius 0.46 m), ±1 m tall. With the default `agent_margin` 0.25 m a drone's centre keeps
/// ≥ 0.71 m horizontally from a neighbour's (> 0.64 m = two Firefly body radii) and may fly
/// side by side at 0.8 m centre distance (0.8 ≥ 0.5 + 0.25 in every direction), but must stay
/// 1.25 m above or below it: flying under a neighbour is excluded.
struct DownwashPrism {
  int sides = 8;             ///< n-gon, n ≥ 3
  double radius = 0.5;       ///< circumradius [m] > 0
  double half_height = 1.0;  ///< [m] > 0
  /// The prism centred at `center` (first vertex at yaw 0, `Polytope::Prism`).
  Polytope At(const Vec3& center) const;
};

}  // namespace swarmpc
