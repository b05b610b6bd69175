// Convex polytopes in H-representation {p : A p ≤ b} (thesis (3.1)), with their vertices.
#pragma once

#include <Eigen/Core>
#include <optional>
#include <string>
#include <vector>

#include "swarmpc/common/types.h"

namespace swarmpc {

/// A bounded convex polytope P = {p ∈ ℝ³ : A p ≤ b} with unit-norm rows of A. Immutable after
/// construction; cheap to copy. Also keeps its vertices (for drawing, bounding spheres and
/// emptiness checks) and the vertex indices of each face.
///
/// Tolerances, relative to the scale s = max(1, max_i |b_i|) [m]: a point is feasible when
/// A p ≤ b + 1e-9 s (`tolerance()`); vertices closer than 1e-6 s are merged, a vertex lies on a
/// face when within 1e-6 s of its plane, and a set thinner than 1e-6 s counts as having no
/// interior.
class Polytope {
 public:
  /// From half-spaces. Rows are normalised to unit length and duplicate/redundant rows are kept.
  /// Returns nullopt and says why in `error` when the set is empty, unbounded, has no interior,
  /// a row of A is zero, an entry is not finite, or A and b disagree in size.
  /// Boundedness is decided exactly on the recession cone {d : A d ≤ 0}: it is {0} iff A has
  /// rank 3 and no extreme-ray candidate ±(a_i × a_j)/‖a_i × a_j‖ satisfies A d ≤ 1e-9.
  /// Vertices are the feasible intersections of all triples of planes. Cost O(m⁴) worst case,
  /// O(m³) typically: setup-time only.
  static std::optional<Polytope> FromHalfspaces(const Eigen::MatrixX3d& A, const Eigen::VectorXd& b,
                                                std::string* error = nullptr);
  /// Axis-aligned box of full edge lengths `size` > 0 [m], rotated by `yaw` [rad] about z.
  /// Rows in order +x', −x', +y', −y', +z, −z (x', y' the yawed axes). Throws
  /// std::invalid_argument for non-positive or non-finite arguments.
  static Polytope Box(const Vec3& center, const Vec3& size, double yaw = 0.0);
  /// Right prism whose cross-section is a regular n-gon (n ≥ 3) of circumradius `radius` in the
  /// xy-plane (first vertex at angle `yaw`), extending ±`half_height` in z about `center`.
  /// Rows: the n sides (side k between vertices k and k+1, at distance radius·cos(π/n)), then
  /// +z, −z. Throws std::invalid_argument for sides < 3 or non-positive sizes.
  static Polytope Prism(int sides, double radius, double half_height, const Vec3& center,
                        double yaw = 0.0);
  /// Convex hull of ≥ 4 affinely independent points; nullopt (and `error`) when degenerate
  /// (fewer than 4 points, non-finite, coincident, collinear or coplanar within 1e-6 s).
  /// Planes through every triple with all points on one side, parallel duplicates removed.
  /// Cost O(n⁴) in the number of points: meant for obstacle descriptions, not hot loops.
  static std::optional<Polytope> ConvexHull(const std::vector<Vec3>& points,
                                            std::string* error = nullptr);

  const Eigen::MatrixX3d& A() const { return A_; }
  const Eigen::VectorXd& b() const { return b_; }
  int num_halfspaces() const { return static_cast<int>(b_.size()); }
  const std::vector<Vec3>& vertices() const { return vertices_; }
  /// For each half-space, the indices of the vertices on it, ordered counter-clockwise seen
  /// from outside (empty for redundant rows that touch no face).
  const std::vector<std::vector<int>>& faces() const { return faces_; }
  /// Centre and radius of a sphere enclosing all vertices.
  const Vec3& center() const { return center_; }
  double bounding_radius() const { return bounding_radius_; }
  /// Feasibility tolerance 1e-9 s [m] (see the class comment).
  double tolerance() const { return tolerance_; }

  /// p ∈ P expanded by `margin` (max_i a_i·p − b_i ≤ margin).
  bool Contains(const Vec3& p, double margin = 0.0) const;
  /// Exact Euclidean distance from p to P when p is outside; minus the distance to the
  /// boundary when inside (= max_i a_i·p − b_i). O(m³) in the number of half-spaces m at worst,
  /// usually O(m). Outside, the nearest point lies on a face whose half-space p violates
  /// (possibly on that face's boundary edge or vertex), so the answer is the smallest distance
  /// to those face polygons; first the foot of the perpendicular on the most violated plane is
  /// tried, which is exact when it lies in P. Allocates nothing.
  double SignedDistance(const Vec3& p) const;
  /// Closest point of P to p (p itself when inside); ‖p − ClosestPoint(p)‖ = SignedDistance(p)
  /// outside. Allocates nothing.
  Vec3 ClosestPoint(const Vec3& p) const;
  /// The same polytope moved by `offset`.
  Polytope Translated(const Vec3& offset) const;

 private:
  Polytope() = default;
  void ComputeVertices(double tol);
  // max_i (a_i·p − b_i), and the row `row` that attains it.
  double MostViolatedRow(const Vec3& p, int* row) const;
  // Distance from p (outside, max violation `violation` at row `worst_row`) to P, and the
  // closest point when `closest` is not null.
  double DistanceOutside(const Vec3& p, int worst_row, double violation, Vec3* closest) const;

  Eigen::MatrixX3d A_;
  Eigen::VectorXd b_;
  std::vector<Vec3> vertices_;
  std::vector<std::vector<int>> faces_;
  Vec3 center_ = Vec3::Zero();
  double bounding_radius_ = 0.0;
  double tolerance_ = 0.0;
  // The face polygons flattened for the distance queries: face i has the edges
  // edges_[edge_begin_[i]] … edges_[edge_begin_[i + 1] − 1], in the order of faces_[i].
  struct Edge {
    Vec3 start;            // first vertex [m]
    Vec3 direction;        // end − start [m]
    Vec3 inward;           // unit in-plane normal pointing into the face
    double inv_length_sq;  // 1 / |direction|² [1/m²]
  };
  std::vector<Edge> edges_;
  std::vector<int> edge_begin_;
};

}  // namespace swarmpc
