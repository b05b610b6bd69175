#include "swarmpc/control/path_follower.h"

#include <utility>

namespace swarmpc {

PathFollower::PathFollower(std::shared_ptr<const PathPlanner> planner, double sight_clearance,
                           double stall_time, double latency)
    : planner_(std::move(planner)),
      sight_clearance_(sight_clearance),
      stall_time_(stall_time),
      latency_(latency) {}

PathFollower::~PathFollower() {
  if (pending_.valid()) pending_.wait();  // the search holds no reference to this follower
}

void PathFollower::Replan(const Vec3& position, const Vec3& goal, double time) {
  // A search costs milliseconds (up to ~0.1 s when it fails over the whole grid): at most one
  // per `kMinReplanInterval` unless the goal changed.
  const bool new_goal = (goal - planned_goal_).norm() > 1e-9;
  if (!new_goal && time - last_plan_time_ < kMinReplanInterval) return;
  if (pending_.valid()) return;  // one search at a time
  last_plan_time_ = time;
  ++plans_;
  planned_goal_ = goal;
  if (latency_ <= 0.0) {
    Take(planner_->Plan(position, goal), position, time);
    return;
  }
  // By value: the planner is immutable and thread-safe, the rest is copied.
  pending_ = std::async(std::launch::async, [planner = planner_, position, goal] {
    return planner->Plan(position, goal);
  });
  pending_ready_ = time + latency_;
  pending_from_ = position;
}

void PathFollower::Take(std::optional<std::vector<Vec3>> path, const Vec3& position, double time) {
  // No path (the goal is walled in): head for the goal and let the local controller hold the
  // drone off the obstacles.
  path_ = path ? std::move(*path) : std::vector<Vec3>{position, planned_goal_};
  next_ = 1;
  best_remaining_ = 1e300;
  best_time_ = time;
}

Vec3 PathFollower::Target(const Vec3& position, const Vec3& goal, double time) {
  if (!planner_ || !planner_->has_obstacles()) return goal;
  if (pending_.valid() && time >= pending_ready_ - 1e-9) Take(pending_.get(), pending_from_, time);
  if (path_.empty() || (goal - planned_goal_).norm() > 1e-9) Replan(position, goal, time);
  if (path_.empty()) return goal;  // the first search is under way
  // The furthest waypoint in sight, never going back along the path. O(path length ×
  // obstacles) segment tests; paths after shortcutting have a handful of waypoints.
  int visible = planner_->FurthestVisible(path_, position, next_, sight_clearance_);
  if (visible == next_ && !planner_->SegmentClear(position, path_[next_], sight_clearance_)) {
    Replan(position, goal, time);  // pushed off the path (the path may change size)
    visible = planner_->FurthestVisible(path_, position, next_, sight_clearance_);
  }
  const int last = static_cast<int>(path_.size()) - 1;  // a path has ≥ 2 waypoints
  next_ = std::min(std::max(next_, visible), last);
  // Progress: the remaining length along the path from here.
  double remaining = (path_[next_] - position).norm();
  for (int i = next_; i < last; ++i) remaining += (path_[i + 1] - path_[i]).norm();
  if (remaining < best_remaining_ - 0.25) {
    best_remaining_ = remaining;
    best_time_ = time;
  } else if (time - best_time_ > stall_time_ && next_ < last) {
    Replan(position, goal, time);  // stuck (e.g. held up by neighbours): try again from here
  }
  return path_[next_];
}

}  // namespace swarmpc
