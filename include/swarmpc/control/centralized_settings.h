// Settings of the centralised OBCA MPC as a scenario gives them (docs/centralized.md).
#pragma once

#include "swarmpc/geometry/downwash_prism.h"

namespace swarmpc {

/// How the per-step problem is solved.
enum class CentralizedMethod {
  /// Per drone, sequential convex programming on the structured QP: at the linearisation
  /// point p̄ the OBCA constraint (3.5) has the exact dual λ* of the closest-point problem, and
  /// its linearisation is the separating half-space n·p ≥ n·c + d_min (n = Gᵀλ*, c the closest
  /// point). Distance to a convex set is convex, so the half-space is an inner approximation;
  /// iterating converges to a KKT point of the per-drone NLP.
  kSqp,
  /// Problem (3.6) for all drones as one IPOPT NLP with exact derivatives.
  kIpopt,
};

/// Whether neighbours' prisms are data (Algorithm 1: at positions predicted from the previous
/// solution, so (3.6) separates into one NLP per drone) or decision variables.
enum class CentralizedCoupling {
  kFixedPrisms,
  /// `centralized-joint`: both drones' positions are variables in each prism constraint.
  kJoint,
};

/// Settings of the centralised OBCA MPC (types `centralized`, `centralized-joint`; thesis ch. 3,
/// docs/centralized.md). Margins are added to the keep-out sets: a drone's centre keeps
/// `body radius + obstacle_margin` from every obstacle and `agent_margin` from every
/// neighbour's downwash prism.
struct CentralizedSpec {
  /// `sqp`: per-drone sequential convex QPs on the QP backend `ControllerSpec::solver` (fast
  /// path); `ipopt`: problem (3.6) as one IPOPT NLP. `centralized-joint` always uses IPOPT.
  CentralizedMethod method = CentralizedMethod::kSqp;
  int sqp_iterations = 3;        ///< SQP iterations per control step, ≥ 1
  double sqp_tolerance = 1e-3;   ///< [m] stop when no predicted position moves more, > 0
  double obstacle_margin = 0.2;  ///< [m] ≥ 0, added to the body radius
  double agent_margin = 0.25;    ///< [m] ≥ 0, distance kept from neighbours' prisms
  DownwashPrism prism;           ///< neighbours' keep-out prism
  double collision_l2 = 1e4;     ///< penalty ½ w s² on a keep-out violation s [m], ≥ 0
  double collision_l1 = 1e3;     ///< penalty w s, ≥ 0 (exact once larger than the multiplier)
};

}  // namespace swarmpc
