// Physical parameters of a multirotor and the built-in presets (mission §1).
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "swarmpc/common/types.h"

namespace swarmpc {

/// One rotor: where it sits in the body frame and which way it spins.
struct Rotor {
  Vec3 position = Vec3::Zero();  ///< hub position in the body frame [m] (z ignored for torques)
  int direction = 1;             ///< +1 counter-clockwise seen from above, −1 clockwise
};

/// Physical parameters of a multirotor. Body frame: x forward, y left, z up (thrust along +z).
struct VehicleParams {
  std::string name = "custom";
  double mass = 1.5;                                  ///< [kg], > 0
  Vec3 inertia = Vec3(0.0347563, 0.0458929, 0.0977);  ///< principal moments [kg m²], > 0
  double force_constant = 8.54858e-6;                 ///< k_F: F_i = k_F Ω_i² [N/(rad/s)²], > 0
  /// k_M/k_F: M_i = k_M Ω_i² = moment_constant F_i [m], > 0 (zero leaves yaw uncontrollable).
  double moment_constant = 0.016;
  double motor_time_constant = 0.025;  ///< first-order rotor-speed lag [s], ≥ 0
  double max_rotor_speed = 838.0;      ///< Ω_max [rad/s], > 0
  double min_rotor_speed = 0.0;        ///< Ω_min [rad/s], 0 ≤ Ω_min < Ω_max
  double body_radius = 0.32;           ///< radius of the collision sphere [m], > 0
  /// Linear aerodynamic drag coefficients [N/(m/s)] on the air-relative velocity, body axes,
  /// each ≥ 0; used by the simulator only when drag is enabled.
  Vec3 drag = Vec3(0.1, 0.1, 0.05);
  std::vector<Rotor> rotors;

  /// Arm length: mean distance of the rotor hubs from the centre of mass [m].
  double arm_length() const;
  /// Total thrust at full rotor speed divided by weight.
  double thrust_to_weight() const;
  /// Hover thrust m g [N].
  double hover_thrust() const { return mass * kGravity; }
  /// The largest angular acceleration [rad/s²] about each body axis the rotors can give from
  /// rest, one side (or one spin direction, for yaw) at Ω_max and the other at Ω_min, in the
  /// better of the two senses: max torque / inertia. O(rotors).
  Vec3 max_angular_acceleration() const;
  /// True when every range documented above holds (all values finite), there are ≥ 4 rotors
  /// with direction ±1, the allocation matrix (see `Mixer`) has full row rank 4 so any wrench
  /// direction can be produced, and the vehicle can hover (1 < thrust-to-weight, and the
  /// minimum rotor speed does not already exceed hover thrust). Otherwise false, with the
  /// first violated condition in `error` (may be nullptr).
  bool IsValid(std::string* error) const;
};

/// Rotors evenly spaced on a circle: rotor k at angle `first_angle_rad` + 2πk/n, spins
/// alternating starting with `first_direction`.
std::vector<Rotor> RotorRing(int count, double arm_length, double first_angle_rad,
                             int first_direction = 1);

/// AscTec Firefly hexacopter as modelled in RotorS (the thesis's vehicle): mission §1 values;
/// rotors `RotorRing(6, 0.215, 30°, +1)` (rotor 0 front-left at 30°, counter-clockwise, then
/// alternating); thrust-to-weight 2.45; drag left at the `VehicleParams` defaults (RotorS has
/// no linear body drag; the values are an assumption for the optional drag model).
VehicleParams FireflyParams();
/// Crazyflie 2.x nano-quadrotor as modelled in gym-pybullet-drones (cf2x, X layout). Rotors in
/// gym-pybullet-drones order: 0 (+x, −y), 1 (−x, −y), 2 (−x, +y), 3 (+x, +y), each 0.028 m
/// per axis (arm 0.0396 m); the diagonal pair 0, 2 spins counter-clockwise and 1, 3 clockwise,
/// which reproduces its yaw torque −M0 + M1 − M2 + M3. Ω_max = sqrt(2.25 m g / (4 k_F))
/// ≈ 2274 rad/s gives thrust-to-weight 2.25. Assumptions (not in the source model): motor time
/// constant 0.02 s; drag = its rotor-drag coefficients (9.1785e-7, 9.1785e-7, 10.311e-7)
/// N/(m/s)/(rad/s) times the summed hover rotor speed, ≈ (0.0056, 0.0056, 0.0062) N/(m/s).
VehicleParams CrazyflieParams();
/// A preset by name ("firefly", "crazyflie"); nullopt for an unknown name.
std::optional<VehicleParams> VehiclePreset(const std::string& name);
/// Names of all presets.
std::vector<std::string> VehiclePresetNames();

}  // namespace swarmpc
