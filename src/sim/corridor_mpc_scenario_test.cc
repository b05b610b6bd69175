// The safe-corridor MPC in closed loop on the nonlinear plant (sim/RunScenario): the swaps and
// crowds the soft ORCA rows brush through, against the safety monitor's ground truth; and the
// same trajectory for any thread count.
#include <gtest/gtest.h>

#include <string>

#include "swarmpc/scenario/builtin_scenarios.h"
#include "swarmpc/sim/runner.h"

namespace swarmpc {
namespace {

Scenario Corridor(const std::string& name, double duration) {
  Scenario s = LoadScenario(name);
  s.controller.type = "corridor-mpc";
  s.duration = duration;
  return s;
}

void ExpectSafeArrival(const RunMetrics& m) {
  EXPECT_TRUE(m.all_reached) << m.reached << " of " << m.agents;
  EXPECT_EQ(m.collisions, 0);
  ASSERT_TRUE(m.min_agent_clearance_m.has_value());
  EXPECT_GT(*m.min_agent_clearance_m, 0.05);
  EXPECT_EQ(m.solver_failures, 0);
}

TEST(CorridorMpcClosedLoopTest, HexagonSwapArrivesWithClearance) {
  const RunResult r = RunScenario(Corridor("hexagon-swap", 20.0), RunOptions::MetricsOnly());
  ExpectSafeArrival(r.metrics);
}

TEST(CorridorMpcClosedLoopTest, CircleSwapOfSixteenArrivesWithClearance) {
  const RunResult r = RunScenario(Corridor("circle-swap-16", 30.0), RunOptions::MetricsOnly());
  ExpectSafeArrival(r.metrics);
}

TEST(CorridorMpcClosedLoopTest, ALossyNoisyLinkIsFlownWithoutFallingBack) {
  // crossing-noisy: 20 % of plan messages lost, 0.1 s delay, 0.1 m observation noise. A lost
  // plan is avoided around the last one held; falling back to the own shifted plan instead
  // made most ticks fall back and 5 drones collide.
  const RunResult r = RunScenario(Corridor("crossing-noisy", 20.0), RunOptions::MetricsOnly());
  ExpectSafeArrival(r.metrics);
}

TEST(CorridorMpcClosedLoopTest, SameTrajectoryForAnyThreadCount) {
  Scenario s = Corridor("hexagon-swap", 3.0);
  s.controller.threads = 1;
  const RunResult one = RunScenario(s);
  s.controller.threads = 2;
  const RunResult two = RunScenario(s);
  ASSERT_EQ(one.trajectory.size(), two.trajectory.size());
  for (size_t k = 0; k < one.trajectory.size(); ++k) {
    ASSERT_EQ(one.trajectory[k].truth, two.trajectory[k].truth) << k;
  }
}

}  // namespace
}  // namespace swarmpc
