#include "swarmpc/dynamics/multirotor_model.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <numbers>
#include <stdexcept>

#include "swarmpc/common/finite_difference.h"

namespace swarmpc {
namespace {

// f(z) with z = [x; u], the function whose Jacobian is [A B].
Eigen::VectorXd StackedDerivative(const VehicleParams& params, const Eigen::VectorXd& z) {
  const State x = z.head<kNx>();
  const Input u = z.tail<kNu>();
  return MultirotorDerivative<double>(params, x, u);
}

Eigen::MatrixXd StackedJacobian(const ContinuousLinearModel& model) {
  Eigen::MatrixXd jacobian(kNx, kNx + kNu);
  jacobian << model.A, model.B;
  return jacobian;
}

Eigen::VectorXd Stack(const State& x, const Input& u) {
  Eigen::VectorXd z(kNx + kNu);
  z << x, u;
  return z;
}

State GenericState() {
  State x;
  x << 1.0, -2.0, 3.5,   // position [m]
      0.4, -0.3, 0.2,    // velocity [m/s]
      0.25, -0.15, 0.7,  // roll, pitch, yaw [rad]
      0.3, -0.2, 0.45;   // body rates [rad/s]
  return x;
}

TEST(MultirotorModelTest, HoverIsAnEquilibriumAtAnyPositionAndYaw) {
  for (const VehicleParams& params : {FireflyParams(), CrazyflieParams()}) {
    State x = State::Zero();
    x(kX) = 3.0;
    x(kY) = -2.0;
    x(kZ) = 5.0;
    for (const double yaw : {0.0, 1.2, -2.9}) {
      x(kYaw) = yaw;
      const State xdot = MultirotorDerivative<double>(params, x, HoverInput(params));
      EXPECT_LT(xdot.cwiseAbs().maxCoeff(), 1e-12) << params.name << " yaw " << yaw;
    }
  }
}

TEST(MultirotorModelTest, LinearizationAtHoverMatchesFiniteDifferences) {
  const VehicleParams params = FireflyParams();
  const Input u_hover = HoverInput(params);
  const ContinuousLinearModel model = LinearizeAtHover(params);
  const Eigen::MatrixXd numerical =
      NumericalJacobian([&](const Eigen::VectorXd& z) { return StackedDerivative(params, z); },
                        Stack(State::Zero(), u_hover));
  EXPECT_LT(MaxAbsDiff(StackedJacobian(model), numerical), 1e-6);
}

TEST(MultirotorModelTest, LinearizationAwayFromHoverMatchesFiniteDifferences) {
  for (const VehicleParams& params : {FireflyParams(), CrazyflieParams()}) {
    const State x = GenericState();
    const Input u(1.3 * params.hover_thrust(), 0.02 * params.mass, -0.01 * params.mass,
                  0.005 * params.mass);
    const ContinuousLinearModel model = Linearize(params, x, u);
    const Eigen::MatrixXd numerical = NumericalJacobian(
        [&](const Eigen::VectorXd& z) { return StackedDerivative(params, z); }, Stack(x, u));
    // Relative to the largest entry (the Crazyflie's 1/I is ~7e4).
    const double scale = std::max(1.0, numerical.cwiseAbs().maxCoeff());
    EXPECT_LT(MaxAbsDiff(StackedJacobian(model), numerical) / scale, 1e-6) << params.name;
    // Away from hover the angle and rate couplings are non-zero, so the test is not trivial.
    EXPECT_GT(std::abs(model.A(kVz, kRoll)), 1.0);
    EXPECT_GT(std::abs(model.A(kYaw, kRoll)), 0.1);
    EXPECT_GT(std::abs(model.A(kP, kQ)), 0.01);
  }
}

TEST(MultirotorModelTest, HoverLinearizationHasTheStructureOfEquation27) {
  const VehicleParams params = FireflyParams();
  const ContinuousLinearModel model = LinearizeAtHover(params);
  MatA expected_a = MatA::Zero();
  expected_a(kX, kVx) = expected_a(kY, kVy) = expected_a(kZ, kVz) = 1.0;
  expected_a(kVx, kPitch) = kGravity;  // ẍ = g θ
  expected_a(kVy, kRoll) = -kGravity;  // ÿ = −g φ
  expected_a(kRoll, kP) = expected_a(kPitch, kQ) = expected_a(kYaw, kR) = 1.0;
  MatB expected_b = MatB::Zero();
  expected_b(kVz, 0) = 1.0 / params.mass;  // z̈ = u1/m (deviation from m g)
  expected_b(kP, 1) = 1.0 / params.inertia.x();
  expected_b(kQ, 2) = 1.0 / params.inertia.y();
  expected_b(kR, 3) = 1.0 / params.inertia.z();
  EXPECT_LT(MaxAbsDiff(model.A, expected_a), 1e-12);
  EXPECT_LT(MaxAbsDiff(model.B, expected_b), 1e-12);
}

TEST(MultirotorModelTest, EulerRatesReproduceTheRotationDerivative) {
  // Ṙ = R [ω]×: checks (2.5), including the ψ̇ row that (2.6) misprints.
  const State x = GenericState();
  const State xdot = MultirotorDerivative<double>(FireflyParams(), x, Input::Zero());
  const Vec3 euler = x.segment<3>(kRoll);
  const Vec3 euler_rates = xdot.segment<3>(kRoll);
  const Vec3 omega = x.segment<3>(kP);
  const Eigen::MatrixXd d_rotation = NumericalJacobian(
      [](const Eigen::VectorXd& angles) {
        const Mat3 r = RotationZXY(angles(0), angles(1), angles(2));
        return Eigen::VectorXd(Eigen::Map<const Eigen::VectorXd>(r.data(), 9));
      },
      Eigen::VectorXd(euler));
  const Eigen::VectorXd r_dot_numeric = d_rotation * euler_rates;
  Mat3 omega_hat;
  omega_hat << 0, -omega.z(), omega.y(), omega.z(), 0, -omega.x(), -omega.y(), omega.x(), 0;
  const Mat3 r_dot = RotationZXY(euler(0), euler(1), euler(2)) * omega_hat;
  EXPECT_LT(MaxAbsDiff(Eigen::Map<const Eigen::VectorXd>(r_dot.data(), 9), r_dot_numeric), 1e-8);
}

TEST(MultirotorModelTest, TranslationalDynamicsFollowEquation23) {
  const VehicleParams params = CrazyflieParams();
  const State x = GenericState();
  const Input u(0.4, 0.0, 0.0, 0.0);
  const State xdot = MultirotorDerivative<double>(params, x, u);
  const Mat3 r = RotationZXY(x(kRoll), x(kPitch), x(kYaw));
  const Vec3 expected = r.col(2) * u(0) / params.mass - Vec3(0, 0, kGravity);
  EXPECT_LT(MaxAbsDiff(xdot.segment<3>(kVx), expected), 1e-12);
  EXPECT_EQ(MaxAbsDiff(xdot.segment<3>(kX), x.segment<3>(kVx)), 0.0);
}

TEST(MultirotorModelTest, RotationalDynamicsFollowEulersEquation24) {
  const VehicleParams params = FireflyParams();
  const State x = GenericState();
  const Input u(10.0, 0.05, -0.02, 0.01);
  const State xdot = MultirotorDerivative<double>(params, x, u);
  const Mat3 inertia = params.inertia.asDiagonal();
  const Vec3 omega = x.segment<3>(kP);
  const Vec3 expected = inertia.inverse() * (u.tail<3>() - omega.cross(inertia * omega));
  EXPECT_LT(MaxAbsDiff(xdot.segment<3>(kP), expected), 1e-12);
}

TEST(MultirotorModelTest, RotationMatrixIsOrthonormalAndMatchesEquation21) {
  for (const Vec3& angles : {Vec3(0.3, -0.2, 1.1), Vec3(-1.2, 2.5, -3.0), Vec3(0, 0, 0)}) {
    const double phi = angles(0), theta = angles(1), psi = angles(2);
    const Mat3 r = RotationZXY(phi, theta, psi);
    EXPECT_LT(MaxAbsDiff(r.transpose() * r, Mat3::Identity()), 1e-14);
    EXPECT_NEAR(r.determinant(), 1.0, 1e-14);
    const double cf = std::cos(phi), sf = std::sin(phi), ct = std::cos(theta), st = std::sin(theta),
                 cp = std::cos(psi), sp = std::sin(psi);
    // (2.1) entry by entry.
    EXPECT_NEAR(r(0, 0), cp * ct - sf * sp * st, 1e-15);
    EXPECT_NEAR(r(0, 1), -cf * sp, 1e-15);
    EXPECT_NEAR(r(0, 2), cp * st + ct * sf * sp, 1e-15);
    EXPECT_NEAR(r(1, 0), ct * sp + cp * sf * st, 1e-15);
    EXPECT_NEAR(r(1, 1), cf * cp, 1e-15);
    EXPECT_NEAR(r(1, 2), sp * st - ct * sf * cp, 1e-15);
    EXPECT_NEAR(r(2, 0), -cf * st, 1e-15);
    EXPECT_NEAR(r(2, 1), sf, 1e-15);
    EXPECT_NEAR(r(2, 2), cf * ct, 1e-15);
    // R = Rz(ψ) Rx(φ) Ry(θ).
    const Mat3 composed =
        (Eigen::AngleAxisd(psi, Vec3::UnitZ()) * Eigen::AngleAxisd(phi, Vec3::UnitX()) *
         Eigen::AngleAxisd(theta, Vec3::UnitY()))
            .toRotationMatrix();
    EXPECT_LT(MaxAbsDiff(r, composed), 1e-14);
  }
}

TEST(MultirotorModelTest, EulerAnglesRoundTrip) {
  for (const Vec3& angles : {Vec3(0.3, -0.2, 1.1), Vec3(-1.4, 2.9, -3.1), Vec3(1.5, -3.0, 3.0),
                             Vec3(0.0, 0.0, 0.0), Vec3(-0.01, 0.02, -0.03)}) {
    const Vec3 recovered = EulerZXYFromRotation(RotationZXY(angles(0), angles(1), angles(2)));
    EXPECT_LT(MaxAbsDiff(recovered, angles), 1e-12) << angles.transpose();
  }
}

// Fine RK4 of ẋ = A x + B u with constant u over [0, dt].
State IntegrateLinear(const ContinuousLinearModel& model, const State& x0, const Input& u,
                      double dt, int steps) {
  const double h = dt / steps;
  State x = x0;
  const auto f = [&](const State& s) -> State { return model.A * s + model.B * u; };
  for (int i = 0; i < steps; ++i) {
    const State k1 = f(x);
    const State k2 = f(x + 0.5 * h * k1);
    const State k3 = f(x + 0.5 * h * k2);
    const State k4 = f(x + h * k3);
    x += h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
  }
  return x;
}

TEST(MultirotorModelTest, ZeroOrderHoldMatchesFineIntegration) {
  const VehicleParams params = FireflyParams();
  for (const ContinuousLinearModel& continuous :
       {LinearizeAtHover(params), Linearize(params, GenericState(), HoverInput(params))}) {
    const double dt = 0.1;
    const DiscreteLinearModel discrete = Discretize(continuous, dt);
    EXPECT_EQ(discrete.dt, dt);
    State x0 = GenericState();
    const Input u(0.8, 0.03, -0.02, 0.01);
    const State expected = IntegrateLinear(continuous, x0, u, dt, 2000);
    const State actual = discrete.A * x0 + discrete.B * u;
    EXPECT_LT(MaxAbsDiff(actual, expected), 1e-9);
  }
}

TEST(MultirotorModelTest, ForwardEulerDiffersFromZeroOrderHoldByDtSquared) {
  const ContinuousLinearModel continuous = LinearizeAtHover(FireflyParams());
  double previous_gap = 0.0;
  for (const double dt : {0.1, 0.05, 0.025}) {
    const DiscreteLinearModel zoh = Discretize(continuous, dt);
    const DiscreteLinearModel euler = Discretize(continuous, dt, Discretization::kForwardEuler);
    EXPECT_LT(MaxAbsDiff(euler.A, MatA::Identity() + continuous.A * dt), 1e-15);
    EXPECT_LT(MaxAbsDiff(euler.B, continuous.B * dt), 1e-15);
    // Leading terms of the difference: A² dt²/2 and A B dt²/2.
    const double gap = MaxAbsDiff(zoh.A, euler.A);
    const double leading = (continuous.A * continuous.A).cwiseAbs().maxCoeff() * dt * dt / 2;
    EXPECT_NEAR(gap / leading, 1.0, 0.05) << "dt " << dt;
    EXPECT_GT(MaxAbsDiff(zoh.B, euler.B), 0.0);
    if (previous_gap > 0.0) {
      EXPECT_NEAR(previous_gap / gap, 4.0, 0.2);
    }
    previous_gap = gap;
  }
}

TEST(MultirotorModelTest, HoverModelCarriesTheHoverInput) {
  const VehicleParams params = CrazyflieParams();
  const DiscreteLinearModel model = HoverModel(params, 0.05);
  EXPECT_EQ(model.dt, 0.05);
  EXPECT_NEAR(model.u_eq(0), 0.027 * kGravity, 1e-15);
  EXPECT_EQ(model.u_eq.tail<3>(), Eigen::Vector3d::Zero());
  // Exact discretisation of a double integrator chain: z after dt under a thrust step δu.
  const double du = 0.01;
  const State x1 = model.A * State::Zero() + model.B * Input(du, 0, 0, 0);
  EXPECT_NEAR(x1(kZ), 0.5 * du / params.mass * 0.05 * 0.05, 1e-16);
  EXPECT_NEAR(x1(kVz), du / params.mass * 0.05, 1e-14);
}

TEST(MultirotorModelTest, DiscretizeRejectsNonPositiveDt) {
  const ContinuousLinearModel model = LinearizeAtHover(FireflyParams());
  EXPECT_THROW(Discretize(model, 0.0), std::invalid_argument);
  EXPECT_THROW(Discretize(model, -0.1), std::invalid_argument);
  EXPECT_THROW(Discretize(model, std::nan("")), std::invalid_argument);
}

}  // namespace
}  // namespace swarmpc
