// Non-cooperative moving obstacles: spheres and polytopes that follow their paths with a random
// velocity deviation and ignore the drones (docs/risk.md). Deterministic for a given seed.
#pragma once

#include <cstdint>
#include <random>
#include <vector>

#include "swarmpc/common/types.h"
#include "swarmpc/scenario/scenario.h"

namespace swarmpc {

/// The true motion of every moving obstacle of a world. Each obstacle heads for the next
/// waypoint of its path at its nominal speed (ping-pong along the path; a one-point path
/// makes it wander about the point), is pulled back toward the path segment it travels at the
/// rate 1/τ (so that it wanders about its path, not away), plus a velocity deviation d per
/// axis:
///  - Ornstein–Uhlenbeck: d ← e^{−h/τ} d + σ √(1 − e^{−2h/τ}) ξ (exact; stationary std σ);
///  - random walk: d ← d + σ √h ξ, each axis clamped to ±3σ√τ so it cannot run away;
/// ξ ~ N(0, 1) independent per obstacle, axis and step. `planar` keeps d_z = 0. The reference
/// point stays inside the world bounds shrunk by the obstacle's radius (reflected at them).
/// O(M) per step.
class MovingObstacleField {
 public:
  MovingObstacleField(const WorldSpec& world, std::uint64_t seed);

  int size() const { return static_cast<int>(specs_.size()); }
  /// Advances every obstacle by `h` seconds.
  void Step(double h);
  const Vec3& position(int m) const { return states_[static_cast<size_t>(m)].position; }
  const Vec3& velocity(int m) const { return states_[static_cast<size_t>(m)].velocity; }
  const std::vector<Vec3>& positions() const { return positions_; }
  const MovingObstacleSpec& spec(int m) const { return specs_[static_cast<size_t>(m)]; }

 private:
  struct ObstacleState {
    Vec3 position = Vec3::Zero(), velocity = Vec3::Zero(), deviation = Vec3::Zero();
    int next = 0;       // index of the waypoint it heads for
    int direction = 1;  // +1 forward along the path, −1 back
  };
  std::vector<MovingObstacleSpec> specs_;
  std::vector<ObstacleState> states_;
  std::vector<Vec3> positions_;
  Vec3 bounds_min_, bounds_max_;
  std::mt19937_64 rng_;
  std::normal_distribution<double> normal_{0.0, 1.0};
};

}  // namespace swarmpc
