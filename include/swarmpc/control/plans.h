// The plans drones broadcast to each other (`orca.share_plans`), as a controller reads them: in
// one process from the plans of the last ticks, in the distributed mode from the messages that
// came in over DDS.
#pragma once

#include <span>

#include "swarmpc/common/types.h"

namespace swarmpc {

/// A broadcast plan x_0..x_N: positions [m] and velocities [m/s], world frame.
struct PlanView {
  std::span<const Vec3> pos, vel;
};

/// Where a drone's controller finds the plans the others broadcast.
class PlanSource {
 public:
  virtual ~PlanSource() = default;
  /// The plan drone `sender` broadcast at control tick `tick`, if it broadcast one and it is
  /// held here. Whether it reaches a given receiver is the `Perception`'s business.
  virtual bool Sent(int sender, long tick, PlanView* plan) const = 0;
};

}  // namespace swarmpc
