#include "swarmpc/control/path_follower.h"

#include <gtest/gtest.h>

#include <memory>
#include <vector>

namespace swarmpc {
namespace {

// A wall x ∈ [-0.15, 0.15] across the volume with a 2 m window at y ∈ [-1, 1], z ∈ [2, 4].
std::shared_ptr<const PathPlanner> WallWithWindow() {
  const auto box = [](const Vec3& lo, const Vec3& hi) {
    return Polytope::Box(0.5 * (lo + hi), hi - lo);
  };
  std::vector<Polytope> wall = {box({-0.15, -8, 0}, {0.15, -1, 7}),
                                box({-0.15, 1, 0}, {0.15, 8, 7}), box({-0.15, -1, 0}, {0.15, 1, 2}),
                                box({-0.15, -1, 4}, {0.15, 1, 7})};
  PathPlannerOptions o;
  o.clearance = 0.5;
  return std::make_shared<PathPlanner>(Vec3(-8, -7, 0), Vec3(8, 7, 7), wall, o);
}

TEST(PathFollowerTest, InTheStepTheFirstTargetIsAWaypoint) {
  PathFollower follower(WallWithWindow(), 0.4);
  const Vec3 p(-5, -3, 1), goal(5, 3, 1);
  const Vec3 target = follower.Target(p, goal, 0.0);
  EXPECT_NE(target, goal);
  EXPECT_EQ(follower.plans(), 1);
  EXPECT_GT(follower.path().size(), 2u);
}

TEST(PathFollowerTest, OffTheThreadThePathIsTakenAfterTheLatencyOnly) {
  const Vec3 p(-5, -3, 1), goal(5, 3, 1);
  PathFollower sync(WallWithWindow(), 0.4);
  const Vec3 waypoint = sync.Target(p, goal, 0.0);
  for (int run = 0; run < 3; ++run) {  // the same every time, however fast the search is
    PathFollower follower(WallWithWindow(), 0.4, 4.0, 0.3);
    EXPECT_EQ(follower.Target(p, goal, 0.0), goal) << "the search is under way";
    EXPECT_EQ(follower.Target(p, goal, 0.1), goal);
    EXPECT_EQ(follower.Target(p, goal, 0.2), goal);
    EXPECT_EQ(follower.plans(), 1) << "one search at a time";
    EXPECT_EQ(follower.Target(p, goal, 0.3), waypoint) << "taken at request + latency";
    EXPECT_EQ(follower.path(), sync.path());
  }
}

}  // namespace
}  // namespace swarmpc
