#include "swarmpc/sim/multirotor_plant.h"

#include <algorithm>
#include <cmath>

#include "swarmpc/dynamics/multirotor_model.h"

namespace swarmpc {

MultirotorPlant::MultirotorPlant(const VehicleParams& vehicle, const PlantOptions& options)
    : vehicle_(vehicle), options_(options) {
  const int n = static_cast<int>(vehicle.rotors.size());
  rotor_positions_.resize(3, n);
  rotor_yaw_coeff_.resize(n);
  const double k_m = vehicle.moment_constant * vehicle.force_constant;
  for (int i = 0; i < n; ++i) {
    rotor_positions_.col(i) = vehicle.rotors[i].position;
    rotor_yaw_coeff_[i] = -vehicle.rotors[i].direction * k_m;
  }
  Reset(Vec3::Zero(), 0.0);
}

void MultirotorPlant::Reset(const Vec3& position, double yaw) {
  const int n = static_cast<int>(rotor_positions_.cols());
  state_ = PlantState{};
  state_.position = position;
  state_.attitude = Eigen::Quaterniond(Eigen::AngleAxisd(yaw, Vec3::UnitZ()));
  const double hover = std::sqrt(vehicle_.hover_thrust() / (n * vehicle_.force_constant));
  state_.rotor_speeds = RotorVector::Constant(n, hover);
  omega_cmd_ = state_.rotor_speeds;
}

MultirotorPlant::Derivative MultirotorPlant::Evaluate(const PlantState& s, const Vec3& wind) const {
  Derivative d;
  const RotorVector thrusts = vehicle_.force_constant * s.rotor_speeds.array().square().matrix();
  const double total_thrust = thrusts.sum();
  const Mat3 rot = s.attitude.toRotationMatrix();
  Vec3 force = rot.col(2) * total_thrust - Vec3(0, 0, vehicle_.mass * kGravity);
  if (options_.drag) {
    const Vec3 air_body = rot.transpose() * (s.velocity - wind);
    force -= rot * vehicle_.drag.cwiseProduct(air_body);
  }
  d.dp = s.velocity;
  d.dv = force / vehicle_.mass;

  // Σ r_i × (0, 0, F_i) = (Σ y_i F_i, −Σ x_i F_i, 0); yaw from rotor drag torques.
  Vec3 torque(rotor_positions_.row(1).dot(thrusts), -rotor_positions_.row(0).dot(thrusts),
              rotor_yaw_coeff_.dot(s.rotor_speeds.array().square().matrix()));
  const Vec3& w = s.body_rates;
  const Vec3 inertia_w = vehicle_.inertia.cwiseProduct(w);
  d.dw = (torque - w.cross(inertia_w)).cwiseQuotient(vehicle_.inertia);

  // q̇ = ½ q ⊗ (0, ω)
  const Eigen::Quaterniond& q = s.attitude;
  d.dq << 0.5 * (-q.x() * w.x() - q.y() * w.y() - q.z() * w.z()),
      0.5 * (q.w() * w.x() + q.y() * w.z() - q.z() * w.y()),
      0.5 * (q.w() * w.y() - q.x() * w.z() + q.z() * w.x()),
      0.5 * (q.w() * w.z() + q.x() * w.y() - q.y() * w.x());

  if (options_.rotor_dynamics && vehicle_.motor_time_constant > 0) {
    d.domega = (omega_cmd_ - s.rotor_speeds) / vehicle_.motor_time_constant;
  } else {
    d.domega = RotorVector::Zero(s.rotor_speeds.size());
  }
  return d;
}

PlantState MultirotorPlant::Add(const PlantState& s, const Derivative& d, double h) {
  PlantState out;
  out.position = s.position + h * d.dp;
  out.velocity = s.velocity + h * d.dv;
  out.attitude.coeffs() = s.attitude.coeffs() + h * Eigen::Vector4d(d.dq[1], d.dq[2], d.dq[3],
                                                                    d.dq[0]);  // x y z w
  out.body_rates = s.body_rates + h * d.dw;
  out.rotor_speeds = s.rotor_speeds + h * d.domega;
  return out;
}

void MultirotorPlant::Step(double dt, const Vec3& wind) {
  if (!options_.rotor_dynamics || vehicle_.motor_time_constant <= 0) {
    state_.rotor_speeds = omega_cmd_;
  }
  const Derivative k1 = Evaluate(state_, wind);
  const Derivative k2 = Evaluate(Add(state_, k1, 0.5 * dt), wind);
  const Derivative k3 = Evaluate(Add(state_, k2, 0.5 * dt), wind);
  const Derivative k4 = Evaluate(Add(state_, k3, dt), wind);
  Derivative sum;
  sum.dp = k1.dp + 2 * k2.dp + 2 * k3.dp + k4.dp;
  sum.dv = k1.dv + 2 * k2.dv + 2 * k3.dv + k4.dv;
  sum.dq = k1.dq + 2 * k2.dq + 2 * k3.dq + k4.dq;
  sum.dw = k1.dw + 2 * k2.dw + 2 * k3.dw + k4.dw;
  sum.domega = k1.domega + 2 * k2.domega + 2 * k3.domega + k4.domega;
  state_ = Add(state_, sum, dt / 6.0);
  state_.attitude.normalize();

  // Flat ground at z = 0: the drone rests on it instead of sinking.
  if (state_.position.z() < 0.0) {
    state_.position.z() = 0.0;
    if (state_.velocity.z() < 0.0) state_.velocity.z() = 0.0;
  }
}

State MultirotorPlant::AsModelState() const {
  State x;
  x.segment<3>(kX) = state_.position;
  x.segment<3>(kVx) = state_.velocity;
  x.segment<3>(kRoll) = EulerZXYFromRotation(state_.attitude.toRotationMatrix());
  x.segment<3>(kP) = state_.body_rates;
  return x;
}

}  // namespace swarmpc
