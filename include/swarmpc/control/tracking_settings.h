// Settings shared by the linear MPCs: state and input limits (2.10) and the terminal cost.
#pragma once

#include "swarmpc/common/types.h"

namespace swarmpc {

/// Default stage weights diag(Q) of (2.9) over the 12 states: the prototype's centralised values
/// (mission §2).
inline Eigen::Matrix<double, kNx, 1> DefaultStateWeights() {
  return (Eigen::Matrix<double, kNx, 1>() << 3, 3, 3, 1.4, 1.4, 1, 0.1, 0.1, 0.1, 1, 1, 0.1)
      .finished();
}
/// Default input weights diag(R) of (2.9) over the 4 inputs (mission §2).
inline Input DefaultInputWeights() { return Input(5, 6.5, 6.5, 6.5); }

/// Limits of the linear MPC (mission §2): symmetric boxes |·| ≤ limit.
struct MpcLimits {
  Vec3 velocity = Vec3(1.5, 1.5, 0.5);      ///< [m/s]
  double angle = 0.3;                       ///< roll, pitch and yaw [rad]
  double rate = 0.5;                        ///< body rates [rad/s]
  Input input = Input(2.0, 1.0, 1.0, 1.0);  ///< thrust deviation from hover [N], moments [N m]
};

/// Weight on the last predicted state of an MPC.
enum class TerminalCost { kLqr, kStage };

}  // namespace swarmpc
