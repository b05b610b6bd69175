// Pieces shared by the decentralised ORCA controllers (orca_mpc.cc, orca_velocity.cc).
#pragma once

#include <algorithm>
#include <tuple>
#include <utility>
#include <vector>

#include "swarmpc/common/types.h"
#include "swarmpc/geometry/polytope.h"
#include "swarmpc/geometry/world.h"

namespace swarmpc::internal {

/// `normal` turned about the vertical by the angle with cosine `c` and sine `s`,
/// counter-clockwise seen from above. The two ORCA normals of a pair are opposite, so both
/// turn the same way relative to the pair: each drone is pushed toward its own right.
inline Vec3 TurnAboutVertical(const Vec3& normal, double c, double s) {
  return Vec3(c * normal.x() - s * normal.y(), s * normal.x() + c * normal.y(), normal.z());
}

/// The plane separating `p` from `poly`: n·q = offset with n unit, the polytope on the side
/// n·q ≤ offset. Outside: n = (p − c)/‖p − c‖ at the closest point c, offset = n·c (the
/// linearisation of the distance, a lower bound of it everywhere since it is convex); inside:
/// the face least violated, the shortest way out. Allocates nothing.
inline void SeparatingPlane(const Polytope& poly, const Vec3& p, Vec3* n, double* offset) {
  const Vec3 c = poly.ClosestPoint(p);
  const Vec3 diff = p - c;
  const double dist = diff.norm();
  if (dist > 1e-9) {
    *n = diff / dist;
    *offset = n->dot(c);
    return;
  }
  int row = 0;
  (poly.A() * p - poly.b()).maxCoeff(&row);
  *n = poly.A().row(row).transpose();
  *offset = poly.b()[row];
}

/// The plane n·q = offset (n unit) separating `p` from the moving obstacle `spec` centred at
/// `centre`, the obstacle on the side n·q ≤ offset: a sphere's tangent plane facing p (n = x
/// when p is at the centre), a polytope body's `SeparatingPlane` moved to `centre`.
inline void MovingObstaclePlane(const MovingObstacleSpec& spec, const Vec3& centre, const Vec3& p,
                                Vec3* n, double* offset) {
  if (spec.shape == MovingObstacleSpec::Shape::kSphere) {
    const Vec3 away = p - centre;
    *n = away.norm() > 1e-9 ? Vec3(away.normalized()) : Vec3::UnitX();
    *offset = n->dot(centre) + spec.radius;
  } else {
    SeparatingPlane(spec.body, p - centre, n, offset);
    *offset += n->dot(centre);
  }
}

/// (signed distance, index) of the polytopes closer to `p` than `reach` [m], nearest first, at
/// most `limit`. O(M) bounding-sphere tests plus a distance query for the candidates.
inline void NearObstacles(const std::vector<Polytope>& obstacles, const Vec3& p, double reach,
                          int limit, std::vector<std::pair<double, int>>* out) {
  out->clear();
  if (limit <= 0) return;
  for (size_t m = 0; m < obstacles.size(); ++m) {
    const Polytope& poly = obstacles[m];
    if ((poly.center() - p).norm() - poly.bounding_radius() > reach) continue;
    const double dist = poly.SignedDistance(p);
    if (dist < reach) out->emplace_back(dist, static_cast<int>(m));
  }
  std::sort(out->begin(), out->end());
  if (static_cast<int>(out->size()) > limit) out->resize(static_cast<size_t>(limit));
}

/// The K neighbours that matter most among the sensed ones: `candidates` (nearest first) are
/// ranked by their distance at closest approach within `tau` [s] if both drones kept their
/// velocities, min over t ∈ [0, τ] of ‖d + t w‖ (d = p_j − p, w = v_j − v); ties keep the
/// nearer. In a converging crowd the nearest K can all be drones flying alongside while a
/// faster one closes in from behind them. Keeps at most `k` in `candidates`. O(C log C).
template <class StateOf>
void MostThreateningFirst(const Vec3& p, const Vec3& v, double tau, int k, const StateOf& state_of,
                          std::vector<int>* candidates,
                          std::vector<std::tuple<double, int, int>>* scratch) {
  scratch->clear();  // (closest-approach distance², rank, drone index)
  for (size_t rank = 0; rank < candidates->size(); ++rank) {
    const int j = (*candidates)[rank];
    const auto& xj = state_of(j);
    const Vec3 d = xj.template segment<3>(0) - p;
    const Vec3 w = xj.template segment<3>(3) - v;
    const double ww = w.squaredNorm();
    const double t = ww > 1e-12 ? std::clamp(-d.dot(w) / ww, 0.0, tau) : 0.0;
    scratch->emplace_back((d + t * w).squaredNorm(), static_cast<int>(rank), j);
  }
  std::sort(scratch->begin(), scratch->end());  // ranks are unique: ties keep the nearer
  const size_t keep = std::min(scratch->size(), static_cast<size_t>(std::max(k, 0)));
  candidates->resize(keep);
  for (size_t n = 0; n < keep; ++n) (*candidates)[n] = std::get<2>((*scratch)[n]);
}

/// Deadlock resolution by priority, for narrow passages (a window, a gap between pillars) where
/// the right-hand bias has no room to act: drones meeting in the passage stop in front of each
/// other for good. A drone that has made no progress toward its goal for `kStallTime` while a
/// neighbour of higher priority (smaller index, which every drone knows from the broadcast) is
/// within `kYieldRadius` and nearly still, yields: for `kYieldTime` it heads for a point
/// `kYieldDistance` away from that neighbour instead of its target, then resumes. The drone of
/// highest priority in a jam never yields, so the jam clears in priority order.
class StallYield {
 public:
  static constexpr double kStallTime = 3.0;      ///< [s] without 0.3 m of progress
  static constexpr double kYieldRadius = 3.0;    ///< [m]
  static constexpr double kStillSpeed = 0.3;     ///< [m/s] "nearly still"
  static constexpr double kYieldTime = 4.0;      ///< [s]
  static constexpr double kYieldDistance = 2.5;  ///< [m]
  static constexpr double kNearGoal = 0.5;       ///< [m] a drone this close to its goal is done

  /// The target for this step: `target`, or the retreat point while yielding. `state_of(j)`
  /// gives neighbour j's broadcast state. O(K).
  template <class StateOf>
  Vec3 Adjust(int self, const Vec3& p, const Vec3& goal, const Vec3& target, double time,
              const std::vector<int>& neighbors, const StateOf& state_of) {
    if (time < yield_until_) return retreat_;
    const double dist = (p - goal).norm();
    if (dist < best_dist_ - 0.3 || dist < kNearGoal) {
      best_dist_ = dist;
      best_time_ = time;
      return target;
    }
    if (time - best_time_ < kStallTime) return target;
    for (int j : neighbors) {  // nearest first
      if (j >= self) continue;
      const auto& xj = state_of(j);
      const Vec3 away = p - xj.template segment<3>(0);
      if (away.norm() > kYieldRadius || xj.template segment<3>(3).norm() > kStillSpeed) continue;
      const Vec3 dir = away.norm() > 1e-6 ? Vec3(away.normalized()) : Vec3::UnitX();
      retreat_ = p + kYieldDistance * dir;
      yield_until_ = time + kYieldTime;
      best_time_ = yield_until_;  // progress is measured afresh after the yield
      best_dist_ = 1e300;
      return retreat_;
    }
    return target;
  }

 private:
  double best_dist_ = 1e300;  // smallest distance to the goal seen [m]
  double best_time_ = 0.0;    // when [s]
  double yield_until_ = -1e300;
  Vec3 retreat_ = Vec3::Zero();
};

}  // namespace swarmpc::internal
