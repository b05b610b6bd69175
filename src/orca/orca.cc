#include "swarmpc/orca/orca.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <limits>
#include <span>

#include "swarmpc/common/check.h"

namespace swarmpc {
namespace {

// Squared sine of the angle below which two planes, or a line and a plane, count as parallel
// (RVO2-3D uses 1e-5 in single precision; 1e-10 is a sine of 1e-5, where the intersection line
// is still accurate to ~1e-11 in double).
constexpr double kParallelSq = 1e-10;
// Squared sine of the angle between d and v_rel below which v_rel counts as on the cone axis.
constexpr double kOnAxisSq = 1e-24;
// The cone formula divides by |d|² − R²; near tangency it divides by this fraction of |d|²
// instead, which bounds t by ~1e6 |v_rel|/|d| (the cone is then a half-space to 1e-6 rad).
constexpr double kMinGapFraction = 1e-12;

// A's plane wrt B for spheres: the normal and u of RVO2-3D Agent::computeNewVelocity.
struct SpherePlane {
  Vec3 normal;
  Vec3 u;
  OrcaRegion region;
};

SpherePlane ComputeSpherePlane(const Vec3& d, const Vec3& v, double radius, double tau, double dt) {
  const double dist_sq = d.squaredNorm();
  const double radius_sq = radius * radius;
  if (dist_sq > radius_sq) {
    // w: from the centre d/tau of the cut-off sphere (radius R/tau) to the relative velocity.
    const double inv_tau = 1.0 / tau;
    const Vec3 w = v - inv_tau * d;
    const double w_sq = w.squaredNorm();
    const double w_dot_d = w.dot(d);
    // w·d < 0 implies w ≠ 0.
    if (w_dot_d < 0.0 && w_dot_d * w_dot_d > radius_sq * w_sq) {
      const double w_length = std::sqrt(w_sq);
      const Vec3 normal = w / w_length;
      return {normal, (radius * inv_tau - w_length) * normal, OrcaRegion::kCutoffSphere};
    }
    // Cone side: the cone is the envelope of the spheres of centre t·d and radius t·R; t solves
    // |d|² t² − 2 (d·v) t + c = 0 with c = |v|² − |d × v|²/(|d|² − R²) (the sphere whose normal
    // line passes through v). Its discriminant (d·v)² − |d|² c equals |d × v|² R²/(|d|² − R²)
    // ≥ 0, computed in that form so that it never rounds below zero.
    const double gap = std::max(dist_sq - radius_sq, kMinGapFraction * dist_sq);
    const double cross_sq = d.cross(v).squaredNorm();
    const double t = (d.dot(v) + std::sqrt(cross_sq * radius_sq / gap)) / dist_sq;
    if (cross_sq > kOnAxisSq * dist_sq * v.squaredNorm()) {
      const Vec3 w_cone = v - t * d;
      const double w_length = w_cone.norm();
      const Vec3 normal = w_cone / w_length;
      return {normal, (radius * t - w_length) * normal, OrcaRegion::kConeSide};
    }
    // v on the axis (then t = |v|/|d| ≥ 1/tau > 0): every cone generator is nearest; take the
    // one towards AnyPerpendicular(d). Its outward normal is tilted back towards the apex by the
    // half-angle α, sin α = R/|d|; the distance from v is t·R.
    const double dist = std::sqrt(dist_sq);
    const double sin_half_angle = radius / dist;
    const double cos_half_angle = std::sqrt(std::max(0.0, 1.0 - sin_half_angle * sin_half_angle));
    const Vec3 normal = cos_half_angle * AnyPerpendicular(d) - sin_half_angle * (d / dist);
    return {normal, (radius * t) * normal, OrcaRegion::kConeSide};
  }
  // Overlap: leave the sphere of centre d/dt and radius R/dt, i.e. be apart after one step.
  const double inv_dt = 1.0 / dt;
  const Vec3 w = v - inv_dt * d;
  const double w_length = w.norm();
  Vec3 normal;
  if (w_length > 0.0) {
    normal = w / w_length;
  } else if (dist_sq > 0.0) {
    normal = -d / std::sqrt(dist_sq);
  } else {
    normal = Vec3::UnitX();
  }
  return {normal, (radius * inv_dt - w_length) * normal, OrcaRegion::kCollision};
}

// ---- The incremental velocity LP (RVO2-3D linearProgram1..4) ----------------------------------

struct Line {
  Vec3 point;
  Vec3 direction;  // unit
};

// How far `v` violates `plane` [m/s]: > 0 outside.
double Violation(const OrcaPlane& plane, const Vec3& v) {
  return plane.normal.dot(plane.point - v);
}

// linearProgram1: the best point of `line` inside the ball and the half-spaces `planes`.
// `direction_opt`: maximise v·opt; else the point closest to `opt`. false when empty; `result`
// is written only on success.
bool SolveOnLine(std::span<const OrcaPlane> planes, const Line& line, double radius,
                 const Vec3& opt, bool direction_opt, Vec3* result) {
  const double dot = line.point.dot(line.direction);
  const double discriminant = dot * dot + radius * radius - line.point.squaredNorm();
  if (discriminant < 0.0) return false;  // The line misses the ball.
  const double sqrt_discriminant = std::sqrt(discriminant);
  double t_left = -dot - sqrt_discriminant;
  double t_right = -dot + sqrt_discriminant;
  for (const OrcaPlane& plane : planes) {
    const double numerator = (plane.point - line.point).dot(plane.normal);
    const double denominator = line.direction.dot(plane.normal);
    if (denominator * denominator <= kParallelSq) {
      // (Almost) parallel: the whole line is in or out.
      if (numerator > 0.0) return false;
      continue;
    }
    const double t = numerator / denominator;
    if (denominator > 0.0) {
      t_left = std::max(t_left, t);
    } else {
      t_right = std::min(t_right, t);
    }
    if (t_left > t_right) return false;
  }
  double t;
  if (direction_opt) {
    t = opt.dot(line.direction) > 0.0 ? t_right : t_left;
  } else {
    t = std::clamp(line.direction.dot(opt - line.point), t_left, t_right);
  }
  *result = line.point + t * line.direction;
  return true;
}

// linearProgram2: the best point on the boundary of `plane` inside the ball and the half-spaces
// `previous`, starting from the best point of the plane's disc. false when empty.
bool SolveOnPlane(std::span<const OrcaPlane> previous, const OrcaPlane& plane, double radius,
                  const Vec3& opt, bool direction_opt, Vec3* result) {
  const double plane_dist = plane.point.dot(plane.normal);
  const double radius_sq = radius * radius;
  if (plane_dist * plane_dist > radius_sq) return false;  // The plane misses the ball.
  // The plane cuts the ball in the disc of this centre and squared radius.
  const double disc_radius_sq = std::max(0.0, radius_sq - plane_dist * plane_dist);
  const Vec3 disc_center = plane_dist * plane.normal;
  if (direction_opt) {
    const Vec3 in_plane = opt - opt.dot(plane.normal) * plane.normal;
    const double in_plane_sq = in_plane.squaredNorm();
    *result = in_plane_sq <= kParallelSq
                  ? disc_center
                  : Vec3(disc_center + std::sqrt(disc_radius_sq / in_plane_sq) * in_plane);
  } else {
    *result = opt + (plane.point - opt).dot(plane.normal) * plane.normal;
    if (result->squaredNorm() > radius_sq) {
      const Vec3 from_center = *result - disc_center;
      const double from_center_sq = from_center.squaredNorm();
      *result = from_center_sq > 0.0
                    ? Vec3(disc_center + std::sqrt(disc_radius_sq / from_center_sq) * from_center)
                    : disc_center;
    }
  }
  for (std::size_t i = 0; i < previous.size(); ++i) {
    const OrcaPlane& other = previous[i];
    if (Violation(other, *result) <= 0.0) continue;
    const Vec3 cross = other.normal.cross(plane.normal);
    // (Almost) parallel, and `other` excludes the current optimum of `plane`: it excludes all
    // of `plane`'s boundary inside the ball.
    if (cross.squaredNorm() <= kParallelSq) return false;
    Line line;
    line.direction = cross.normalized();
    // In `plane`, perpendicular to the line; line_normal·other.normal = −|cross| ≠ 0.
    const Vec3 line_normal = line.direction.cross(plane.normal);
    line.point = plane.point +
                 ((other.point - plane.point).dot(other.normal) / line_normal.dot(other.normal)) *
                     line_normal;
    if (!SolveOnLine(previous.first(i), line, radius, opt, direction_opt, result)) return false;
  }
  return true;
}

// linearProgram3: the best point of the ball inside all half-spaces. Returns planes.size() on
// success, else the index of the plane that made the set empty, with `result` the optimum
// before it.
std::size_t SolveInBall(std::span<const OrcaPlane> planes, double radius, const Vec3& opt,
                        bool direction_opt, Vec3* result) {
  if (direction_opt) {
    *result = radius * opt;  // `opt` is a unit direction here.
  } else if (opt.squaredNorm() > radius * radius) {
    *result = radius * opt.normalized();
  } else {
    *result = opt;
  }
  for (std::size_t i = 0; i < planes.size(); ++i) {
    if (Violation(planes[i], *result) <= 0.0) continue;
    const Vec3 before = *result;
    if (!SolveOnPlane(planes.first(i), planes[i], radius, opt, direction_opt, result)) {
      *result = before;
      return i;
    }
  }
  return planes.size();
}

// linearProgram4: the point of the ball minimising the largest violation, given that planes
// [0, begin) are satisfied by `result`. A 4D LP in (v, violation) solved incrementally: when
// plane i is violated more than the current optimum, the new optimum has violation_j ≤
// violation_i for all j < i (half-spaces through the intersection line of i and j, normal
// n_j − n_i) and maximises v·n_i, a direction LP over those.
void MinimizeViolation(std::span<const OrcaPlane> planes, std::size_t begin, double radius,
                       std::vector<OrcaPlane>* projected, Vec3* result) {
  double distance = 0.0;
  for (std::size_t i = begin; i < planes.size(); ++i) {
    const OrcaPlane& plane = planes[i];
    if (Violation(plane, *result) <= distance) continue;
    projected->clear();
    for (std::size_t j = 0; j < i; ++j) {
      const OrcaPlane& other = planes[j];
      OrcaPlane bisector;
      const Vec3 cross = other.normal.cross(plane.normal);
      if (cross.squaredNorm() <= kParallelSq) {
        // Parallel and same sense: violation_j ≤ violation_i holds wherever it matters.
        if (plane.normal.dot(other.normal) > 0.0) continue;
        bisector.point = 0.5 * (plane.point + other.point);
      } else {
        const Vec3 line_normal = cross.cross(plane.normal);
        bisector.point = plane.point + ((other.point - plane.point).dot(other.normal) /
                                        line_normal.dot(other.normal)) *
                                           line_normal;
      }
      bisector.normal = (other.normal - plane.normal).normalized();
      projected->push_back(bisector);
    }
    const Vec3 before = *result;
    if (SolveInBall(*projected, radius, plane.normal, /*direction_opt=*/true, result) <
        projected->size()) {
      // Cannot happen in exact arithmetic (`before` is feasible); keep it on round-off.
      *result = before;
    }
    distance = Violation(plane, *result);
  }
}

}  // namespace

Vec3 AnyPerpendicular(const Vec3& v) {
  const double v_sq = v.squaredNorm();
  if (v_sq == 0.0) return Vec3::UnitX();
  const Vec3 z_cross = Vec3::UnitZ().cross(v);
  if (z_cross.squaredNorm() > 1e-6 * v_sq) return z_cross.normalized();
  return Vec3::UnitX().cross(v).normalized();  // v within 1e-3 rad of ±ẑ.
}

OrcaPlaneResult ComputeOrcaPlane(const Vec3& relative_position, const Vec3& velocity_a,
                                 const Vec3& velocity_b, const OrcaPairShape& shape, double tau,
                                 double dt, double responsibility) {
  SWARMPC_CHECK(tau > 0.0 && dt > 0.0 && shape.z_scale > 0.0 && shape.combined_radius >= 0.0,
                "ComputeOrcaPlane needs tau, dt, z_scale > 0 and a radius >= 0");
  OrcaPlaneResult result;
  const Vec3 relative_velocity = velocity_a - velocity_b;
  if (shape.z_scale == 1.0) {
    const SpherePlane sphere =
        ComputeSpherePlane(relative_position, relative_velocity, shape.combined_radius, tau, dt);
    result.plane.normal = sphere.normal;
    result.u = sphere.u;
    result.region = sphere.region;
  } else {
    // Scaled coordinates x' = S x, S = diag(1, 1, 1/z_scale): the ellipsoid is a sphere there.
    const Vec3 scale(1.0, 1.0, 1.0 / shape.z_scale);
    const SpherePlane sphere =
        ComputeSpherePlane(relative_position.cwiseProduct(scale),
                           relative_velocity.cwiseProduct(scale), shape.combined_radius, tau, dt);
    // (S v − p')·n' ≥ 0 ⇔ (v − S⁻¹p')·(S n') ≥ 0.
    result.plane.normal = sphere.normal.cwiseProduct(scale).normalized();
    result.u = sphere.u.cwiseQuotient(scale);
    result.region = sphere.region;
  }
  result.plane.point = velocity_a + responsibility * result.u;
  return result;
}

OrcaVelocityResult SolveOrcaVelocity(const std::vector<OrcaPlane>& planes, const Vec3& preferred,
                                     double max_speed) {
  std::vector<OrcaPlane> scratch;
  return SolveOrcaVelocity(planes, preferred, max_speed, &scratch);
}

OrcaVelocityResult SolveOrcaVelocity(const std::vector<OrcaPlane>& planes, const Vec3& preferred,
                                     double max_speed, std::vector<OrcaPlane>* scratch) {
  SWARMPC_CHECK(scratch != nullptr, "SolveOrcaVelocity needs scratch storage");
  SWARMPC_CHECK(max_speed > 0.0, "SolveOrcaVelocity needs max_speed > 0");
  const double radius = std::max(0.0, max_speed);
  OrcaVelocityResult result;
  const std::size_t fail =
      SolveInBall(planes, radius, preferred, /*direction_opt=*/false, &result.velocity);
  result.feasible = fail == planes.size();
  if (!result.feasible) {
    scratch->reserve(planes.size());  // Only the first fail may allocate.
    MinimizeViolation(planes, fail, radius, scratch, &result.velocity);
  }
  result.max_violation = -std::numeric_limits<double>::infinity();
  for (const OrcaPlane& plane : planes) {
    result.max_violation = std::max(result.max_violation, Violation(plane, result.velocity));
  }
  return result;
}

}  // namespace swarmpc
