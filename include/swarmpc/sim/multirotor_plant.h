// The high-fidelity plant of one drone: full nonlinear rigid body with rotor dynamics.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "swarmpc/common/types.h"
#include "swarmpc/dynamics/mixer.h"
#include "swarmpc/dynamics/vehicle.h"

namespace swarmpc {

/// Upper bound on the rotor count (keeps the plant state on the stack).
inline constexpr int kMaxRotors = 12;
using RotorVector = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, kMaxRotors, 1>;

/// Ground-truth state of one drone. Attitude is a unit quaternion (body → inertial), so the
/// plant has no Euler singularity and differs from the controller's model.
struct PlantState {
  Vec3 position = Vec3::Zero();  ///< [m], inertial (z up)
  Vec3 velocity = Vec3::Zero();  ///< [m/s], inertial
  Eigen::Quaterniond attitude = Eigen::Quaterniond::Identity();
  Vec3 body_rates = Vec3::Zero();  ///< ω [rad/s], body frame
  RotorVector rotor_speeds;        ///< Ω_i [rad/s]

  /// Every component finite (rotor speeds too). O(rotors), no conversion.
  bool AllFinite() const {
    return position.allFinite() && velocity.allFinite() && attitude.coeffs().allFinite() &&
           body_rates.allFinite() && rotor_speeds.allFinite();
  }
};

/// Plant options (a subset of the scenario's simulation settings).
struct PlantOptions {
  bool rotor_dynamics = true;  ///< Ω̇ = (Ω_cmd − Ω)/τ_m, else Ω = Ω_cmd instantly
  bool drag = false;           ///< F = −R diag(c) Rᵀ (v − v_wind)
};

/// Multirotor rigid-body dynamics, integrated with classical RK4:
///   ṗ = v,  m v̇ = R Σ_i k_F Ω_i² e_z − m g e_z + F_drag,
///   q̇ = ½ q ⊗ (0, ω),  I ω̇ = Σ_i (r_i × k_F Ω_i² e_z − d_i k_M Ω_i² e_z) − ω × I ω,
///   Ω̇_i = (Ω_cmd,i − Ω_i)/τ_m.
/// A flat ground at z = 0 stops the drone (it cannot sink below it).
/// Each `Step` costs O(n_rotors); nothing allocates.
class MultirotorPlant {
 public:
  MultirotorPlant(const VehicleParams& vehicle, const PlantOptions& options);

  /// At rest at `position` with yaw `yaw`, rotors at hover speed.
  void Reset(const Vec3& position, double yaw);
  /// Rotor-speed setpoints [rad/s], held until the next call (already saturated by the mixer).
  void SetRotorSetpoints(const RotorVector& omega_cmd) { omega_cmd_ = omega_cmd; }
  /// Advances by `dt` [s] with the given wind velocity [m/s] (used only when drag is on).
  void Step(double dt, const Vec3& wind);

  const PlantState& state() const { return state_; }
  const RotorVector& rotor_setpoints() const { return omega_cmd_; }
  /// The state in the thesis's 12-vector layout (ZXY Euler angles).
  State AsModelState() const;
  const VehicleParams& vehicle() const { return vehicle_; }

 private:
  struct Derivative {
    Vec3 dp, dv;
    Eigen::Vector4d dq;  // w x y z
    Vec3 dw;
    RotorVector domega;
  };
  Derivative Evaluate(const PlantState& s, const Vec3& wind) const;
  static PlantState Add(const PlantState& s, const Derivative& d, double h);

  VehicleParams vehicle_;
  PlantOptions options_;
  PlantState state_;
  RotorVector omega_cmd_;
  Eigen::Matrix<double, 3, Eigen::Dynamic, 0, 3, kMaxRotors> rotor_positions_;
  RotorVector rotor_yaw_coeff_;  // −d_i k_M per rotor
};

}  // namespace swarmpc
