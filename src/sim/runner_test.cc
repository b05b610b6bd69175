#include "swarmpc/sim/runner.h"

#include <gtest/gtest.h>

#include "swarmpc/scenario/builtin_scenarios.h"

namespace swarmpc {
namespace {

TEST(SampleStatsTest, NearestRankPercentiles) {
  std::vector<double> v;
  for (int i = 1; i <= 100; ++i) v.push_back(i);
  const SampleStats s = SampleStats::Of(v);
  EXPECT_DOUBLE_EQ(s.mean, 50.5);
  EXPECT_DOUBLE_EQ(s.p50, 50);
  EXPECT_DOUBLE_EQ(s.p95, 95);
  EXPECT_DOUBLE_EQ(s.p99, 99);
  EXPECT_DOUBLE_EQ(s.max, 100);
  EXPECT_NEAR(s.std, 29.011491975882016, 1e-12);
  EXPECT_EQ(SampleStats::Of({}).count, 0);
}

// Closed loop on the nonlinear plant (rotor lag, saturation) with the tracking MPC.
TEST(RunnerTest, SingleHoverTakesOffAndHolds) {
  const Scenario s = LoadScenario("single-hover");
  const RunResult r = RunScenario(s);
  const RunMetrics& m = r.metrics;
  EXPECT_TRUE(m.all_reached);
  ASSERT_TRUE(m.makespan_s.has_value());
  EXPECT_LT(*m.makespan_s, 8.0);
  EXPECT_EQ(m.solver_failures, 0);
  EXPECT_EQ(m.collisions, 0);
  EXPECT_LT(m.agent_outcomes[0].final_distance, 0.05);
  // Holds: after arrival the drone stays within tolerance, overshoots little and comes to rest.
  double max_z = 0;
  for (const TrajectorySample& t : r.trajectory) {
    max_z = std::max(max_z, t.truth[kZ]);
    if (t.time > *m.makespan_s) {
      EXPECT_LT((t.truth.head<3>() - s.agents[0].goal).norm(), s.goal_tolerance);
    }
    if (t.time > *m.makespan_s + 3.0) {
      EXPECT_LT(t.truth.segment<3>(kVx).norm(), 0.05);
    }
  }
  EXPECT_LT(max_z - s.agents[0].goal.z(), 0.1);
}

TEST(RunnerTest, PointToPointReachesGoalWithinLimits) {
  const Scenario s = LoadScenario("point-to-point");
  const RunResult r = RunScenario(s);
  const RunMetrics& m = r.metrics;
  EXPECT_TRUE(m.all_reached);
  EXPECT_EQ(m.solver_failures, 0);
  double max_tilt = 0, max_vxy = 0, max_vz = 0;
  for (const TrajectorySample& t : r.trajectory) {
    max_tilt = std::max({max_tilt, std::abs(t.truth[kRoll]), std::abs(t.truth[kPitch])});
    max_vxy = std::max({max_vxy, std::abs(t.truth[kVx]), std::abs(t.truth[kVy])});
    max_vz = std::max(max_vz, std::abs(t.truth[kVz]));
  }
  const MpcLimits& lim = s.controller.limits;
  // The plant is not the model: allow a small overshoot of the model's limits.
  EXPECT_LT(max_vxy, lim.velocity.x() * 1.1);
  EXPECT_LT(max_vz, lim.velocity.z() * 1.2);
  EXPECT_LT(max_tilt, lim.angle * 1.2);
}

TEST(RunnerTest, SameSeedSameRunDifferentSeedDifferentRun) {
  std::vector<ScenarioOverride> noisy = {{"simulation.noise.position", "0.02"}, {"duration", "3"}};
  auto final_x = [&](const char* seed) {
    auto o = noisy;
    o.push_back({"simulation.seed", seed});
    const RunResult r = RunScenario(LoadScenario("point-to-point", o));
    return r.trajectory.back().truth;
  };
  EXPECT_EQ(final_x("4"), final_x("4"));
  EXPECT_NE(final_x("4"), final_x("5"));
}

TEST(RunnerTest, ReachesGoalWithSensorNoiseWindAndDrag) {
  const Scenario s = LoadScenario(
      "point-to-point",
      {{"simulation.noise", "{position: 0.01, velocity: 0.02, attitude: 0.002, rate: 0.01}"},
       {"simulation.wind", "{mean: [0.5, 0, 0], gust_sigma: 0.3}"}});
  RunOptions options;
  options.record_trajectory = false;
  const RunResult r = RunScenario(s, options);
  EXPECT_TRUE(r.metrics.all_reached) << r.metrics.agent_outcomes[0].final_distance;
  EXPECT_EQ(r.metrics.solver_failures, 0);
  EXPECT_TRUE(r.trajectory.empty());
}

// The quick-start default: six drones, paths that never cross, no collision avoidance needed.
TEST(RunnerTest, HexagonExpandAllArriveWithoutContact) {
  RunOptions options;
  options.record_trajectory = false;
  const RunResult r = RunScenario(LoadScenario("hexagon-expand"), options);
  EXPECT_TRUE(r.metrics.all_reached);
  EXPECT_EQ(r.metrics.agents, 6);
  EXPECT_EQ(r.metrics.collisions, 0);
  EXPECT_EQ(r.metrics.solver_failures, 0);
  ASSERT_TRUE(r.metrics.min_agent_clearance_m.has_value());
  EXPECT_GT(*r.metrics.min_agent_clearance_m, 0.5);  // starts are 1.5 m apart, minus 2 × 0.32
  EXPECT_EQ(r.metrics.solve_time_ms.count, 6 * r.metrics.controller_ticks);
}

// The second preset flies with the same controller defaults: a 27 g nano-quadrotor, whose
// rotors the default input limits would saturate if the MPC used them.
TEST(RunnerTest, CrazyflieFliesPointToPointWithoutSaturating) {
  RunOptions options;
  options.record_trajectory = false;
  const RunResult r = RunScenario(
      LoadScenario("point-to-point",
                   {{"vehicle", "crazyflie"}, {"agents.0.goal", "[2, 1, 1.5]"}, {"duration", "6"}}),
      options);
  EXPECT_TRUE(r.metrics.all_reached) << r.metrics.agent_outcomes[0].final_distance;
  EXPECT_EQ(r.metrics.solver_failures, 0);
  EXPECT_EQ(r.metrics.saturated_commands, 0);
}

}  // namespace
}  // namespace swarmpc
