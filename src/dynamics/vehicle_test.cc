#include "swarmpc/dynamics/vehicle.h"

#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <numbers>
#include <string>

namespace swarmpc {
namespace {

TEST(VehicleTest, PresetsAreValid) {
  for (const std::string& name : VehiclePresetNames()) {
    const std::optional<VehicleParams> params = VehiclePreset(name);
    ASSERT_TRUE(params.has_value()) << name;
    EXPECT_EQ(params->name, name);
    std::string error;
    EXPECT_TRUE(params->IsValid(&error)) << name << ": " << error;
  }
  EXPECT_FALSE(VehiclePreset("mavic").has_value());
}

TEST(VehicleTest, FireflyMatchesRotorS) {
  const VehicleParams firefly = FireflyParams();
  EXPECT_EQ(firefly.rotors.size(), 6u);
  EXPECT_NEAR(firefly.arm_length(), 0.215, 1e-15);
  // 6 k_F Ω_max² / (m g) = 6 · 8.54858e-6 · 838² / (1.5 · 9.81) = 2.4478.
  EXPECT_NEAR(firefly.thrust_to_weight(), 2.4478, 1e-4);
  EXPECT_NEAR(firefly.hover_thrust(), 14.715, 1e-12);
  // Rotor 0 at 30°, counter-clockwise; directions alternate.
  EXPECT_NEAR(firefly.rotors[0].position.x(), 0.215 * std::cos(std::numbers::pi / 6), 1e-15);
  EXPECT_NEAR(firefly.rotors[0].position.y(), 0.215 * 0.5, 1e-15);
  for (int k = 0; k < 6; ++k) EXPECT_EQ(firefly.rotors[k].direction, k % 2 == 0 ? 1 : -1);
}

TEST(VehicleTest, CrazyflieMatchesGymPybulletDrones) {
  const VehicleParams cf = CrazyflieParams();
  EXPECT_EQ(cf.rotors.size(), 4u);
  EXPECT_NEAR(cf.thrust_to_weight(), 2.25, 1e-12);
  // sqrt(2.25 · 0.027 · 9.81 / (4 · 2.88e-8)) = 2274.4 rad/s (≈ 21 700 rpm).
  EXPECT_NEAR(cf.max_rotor_speed, 2274.4, 0.1);
  EXPECT_NEAR(cf.arm_length(), 0.028 * std::sqrt(2.0), 1e-15);
  // Diagonal pairs share the spin direction.
  EXPECT_EQ(cf.rotors[0].direction, cf.rotors[2].direction);
  EXPECT_EQ(cf.rotors[1].direction, cf.rotors[3].direction);
  EXPECT_EQ(cf.rotors[0].direction, -cf.rotors[1].direction);
  // Rotor drag at hover: 4 · sqrt(m g / (4 k_F)) = 6065 rad/s times 9.1785e-7.
  EXPECT_NEAR(cf.drag.x(), 5.567e-3, 1e-6);
  EXPECT_NEAR(cf.drag.z(), 6.254e-3, 1e-6);
}

TEST(VehicleTest, RotorRingPlacesRotorsOnACircle) {
  const std::vector<Rotor> ring = RotorRing(4, 0.25, std::numbers::pi / 4, -1);
  ASSERT_EQ(ring.size(), 4u);
  const double c = 0.25 / std::sqrt(2.0);
  EXPECT_NEAR(ring[0].position.x(), c, 1e-15);
  EXPECT_NEAR(ring[0].position.y(), c, 1e-15);
  EXPECT_NEAR(ring[1].position.x(), -c, 1e-15);
  EXPECT_NEAR(ring[1].position.y(), c, 1e-15);
  EXPECT_NEAR(ring[2].position.x(), -c, 1e-15);
  EXPECT_NEAR(ring[2].position.y(), -c, 1e-15);
  EXPECT_EQ(ring[0].direction, -1);
  EXPECT_EQ(ring[1].direction, 1);
  EXPECT_EQ(ring[3].direction, 1);
  EXPECT_TRUE(RotorRing(0, 0.25, 0.0).empty());
}

TEST(VehicleTest, IsValidRejectsEachBadRange) {
  struct Case {
    const char* expected;  // part of the error message
    std::function<void(VehicleParams&)> spoil;
  };
  const Case cases[] = {
      {"mass", [](VehicleParams& p) { p.mass = -1.0; }},
      {"inertia", [](VehicleParams& p) { p.inertia.y() = 0.0; }},
      {"min_rotor_speed", [](VehicleParams& p) { p.min_rotor_speed = 900.0; }},
      {"motor_time_constant", [](VehicleParams& p) { p.motor_time_constant = std::nan(""); }},
      {"drag", [](VehicleParams& p) { p.drag.z() = -0.1; }},
      {"at least 4 rotors", [](VehicleParams& p) { p.rotors.resize(3); }},
      {"direction", [](VehicleParams& p) { p.rotors[2].direction = 0; }},
      // Too heavy to hover: 6 k_F Ω_max² = 36 N < 5 kg · g.
      {"cannot hover", [](VehicleParams& p) { p.mass = 5.0; }},
  };
  for (const Case& c : cases) {
    VehicleParams params = FireflyParams();
    c.spoil(params);
    std::string error;
    EXPECT_FALSE(params.IsValid(&error)) << c.expected;
    EXPECT_NE(error.find(c.expected), std::string::npos) << error;
  }
  EXPECT_FALSE(VehicleParams().IsValid(nullptr));  // no rotors
}

TEST(VehicleTest, IsValidRejectsRankDeficientLayouts) {
  std::string error;
  // A quad X whose diagonal pairs spin opposite ways (adjacent rotors share a direction):
  // the yaw row equals a combination of the roll/pitch rows.
  VehicleParams params = CrazyflieParams();
  params.rotors[1].direction = 1;
  params.rotors[2].direction = -1;
  EXPECT_FALSE(params.IsValid(&error));
  EXPECT_NE(error.find("rank deficient"), std::string::npos) << error;

  // All rotors spinning the same way: no yaw moment at all.
  params = FireflyParams();
  for (Rotor& rotor : params.rotors) rotor.direction = 1;
  EXPECT_FALSE(params.IsValid(&error));
  EXPECT_NE(error.find("rank deficient"), std::string::npos);

  // All rotors on the x axis: no roll moment.
  params = CrazyflieParams();
  for (Rotor& rotor : params.rotors) rotor.position.y() = 0.0;
  EXPECT_FALSE(params.IsValid(&error));
  EXPECT_NE(error.find("rank deficient"), std::string::npos);
}

}  // namespace
}  // namespace swarmpc
