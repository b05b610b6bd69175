#include "swarmpc/sim/moving_obstacles.h"

#include <algorithm>
#include <cmath>

namespace swarmpc {

MovingObstacleField::MovingObstacleField(const WorldSpec& world, std::uint64_t seed)
    : specs_(world.moving_obstacles),
      bounds_min_(world.bounds_min),
      bounds_max_(world.bounds_max),
      rng_(seed) {
  states_.resize(specs_.size());
  positions_.resize(specs_.size());
  for (size_t m = 0; m < specs_.size(); ++m) {
    states_[m].position = specs_[m].path.empty() ? Vec3::Zero() : specs_[m].path.front();
    states_[m].next = specs_[m].path.size() > 1 ? 1 : 0;
    if (specs_[m].path.size() > 1) {  // already under way at t = 0
      const Vec3 to = specs_[m].path[1] - states_[m].position;
      if (to.norm() > 1e-9) states_[m].velocity = specs_[m].speed * to.normalized();
    }
    positions_[m] = states_[m].position;
  }
}

void MovingObstacleField::Step(double h) {
  for (size_t m = 0; m < specs_.size(); ++m) {
    const MovingObstacleSpec& spec = specs_[m];
    ObstacleState& s = states_[m];
    // Nominal velocity: toward the next waypoint; switch waypoints within a step's travel.
    Vec3 nominal = Vec3::Zero();
    const int n_path = static_cast<int>(spec.path.size());
    if (n_path > 1) {
      // The waypoint counts as reached within 0.3 m or once the obstacle is past it along its
      // segment (a deviation may keep it from ever passing within a few centimetres).
      auto along_segment = [&](Vec3* from, Vec3* seg) {
        *from = spec.path[static_cast<size_t>(s.next - s.direction)];
        *seg = spec.path[static_cast<size_t>(s.next)] - *from;
        const double len2 = seg->squaredNorm();
        return len2 > 1e-12 ? (s.position - *from).dot(*seg) / len2 : 1.0;
      };
      Vec3 from, seg;
      double along = along_segment(&from, &seg);
      if ((spec.path[static_cast<size_t>(s.next)] - s.position).norm() < 0.3 || along >= 1.0) {
        if (s.next + s.direction < 0 || s.next + s.direction >= n_path) s.direction = -s.direction;
        s.next += s.direction;
        along = along_segment(&from, &seg);
      }
      const Vec3 to = spec.path[static_cast<size_t>(s.next)] - s.position;
      if (to.norm() > 1e-9) nominal = spec.speed * to.normalized();
      // Pulled back toward the segment it travels (rate 1/τ), so deviations stay local.
      nominal += (from + std::clamp(along, 0.0, 1.0) * seg - s.position) / spec.time_constant;
    } else if (n_path == 1) {
      nominal = (spec.path.front() - s.position) / std::max(spec.time_constant, h);  // drift back
    }
    // Deviation.
    switch (spec.deviation) {
      case MovingObstacleSpec::Deviation::kNone:
        s.deviation.setZero();
        break;
      case MovingObstacleSpec::Deviation::kOrnsteinUhlenbeck: {
        const double decay = std::exp(-h / spec.time_constant);
        const double spread = spec.sigma * std::sqrt(1.0 - decay * decay);
        for (int k = 0; k < 3; ++k)
          s.deviation[k] = decay * s.deviation[k] + spread * normal_(rng_);
        break;
      }
      case MovingObstacleSpec::Deviation::kRandomWalk: {
        const double step = spec.sigma * std::sqrt(h);
        const double cap = 3.0 * spec.sigma * std::sqrt(spec.time_constant);
        for (int k = 0; k < 3; ++k) {
          s.deviation[k] = std::clamp(s.deviation[k] + step * normal_(rng_), -cap, cap);
        }
        break;
      }
    }
    if (spec.planar) s.deviation.z() = 0.0;
    s.velocity = nominal + s.deviation;
    s.position += h * s.velocity;
    // Reflect at the bounds shrunk by the radius (never narrower than a point).
    for (int k = 0; k < 3; ++k) {
      const double lo =
          std::min(bounds_min_[k] + spec.radius, 0.5 * (bounds_min_[k] + bounds_max_[k]));
      const double hi = std::max(bounds_max_[k] - spec.radius, lo);
      if (s.position[k] < lo || s.position[k] > hi) {
        s.position[k] = std::clamp(s.position[k], lo, hi);
        s.deviation[k] = -s.deviation[k];
        s.velocity[k] = 0.0;
      }
    }
    positions_[m] = s.position;
  }
}

}  // namespace swarmpc
