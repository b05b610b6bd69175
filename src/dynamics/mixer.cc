#include "swarmpc/dynamics/mixer.h"

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include "swarmpc/common/check.h"

namespace swarmpc {

Eigen::MatrixXd AllocationMatrix(const VehicleParams& params) {
  const Eigen::Index n = static_cast<Eigen::Index>(params.rotors.size());
  const double k_f = params.force_constant;
  const double k_m = params.moment_constant * params.force_constant;
  Eigen::MatrixXd allocation(4, n);
  for (Eigen::Index i = 0; i < n; ++i) {
    const Rotor& rotor = params.rotors[static_cast<std::size_t>(i)];
    allocation(0, i) = k_f;
    allocation(1, i) = rotor.position.y() * k_f;
    allocation(2, i) = -rotor.position.x() * k_f;
    allocation(3, i) = -rotor.direction * k_m;
  }
  return allocation;
}

Mixer::Mixer(const VehicleParams& params) {
  std::string error;
  if (!params.IsValid(&error)) throw std::invalid_argument("Mixer: " + error);
  allocation_ = AllocationMatrix(params);
  // Full row rank (checked by IsValid), so pinv(M) = Mᵀ (M Mᵀ)⁻¹ gives the minimum-norm Ω².
  // M Mᵀ is 4 × 4 symmetric positive definite; its condition number is the square of M's,
  // at most ~1e4 for real layouts (moment rows are k_F times the arm length).
  const Eigen::Matrix4d gram = allocation_ * allocation_.transpose();
  pseudo_inverse_ = gram.llt().solve(allocation_).transpose();
  min_speed_sq_ = params.min_rotor_speed * params.min_rotor_speed;
  max_speed_sq_ = params.max_rotor_speed * params.max_rotor_speed;
}

Input Mixer::WrenchFromRotorSpeeds(const Eigen::VectorXd& omega) const {
  SWARMPC_CHECK(omega.size() == allocation_.cols(),
                "Mixer::WrenchFromRotorSpeeds: " + std::to_string(omega.size()) +
                    " rotor speeds for " + std::to_string(allocation_.cols()) + " rotors");
  Input wrench = Input::Zero();
  for (Eigen::Index i = 0; i < allocation_.cols(); ++i) {
    wrench += allocation_.col(i) * (omega(i) * omega(i));
  }
  return wrench;
}

Eigen::VectorXd Mixer::RotorSpeedsFromWrench(const Input& wrench, bool* saturated) const {
  Eigen::VectorXd omega(allocation_.cols());
  ComputeRotorSpeeds(wrench, &omega, saturated);
  return omega;
}

void Mixer::ComputeRotorSpeeds(const Input& wrench, Eigen::VectorXd* omega, bool* saturated) const {
  const Eigen::Index n = allocation_.cols();
  if (omega->size() != n) omega->resize(n);
  bool any_saturated = false;
  for (Eigen::Index i = 0; i < n; ++i) {
    const double speed_sq = pseudo_inverse_.row(i).dot(wrench);
    if (speed_sq < min_speed_sq_ || speed_sq > max_speed_sq_) any_saturated = true;
    (*omega)(i) = std::sqrt(std::clamp(speed_sq, min_speed_sq_, max_speed_sq_));
  }
  if (saturated != nullptr) *saturated = any_saturated;
}

}  // namespace swarmpc
