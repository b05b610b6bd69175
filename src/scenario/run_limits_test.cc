// The parser refuses what the simulator cannot fly: tick counts past the runner's limits, a
// rotor lag or a body the physics step does not resolve (the plant's state would turn to NaN).
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "parser_test_util.h"
#include "swarmpc/dynamics/vehicle.h"
#include "swarmpc/scenario/builtin_scenarios.h"

namespace swarmpc {
namespace {

using testing::ExpectHeaderErrors;
using testing::OneAgent;

TEST(RunLimitsTest, TickCountsMustFitOneRun) {
  ExpectHeaderErrors({
      {"duration: 1e9\n", 3, "duration", "duration / dt = 1e+10 control ticks; at most 1e+07"},
      {"duration: 1e308\n", 3, "duration", "control ticks; at most"},
      {"duration: 1e-300\n", 3, "duration",
       "duration = 1e-300 s is shorter than one control period (dt = 0.1 s)"},
      {"duration: 30\ncontroller: {dt: 1e300}\n", 3, "duration",
       "shorter than one control period (dt = 1e+300 s)"},
      {"duration: 4000\ncontroller: {dt: 2000}\n", 4, "controller.dt",
       "dt * rate = 2e+06 physics steps per control period; at most 1e+06"},
  });
  // A run of exactly one tick, and one just inside the tick limit, are fine.
  EXPECT_NO_THROW(ParseScenario(OneAgent("duration: 0.1\n"), "t.yaml"));
  EXPECT_NO_THROW(ParseScenario(OneAgent("duration: 1e6\n"), "t.yaml"));
}

TEST(RunLimitsTest, UntilArrivedIsANonNegativeTime) {
  EXPECT_FALSE(ParseScenario(OneAgent(""), "t.yaml").until_arrived_s.has_value());
  EXPECT_EQ(ParseScenario(OneAgent("until_arrived: 2\n"), "t.yaml").until_arrived_s, 2.0);
  EXPECT_EQ(ParseScenario(OneAgent("until_arrived: 0\n"), "t.yaml").until_arrived_s, 0.0);
  ExpectHeaderErrors({{"until_arrived: -1\n", 3, "until_arrived", "must be >= 0"}});
}

TEST(RunLimitsTest, TheRotorLagMustSpanAPhysicsStep) {
  ExpectHeaderErrors({
      {"vehicle: {preset: firefly, motor_time_constant: 0.0001}\n", 3,
       "vehicle.motor_time_constant",
       "motor_time_constant = 0.0001 s is shorter than the physics step 1/rate = 0.001 s, whose "
       "rotor lag would diverge: raise simulation.rate to at least 10000 Hz, or set "
       "motor_time_constant: 0"},
      // The preset's own lag at too slow a physics rate: reported at the rate.
      {"vehicle: {preset: firefly, motor_time_constant: 0.005}\nsimulation: {rate: 100}\n", 3,
       "vehicle.motor_time_constant", "1/rate = 0.01 s"},
  });
  // Instant rotors, or no rotor dynamics at all, have no lag to resolve.
  EXPECT_NO_THROW(
      ParseScenario(OneAgent("vehicle: {preset: firefly, motor_time_constant: 0}\n"), "t.yaml"));
  EXPECT_NO_THROW(ParseScenario(OneAgent("vehicle: {preset: firefly, motor_time_constant: "
                                         "0.0001}\nsimulation: {rotor_dynamics: false}\n"),
                                "t.yaml"));
  // Set on the command line: the error names the key.
  const testing::ErrorInfo e = testing::ParseError(
      OneAgent("simulation: {rate: 100}\n"), {ParseOverride("vehicle.motor_time_constant=0.0001")});
  EXPECT_TRUE(e.thrown);
  EXPECT_EQ(e.key, "vehicle.motor_time_constant") << e.what;
}

TEST(RunLimitsTest, MassAndInertiaMustBeInRangeAndResolved) {
  ExpectHeaderErrors({
      {"vehicle:\n  preset: firefly\n  inertia: [1e-300, 1e-300, 1e-300]\n", 5, "vehicle.inertia",
       "each moment must be within 1e-09 .. 10000 kg m^2"},
      {"vehicle: {preset: firefly, mass: 1e-6}\n", 3, "vehicle.mass",
       "mass = 1e-06 kg is outside 0.001 .. 10000 kg"},
      // In range, but the body turns 1 rad in less than two physics steps at full torque.
      {"vehicle: {preset: firefly, inertia: [1e-8, 1e-8, 1e-8]}\n", 3, "vehicle.inertia",
       "at full torque the body turns 1 rad in"},
  });
}

TEST(RunLimitsTest, EveryBuiltinAndPresetPassesWithRoomToSpare) {
  for (const BuiltinScenarioInfo& b : BuiltinScenarios()) {
    SCOPED_TRACE(b.name);
    EXPECT_NO_THROW(LoadScenario(b.name));
  }
  // The presets at the slowest physics rate the format allows (100 Hz): their fastest turn of
  // 1 rad takes several physics steps, their rotor lag more than one.
  for (const VehicleParams& v : {FireflyParams(), CrazyflieParams()}) {
    SCOPED_TRACE(v.name);
    const double h = 0.01;
    EXPECT_GT(std::sqrt(2.0 / v.max_angular_acceleration().maxCoeff()), 4 * h);
    EXPECT_GT(v.motor_time_constant, h);
  }
}

TEST(RunLimitsTest, MaxAngularAccelerationIsTorqueOverInertia) {
  // The firefly's six rotors on a 0.215 m ring at 30 + 60 k degrees: about x the three with
  // y > 0 at full thrust, y_k = 0.215 sin(30°), 0.215, 0.215 sin(150°).
  const VehicleParams v = FireflyParams();
  const double f = v.force_constant * v.max_rotor_speed * v.max_rotor_speed;
  const Vec3 alpha = v.max_angular_acceleration();
  EXPECT_NEAR(alpha.x(), f * 0.215 * 2.0 / v.inertia.x(), 1e-9 * alpha.x());
  // About y: the rotors at ±30° (x = 0.215 cos 30° each); the ones at ±90° have x = 0.
  EXPECT_NEAR(alpha.y(), f * 2.0 * 0.215 * std::cos(std::numbers::pi / 6) / v.inertia.y(),
              1e-9 * alpha.y());
  // About z: the three rotors of one spin direction, each c f.
  EXPECT_NEAR(alpha.z(), 3.0 * v.moment_constant * f / v.inertia.z(), 1e-9 * alpha.z());
}

}  // namespace
}  // namespace swarmpc
