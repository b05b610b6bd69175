#include "detour_yield.h"

#include <gtest/gtest.h>

#include <memory>
#include <vector>

namespace swarmpc::internal {
namespace {

constexpr double kDt = 0.1;

std::shared_ptr<const PathPlanner> Room() {
  PathPlannerOptions o;
  o.resolution = 0.1;
  o.clearance = 0.0;
  return std::make_shared<PathPlanner>(Vec3(-1.5, -1.5, 0.2), Vec3(1.5, 1.5, 2.2),
                                       std::vector<Polytope>{}, o);
}

DetourYield::Options WithPlanner(std::shared_ptr<const PathPlanner> planner) {
  DetourYield::Options o;
  o.planner = std::move(planner);
  o.keep_out_radius = 0.3;
  o.z_scale = 2.0;
  return o;
}

// Flies drone `self` from x = 0 to x = 3 along the x axis at 1 m/s (goal at x = 10), then
// holds it at x = 3 with `blocker` ahead; returns the time at which it stops.
double FlyThenStall(DetourYield* rule, int self, const std::vector<YieldNeighbor>& blocker) {
  const Vec3 goal(10, 0, 1);
  double t = 0.0;
  for (; t < 3.0; t += kDt) {
    const Vec3 p(t, 0, 1);
    EXPECT_EQ(rule->Adjust(self, p, goal, goal, t, {}), goal) << "flying freely at t = " << t;
  }
  const double stop = t;
  for (; t < stop + DetourYield::kStallTime - 1e-9; t += kDt) {
    EXPECT_EQ(rule->Adjust(self, Vec3(3, 0, 1), goal, goal, t, blocker), goal);
  }
  return t;
}

TEST(DetourYieldTest, YieldsBackAlongItsTrailToAStillDroneOfHigherPriority) {
  DetourYield rule(DetourYield::Options{});  // no grid: no detours
  const std::vector<YieldNeighbor> blocker{{0, Vec3(3.8, 0, 1), Vec3::Zero(), Vec3(-5, 0, 1)}};
  double t = FlyThenStall(&rule, 1, blocker);
  const Vec3 goal(10, 0, 1);
  Vec3 p(3, 0, 1);
  Vec3 target = goal;
  // Within one more second of standing (the stall clock started at the last progress).
  for (const double end = t + 1.0; t < end && rule.mode() == DetourYield::Mode::kNormal; t += kDt) {
    target = rule.Adjust(1, p, goal, goal, t, blocker);
  }
  ASSERT_EQ(rule.mode(), DetourYield::Mode::kRetreat);
  EXPECT_EQ(rule.yields(), 1);
  // Follow the targets: back along the trail (the x axis).
  double min_x = p.x();
  for (int k = 0; k < 40 && rule.mode() == DetourYield::Mode::kRetreat; ++k) {
    EXPECT_LT(target.x(), 3.0);
    EXPECT_NEAR(target.y(), 0.0, 1e-12);
    EXPECT_NEAR(target.z(), 1.0, 1e-12);
    const Vec3 to = target - p;  // 1 m/s toward the target
    p = to.norm() <= 0.1 ? target : Vec3(p + 0.1 * to.normalized());
    min_x = std::min(min_x, p.x());
    t += kDt;
    target = rule.Adjust(1, p, goal, goal, t, blocker);
  }
  // At least kYieldDistance back (trail points are ≥ kTrailStep apart), never past the trail.
  EXPECT_LE(min_x, 3.0 - DetourYield::kYieldDistance + 0.3);
  EXPECT_GE(min_x, -1e-9);
}

TEST(DetourYieldTest, NeverYieldsToLowerPriorityOrToADroneParkedAtItsGoal) {
  const Vec3 goal(10, 0, 1);
  for (const YieldNeighbor& nb :
       {YieldNeighbor{2, Vec3(3.8, 0, 1), Vec3::Zero(), Vec3(-5, 0, 1)},      // lower priority
        YieldNeighbor{0, Vec3(3.8, 0, 1), Vec3::Zero(), Vec3(3.8, 0, 1)},     // parked
        YieldNeighbor{0, Vec3(3.8, 0, 1), Vec3(0.5, 0, 0), Vec3(-5, 0, 1)}})  // moving
  {
    DetourYield rule(DetourYield::Options{});
    const double stop = FlyThenStall(&rule, 1, {nb});
    for (double t = stop; t < stop + 3.0; t += kDt) {
      EXPECT_EQ(rule.Adjust(1, Vec3(3, 0, 1), goal, goal, t, {nb}), goal) << "neighbour " << nb.id;
    }
    EXPECT_EQ(rule.mode(), DetourYield::Mode::kNormal);
    EXPECT_EQ(rule.yields(), 0);
  }
}

TEST(DetourYieldTest, DetoursAroundAStillDroneOnTheGrid) {
  DetourYield rule(WithPlanner(Room()));
  const Vec3 p(-1.0, 0.0, 1.0), goal(1.0, 0.0, 1.0);
  const std::vector<YieldNeighbor> still{{0, Vec3(0.0, 0.0, 1.0), Vec3::Zero(), Vec3(-1, 0, 1)}};
  Vec3 target = goal;
  double t = 0.0;
  for (; t < DetourYield::kStallTime + 1.0 && rule.mode() == DetourYield::Mode::kNormal; t += kDt) {
    target = rule.Adjust(1, p, goal, goal, t, still);
  }
  ASSERT_EQ(rule.mode(), DetourYield::Mode::kDetour);
  EXPECT_EQ(rule.detours(), 1);
  // A waypoint off the straight line, outside the still drone's keep-out ellipsoid.
  const Vec3 off = target - still[0].position;
  EXPECT_GT(Vec3(off.x(), off.y(), off.z() / 2.0).norm(), 0.3 - 1e-9);
  EXPECT_GT(std::hypot(target.y(), target.z() - 1.0), 0.2);
}

TEST(DetourYieldTest, AParkedDroneMakesWayForTheNeighbourItBlocks) {
  const Vec3 goal(0.0, 0.0, 1.0);
  // Neighbour 5 stands still 0.3 m short of this drone, its goal beyond it.
  const YieldNeighbor presser{5, Vec3(-0.3, 0, 1), Vec3::Zero(), Vec3(1.2, 0, 1)};
  DetourYield rule(WithPlanner(Room()));
  Vec3 target = goal;
  double t = 0.0;
  for (; t < DetourYield::kPressTime + 1.0 && rule.mode() == DetourYield::Mode::kNormal; t += kDt) {
    target = rule.Adjust(0, goal, goal, goal, t, {presser});
  }
  EXPECT_GE(t, DetourYield::kPressTime);
  ASSERT_EQ(rule.mode(), DetourYield::Mode::kMakeWay);
  EXPECT_EQ(rule.make_ways(), 1);
  // One keep-out radius aside, perpendicular to the presser's line (the x axis).
  EXPECT_NEAR((target - goal).norm(), 0.3, 1e-12);
  EXPECT_NEAR(target.x(), 0.0, 1e-12);
  // Back to the goal after kYieldTime.
  const double back = t + DetourYield::kYieldTime;
  for (; t < back - 1e-9; t += kDt) {
    EXPECT_EQ(rule.Adjust(0, target, goal, goal, t, {presser}), target);
  }
  EXPECT_EQ(rule.Adjust(0, target, goal, goal, back + kDt, {presser}), goal);

  // Another parked drone nearer the presser makes way instead: this one stays.
  DetourYield second(WithPlanner(Room()));
  const YieldNeighbor nearer{3, Vec3(-0.2, 0.2, 1), Vec3::Zero(), Vec3(-0.2, 0.2, 1)};
  for (t = 0.0; t <= 2 * DetourYield::kPressTime; t += kDt) {
    EXPECT_EQ(second.Adjust(0, goal, goal, goal, t, {presser, nearer}), goal);
  }
  EXPECT_EQ(second.make_ways(), 0);
}

}  // namespace
}  // namespace swarmpc::internal
