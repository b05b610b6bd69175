#include "detour_yield.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <optional>

namespace swarmpc::internal {
namespace {

constexpr double kProgress = 0.3;  // [m] that counts as progress
constexpr double kReached = 0.2;   // [m] a waypoint this close is passed
constexpr int kRetreatLead = 5;    // trail points the retreat target runs ahead (≈ 1 m)
constexpr double kPressGap = 1.0;  // [s] a press interrupted this long starts afresh

double ScaledDistance(const Vec3& a, const Vec3& b, double z_scale) {
  const Vec3 d = a - b;
  return Vec3(d.x(), d.y(), d.z() / z_scale).norm();
}

}  // namespace

Vec3 DetourYield::Adjust(int self, const Vec3& p, const Vec3& goal, const Vec3& target, double time,
                         const std::vector<YieldNeighbor>& neighbors) {
  const double dist = (p - goal).norm();
  if (mode_ == Mode::kRetreat) {
    if (Yielding(p, time, neighbors)) return RetreatTarget(p);
    // Done: the trail now ends here.
    if (away_) back_ = trail_size_;  // off the trail: start a new one
    trail_size_ -= back_;
    trail_head_ = (trail_head_ - back_ + kTrailPoints) % kTrailPoints;
    mode_ = Mode::kNormal;
    Progressed(dist, time);
  }
  if (mode_ == Mode::kMakeWay) {
    if (time < aside_until_) return aside_;
    mode_ = Mode::kNormal;
    press_start_ = -1.0;
  }
  Record(p);
  if (mode_ == Mode::kDetour) {
    const std::optional<Vec3> waypoint = DetourTarget(p, time);
    if (waypoint && mode_ == Mode::kDetour) return *waypoint;
    // The goal in sight, or stuck on the detour too: then yield, else wait.
    if (!waypoint && StartRetreat(self, p, neighbors, time)) return RetreatTarget(p);
    mode_ = Mode::kNormal;
    Progressed(dist, time);
    return target;
  }
  if (dist < kNearGoal) {
    Progressed(dist, time);
    return MakeWay(p, time, neighbors) ? aside_ : target;
  }
  press_start_ = -1.0;
  if (dist < best_dist_ - kProgress) {
    Progressed(dist, time);
    return target;
  }
  if (time - best_time_ < kStallTime) return target;
  // Stalled: detour, else yield, else wait another kStallTime.
  if (PlanDetour(p, goal, neighbors)) {
    mode_ = Mode::kDetour;
    best_remaining_ = 1e300;
    best_time_ = time;
    return DetourTarget(p, time).value_or(target);  // never stuck on its first step
  }
  if (StartRetreat(self, p, neighbors, time)) return RetreatTarget(p);
  best_time_ = time;
  return target;
}

void DetourYield::Record(const Vec3& p) {
  if (trail_size_ > 0 && (p - trail_[static_cast<size_t>(trail_head_)]).norm() < kTrailStep) {
    return;
  }
  // Loop erasure: back near an older point, the trail since then is dropped, so that it stays
  // the way back however long the drone jostles in one place. O(kTrailPoints).
  for (int k = trail_size_ - 1; k >= 1; --k) {
    if ((p - TrailPoint(k)).norm() < kTrailStep) {
      trail_size_ -= k;
      trail_head_ = (trail_head_ - k + kTrailPoints) % kTrailPoints;
      return;
    }
  }
  if (trail_size_ > 0) trail_head_ = (trail_head_ + 1) % kTrailPoints;
  trail_[static_cast<size_t>(trail_head_)] = p;
  trail_size_ = std::min(trail_size_ + 1, kTrailPoints);
}

bool DetourYield::PlanDetour(const Vec3& p, const Vec3& goal,
                             const std::vector<YieldNeighbor>& neighbors) {
  if (!options_.planner) return false;
  keep_outs_.clear();
  for (const YieldNeighbor& nb : neighbors) {
    if (nb.velocity.norm() >= kStillSpeed) continue;
    // Shrunk to just short of this drone, so that the start is outside (noise, tracking error).
    const double radius =
        std::min(options_.keep_out_radius, ScaledDistance(p, nb.position, options_.z_scale) - 0.01);
    if (radius > 0.0) keep_outs_.push_back({nb.position, radius, options_.z_scale});
  }
  if (keep_outs_.empty()) return false;  // held up by moving drones: they will pass
  std::optional<std::vector<Vec3>> path =
      options_.planner->Plan(p, goal, keep_outs_, options_.max_expanded_cells, nullptr);
  if (!path || path->size() < 3) return false;  // none, or straight (nothing to go around)
  path_ = std::move(*path);
  next_ = 1;
  ++detours_;
  return true;
}

std::optional<Vec3> DetourYield::DetourTarget(const Vec3& p, double time) {
  // The furthest waypoint in sight: O(W) segment tests for W waypoints.
  const int last = static_cast<int>(path_.size()) - 1;
  for (int i = last; i > next_; --i) {
    if (options_.planner->SegmentClear(p, path_[static_cast<size_t>(i)], options_.sight_clearance,
                                       keep_outs_)) {
      next_ = i;
      break;
    }
  }
  if (next_ < last && (p - path_[static_cast<size_t>(next_)]).norm() < kReached) ++next_;
  if (next_ == last) {  // the goal is in sight: the corridors take it from here
    mode_ = Mode::kNormal;
    return path_.back();
  }
  double remaining = (path_[static_cast<size_t>(next_)] - p).norm();
  for (int i = next_; i < last; ++i) {
    remaining += (path_[static_cast<size_t>(i) + 1] - path_[static_cast<size_t>(i)]).norm();
  }
  if (remaining < best_remaining_ - kProgress) {
    best_remaining_ = remaining;
    best_time_ = time;
  } else if (time - best_time_ > kStallTime) {
    return std::nullopt;  // stuck on the detour too
  }
  return path_[static_cast<size_t>(next_)];
}

bool DetourYield::StartRetreat(
    int self, const Vec3& p, const std::vector<YieldNeighbor>& neighbors,
    double time) {  // The nearest still neighbour of higher priority within reach.
  const YieldNeighbor* blocker = nullptr;
  for (const YieldNeighbor& nb : neighbors) {
    const bool parked = (nb.position - nb.goal).norm() < kNearGoal;
    if (nb.id < self && !parked && nb.velocity.norm() < kStillSpeed &&
        (nb.position - p).norm() < kYieldRadius &&
        (blocker == nullptr || (nb.position - p).norm() < (blocker->position - p).norm())) {
      blocker = &nb;
    }
  }
  if (blocker == nullptr) return false;
  mode_ = Mode::kRetreat;
  back_ = 0;
  // Back along the trail to the first point kYieldDistance away (or its oldest).
  back_steps_ = 0;
  while (back_steps_ < trail_size_ - 1 && (TrailPoint(back_steps_) - p).norm() < kYieldDistance) {
    ++back_steps_;
  }
  // A trail shorter than half the distance (used up by earlier yields): straight away from the
  // blocker instead, kept in the bounds.
  away_ = (TrailPoint(back_steps_) - p).norm() < 0.5 * kYieldDistance;
  if (away_) {
    const Vec3 off = p - blocker->position;
    away_target_ =
        p + kYieldDistance * (off.norm() > 1e-6 ? Vec3(off.normalized()) : Vec3::UnitX());
    if (options_.planner) {
      away_target_ = away_target_.cwiseMax(options_.planner->bounds_min())
                         .cwiseMin(options_.planner->bounds_max());
    }
  }
  yield_start_ = time;
  blocker_ = blocker->id;
  blocker_at_ = blocker->position;
  ++yields_;
  return true;
}

bool DetourYield::Yielding(const Vec3& p, double time,
                           const std::vector<YieldNeighbor>& neighbors) const {
  // Back off for kYieldTime; hold on (up to kMaxYieldTime) while the drone yielded to is still
  // near and has not passed, only when it moves (a drone parked at its goal never passes).
  const double held = time - yield_start_;
  if (held < kYieldTime) return true;
  if (held >= kMaxYieldTime) return false;
  for (const YieldNeighbor& nb : neighbors) {
    if (nb.id != blocker_) continue;
    return nb.velocity.norm() >= kStillSpeed && (nb.position - p).norm() < kYieldRadius &&
           (nb.position - blocker_at_).norm() < kPassed;
  }
  return false;  // out of sight: gone
}

Vec3 DetourYield::RetreatTarget(const Vec3& p) {
  if (away_) return away_target_;
  while (back_ < back_steps_ && (p - TrailPoint(back_ + 1)).norm() < kReached) ++back_;
  return TrailPoint(std::min(back_ + kRetreatLead, back_steps_));
}

bool DetourYield::MakeWay(const Vec3& p, double time, const std::vector<YieldNeighbor>& neighbors) {
  const YieldNeighbor* presser = nullptr;
  for (const YieldNeighbor& nb : neighbors) {
    const Vec3 way = nb.goal - nb.position;
    // Slow rather than still: a drone that is held up jostles against its corridors.
    if (way.norm() < kNearGoal || nb.velocity.norm() >= kPressSpeed) continue;
    const double gap = ScaledDistance(p, nb.position, options_.z_scale);
    if (gap >= 1.5 * options_.keep_out_radius) continue;
    if (way.dot(p - nb.position) <= 0.0) continue;  // not in its way
    // Only the parked drone nearest to it makes way (as far as this drone sees).
    bool nearest = true;
    for (const YieldNeighbor& other : neighbors) {
      if (other.id != nb.id && (other.position - other.goal).norm() < kNearGoal &&
          ScaledDistance(other.position, nb.position, options_.z_scale) < gap) {
        nearest = false;
        break;
      }
    }
    if (!nearest) continue;
    presser = &nb;
    break;
  }
  if (presser == nullptr) {
    if (time - last_press_ > kPressGap) press_start_ = -1.0;
    return false;
  }
  if (press_start_ < 0.0) press_start_ = time;
  last_press_ = time;
  if (time - press_start_ < kPressTime || !options_.planner) return false;
  // Candidates: ± two directions perpendicular to the presser's line to its goal.
  const Vec3 a0 = presser->position, a1 = presser->goal;
  const Vec3 u = (a1 - a0).normalized();
  Vec3 side = u.cross(Vec3::UnitZ());
  if (side.norm() < 0.1) side = u.cross(Vec3::UnitX());
  side.normalize();
  const Vec3 other = u.cross(side);
  const double step = options_.keep_out_radius;
  const Vec3& lo = options_.planner->bounds_min();
  const Vec3& hi = options_.planner->bounds_max();
  double best = -1.0;
  for (const Vec3& dir : {side, Vec3(-side), other, Vec3(-other)}) {
    const Vec3 c = p + step * dir;
    if ((c.array() < lo.array()).any() || (c.array() > hi.array()).any()) continue;
    if (!options_.planner->SegmentClear(p, c, options_.sight_clearance)) continue;
    // Distance to the presser's line segment, and to every other neighbour: O(K).
    const double t = std::clamp((c - a0).dot(a1 - a0) / (a1 - a0).squaredNorm(), 0.0, 1.0);
    double score = ScaledDistance(c, a0 + t * (a1 - a0), options_.z_scale);
    for (const YieldNeighbor& nb : neighbors) {
      if (nb.id != presser->id) {
        score = std::min(score, ScaledDistance(c, nb.position, options_.z_scale));
      }
    }
    if (score > best) {
      best = score;
      aside_ = c;
    }
  }
  if (best < 0.0) return false;
  mode_ = Mode::kMakeWay;
  aside_until_ = time + kYieldTime;
  ++make_ways_;
  return true;
}

}  // namespace swarmpc::internal
