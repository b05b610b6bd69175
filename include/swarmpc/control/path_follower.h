// Where a drone heads next among static obstacles: the goal, or a waypoint of a coarse path.
#pragma once

#include <future>
#include <memory>
#include <optional>
#include <vector>

#include "swarmpc/common/types.h"
#include "swarmpc/planning/path_planner.h"

namespace swarmpc {

/// The local controllers (ORCA-MPC, ORCA) only look a few metres ahead, so a wall with a window
/// or a concave pocket of boxes can trap a drone that heads straight for its goal. A
/// `PathFollower` gives each control step the target to head for instead: the furthest
/// waypoint of a coarse global path (`PathPlanner`, planned on the known static map) that is in
/// line of sight of the drone's measured position. It plans on the first call, and plans again
/// from where the drone is when no waypoint is in sight (it was pushed off the path) or when it
/// made no progress along the path for `stall_time` seconds — at most once a second. Without
/// obstacles, or when the goal is in sight, the target is the goal itself.
///
/// With a `latency` > 0 [s] the search runs off the control thread (`std::async`) and its path
/// is taken at the first call at or after request time + latency, waiting for it only if it is
/// not done by then: a control step never runs a search, and the result depends only on the
/// inputs, never on the timing (deterministic). Until the first path arrives the target is the
/// goal; while a later one is under way, the old path. One search at a time.
class PathFollower {
 public:
  /// `planner` may be null (open space: the target is always the goal). `sight_clearance` [m]:
  /// the clearance a line of sight needs (body radius + margin, less than the planner's).
  PathFollower(std::shared_ptr<const PathPlanner> planner, double sight_clearance,
               double stall_time = 4.0, double latency = 0.0);
  ~PathFollower();
  PathFollower(PathFollower&&) = default;

  /// The target for this step. `time` [s] is the control time (for the stall test).
  Vec3 Target(const Vec3& position, const Vec3& goal, double time);

  int plans() const { return plans_; }  ///< paths planned so far
  const std::vector<Vec3>& path() const { return path_; }

 private:
  void Replan(const Vec3& position, const Vec3& goal, double time);
  void Take(std::optional<std::vector<Vec3>> path, const Vec3& position, double time);

  std::shared_ptr<const PathPlanner> planner_;
  double sight_clearance_;
  double stall_time_;
  double latency_;
  std::future<std::optional<std::vector<Vec3>>> pending_;  // the search under way
  double pending_ready_ = 0.0;                             // when its path is taken [s]
  Vec3 pending_from_ = Vec3::Zero();                       // where it was asked from
  std::vector<Vec3> path_;
  Vec3 planned_goal_ = Vec3::Constant(1e300);
  int next_ = 0;  // index of the current target waypoint in path_
  int plans_ = 0;
  double best_remaining_ = 1e300;                    // smallest remaining path length seen [m]
  double best_time_ = 0.0;                           // when it was seen [s]
  double last_plan_time_ = -1e300;                   // [s]
  static constexpr double kMinReplanInterval = 1.0;  // [s]
};

}  // namespace swarmpc
