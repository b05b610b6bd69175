#include "swarmpc/sim/multirotor_plant.h"

#include <gtest/gtest.h>

#include <cmath>

#include "swarmpc/dynamics/mixer.h"
#include "swarmpc/dynamics/multirotor_model.h"

namespace swarmpc {
namespace {

TEST(MultirotorPlantTest, HoverIsAnEquilibrium) {
  for (const VehicleParams& v : {FireflyParams(), CrazyflieParams()}) {
    MultirotorPlant plant(v, PlantOptions{});
    plant.Reset(Vec3(1, 2, 3), 0.7);
    for (int i = 0; i < 2000; ++i) plant.Step(1e-3, Vec3::Zero());
    EXPECT_LT((plant.state().position - Vec3(1, 2, 3)).norm(), 1e-9) << v.name;
    EXPECT_LT(plant.state().velocity.norm(), 1e-9) << v.name;
    EXPECT_NEAR(plant.AsModelState()[kYaw], 0.7, 1e-12);
  }
}

TEST(MultirotorPlantTest, FreeFallStopsAtGround) {
  MultirotorPlant plant(FireflyParams(), PlantOptions{.rotor_dynamics = false});
  plant.Reset(Vec3(0, 0, 2), 0.0);
  plant.SetRotorSetpoints(RotorVector::Zero(6));
  for (int i = 0; i < 500; ++i) plant.Step(1e-3, Vec3::Zero());
  // z = 2 − g t²/2 after 0.5 s (RK4 is exact for constant acceleration).
  EXPECT_NEAR(plant.state().position.z(), 2.0 - 0.5 * kGravity * 0.25, 1e-9);
  for (int i = 0; i < 1500; ++i) plant.Step(1e-3, Vec3::Zero());
  EXPECT_DOUBLE_EQ(plant.state().position.z(), 0.0);
  EXPECT_GE(plant.state().velocity.z(), 0.0);
}

// The plant, the mixer and the controller's model (2.6) must agree on every sign convention:
// for a wrench realised exactly by the rotors, the plant's accelerations equal f(x, u).
TEST(MultirotorPlantTest, AgreesWithNonlinearModelForAnyWrench) {
  for (const VehicleParams& v : {FireflyParams(), CrazyflieParams()}) {
    const Mixer mixer(v);
    MultirotorPlant plant(v, PlantOptions{.rotor_dynamics = false});
    const double m = v.mass;
    const Input wrench(1.1 * m * kGravity, 0.02 * m, -0.015 * m, 0.004 * m);
    bool saturated = true;
    const Eigen::VectorXd omega = mixer.RotorSpeedsFromWrench(wrench, &saturated);
    ASSERT_FALSE(saturated);
    plant.Reset(Vec3::Zero(), 0.3);
    plant.SetRotorSetpoints(omega);
    const double h = 1e-6;
    plant.Step(h, Vec3::Zero());
    State x0 = State::Zero();
    x0[kYaw] = 0.3;
    const State f = MultirotorDerivative<double>(v, x0, wrench);
    const State x1 = plant.AsModelState();
    const State numeric = (x1 - x0) / h;
    for (int i : {kVx, kVy, kVz}) EXPECT_NEAR(numeric[i], f[i], 1e-4) << v.name << " " << i;
    // Body rates grow at ω̇ = I⁻¹ M from rest.
    for (int i : {kP, kQ, kR}) {
      EXPECT_NEAR(numeric[i], f[i], 1e-4 * std::abs(f[i]) + 1e-6) << v.name << " " << i;
    }
  }
}

TEST(MultirotorPlantTest, RotorLagIsFirstOrder) {
  const VehicleParams v = FireflyParams();
  MultirotorPlant plant(v, PlantOptions{});
  plant.Reset(Vec3(0, 0, 5), 0.0);
  const double hover = plant.state().rotor_speeds[0];
  plant.SetRotorSetpoints(RotorVector::Constant(6, hover + 100.0));
  const double tau = v.motor_time_constant;
  for (int i = 0; i < 25; ++i) plant.Step(1e-3, Vec3::Zero());  // one time constant
  EXPECT_NEAR(plant.state().rotor_speeds[0] - hover, 100.0 * (1 - std::exp(-1.0)), 1e-6);
  (void)tau;
}

TEST(MultirotorPlantTest, DragPullsTowardWindVelocity) {
  MultirotorPlant plant(FireflyParams(), PlantOptions{.drag = true});
  plant.Reset(Vec3(0, 0, 5), 0.0);
  for (int i = 0; i < 200; ++i) plant.Step(1e-3, Vec3(2.0, 0, 0));
  EXPECT_GT(plant.state().velocity.x(), 0.0);
  // Initial acceleration ≈ c_x v_wind / m.
  MultirotorPlant fresh(FireflyParams(), PlantOptions{.drag = true});
  fresh.Reset(Vec3(0, 0, 5), 0.0);
  fresh.Step(1e-4, Vec3(2.0, 0, 0));
  EXPECT_NEAR(fresh.state().velocity.x() / 1e-4, 0.1 * 2.0 / 1.5, 1e-3);
}

}  // namespace
}  // namespace swarmpc
