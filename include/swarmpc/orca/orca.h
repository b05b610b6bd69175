// 3D ORCA (optimal reciprocal collision avoidance): the half-space of velocities a drone may pick
// with respect to one neighbour, and the velocity linear program over all of them.
//
// The algorithms are those of RVO2-3D (van den Berg, Guy, Lin, Manocha 2011, "Reciprocal n-body
// collision avoidance"): Agent::computeNewVelocity builds one plane per neighbour, and
// linearProgram1..4 pick the velocity, in double precision and without the NaNs the reference
// produces in degenerate inputs. Pairs may be ellipsoids stretched vertically (downwash).
#pragma once

#include <vector>

#include "swarmpc/common/types.h"

namespace swarmpc {

/// An ORCA half-space {v : (v − point)·normal ≥ 0} in velocity space [m/s]; `normal` unit.
struct OrcaPlane {
  /// A point on the boundary plane [m/s].
  Vec3 point = Vec3::Zero();
  /// Unit normal, pointing into the permitted side [-].
  Vec3 normal = Vec3::UnitZ();
};

/// The collision set of a pair: relative positions d = p_B − p_A with
/// d_x² + d_y² + (d_z / z_scale)² < combined_radius². z_scale = 1: spheres (R = r_A + r_B);
/// z_scale > 1: an ellipsoid stretched vertically (downwash: drones keep further apart
/// vertically than horizontally).
struct OrcaPairShape {
  /// Horizontal semi-axis R of the collision set [m], ≥ 0 (r_A + r_B for spheres).
  double combined_radius = 0.0;
  /// Vertical semi-axis over horizontal semi-axis [-], > 0 (1: sphere).
  double z_scale = 1.0;
};

/// Which part of the truncated velocity obstacle the relative velocity was projected on.
enum class OrcaRegion {
  /// The sphere that truncates the cone at the time horizon (no overlap now).
  kCutoffSphere,
  /// The side of the cone (no overlap now).
  kConeSide,
  /// The pair overlaps now (|d| ≤ R, scaled): resolved within one time step dt.
  kCollision,
};

/// A's ORCA plane wrt B, with the velocity change that leaves the velocity obstacle.
struct OrcaPlaneResult {
  /// A's half-space [m/s].
  OrcaPlane plane;
  /// Smallest change of the relative velocity v_A − v_B onto the boundary of the (truncated)
  /// velocity obstacle, in world coordinates [m/s]; the normal is parallel to S² u (S below),
  /// i.e. to u for spheres.
  Vec3 u = Vec3::Zero();
  /// Which boundary part u points to.
  OrcaRegion region = OrcaRegion::kConeSide;
};

/// A's ORCA half-space with respect to B. `relative_position` = p_B − p_A [m]; v_A, v_B [m/s];
/// tau > 0 the time horizon [s]; dt > 0 the time step used when the pair already overlaps [s];
/// `responsibility` ∈ [0, 1] the share of u that A takes (½ reciprocal, 1 for a non-cooperative
/// neighbour). point = v_A + responsibility·u. Ellipsoids: computed in coordinates scaled by
/// S = diag(1, 1, 1/z_scale), where the set is a sphere, and mapped back (normal ∝ S n',
/// renormalised; u = S⁻¹ u'); z_scale = 1 takes the sphere path bit for bit.
///
/// Region choice as in RVO2-3D: overlap when |S d|² ≤ R² (exact tangency counts as overlap);
/// otherwise cut-off sphere when w = v − d/tau has w·d < 0 and (w·d)² > R²|w|², else cone side.
/// Always finite. Degenerate inputs and the directions chosen for them (stated for spheres;
/// ellipsoids make the same choice in scaled coordinates); each is the limit of the generic
/// formula where one exists:
///  - cone side with v_rel ∥ d (within 1e-12 rad; includes the cut-off/cone tie v_rel = d/tau):
///    the cone normal in the plane of d and `AnyPerpendicular(d)`, tilted back towards the apex
///    by the half-angle asin(R/|d|), |u| = R |v_rel|/|d|;
///  - overlap with v_rel = d/dt: normal −d̂ (A backs away from B);
///  - coincident positions (d = 0): normal v̂_rel; with v_A = v_B too, +x (the pair's planes then
///    coincide instead of being opposite: with only relative data the two cannot be told apart);
///  - nearly tangent pairs: the cone formula divides by max(|d|² − R², 1e-12·|d|²).
/// Unlike RVO2-3D, the cone's discriminant is evaluated as |d × v|² R²/(|d|² − R²), not as
/// the cancelling b² − a c (which costs RVO2 up to ~1e-4 in single precision).
/// O(1) time, no allocation.
OrcaPlaneResult ComputeOrcaPlane(const Vec3& relative_position, const Vec3& velocity_a,
                                 const Vec3& velocity_b, const OrcaPairShape& shape, double tau,
                                 double dt, double responsibility = 0.5);

/// The outcome of `SolveOrcaVelocity`.
struct OrcaVelocityResult {
  /// The chosen velocity [m/s], always inside the ball |v| ≤ max_speed (up to round-off).
  Vec3 velocity = Vec3::Zero();
  /// false: the half-spaces and the speed ball do not intersect (linearProgram4 was used).
  bool feasible = true;
  /// max_i −(v − point_i)·normal_i [m/s]; ≤ 0 when feasible up to round-off (~1e-15·max_speed;
  /// the raw value, not clamped: negative values are the smallest slack); −∞ without planes.
  double max_violation = 0.0;
};

/// The velocity closest to `preferred` inside every half-space and the ball |v| ≤ max_speed
/// (RVO2-3D linearProgram3); when that set is empty, the velocity of the ball that minimises
/// the largest violation (linearProgram4). Deterministic: the planes are taken in the given
/// order (RVO2 sorts neighbours by distance), no shuffling. `preferred` [m/s], max_speed > 0
/// [m/s] (debug-asserted; a negative value acts as 0). Planes within 1e-5 rad of parallel count
/// as parallel (RVO2-3D: ~3e-3 rad, its 1e-5 threshold on squared sines in single precision).
///
/// Complexity, m planes: the incremental LP (Seidel style) does O(m) work when no plane moves
/// the optimum, each plane that does re-solves a 2D LP over the previous ones, each of which may
/// re-solve a 1D LP: O(m³) worst case, O(m) expected for a random order. The infeasible
/// fallback repeats a direction LP over m − 1 projected planes for each plane that raises the
/// violation: O(m⁴) worst case. m ≤ ~12 neighbours in practice. Allocates only in the
/// infeasible case (one scratch vector of m planes); the overload below takes it from the
/// caller.
OrcaVelocityResult SolveOrcaVelocity(const std::vector<OrcaPlane>& planes, const Vec3& preferred,
                                     double max_speed);

/// As above, with caller-owned scratch space for the infeasible case: `scratch` (not null) is
/// cleared and grown to at most planes.size(); once its capacity suffices, no call allocates.
OrcaVelocityResult SolveOrcaVelocity(const std::vector<OrcaPlane>& planes, const Vec3& preferred,
                                     double max_speed, std::vector<OrcaPlane>* scratch);

/// A unit vector perpendicular to `v`, deterministic and odd (AnyPerpendicular(−v) =
/// −AnyPerpendicular(v), which keeps degenerate ORCA planes reciprocal): (ẑ × v)/|ẑ × v|, or
/// (x̂ × v)/|x̂ × v| when v is within 1e-3 rad of ±ẑ; x̂ for v = 0.
Vec3 AnyPerpendicular(const Vec3& v);

}  // namespace swarmpc
