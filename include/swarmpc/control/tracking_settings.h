// Settings shared by the linear MPCs: state and input limits (2.10) and the terminal cost.
#pragma once

#include <algorithm>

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

/// The limits and input weights above are the firefly's (mass 1.5 kg, inertia diag(0.0347563,
/// 0.0458929, 0.0977) kg m²). For another vehicle they ask for the same accelerations: the
/// thrust limit scales with the mass, each moment limit with its inertia, capped at 90 % of the
/// thrust the rotors can add or take away from hover; the input weights scale by the inverse
/// squares, so that the cost of an acceleration is the same. The firefly's values come out
/// unchanged (every scale is exactly 1).
inline MpcLimits LimitsForVehicle(const VehicleParams& vehicle) {
  MpcLimits limits;
  const Vec3 inertia_scale = vehicle.inertia.cwiseQuotient(Vec3(0.0347563, 0.0458929, 0.0977));
  const double mass_scale = vehicle.mass / 1.5;
  if (mass_scale == 1.0 && inertia_scale == Vec3::Ones()) return limits;
  const double max_thrust = static_cast<double>(vehicle.rotors.size()) * vehicle.force_constant *
                            vehicle.max_rotor_speed * vehicle.max_rotor_speed;
  const double authority = std::min(max_thrust - vehicle.hover_thrust(), vehicle.hover_thrust());
  limits.input[0] = std::min(limits.input[0] * mass_scale, 0.9 * std::max(authority, 0.0));
  for (int i = 0; i < 3; ++i) limits.input[1 + i] *= inertia_scale[i];
  return limits;
}
/// The input weights diag(R) for `vehicle`, scaled as `LimitsForVehicle` says.
inline Input InputWeightsForVehicle(const VehicleParams& vehicle) {
  const Vec3 inertia_scale = vehicle.inertia.cwiseQuotient(Vec3(0.0347563, 0.0458929, 0.0977));
  const double mass_scale = vehicle.mass / 1.5;
  Input r = DefaultInputWeights();
  if (mass_scale == 1.0 && inertia_scale == Vec3::Ones()) return r;
  r[0] /= mass_scale * mass_scale;
  for (int i = 0; i < 3; ++i) r[1 + i] /= inertia_scale[i] * inertia_scale[i];
  return r;
}

/// Weight on the last predicted state of an MPC.
enum class TerminalCost { kLqr, kStage };

}  // namespace swarmpc
