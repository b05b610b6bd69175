// Settings shared by the linear MPCs: state and input limits (2.10) and the terminal cost.
#pragma once

#include <algorithm>
#include <cmath>

#include "swarmpc/common/types.h"
#include "swarmpc/dynamics/vehicle.h"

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

/// The limits and input weights above are the firefly's, tuned for it in the thesis. Another
/// vehicle gets limits from its own thrust: half of what its rotors can add to (or take from)
/// the hover thrust, u1 ≤ ½ min(T_max − m g, m g); half of the body moments its rotors can make
/// with that per-rotor margin ΔF = min(F_max − F_hover, F_hover): roll Σ|y_i| ΔF, pitch
/// Σ|x_i| ΔF, yaw n k_M/k_F ΔF (all halved). The input weights scale by the inverse squares of
/// the limits' ratios to the firefly's, so that a full input costs what it costs the firefly.
/// The firefly keeps its tuned values exactly.
inline MpcLimits LimitsForVehicle(const VehicleParams& vehicle) {
  MpcLimits limits;
  if (vehicle.name == "firefly") return limits;
  const double n = static_cast<double>(vehicle.rotors.size());
  if (n < 1) return limits;
  const double f_max = vehicle.force_constant * vehicle.max_rotor_speed * vehicle.max_rotor_speed;
  const double f_hover = vehicle.hover_thrust() / n;
  const double margin = std::max(std::min(f_max - f_hover, f_hover), 0.0);
  double sum_x = 0.0, sum_y = 0.0;
  for (const Rotor& r : vehicle.rotors) {
    sum_x += std::abs(r.position.x());
    sum_y += std::abs(r.position.y());
  }
  const Input authority(n * margin, sum_y * margin, sum_x * margin,
                        n * vehicle.moment_constant * margin);
  for (int i = 0; i < 4; ++i) {
    if (authority[i] > 0) limits.input[i] = 0.5 * authority[i];
  }
  return limits;
}
/// The input weights diag(R) for `vehicle`, scaled as `LimitsForVehicle` says.
inline Input InputWeightsForVehicle(const VehicleParams& vehicle) {
  const Input ratio = LimitsForVehicle(vehicle).input.cwiseQuotient(MpcLimits{}.input);
  return DefaultInputWeights().cwiseQuotient(ratio.cwiseProduct(ratio));
}

/// Weight on the last predicted state of an MPC.
enum class TerminalCost { kLqr, kStage };

}  // namespace swarmpc
