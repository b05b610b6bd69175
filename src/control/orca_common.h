// Pieces shared by the decentralised ORCA controllers (orca_mpc.cc, orca_velocity.cc).
#pragma once

#include <algorithm>
#include <utility>
#include <vector>

#include "swarmpc/common/types.h"
#include "swarmpc/geometry/polytope.h"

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

}  // namespace swarmpc::internal
