#include "swarmpc/geometry/polytope.h"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <sstream>
#include <stdexcept>
#include <string>
#include <utility>

#include "swarmpc/common/check.h"

namespace swarmpc {
namespace {

// Feasibility tolerance relative to the scale s = max(1, max|b|) (see the class comment).
constexpr double kRelativeTolerance = 1e-9;
// Vertex merging, face membership and minimum thickness, as a multiple of the tolerance.
constexpr double kMergeFactor = 1e3;
// Triples of unit normals with |det| below this are treated as not meeting in a point.
constexpr double kMinTripleDeterminant = 1e-10;
// Directions d with A d ≤ kRecessionTolerance (unit d, unit rows) count as recession rays.
constexpr double kRecessionTolerance = 1e-9;

std::optional<Polytope> Fail(std::string* error, const std::string& message) {
  if (error != nullptr) *error = message;
  return std::nullopt;
}

std::string Format(const Vec3& v) {
  std::ostringstream out;
  // + 0.0 turns −0 into 0 for readable messages.
  out << "(" << v.x() + 0.0 << ", " << v.y() + 0.0 << ", " << v.z() + 0.0 << ")";
  return out.str();
}

double Scale(const Eigen::VectorXd& b) {
  return std::max(1.0, b.size() > 0 ? b.cwiseAbs().maxCoeff() : 0.0);
}

// Returns a unit recession direction d ≠ 0 with A d ≤ 0 (within tolerance) if {d : A d ≤ 0} is
// not {0}; nullopt when the polytope is bounded. Rows of A are unit vectors.
//  - rank(A) < 3: the cone contains the line through the null vector of A.
//  - rank(A) = 3: the cone is pointed, so if it is not {0} it has an extreme ray, and an extreme
//    ray of a 3D cone lies on two linearly independent planes a_i·d = 0, a_j·d = 0, i.e. along
//    ±(a_i × a_j). Testing all pairs is therefore exact. O(m³).
std::optional<Vec3> RecessionDirection(const Eigen::MatrixX3d& A) {
  const Mat3 gram = A.transpose() * A;
  Eigen::SelfAdjointEigenSolver<Mat3> eigen;
  eigen.computeDirect(gram);  // eigenvalues ascending; trace(gram) = m
  if (eigen.eigenvalues()(0) <= 1e-10 * static_cast<double>(A.rows())) {
    return Vec3(eigen.eigenvectors().col(0).normalized());
  }
  const Eigen::Index m = A.rows();
  for (Eigen::Index i = 0; i < m; ++i) {
    for (Eigen::Index j = i + 1; j < m; ++j) {
      const Vec3 cross = A.row(i).transpose().cross(A.row(j).transpose());
      const double norm = cross.norm();
      if (norm < 1e-9) continue;  // parallel or anti-parallel rows
      const Vec3 d = cross / norm;
      for (const double sign : {1.0, -1.0}) {
        if ((A * (sign * d)).maxCoeff() <= kRecessionTolerance) return Vec3(sign * d);
      }
    }
  }
  return std::nullopt;
}

}  // namespace

std::optional<Polytope> Polytope::FromHalfspaces(const Eigen::MatrixX3d& A,
                                                 const Eigen::VectorXd& b, std::string* error) {
  const Eigen::Index m = A.rows();
  if (b.size() != m) {
    return Fail(error, "Polytope: A has " + std::to_string(m) + " rows but b has " +
                           std::to_string(b.size()) + " entries");
  }
  if (m < 4) {
    return Fail(error, "Polytope: a bounded polytope in 3D needs at least 4 half-spaces, got " +
                           std::to_string(m));
  }
  Polytope polytope;
  polytope.A_ = A;
  polytope.b_ = b;
  for (Eigen::Index i = 0; i < m; ++i) {
    if (!A.row(i).allFinite() || !std::isfinite(b(i))) {
      return Fail(error, "Polytope: row " + std::to_string(i) + " of A or b is not finite");
    }
    const double norm = A.row(i).norm();
    if (!(norm > 0.0)) {
      return Fail(error, "Polytope: row " + std::to_string(i) + " of A is zero");
    }
    polytope.A_.row(i) /= norm;
    polytope.b_(i) /= norm;
  }
  if (const std::optional<Vec3> ray = RecessionDirection(polytope.A_)) {
    return Fail(error, "Polytope: unbounded, it extends to infinity along " + Format(*ray));
  }
  const double scale = Scale(polytope.b_);
  polytope.tolerance_ = kRelativeTolerance * scale;
  polytope.ComputeVertices(polytope.tolerance_);
  if (polytope.vertices_.empty()) {
    return Fail(error,
                "Polytope: empty, no point satisfies all " + std::to_string(m) + " half-spaces");
  }
  // The vertex centroid is a strict convex combination of all vertices, so it is interior iff
  // the polytope is full-dimensional.
  Vec3 centroid = Vec3::Zero();
  for (const Vec3& v : polytope.vertices_) centroid += v;
  centroid /= static_cast<double>(polytope.vertices_.size());
  const double depth = -(polytope.A_ * centroid - polytope.b_).maxCoeff();
  if (!(depth > kMergeFactor * polytope.tolerance_)) {
    std::ostringstream message;
    message << "Polytope: no interior, the set is flat (thickness below "
            << kMergeFactor * polytope.tolerance_ << " m; " << polytope.vertices_.size()
            << " vertices) or empty";
    return Fail(error, message.str());
  }
  return polytope;
}

void Polytope::ComputeVertices(double tol) {
  const Eigen::Index m = A_.rows();
  const double merge_tol = kMergeFactor * tol;
  vertices_.clear();
  std::vector<double> conditioning;  // |det| of the triple each vertex was computed from
  for (Eigen::Index i = 0; i < m; ++i) {
    const Vec3 ai = A_.row(i).transpose();
    for (Eigen::Index j = i + 1; j < m; ++j) {
      const Vec3 aj = A_.row(j).transpose();
      const Vec3 aj_x_ai = aj.cross(ai);
      for (Eigen::Index k = j + 1; k < m; ++k) {
        const Vec3 ak = A_.row(k).transpose();
        const Vec3 aj_x_ak = aj.cross(ak);
        const double det = ai.dot(aj_x_ak);
        if (std::abs(det) < kMinTripleDeterminant) continue;
        // Cramer's rule for [ai; aj; ak] v = [bi; bj; bk].
        const Vec3 v = (b_(i) * aj_x_ak + b_(j) * ak.cross(ai) + b_(k) * (-aj_x_ai)) / det;
        if ((A_ * v - b_).maxCoeff() > tol) continue;
        bool duplicate = false;
        for (std::size_t n = 0; n < vertices_.size(); ++n) {
          if ((vertices_[n] - v).norm() <= merge_tol) {
            duplicate = true;
            // Keep the copy from the best-conditioned triple.
            if (std::abs(det) > conditioning[n]) {
              vertices_[n] = v;
              conditioning[n] = std::abs(det);
            }
            break;
          }
        }
        if (!duplicate) {
          vertices_.push_back(v);
          conditioning.push_back(std::abs(det));
        }
      }
    }
  }

  faces_.assign(static_cast<std::size_t>(m), {});
  for (Eigen::Index i = 0; i < m; ++i) {
    const Vec3 normal = A_.row(i).transpose();
    std::vector<int> face;
    Vec3 face_center = Vec3::Zero();
    for (std::size_t n = 0; n < vertices_.size(); ++n) {
      if (std::abs(normal.dot(vertices_[n]) - b_(i)) <= merge_tol) {
        face.push_back(static_cast<int>(n));
        face_center += vertices_[n];
      }
    }
    if (face.size() < 3) continue;  // redundant row, or touches only an edge or a vertex
    face_center /= static_cast<double>(face.size());
    // Right-handed in-plane basis (u, w, normal): increasing angle is counter-clockwise seen
    // from outside, i.e. from the tip of the outward normal.
    Vec3 u = normal.unitOrthogonal();
    const Vec3 w = normal.cross(u);
    std::vector<std::pair<double, int>> by_angle;
    by_angle.reserve(face.size());
    for (const int n : face) {
      const Vec3 r = vertices_[static_cast<std::size_t>(n)] - face_center;
      by_angle.emplace_back(std::atan2(r.dot(w), r.dot(u)), n);
    }
    std::sort(by_angle.begin(), by_angle.end());
    for (std::size_t n = 0; n < face.size(); ++n) face[n] = by_angle[n].second;
    faces_[static_cast<std::size_t>(i)] = std::move(face);
  }

  edges_.clear();
  edge_begin_.assign(static_cast<std::size_t>(m) + 1, 0);
  for (Eigen::Index i = 0; i < m; ++i) {
    const Vec3 normal = A_.row(i).transpose();
    const std::vector<int>& face = faces_[static_cast<std::size_t>(i)];
    for (std::size_t k = 0; k < face.size(); ++k) {
      Edge edge;
      edge.start = vertices_[static_cast<std::size_t>(face[k])];
      edge.direction =
          vertices_[static_cast<std::size_t>(face[(k + 1) % face.size()])] - edge.start;
      // Counter-clockwise about the outward normal, so normal × direction points inwards.
      edge.inward = normal.cross(edge.direction).normalized();
      edge.inv_length_sq = 1.0 / edge.direction.squaredNorm();
      edges_.push_back(edge);
    }
    edge_begin_[static_cast<std::size_t>(i) + 1] = static_cast<int>(edges_.size());
  }

  if (vertices_.empty()) {
    center_ = Vec3::Zero();
    bounding_radius_ = 0.0;
    return;
  }
  // Enclosing sphere: centred at the vertex centroid or at the bounding-box centre, whichever
  // gives the smaller radius (exact for boxes and regular prisms, not minimal in general).
  Vec3 lower = vertices_.front(), upper = vertices_.front(), centroid = Vec3::Zero();
  for (const Vec3& v : vertices_) {
    lower = lower.cwiseMin(v);
    upper = upper.cwiseMax(v);
    centroid += v;
  }
  centroid /= static_cast<double>(vertices_.size());
  const Vec3 box_center = 0.5 * (lower + upper);
  double centroid_radius = 0.0, box_radius = 0.0;
  for (const Vec3& v : vertices_) {
    centroid_radius = std::max(centroid_radius, (v - centroid).norm());
    box_radius = std::max(box_radius, (v - box_center).norm());
  }
  center_ = centroid_radius <= box_radius ? centroid : box_center;
  bounding_radius_ = std::min(centroid_radius, box_radius);
}

Polytope Polytope::Box(const Vec3& center, const Vec3& size, double yaw) {
  if (!center.allFinite() || !size.allFinite() || !std::isfinite(yaw) ||
      !(size.array() > 0.0).all()) {
    throw std::invalid_argument(
        "Polytope::Box: size must be > 0 and all arguments finite, got "
        "size " +
        Format(size));
  }
  const double c = std::cos(yaw), s = std::sin(yaw);
  const Vec3 axes[3] = {Vec3(c, s, 0.0), Vec3(-s, c, 0.0), Vec3::UnitZ()};
  Eigen::MatrixX3d A(6, 3);
  Eigen::VectorXd b(6);
  for (int k = 0; k < 3; ++k) {
    const double offset = axes[k].dot(center);
    A.row(2 * k) = axes[k].transpose();
    b(2 * k) = offset + 0.5 * size(k);
    A.row(2 * k + 1) = -axes[k].transpose();
    b(2 * k + 1) = -offset + 0.5 * size(k);
  }
  std::string error;
  std::optional<Polytope> box = FromHalfspaces(A, b, &error);
  if (!box) throw std::invalid_argument("Polytope::Box: " + error);
  return *std::move(box);
}

Polytope Polytope::Prism(int sides, double radius, double half_height, const Vec3& center,
                         double yaw) {
  if (sides < 3 || !(std::isfinite(radius) && radius > 0.0) ||
      !(std::isfinite(half_height) && half_height > 0.0) || !center.allFinite() ||
      !std::isfinite(yaw)) {
    throw std::invalid_argument(
        "Polytope::Prism: needs sides >= 3, radius > 0, half_height > 0, finite arguments; got " +
        std::to_string(sides) + " sides, radius " + std::to_string(radius) + ", half height " +
        std::to_string(half_height));
  }
  Eigen::MatrixX3d A(sides + 2, 3);
  Eigen::VectorXd b(sides + 2);
  const double apothem = radius * std::cos(std::numbers::pi / sides);
  for (int k = 0; k < sides; ++k) {
    const double angle = yaw + 2.0 * std::numbers::pi * (k + 0.5) / sides;
    const Vec3 normal(std::cos(angle), std::sin(angle), 0.0);
    A.row(k) = normal.transpose();
    b(k) = normal.dot(center) + apothem;
  }
  A.row(sides) = Vec3::UnitZ().transpose();
  b(sides) = center.z() + half_height;
  A.row(sides + 1) = -Vec3::UnitZ().transpose();
  b(sides + 1) = -center.z() + half_height;
  std::string error;
  std::optional<Polytope> prism = FromHalfspaces(A, b, &error);
  if (!prism) throw std::invalid_argument("Polytope::Prism: " + error);
  return *std::move(prism);
}

std::optional<Polytope> Polytope::ConvexHull(const std::vector<Vec3>& points, std::string* error) {
  const std::size_t n = points.size();
  if (n < 4) {
    return Fail(error, "Polytope::ConvexHull: needs at least 4 points, got " + std::to_string(n));
  }
  double scale = 1.0;
  for (std::size_t i = 0; i < n; ++i) {
    if (!points[i].allFinite()) {
      return Fail(error, "Polytope::ConvexHull: point " + std::to_string(i) + " is not finite");
    }
    scale = std::max(scale, points[i].cwiseAbs().maxCoeff());
  }
  const double tol = kRelativeTolerance * scale;
  const double degenerate_tol = kMergeFactor * tol;

  // Affine independence, as the initial simplex of quickhull: the farthest point from p0, the
  // farthest from that line, the farthest from that plane.
  const Vec3& p0 = points[0];
  std::size_t i1 = 0;
  for (std::size_t i = 1; i < n; ++i) {
    if ((points[i] - p0).norm() > (points[i1] - p0).norm()) i1 = i;
  }
  const double spread = (points[i1] - p0).norm();
  if (!(spread > degenerate_tol)) {
    return Fail(error, "Polytope::ConvexHull: degenerate, all points coincide");
  }
  const Vec3 axis = (points[i1] - p0) / spread;
  std::size_t i2 = 0;
  double line_distance = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    const double d = (points[i] - p0).cross(axis).norm();
    if (d > line_distance) {
      line_distance = d;
      i2 = i;
    }
  }
  if (!(line_distance > degenerate_tol)) {
    return Fail(error, "Polytope::ConvexHull: degenerate, all points are collinear");
  }
  const Vec3 plane_normal = axis.cross(points[i2] - p0).normalized();
  double plane_distance = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    plane_distance = std::max(plane_distance, std::abs(plane_normal.dot(points[i] - p0)));
  }
  if (!(plane_distance > degenerate_tol)) {
    return Fail(error, "Polytope::ConvexHull: degenerate, all points are coplanar");
  }

  std::vector<Vec3> normals;
  std::vector<double> offsets;
  for (std::size_t i = 0; i < n; ++i) {
    for (std::size_t j = i + 1; j < n; ++j) {
      for (std::size_t k = j + 1; k < n; ++k) {
        Vec3 normal = (points[j] - points[i]).cross(points[k] - points[i]);
        const double norm = normal.norm();
        if (norm <= 1e-12 * scale * scale) continue;  // (nearly) collinear triple
        normal /= norm;
        double offset = normal.dot(points[i]);
        double lowest = 0.0, highest = 0.0;
        for (const Vec3& p : points) {
          const double s = normal.dot(p) - offset;
          lowest = std::min(lowest, s);
          highest = std::max(highest, s);
        }
        if (highest <= tol) {
          // All points below: already outward.
        } else if (lowest >= -tol) {
          normal = -normal;
          offset = -offset;
        } else {
          continue;  // points on both sides: not a supporting plane
        }
        bool duplicate = false;
        for (std::size_t f = 0; f < normals.size() && !duplicate; ++f) {
          duplicate = normals[f].dot(normal) >= 1.0 - 1e-12 && std::abs(offsets[f] - offset) <= tol;
        }
        if (!duplicate) {
          normals.push_back(normal);
          offsets.push_back(offset);
        }
      }
    }
  }
  Eigen::MatrixX3d A(static_cast<Eigen::Index>(normals.size()), 3);
  Eigen::VectorXd b(static_cast<Eigen::Index>(normals.size()));
  for (std::size_t f = 0; f < normals.size(); ++f) {
    A.row(static_cast<Eigen::Index>(f)) = normals[f].transpose();
    b(static_cast<Eigen::Index>(f)) = offsets[f];
  }
  std::string hull_error;
  std::optional<Polytope> hull = FromHalfspaces(A, b, &hull_error);
  if (!hull) return Fail(error, "Polytope::ConvexHull: " + hull_error);
  return hull;
}

bool Polytope::Contains(const Vec3& p, double margin) const {
  for (Eigen::Index i = 0; i < A_.rows(); ++i) {
    if (A_.row(i).dot(p) - b_(i) > margin) return false;
  }
  return true;
}

double Polytope::MostViolatedRow(const Vec3& p, int* row) const {
  double violation = -std::numeric_limits<double>::infinity();
  *row = 0;
  for (Eigen::Index i = 0; i < A_.rows(); ++i) {
    const double s = A_.row(i).dot(p) - b_(i);
    if (s > violation) {
      violation = s;
      *row = static_cast<int>(i);
    }
  }
  return violation;
}

double Polytope::SignedDistance(const Vec3& p) const {
  int worst_row = 0;
  const double violation = MostViolatedRow(p, &worst_row);
  if (violation <= 0.0) return violation;  // inside: −(distance to the nearest facet plane)
  return DistanceOutside(p, worst_row, violation, nullptr);
}

Vec3 Polytope::ClosestPoint(const Vec3& p) const {
  int worst_row = 0;
  const double violation = MostViolatedRow(p, &worst_row);
  if (violation <= 0.0) return p;
  Vec3 closest;
  DistanceOutside(p, worst_row, violation, &closest);
  return closest;
}

double Polytope::DistanceOutside(const Vec3& p, int worst_row, double violation,
                                 Vec3* closest) const {
  // dist(p, P) ≥ a_i·p − b_i for every row (P lies in each half-space), so if the foot of the
  // perpendicular on the most violated plane is in P, it is the closest point.
  const Vec3 foot = p - violation * A_.row(worst_row).transpose();
  if (Contains(foot, tolerance_)) {
    if (closest != nullptr) *closest = foot;
    return violation;
  }
  // Otherwise the closest point q lies on a face i with a_i·p > b_i: p − q is in the normal
  // cone at q, a non-negative combination Σ λ_i a_i of the facets through q, and
  // |p − q|² = Σ λ_i (a_i·p − b_i) > 0 forces a positive λ_i on a violated row i. So the
  // smallest distance from p to the polygons of the violated faces is exact. Within face i the
  // same argument in 2D puts the nearest polygon point of the in-plane projection on an edge
  // whose line the projection violates (or the projection itself when it violates none).
  double best_sq = std::numeric_limits<double>::infinity();
  Vec3 best = foot;
  // The most violated face first: it is usually the nearest, and then prunes the others.
  for (Eigen::Index n = -1; n < A_.rows(); ++n) {
    if (n == worst_row) continue;
    const Eigen::Index i = n < 0 ? worst_row : n;
    const double s = A_.row(i).dot(p) - b_(i);
    if (s <= 0.0 || s * s >= best_sq) continue;  // the face is at least s away
    const int begin = edge_begin_[static_cast<std::size_t>(i)];
    const int end = edge_begin_[static_cast<std::size_t>(i) + 1];
    if (begin == end) continue;  // redundant row without a face
    const Vec3 projected = p - s * A_.row(i).transpose();
    bool inside_polygon = true;
    for (int k = begin; k < end; ++k) {
      const Edge& edge = edges_[static_cast<std::size_t>(k)];
      if ((projected - edge.start).dot(edge.inward) >= 0.0) continue;
      inside_polygon = false;
      const double t =
          std::clamp((p - edge.start).dot(edge.direction) * edge.inv_length_sq, 0.0, 1.0);
      const Vec3 nearest = edge.start + t * edge.direction;
      const double d_sq = (p - nearest).squaredNorm();
      if (d_sq < best_sq) {
        best_sq = d_sq;
        best = nearest;
      }
    }
    if (inside_polygon) {
      best_sq = s * s;
      best = projected;
    }
  }
  // p violates a row with a face (P is the intersection of those), and every violated face is
  // searched unless a nearer point was found, so the distance is finite whenever its square can
  // be: when the largest violation squared is. (Non-finite p or huge violations give +inf.)
  SWARMPC_CHECK(std::isfinite(best_sq) || !std::isfinite(violation * violation),
                "Polytope::DistanceOutside: no nearest point found for a violation of " +
                    std::to_string(violation));
  if (closest != nullptr) *closest = best;
  return std::sqrt(best_sq);
}

Polytope Polytope::Translated(const Vec3& offset) const {
  Polytope moved = *this;
  moved.b_ += A_ * offset;
  for (Vec3& v : moved.vertices_) v += offset;
  for (Edge& edge : moved.edges_) edge.start += offset;
  moved.center_ += offset;
  moved.tolerance_ = std::max(tolerance_, kRelativeTolerance * Scale(moved.b_));
  return moved;
}

}  // namespace swarmpc
