// The multirotor models of the thesis: nonlinear (2.3)–(2.6), hover linearisation (2.7) and the
// discrete LTI model (2.8).
#pragma once

#include <cmath>

#include "swarmpc/common/types.h"
#include "swarmpc/dynamics/vehicle.h"

namespace swarmpc {

/// ZXY Euler rotation body → inertial (2.1): R = Rz(ψ) Rx(φ) Ry(θ).
Mat3 RotationZXY(double roll, double pitch, double yaw);
/// Inverse of `RotationZXY`: returns (roll φ ∈ [−π/2, π/2], pitch θ ∈ (−π, π], yaw
/// ψ ∈ (−π, π]) [rad]; unique for |φ| < π/2 (at |φ| = π/2 only θ + ψ or θ − ψ is defined).
Vec3 EulerZXYFromRotation(const Mat3& rotation);

/// Right-hand side ẋ = f(x, u) of the nonlinear model (2.6) with absolute thrust u1 [N]:
///   r̈ = −g e3 + R(φ, θ, ψ) e3 u1 / m                       (2.3)
///   [φ̇ θ̇ ψ̇] from (2.5), i.e. ψ̇ = (−sθ p + cθ r)/cφ            (2.5)
///   I ω̇ = u_{2:4} − ω × I ω, I = diag(inertia)                (2.4)
/// The thesis's (2.6) writes q instead of r in the ψ̇ row; that is a typo, (2.5) is used
/// (and checked against Ṙ = R [ω]× in the tests). Singular at φ = ±π/2. Rotor dynamics,
/// drag and wind are the simulator's business, not part of this model.
/// Templated on the scalar (double, Eigen::AutoDiffScalar, …) so it can be differentiated
/// automatically; defined here so any scalar type works, explicitly instantiated for double.
template <typename T>
Eigen::Matrix<T, kNx, 1> MultirotorDerivative(const VehicleParams& params,
                                              const Eigen::Matrix<T, kNx, 1>& x,
                                              const Eigen::Matrix<T, kNu, 1>& u) {
  using std::cos;
  using std::sin;
  const T sphi = sin(x(kRoll)), cphi = cos(x(kRoll));
  const T stheta = sin(x(kPitch)), ctheta = cos(x(kPitch));
  const T spsi = sin(x(kYaw)), cpsi = cos(x(kYaw));
  const T& p = x(kP);
  const T& q = x(kQ);
  const T& r = x(kR);
  const double inv_mass = 1.0 / params.mass;
  const double ixx = params.inertia.x(), iyy = params.inertia.y(), izz = params.inertia.z();

  Eigen::Matrix<T, kNx, 1> xdot;
  xdot(kX) = x(kVx);
  xdot(kY) = x(kVy);
  xdot(kZ) = x(kVz);
  // Third column of R (2.1) times u1/m, minus gravity (2.3).
  const T thrust_acc = u(0) * inv_mass;
  xdot(kVx) = (cpsi * stheta + ctheta * sphi * spsi) * thrust_acc;
  xdot(kVy) = (spsi * stheta - ctheta * sphi * cpsi) * thrust_acc;
  xdot(kVz) = cphi * ctheta * thrust_acc - kGravity;
  // Euler-angle rates (2.5).
  const T yaw_rate = (ctheta * r - stheta * p) / cphi;
  xdot(kRoll) = ctheta * p + stheta * r;
  xdot(kPitch) = q - sphi * yaw_rate;
  xdot(kYaw) = yaw_rate;
  // Euler's equations (2.4) with diagonal inertia: ω × Iω = ((Izz−Iyy) q r, (Ixx−Izz) p r,
  // (Iyy−Ixx) p q).
  xdot(kP) = (u(1) - (izz - iyy) * q * r) / ixx;
  xdot(kQ) = (u(2) - (ixx - izz) * p * r) / iyy;
  xdot(kR) = (u(3) - (iyy - ixx) * p * q) / izz;
  return xdot;
}

extern template Eigen::Matrix<double, kNx, 1> MultirotorDerivative<double>(
    const VehicleParams&, const Eigen::Matrix<double, kNx, 1>&,
    const Eigen::Matrix<double, kNu, 1>&);

/// Continuous-time linear model ẋ = A x + B u about an equilibrium.
struct ContinuousLinearModel {
  MatA A;
  MatB B;
};

/// Discrete LTI model x⁺ = A x + B u (2.8). The input is the deviation from `u_eq`
/// (hover: u_eq = [m g, 0, 0, 0]); the state is absolute (the equilibrium state is any
/// position with zero velocity, angles and rates, so x itself is the deviation up to position).
struct DiscreteLinearModel {
  MatA A;
  MatB B;
  Input u_eq = Input::Zero();
  double dt = 0.1;
};

/// Hover equilibrium input [m g, 0, 0, 0].
Input HoverInput(const VehicleParams& params);

/// Jacobians A = ∂f/∂x, B = ∂f/∂u of (2.6) at any (x_eq, u_eq), by forward-mode automatic
/// differentiation of `MultirotorDerivative` (Eigen::AutoDiffScalar with 16 fixed-size
/// derivatives: no allocation). At hover this is (2.7). Need not be an equilibrium: the
/// affine term f(x_eq, u_eq) is not returned.
ContinuousLinearModel Linearize(const VehicleParams& params, const State& x_eq, const Input& u_eq);
ContinuousLinearModel LinearizeAtHover(const VehicleParams& params);

enum class Discretization {
  kZeroOrderHold,  ///< exact for piecewise-constant inputs (matrix exponential)
  kForwardEuler,   ///< A_d = I + A dt, B_d = B dt (the prototype's choice)
};

/// Discretises `model` with sampling time `dt` [s] > 0 (throws std::invalid_argument
/// otherwise). Zero-order hold: [[A_d, B_d], [0, I]] = exp([[A, B], [0, 0]] dt). The result's
/// `u_eq` is zero; `HoverModel` sets it.
DiscreteLinearModel Discretize(const ContinuousLinearModel& model, double dt,
                               Discretization method = Discretization::kZeroOrderHold);
/// Hover linearisation discretised: the controller's model.
DiscreteLinearModel HoverModel(const VehicleParams& params, double dt,
                               Discretization method = Discretization::kZeroOrderHold);

}  // namespace swarmpc
