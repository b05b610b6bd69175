// The exact dual of the point–polytope distance (thesis (3.3)–(3.5)): the multipliers and the
// separating half-space at a point.
#pragma once

#include <Eigen/Core>

#include "swarmpc/common/types.h"
#include "swarmpc/geometry/polytope.h"

namespace swarmpc {

/// The exact dual of the point–polytope distance problem (3.3) at a point p: the λ that attains
/// dist(p, P) = max {(G p − h)ᵀλ : λ ≥ 0, ‖Gᵀλ‖ ≤ 1} (the proof of (3.5)), and the separating
/// half-space it defines. Outside P: `normal` = Gᵀλ = (p − c)/‖p − c‖ with c the closest point,
/// λ supported on the faces active at c. Inside P (or on it): the most violated row k,
/// λ = e_k, `normal` = a_k, `distance` = max_i a_i·p − b_i ≤ 0 (minus the depth).
/// In both cases {q : normal·q ≤ offset} ⊇ P with offset = normal·c (= b_k inside), and the
/// linearisation of dist at p is dist(p) + normal·(q − p) = normal·q − offset, a lower bound of
/// dist(q) everywhere because dist is convex.
struct PolytopeDual {
  double distance = 0.0;        ///< signed distance [m]
  Vec3 normal = Vec3::UnitX();  ///< unit outward normal of the separating plane
  double offset = 0.0;          ///< the plane is normal·q = offset [m]
  Vec3 closest = Vec3::Zero();  ///< closest point of P (p itself when inside)
  Eigen::VectorXd lambda;       ///< dual multipliers, one per row of P, λ ≥ 0, ‖Gᵀλ‖ = 1
};

/// Computes `PolytopeDual` of `shape` at `p`. λ on a face is exact (1 on that row); at an edge
/// or vertex it is the least-squares nonnegative combination of the active rows' normals that
/// reproduces `normal` (exact up to rounding for a non-degenerate vertex). Allocates λ.
PolytopeDual ComputePolytopeDual(const Polytope& shape, const Vec3& p);

}  // namespace swarmpc
