#include "swarmpc/sim/safety_monitor.h"

#include <algorithm>

#include "swarmpc/sim/moving_obstacles.h"

namespace swarmpc {
namespace {

// A clearance [m] when there is something to measure it against and a step measured it (it
// starts at 1e300), else none.
std::optional<double> Measured(bool measurable, double clearance) {
  if (!measurable || clearance > 1e299) return std::nullopt;
  return clearance;
}

}  // namespace

SafetyMonitor::SafetyMonitor(const WorldSpec& world, double body_radius, int num_agents)
    : obstacles_(world.obstacles),
      moving_(world.moving_obstacles),
      radius_(body_radius),
      num_agents_(num_agents) {}

void SafetyMonitor::Check(double time, const std::vector<Vec3>& positions,
                          const std::vector<Vec3>& moving) {
  double step_agent = 1e300;
  for (int i = 0; i < num_agents_; ++i) {
    for (int j = i + 1; j < num_agents_; ++j) {
      const double gap = (positions[i] - positions[j]).norm() - 2.0 * radius_;
      step_agent = std::min(step_agent, gap);
      const auto key = std::make_pair(i, j);
      if (gap < 0.0) {
        if (agent_contacts_.insert(key).second) {
          collisions_.push_back({time, i, j, false, false, -gap});
        }
      } else {
        agent_contacts_.erase(key);
      }
    }
  }
  double step_obstacle = 1e300;
  for (int i = 0; i < num_agents_; ++i) {
    for (int m = 0; m < static_cast<int>(obstacles_.size()); ++m) {
      const Polytope& shape = obstacles_[m].shape;
      // Lower bound from the bounding sphere: skip the exact distance when it cannot lower the
      // step minimum and the drone is certainly clear.
      const double bound =
          (positions[i] - shape.center()).norm() - shape.bounding_radius() - radius_;
      const auto key = std::make_pair(i, m);
      if (bound > 0.0 && bound >= step_obstacle) {
        obstacle_contacts_.erase(key);
        continue;
      }
      const double gap = shape.SignedDistance(positions[i]) - radius_;
      step_obstacle = std::min(step_obstacle, gap);
      if (gap < 0.0) {
        if (obstacle_contacts_.insert(key).second) {
          collisions_.push_back({time, i, m, true, false, -gap});
        }
      } else {
        obstacle_contacts_.erase(key);
      }
    }
  }
  const int n_static = static_cast<int>(obstacles_.size());
  const int n_moving = std::min(static_cast<int>(moving_.size()), static_cast<int>(moving.size()));
  for (int i = 0; i < num_agents_; ++i) {
    for (int m = 0; m < n_moving; ++m) {
      const MovingObstacleSpec& spec = moving_[static_cast<size_t>(m)];
      const Vec3& center = moving[static_cast<size_t>(m)];
      const auto key = std::make_pair(i, n_static + m);
      const double gap = SignedDistance(spec, center, positions[i]) - radius_;
      step_obstacle = std::min(step_obstacle, gap);
      if (gap < 0.0) {
        if (obstacle_contacts_.insert(key).second) {
          collisions_.push_back({time, i, n_static + m, true, true, -gap});
        }
      } else {
        obstacle_contacts_.erase(key);
      }
    }
  }
  last_agent_ = step_agent;
  last_obstacle_ = step_obstacle;
  min_agent_ = std::min(min_agent_, step_agent);
  min_obstacle_ = std::min(min_obstacle_, step_obstacle);
}

std::optional<double> SafetyMonitor::min_agent_clearance() const {
  return Measured(num_agents_ >= 2, min_agent_);
}
std::optional<double> SafetyMonitor::min_obstacle_clearance() const {
  return Measured(!obstacles_.empty() || !moving_.empty(), min_obstacle_);
}
std::optional<double> SafetyMonitor::last_agent_clearance() const {
  return Measured(num_agents_ >= 2, last_agent_);
}
std::optional<double> SafetyMonitor::last_obstacle_clearance() const {
  return Measured(!obstacles_.empty() || !moving_.empty(), last_obstacle_);
}

}  // namespace swarmpc
