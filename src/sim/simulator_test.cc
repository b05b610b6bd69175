#include "swarmpc/sim/simulator.h"

#include <gtest/gtest.h>

#include <cmath>

#include "swarmpc/sim/disturbances.h"
#include "swarmpc/sim/safety_monitor.h"

namespace swarmpc {
namespace {

Scenario TwoDrones() {
  Scenario s;
  s.name = "two";
  s.vehicle = FireflyParams();
  s.agents = {{"a", Vec3(0, 0, 2), Vec3(5, 0, 2), 0.0}, {"b", Vec3(2, 0, 2), Vec3(0, 0, 2), 0.0}};
  return s;
}

TEST(WindFieldTest, GustsHaveTheConfiguredStationaryDeviation) {
  WindSpec spec;
  spec.mean = Vec3(1, 0, 0);
  spec.gust_sigma = 0.5;
  spec.gust_time_constant = 0.2;
  WindField wind(spec, 7);
  double sum = 0, sum_sq = 0;
  const int n = 400000;
  for (int i = 0; i < n; ++i) {
    wind.Step(0.01);
    const double g = wind.velocity().y();
    sum += g;
    sum_sq += g * g;
  }
  const double mean = sum / n;
  EXPECT_NEAR(mean, 0.0, 0.02);
  EXPECT_NEAR(std::sqrt(sum_sq / n - mean * mean), 0.5, 0.02);
  EXPECT_NEAR(wind.velocity().x(), 1.0, 3.0);
}

TEST(StateSensorTest, NoiseHasTheConfiguredDeviationPerGroup) {
  SensorNoiseSpec spec{.position = 0.1, .velocity = 0.0, .attitude = 0.01, .rate = 0.0};
  StateSensor sensor(spec, 3);
  const State truth = State::Constant(1.0);
  double sq_pos = 0, sq_att = 0;
  const int n = 20000;
  for (int i = 0; i < n; ++i) {
    const State m = sensor.Measure(truth);
    sq_pos += std::pow(m[kX] - 1.0, 2);
    sq_att += std::pow(m[kRoll] - 1.0, 2);
    ASSERT_EQ(m[kVx], 1.0);
    ASSERT_EQ(m[kP], 1.0);
  }
  EXPECT_NEAR(std::sqrt(sq_pos / n), 0.1, 0.003);
  EXPECT_NEAR(std::sqrt(sq_att / n), 0.01, 0.0003);
}

TEST(SimulatorTest, DeterministicForAGivenSeed) {
  Scenario s = TwoDrones();
  s.simulation.noise.position = 0.05;
  s.simulation.wind.gust_sigma = 1.0;
  auto run = [&](std::uint64_t seed) {
    s.simulation.seed = seed;
    Simulator sim(s);
    State last;
    for (int k = 0; k < 20; ++k) {
      for (int i = 0; i < 2; ++i) sim.SetCommand(i, Input(15.0, 0.01, 0, 0));
      sim.Advance(50);
      last = sim.Measure(0);
    }
    return last;
  };
  EXPECT_EQ(run(5), run(5));
  EXPECT_NE(run(5), run(6));
}

TEST(SimulatorTest, MeasurementIsTruthPlusNoiseOnly) {
  Scenario s = TwoDrones();
  Simulator clean(s);
  EXPECT_EQ(clean.Measure(0), clean.TrueState(0));
  s.simulation.noise.position = 0.05;
  Simulator noisy(s);
  EXPECT_NE(noisy.Measure(0), noisy.TrueState(0));
  EXPECT_LT((noisy.Measure(0) - noisy.TrueState(0)).cwiseAbs().maxCoeff(), 0.5);
}

TEST(SimulatorTest, CommandIsHeldBetweenTicks) {
  Scenario s = TwoDrones();
  s.simulation.rotor_dynamics = false;
  Simulator sim(s);
  sim.SetCommand(0, Input(s.vehicle.hover_thrust() + 1.5, 0, 0, 0));
  sim.SetCommand(1, Input(s.vehicle.hover_thrust(), 0, 0, 0));
  sim.Advance(100);  // 0.1 s at 1 kHz
  EXPECT_NEAR(sim.truth(0).velocity.z(), 1.5 / s.vehicle.mass * 0.1, 1e-9);
  EXPECT_NEAR(sim.truth(1).velocity.z(), 0.0, 1e-9);
  EXPECT_NEAR(sim.time(), 0.1, 1e-12);
}

TEST(SafetyMonitorTest, CountsDistinctContactEventsAndExactClearances) {
  WorldSpec world;
  world.obstacles.push_back(
      {ObstacleSpec::Kind::kBox, Polytope::Box(Vec3(10, 0, 0), Vec3(2, 2, 2))});
  SafetyMonitor monitor(world, 0.5, 2);
  monitor.Check(0.0, {Vec3(0, 0, 0), Vec3(2, 0, 0)});
  EXPECT_NEAR(*monitor.min_agent_clearance(), 1.0, 1e-12);
  EXPECT_NEAR(*monitor.min_obstacle_clearance(), 9.0 - 2.0 - 0.5, 1e-12);  // b to face x = 9
  monitor.Check(0.1, {Vec3(0, 0, 0), Vec3(0.9, 0, 0)});                    // overlap by 0.1
  monitor.Check(0.2, {Vec3(0, 0, 0), Vec3(0.8, 0, 0)});                    // still the same event
  monitor.Check(0.3, {Vec3(0, 0, 0), Vec3(2.0, 0, 0)});                    // separated
  monitor.Check(0.4, {Vec3(0, 0, 0), Vec3(0.95, 0, 0)});                   // a second event
  ASSERT_EQ(monitor.collisions().size(), 2u);
  EXPECT_DOUBLE_EQ(monitor.collisions()[0].time, 0.1);
  EXPECT_NEAR(monitor.collisions()[0].depth, 0.1, 1e-12);
  EXPECT_NEAR(*monitor.min_agent_clearance(), -0.2, 1e-12);
  // Drone at (8.6, 0.5, 0) is 0.4 m from the face x = 9: 0.1 m into contact.
  monitor.Check(0.5, {Vec3(8.6, 0.5, 0), Vec3(0, 5, 0)});
  EXPECT_NEAR(*monitor.last_obstacle_clearance(), 0.4 - 0.5, 1e-12);
  ASSERT_EQ(monitor.collisions().size(), 3u);
  EXPECT_TRUE(monitor.collisions()[2].with_obstacle);
}

}  // namespace
}  // namespace swarmpc
