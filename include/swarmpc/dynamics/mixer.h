// Control allocation between (thrust, body moments) and rotor speeds, for any rotor layout.
#pragma once

#include <Eigen/Core>

#include "swarmpc/common/types.h"
#include "swarmpc/dynamics/vehicle.h"

namespace swarmpc {

/// Maps wrench w = [thrust N, Mx, My, Mz N m] to rotor speeds Ω and back, via the allocation
/// matrix M (4 × n): w = M (Ω²), with
///   thrust = Σ k_F Ω_i², Mx = Σ y_i k_F Ω_i², My = Σ −x_i k_F Ω_i²,
///   Mz = Σ −d_i k_M Ω_i² (a counter-clockwise rotor, d_i = +1, pushes the body clockwise).
class Mixer {
 public:
  /// Precomputes M and its pseudo-inverse. Throws std::invalid_argument when
  /// `params.IsValid()` fails (bad user input at setup; the per-step calls never throw).
  explicit Mixer(const VehicleParams& params);

  int rotor_count() const { return static_cast<int>(allocation_.cols()); }
  const Eigen::MatrixXd& allocation() const { return allocation_; }

  /// Wrench produced by rotor speeds `omega` [rad/s] (size `rotor_count()`; another size is a
  /// bug: `InternalError`).
  Input WrenchFromRotorSpeeds(const Eigen::VectorXd& omega) const;
  /// Rotor speeds that produce `wrench` (minimum-norm Ω² for n > 4), each clamped to
  /// [Ω_min, Ω_max]. `saturated` (optional) is set when any rotor hit a limit.
  /// Clamping is per rotor, so a saturated result generally produces neither the requested
  /// thrust nor the requested moments exactly (no attempt is made to prioritise thrust).
  Eigen::VectorXd RotorSpeedsFromWrench(const Input& wrench, bool* saturated = nullptr) const;
  /// `RotorSpeedsFromWrench` writing into `omega` (resized to `rotor_count()` only if needed,
  /// so a caller that keeps the vector allocates nothing per call: use this one in 1 kHz loops).
  void ComputeRotorSpeeds(const Input& wrench, Eigen::VectorXd* omega,
                          bool* saturated = nullptr) const;

 private:
  Eigen::MatrixXd allocation_;      // 4 × n
  Eigen::MatrixXd pseudo_inverse_;  // n × 4
  double min_speed_sq_, max_speed_sq_;
};

/// The allocation matrix M (4 × n) of the class comment, w = M (Ω²), for `params.rotors`
/// (no validation: used by `VehicleParams::IsValid` itself).
Eigen::MatrixXd AllocationMatrix(const VehicleParams& params);

}  // namespace swarmpc
