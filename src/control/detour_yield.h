// Deadlock resolution of the safe-corridor MPC (docs/corridor.md, "Deadlocks"): detour around
// the drones that stand still, else yield by priority back along the own trail.
#pragma once

#include <array>
#include <memory>
#include <optional>
#include <vector>

#include "swarmpc/common/types.h"
#include "swarmpc/planning/path_planner.h"

namespace swarmpc::internal {

/// What a drone knows of one neighbour for the rule: its index, perceived motion and goal (the
/// mission is known to every drone).
struct YieldNeighbor {
  int id = -1;
  Vec3 position = Vec3::Zero(), velocity = Vec3::Zero(), goal = Vec3::Zero();
};

/// The target a drone heads for when its corridors hold it up. A drone is *stalled* when it
/// came no 0.3 m closer to its goal for `kStallTime` while more than `kNearGoal` from it. Then,
/// once per stall:
/// 1. **Detour.** It plans a path to its goal on `planner`'s grid (static obstacles) that also
///    keeps out of the downwash ellipsoid (radius `keep_out_radius`, `z_scale`) of every sensed
///    neighbour that stands still (slower than `kStillSpeed`): the drones parked at their goals
///    or waiting in a bottleneck. A bounded search (`max_expanded_cells`), so a step's time is
///    bounded. If there is such a path, it follows it (the furthest waypoint in sight) until it
///    reaches the goal's side or makes no progress along it for `kStallTime`.
/// 2. **Yield by priority** (no detour, or stuck on it): when a neighbour with a smaller index
///    stands still within `kYieldRadius`, the drone backs off along the way it came (its own
///    trail, free of obstacles when it flew it, loops erased) to its first point
///    `kYieldDistance` away (or its oldest; when that is less than half as far, straight away
///    from that neighbour instead, within the bounds) and holds there for
///    `kYieldTime`, and longer (at most `kMaxYieldTime`) while that neighbour is still within
///    `kYieldRadius` and has not moved `kPassed` from where it stood: the higher-priority drone
///    goes first through the bottleneck. Drone 0 never yields, so a standoff always has a drone
///    that keeps going. Nobody yields to a drone parked at its goal (within `kNearGoal`).
/// 3. **Make way.** A drone parked at its goal that a held-up neighbour presses on (slower than
///    `kPressSpeed`, not at its goal, within 1.5 keep-out radii, this drone on its side toward
///    its goal, and no other parked drone nearer to it) for `kPressTime` (gaps under 1 s
///    forgiven) steps aside for `kYieldTime`, off that neighbour's line to its goal: the
///    side point (1.5 keep-out radii away, perpendicular to that line) farthest from the other
///    neighbours and the line that is in the bounds and in sight. Then it returns.
/// Deterministic (no clock, no randomness); O(K) per step, plus one bounded search per stall.
class DetourYield {
 public:
  static constexpr double kStallTime = 2.0;      ///< [s] without 0.3 m of progress
  static constexpr double kStillSpeed = 0.3;     ///< [m/s] "stands still"
  static constexpr double kNearGoal = 0.3;       ///< [m] a drone this close is done
  static constexpr double kYieldRadius = 3.0;    ///< [m]
  static constexpr double kYieldDistance = 2.5;  ///< [m] back along the trail
  static constexpr double kYieldTime = 5.0;      ///< [s]
  static constexpr double kMaxYieldTime = 20.0;  ///< [s]
  static constexpr double kPassed = 1.5;         ///< [m]
  static constexpr double kPressSpeed = 0.45;    ///< [m/s] a presser is slower
  static constexpr double kPressTime = 3.0;      ///< [s] pressed this long: make way
  static constexpr double kTrailStep = 0.2;      ///< [m] between trail points
  static constexpr int kTrailPoints = 64;

  struct Options {
    std::shared_ptr<const PathPlanner> planner;  ///< the grid; null: no detours
    double keep_out_radius = 0.0;                ///< [m], z-scaled
    double z_scale = 1.0;
    double sight_clearance = 0.0;  ///< [m] from obstacles for a line of sight to a waypoint
    long max_expanded_cells = 20'000;
  };

  enum class Mode { kNormal, kDetour, kRetreat, kMakeWay };

  explicit DetourYield(Options options) : options_(std::move(options)) {}

  /// The target for this step: `target` (the path follower's), a detour waypoint or a trail
  /// point. `neighbors`: the sensed ones, any order. O(K) without a search.
  Vec3 Adjust(int self, const Vec3& p, const Vec3& goal, const Vec3& target, double time,
              const std::vector<YieldNeighbor>& neighbors);

  Mode mode() const { return mode_; }
  int detours() const { return detours_; }      ///< detour paths planned so far
  int yields() const { return yields_; }        ///< retreats so far
  int make_ways() const { return make_ways_; }  ///< steps aside so far

 private:
  void Record(const Vec3& p);
  /// The trail point k steps back from the newest (0), k < trail_size_.
  const Vec3& TrailPoint(int k) const {
    return trail_[static_cast<size_t>((trail_head_ - k + kTrailPoints) % kTrailPoints)];
  }
  bool PlanDetour(const Vec3& p, const Vec3& goal, const std::vector<YieldNeighbor>& neighbors);
  bool StartRetreat(int self, const Vec3& p, const std::vector<YieldNeighbor>& neighbors,
                    double time);
  // The waypoint to head for (mode kNormal once the goal is in sight); nullopt when no progress
  // was made along the detour for kStallTime.
  std::optional<Vec3> DetourTarget(const Vec3& p, double time);
  Vec3 RetreatTarget(const Vec3& p);
  // The parked drone's rule 3: true when it starts stepping aside (to aside_).
  bool MakeWay(const Vec3& p, double time, const std::vector<YieldNeighbor>& neighbors);
  bool Yielding(const Vec3& p, double time, const std::vector<YieldNeighbor>& neighbors) const;
  void Progressed(double dist, double time) {
    best_dist_ = dist;
    best_time_ = time;
  }

  Options options_;
  Mode mode_ = Mode::kNormal;
  double best_dist_ = 1e300;  // smallest distance to the goal seen in this mode [m]
  double best_time_ = 0.0;    // when [s]
  // The trail: the last kTrailPoints positions kTrailStep apart, a ring (oldest overwritten).
  std::array<Vec3, kTrailPoints> trail_{};
  int trail_size_ = 0, trail_head_ = 0;  // head: the newest
  // Detour: the path, the current waypoint, the keep-outs it was planned with.
  std::vector<Vec3> path_;
  std::vector<KeepOut> keep_outs_;
  int next_ = 0;
  double best_remaining_ = 1e300;
  // Retreat: the trail point headed for (steps back from the newest) and the end time.
  int back_ = 0, back_steps_ = 0;
  bool away_ = false;  // straight away from the blocker (the trail is too short)
  Vec3 away_target_ = Vec3::Zero();
  double yield_start_ = 0.0;
  int blocker_ = -1;  // the neighbour yielded to, and where it stood
  Vec3 blocker_at_ = Vec3::Zero();
  // Make way: since when pressed (< 0: not), the side point and until when.
  double press_start_ = -1.0, last_press_ = -1e300, aside_until_ = 0.0;
  Vec3 aside_ = Vec3::Zero();
  int detours_ = 0, yields_ = 0, make_ways_ = 0;
};

}  // namespace swarmpc::internal
