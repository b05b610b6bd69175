// The keep-out settings the centralised and the obca-risk MPC options share (the margins, the
// neighbours' downwash prism, the penalties on a violation) and their check.
#pragma once

#include <string>

#include "swarmpc/common/check.h"
#include "swarmpc/geometry/downwash_prism.h"

namespace swarmpc {

/// `IsValid` of the keep-out settings of `options`: margins ≥ 0, a prism of ≥ 3 sides and
/// positive sizes, penalties ≥ 0.
template <class Options>
bool KeepOutSettingsValid(const Options& options, std::string* error) {
  if (!(options.obstacle_margin >= 0) || !(options.agent_margin >= 0)) {
    return Invalid(error, "margins must be >= 0");
  }
  const DownwashPrism& prism = options.prism;
  if (prism.sides < 3 || !(prism.radius > 0) || !(prism.half_height > 0)) {
    return Invalid(error, "downwash prism needs >= 3 sides and positive sizes");
  }
  if (!(options.collision_l2 >= 0) || !(options.collision_l1 >= 0)) {
    return Invalid(error, "collision penalties must be >= 0");
  }
  return true;
}

}  // namespace swarmpc
