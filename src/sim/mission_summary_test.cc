#include "swarmpc/sim/mission_summary.h"

#include <gtest/gtest.h>

namespace swarmpc {
namespace {

Scenario TwoDrones() {
  Scenario s;
  s.name = "two";
  s.goal_tolerance = 0.1;
  s.controller.dt = 0.1;
  s.controller.limits.velocity = Vec3(1.5, 1.5, 0.5);
  s.agents = {{"a", Vec3(0, 0, 1), Vec3(3, 0, 1)}, {"b", Vec3(1, 1, 1), Vec3(1, 0.5, 2.5)}};
  return s;
}

/// A recorded run of `ticks` ticks; `stalled(i, t)` says whether drone i stands still away from
/// its goal at tick t (otherwise it moves at 1 m/s).
template <typename Stalled>
RunResult Recorded(const Scenario& s, int ticks, Stalled stalled) {
  RunResult r;
  for (int t = 0; t < ticks; ++t) {
    for (int i = 0; i < static_cast<int>(s.agents.size()); ++i) {
      TrajectorySample sample;
      sample.time = t * s.controller.dt;
      sample.agent = i;
      sample.truth.segment<3>(kX) = s.agents[i].start;
      if (!stalled(i, t)) sample.truth.segment<3>(kVx) = Vec3(1, 0, 0);
      r.trajectory.push_back(sample);
    }
  }
  return r;
}

TEST(MissionSummaryTest, LowerBoundIsTheSlowestAxisOfTheSlowestDrone) {
  // a: 3 m along x at 1.5 m/s = 2 s; b: 1.5 m along z at 0.5 m/s = 3 s (y: 0.5 m, 0.33 s).
  EXPECT_DOUBLE_EQ(StraightLineMakespanBound(TwoDrones()), 3.0);
  EXPECT_DOUBLE_EQ(StraightLineMakespanBound(Scenario{}), 0.0);
}

TEST(MissionSummaryTest, OnlyStallsLongerThanTheMinimumCount) {
  const Scenario s = TwoDrones();
  // a stands still for ticks 10..39 (3 s), b for ticks 30..44 (1.5 s: not a deadlock).
  const RunResult r = Recorded(
      s, 50, [](int i, int t) { return i == 0 ? (t >= 10 && t < 40) : (t >= 30 && t < 45); });
  int agents = -1;
  EXPECT_NEAR(DeadlockTime(s, r, {}, &agents), 3.0, 1e-12);
  EXPECT_EQ(agents, 1);
  // With a 1 s minimum b counts too: the union of ticks 10..39 and 30..44 is 3.5 s.
  EXPECT_NEAR(DeadlockTime(s, r, {0.05, 1.0}, &agents), 3.5, 1e-12);
  EXPECT_EQ(agents, 2);
}

TEST(MissionSummaryTest, OverlappingDeadlocksCountOnceAndAStallMayLastToTheEnd) {
  const Scenario s = TwoDrones();
  // a: ticks 10..39; b: from tick 20 to the end of the run (tick 49).
  const RunResult r =
      Recorded(s, 50, [](int i, int t) { return i == 0 ? (t >= 10 && t < 40) : t >= 20; });
  int agents = -1;
  EXPECT_NEAR(DeadlockTime(s, r, {}, &agents), 4.0, 1e-12);
  EXPECT_EQ(agents, 2);
}

TEST(MissionSummaryTest, StandingAtTheGoalIsNoDeadlock) {
  Scenario s = TwoDrones();
  for (AgentSpec& a : s.agents) a.goal = a.start;
  const RunResult r = Recorded(s, 50, [](int, int) { return true; });
  int agents = -1;
  EXPECT_EQ(DeadlockTime(s, r, {}, &agents), 0.0);
  EXPECT_EQ(agents, 0);
  EXPECT_EQ(DeadlockTime(s, RunResult{}), 0.0);  // no trajectory recorded
}

TEST(MissionSummaryTest, SummaryCountsCollisionsByKindAndRatesTheMakespan) {
  const Scenario s = TwoDrones();
  RunResult r = Recorded(s, 10, [](int, int) { return false; });
  RunMetrics& m = r.metrics;
  m.scenario = "two";
  m.agents = 2;
  m.reached = 2;
  m.all_reached = true;
  m.makespan_s = 4.5;
  m.collision_events = {{1.0, 0, 1, false, false, 0.01},
                        {2.0, 0, 0, true, false, 0.02},
                        {3.0, 1, 2, true, true, 0.03}};
  m.solve_time_ms = SampleStats::Of({1, 2, 3});
  const MissionSummary summary = SummarizeMission(s, r);
  EXPECT_EQ(summary.name, "two");
  EXPECT_EQ(summary.agent_collisions, 1);
  EXPECT_EQ(summary.obstacle_collisions, 2);
  EXPECT_DOUBLE_EQ(summary.lower_bound_s, 3.0);
  ASSERT_TRUE(summary.makespan_ratio.has_value());
  EXPECT_DOUBLE_EQ(*summary.makespan_ratio, 1.5);
  EXPECT_DOUBLE_EQ(summary.step_ms.max, 3.0);
  EXPECT_EQ(summary.deadlock_s, 0.0);
  m.all_reached = false;
  m.makespan_s.reset();
  EXPECT_FALSE(SummarizeMission(s, r).makespan_ratio.has_value());
}

}  // namespace
}  // namespace swarmpc
