#include "swarmpc/dynamics/mixer.h"

#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <cmath>
#include <stdexcept>

#include "swarmpc/common/check.h"
#include "swarmpc/common/finite_difference.h"
#include "swarmpc/dynamics/multirotor_model.h"

namespace swarmpc {
namespace {

TEST(MixerTest, CrazyflieAllocationMatrixEntries) {
  const VehicleParams cf = CrazyflieParams();
  const Mixer mixer(cf);
  ASSERT_EQ(mixer.rotor_count(), 4);
  const double kf = 2.88e-8, km = 0.0251 * 2.88e-8, h = 0.028;
  Eigen::Matrix4d expected;
  // Rotors: 0 (+x, −y) ccw, 1 (−x, −y) cw, 2 (−x, +y) ccw, 3 (+x, +y) cw.
  expected << kf, kf, kf, kf,            //
      -h * kf, -h * kf, h * kf, h * kf,  // Mx = Σ y_i F_i
      -h * kf, h * kf, h * kf, -h * kf,  // My = −Σ x_i F_i
      -km, km, -km, km;                  // Mz = −Σ d_i k_M Ω_i²
  EXPECT_LT(MaxAbsDiff(mixer.allocation(), expected), 1e-20);
}

TEST(MixerTest, FireflyHoverRotorSpeeds) {
  const VehicleParams firefly = FireflyParams();
  const Mixer mixer(firefly);
  bool saturated = true;
  const Eigen::VectorXd omega = mixer.RotorSpeedsFromWrench(HoverInput(firefly), &saturated);
  EXPECT_FALSE(saturated);
  // sqrt(m g / (6 k_F)) = sqrt(14.715 / (6 · 8.54858e-6)) = 535.62 rad/s.
  const double expected = std::sqrt(1.5 * kGravity / (6 * 8.54858e-6));
  EXPECT_NEAR(expected, 535.62, 0.01);
  for (int i = 0; i < 6; ++i) EXPECT_NEAR(omega(i), expected, 1e-9);
}

TEST(MixerTest, WrenchRoundTripsThroughRotorSpeeds) {
  struct Case {
    VehicleParams params;
    Input wrench;
  };
  const Case cases[] = {
      {FireflyParams(), Input(16.0, 0.3, -0.2, 0.05)},
      {FireflyParams(), Input(9.0, -0.2, 0.15, -0.05)},
      {CrazyflieParams(), Input(0.30, 1.0e-3, -8.0e-4, 2.0e-4)},
      {CrazyflieParams(), Input(0.20, -5.0e-4, 1.0e-3, -3.0e-4)},
  };
  for (const Case& c : cases) {
    const Mixer mixer(c.params);
    bool saturated = true;
    const Eigen::VectorXd omega = mixer.RotorSpeedsFromWrench(c.wrench, &saturated);
    EXPECT_FALSE(saturated) << c.params.name;
    EXPECT_GT(omega.minCoeff(), 0.0);
    EXPECT_LT(omega.maxCoeff(), c.params.max_rotor_speed);
    const Input back = mixer.WrenchFromRotorSpeeds(omega);
    EXPECT_LT(MaxAbsDiff(back, c.wrench), 1e-12 * c.wrench.cwiseAbs().maxCoeff()) << c.params.name;
  }
}

TEST(MixerTest, HexacopterUsesTheMinimumNormSolution) {
  // For n = 6 any Ω² + null-space vector gives the same wrench; the mixer returns the one of
  // least norm, i.e. Ω² orthogonal to the null space of M.
  const Mixer mixer(FireflyParams());
  const Eigen::VectorXd omega = mixer.RotorSpeedsFromWrench(Input(16.0, 0.3, -0.2, 0.05));
  const Eigen::VectorXd omega_sq = omega.cwiseAbs2();
  const Eigen::MatrixXd& m = mixer.allocation();
  // Ω² in the row space of M: Ω² = Mᵀ y for y = (M Mᵀ)⁻¹ M Ω².
  const Eigen::Vector4d y = (m * m.transpose()).ldlt().solve(m * omega_sq);
  EXPECT_LT(MaxAbsDiff(m.transpose() * y, omega_sq), 1e-9 * omega_sq.maxCoeff());
}

TEST(MixerTest, SaturationClampsAndFlags) {
  const VehicleParams firefly = FireflyParams();
  const Mixer mixer(firefly);
  bool saturated = false;
  // Three times the maximum thrust: every rotor at Ω_max.
  const Eigen::VectorXd full = mixer.RotorSpeedsFromWrench(Input(108.0, 0, 0, 0), &saturated);
  EXPECT_TRUE(saturated);
  for (int i = 0; i < 6; ++i) EXPECT_DOUBLE_EQ(full(i), 838.0);

  // A yaw moment too large for hover thrust: the counter-rotating rotors want Ω² < 0.
  const Eigen::VectorXd yawing = mixer.RotorSpeedsFromWrench(Input(14.715, 0, 0, 2.0), &saturated);
  EXPECT_TRUE(saturated);
  EXPECT_EQ(yawing.minCoeff(), 0.0);

  // A raised Ω_min is a floor.
  VehicleParams floored = firefly;
  floored.min_rotor_speed = 100.0;
  const Mixer floored_mixer(floored);
  const Eigen::VectorXd idle = floored_mixer.RotorSpeedsFromWrench(Input::Zero(), &saturated);
  EXPECT_TRUE(saturated);
  for (int i = 0; i < 6; ++i) EXPECT_DOUBLE_EQ(idle(i), 100.0);
}

TEST(MixerTest, ComputeRotorSpeedsMatchesRotorSpeedsFromWrench) {
  const Mixer mixer(CrazyflieParams());
  const Input wrench(0.3, 1e-3, -8e-4, 2e-4);
  Eigen::VectorXd omega(4);
  bool saturated = true;
  mixer.ComputeRotorSpeeds(wrench, &omega, &saturated);
  EXPECT_FALSE(saturated);
  EXPECT_EQ(MaxAbsDiff(omega, mixer.RotorSpeedsFromWrench(wrench)), 0.0);
}

TEST(MixerTest, RejectsInvalidVehicles) {
  VehicleParams params = CrazyflieParams();
  params.rotors.pop_back();
  EXPECT_THROW(Mixer{params}, std::invalid_argument);
}

TEST(MixerTest, RotorSpeedsOfTheWrongSizeAreABug) {
  const Mixer mixer(CrazyflieParams());
  EXPECT_THROW(mixer.WrenchFromRotorSpeeds(Eigen::VectorXd::Ones(3)), InternalError);
}

}  // namespace
}  // namespace swarmpc
