#include "swarmpc/dynamics/multirotor_model.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>
#include <unsupported/Eigen/AutoDiff>
#include <unsupported/Eigen/MatrixFunctions>

namespace swarmpc {
namespace {

// Forward-mode AD over the 16 inputs of f(x, u); fixed size, so no heap allocation.
using AutoDiff16 = Eigen::AutoDiffScalar<Eigen::Matrix<double, kNx + kNu, 1>>;

}  // namespace

template Eigen::Matrix<double, kNx, 1> MultirotorDerivative<double>(
    const VehicleParams&, const Eigen::Matrix<double, kNx, 1>&,
    const Eigen::Matrix<double, kNu, 1>&);

Mat3 RotationZXY(double roll, double pitch, double yaw) {
  const double sphi = std::sin(roll), cphi = std::cos(roll);
  const double stheta = std::sin(pitch), ctheta = std::cos(pitch);
  const double spsi = std::sin(yaw), cpsi = std::cos(yaw);
  Mat3 rotation;
  rotation << cpsi * ctheta - sphi * spsi * stheta, -cphi * spsi,
      cpsi * stheta + ctheta * sphi * spsi,  //
      ctheta * spsi + cpsi * sphi * stheta, cphi * cpsi,
      spsi * stheta - ctheta * sphi * cpsi,  //
      -cphi * stheta, sphi, cphi * ctheta;
  return rotation;
}

Vec3 EulerZXYFromRotation(const Mat3& rotation) {
  // (2.1): R(2,1) = sφ, R(2,0) = −cφ sθ, R(2,2) = cφ cθ, R(0,1) = −cφ sψ, R(1,1) = cφ cψ.
  const double roll = std::asin(std::clamp(rotation(2, 1), -1.0, 1.0));
  const double pitch = std::atan2(-rotation(2, 0), rotation(2, 2));
  const double yaw = std::atan2(-rotation(0, 1), rotation(1, 1));
  return Vec3(roll, pitch, yaw);
}

Input HoverInput(const VehicleParams& params) {
  return Input(params.hover_thrust(), 0.0, 0.0, 0.0);
}

ContinuousLinearModel Linearize(const VehicleParams& params, const State& x_eq, const Input& u_eq) {
  constexpr int kNz = kNx + kNu;
  Eigen::Matrix<AutoDiff16, kNx, 1> x;
  Eigen::Matrix<AutoDiff16, kNu, 1> u;
  for (int i = 0; i < kNx; ++i) x(i) = AutoDiff16(x_eq(i), kNz, i);
  for (int i = 0; i < kNu; ++i) u(i) = AutoDiff16(u_eq(i), kNz, kNx + i);
  const Eigen::Matrix<AutoDiff16, kNx, 1> xdot = MultirotorDerivative(params, x, u);
  ContinuousLinearModel model;
  for (int i = 0; i < kNx; ++i) {
    model.A.row(i) = xdot(i).derivatives().head<kNx>().transpose();
    model.B.row(i) = xdot(i).derivatives().tail<kNu>().transpose();
  }
  return model;
}

ContinuousLinearModel LinearizeAtHover(const VehicleParams& params) {
  return Linearize(params, State::Zero(), HoverInput(params));
}

DiscreteLinearModel Discretize(const ContinuousLinearModel& model, double dt,
                               Discretization method) {
  if (!(std::isfinite(dt) && dt > 0.0)) {
    throw std::invalid_argument("Discretize: dt must be > 0 s, got " + std::to_string(dt));
  }
  DiscreteLinearModel discrete;
  discrete.dt = dt;
  switch (method) {
    case Discretization::kZeroOrderHold: {
      constexpr int kN = kNx + kNu;
      Eigen::Matrix<double, kN, kN> augmented = Eigen::Matrix<double, kN, kN>::Zero();
      augmented.topLeftCorner<kNx, kNx>() = model.A * dt;
      augmented.topRightCorner<kNx, kNu>() = model.B * dt;
      const Eigen::Matrix<double, kN, kN> exponential = augmented.exp();
      discrete.A = exponential.topLeftCorner<kNx, kNx>();
      discrete.B = exponential.topRightCorner<kNx, kNu>();
      break;
    }
    case Discretization::kForwardEuler:
      discrete.A = MatA::Identity() + model.A * dt;
      discrete.B = model.B * dt;
      break;
  }
  return discrete;
}

DiscreteLinearModel HoverModel(const VehicleParams& params, double dt, Discretization method) {
  DiscreteLinearModel model = Discretize(LinearizeAtHover(params), dt, method);
  model.u_eq = HoverInput(params);
  return model;
}

}  // namespace swarmpc
