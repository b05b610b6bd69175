// The safe-corridor MPC (`corridor-mpc`, docs/corridor.md): every drone solves its own linear
// MPC whose position constraints come from the plans the drones broadcast, so that a drone that
// follows its plan cannot collide and the previous plan, shifted by one step, satisfies the next
// problem's constraints.
#pragma once

#include <memory>
#include <string>

#include "swarmpc/common/types.h"
#include "swarmpc/control/controller.h"
#include "swarmpc/control/corridor_settings.h"
#include "swarmpc/control/decentralized_mpc.h"
#include "swarmpc/control/tracking_mpc.h"
#include "swarmpc/dynamics/vehicle.h"
#include "swarmpc/geometry/world.h"
#include "swarmpc/planning/path_planner.h"
#include "swarmpc/qp/ocp_qp.h"
#include "swarmpc/risk/risk_spec.h"

namespace swarmpc {

/// `spec` with every "derived" entry filled from the vehicle: each drone is a sphere of safety
/// radius r_s = 1.25 r + 0.06 m (r the body radius: the Crazyflie's 0.07 m gives the 0.15 m peer
/// planners fly it with), so agent_margin = obstacle_margin · 2 = 2 (r_s − r); the downwash
/// ellipsoid is stretched 2× vertically (the Crazyflie swarm standard).
CorridorSpec CorridorSpecForVehicle(const CorridorSpec& spec, const VehicleParams& vehicle);

/// Settings of `CorridorMpc`.
struct CorridorMpcOptions {
  /// Model, cost (2.9), limits, flight volume and QP backend: the tracking MPC's.
  TrackingMpcOptions tracking;
  CorridorSpec corridor;  ///< margins and z scale already derived (none negative or 0)
  RiskSpec risk;          ///< risk-aware tightening of the neighbour and moving-obstacle rows
  int threads = 1;        ///< ≥ 0 worker threads (0: one per core)

  bool IsValid(std::string* error) const;
  /// R = 2 body radius + agent margin [m]: the separation two drones' centres keep in the
  /// z-scaled metric.
  double PairRadius() const { return 2.0 * tracking.body_radius + corridor.agent_margin; }
  /// d_min from a drone's centre to a polytope [m].
  double ObstacleDistance() const { return tracking.body_radius + corridor.obstacle_margin; }
  /// The longest step [m] a drone's plan makes in one period at the velocity limit, ‖v_max‖ dt.
  double MaxStep() const { return tracking.limits.velocity.norm() * tracking.dt; }
  /// The global path planner of `world`'s obstacles (nullptr without obstacles).
  std::shared_ptr<const PathPlanner> MakePathPlanner(const WorldSpec& world) const;
  /// The grid of the deadlock detours (docs/corridor.md): `world`'s bounds and obstacles with
  /// cells of min(planner_resolution, R / 3), so that a gap between two still drones shows,
  /// coarser where that would exceed a million cells; `path_planner` itself when that is the
  /// same grid.
  std::shared_ptr<const PathPlanner> MakeDetourPlanner(
      const WorldSpec& world, const std::shared_ptr<const PathPlanner>& path_planner) const;
};

/// A half-space a·p ≥ b on a drone's position p [m].
struct PositionHalfSpace {
  Vec3 a = Vec3::Zero();
  double b = 0.0;
};

/// The separating plane of drones i (`self`) and j (`other`) at one step, from the positions
/// `pi`, `pj` their previous plans (both broadcast at the same tick) predict for it. In the
/// z-scaled metric E = diag(1, 1, 1/z_scale): w = E(pi − pj), n = w/‖w‖ turned about the
/// vertical by min(`bias`, acos(R/‖w‖)) [rad] (0 when ‖w‖ ≤ R), and
///   reciprocal: nᵀE p ≥ nᵀE (pi + pj)/2 + R/2   (j gets the mirrored plane),
///   otherwise:  nᵀE p ≥ nᵀE pj + R               (j does not cooperate: the whole avoidance).
/// Both drones of a pair compute mirrored planes from the same two plans, so if both satisfy
/// theirs, ‖E(p_i − p_j)‖ ≥ nᵀE(p_i − p_j) ≥ R; and pi satisfies its own plane whenever
/// ‖E(pi − pj)‖ ≥ R (the turn is capped so that nᵀw ≥ R) — the previous plans, shifted, stay
/// feasible. Coincident points (‖w‖ < 1e-9) separate along x, the drone of smaller index on
/// the negative side.
PositionHalfSpace PairHalfSpace(const Vec3& pi, const Vec3& pj, int self, int other, double radius,
                                double z_scale, double bias, bool reciprocal);

/// The pair radius R' ≥ R that keeps two drones at least R apart (z-scaled) between samples as
/// well, when both plans move linearly between samples by at most `max_step` [m] each: the
/// relative position moves by at most 2 `max_step`, and a chord of length L whose ends are R'
/// from the origin passes within √(R'² − L²/4) of it, so R' = √(R² + max_step²).
double InterSampleRadius(double radius, double max_step);

class CorridorQpProblem;

/// The safe-corridor MPC of a swarm of identical drones: a `DecentralizedMpc` whose drones each
/// solve a `CorridorQpProblem`. Drones share plans always (the corridors are built from them).
/// Fallback: a drone that cannot solve, or that misses the newest plan of a neighbour it
/// cooperates with, flies its previous plan shifted by one step (which every neighbour planned
/// around) for at most N − 1 consecutive steps, then the LQR brake to hover. Counted in
/// `failures`; never throws in `Step`, never returns a non-finite wrench.
class CorridorMpc : public DecentralizedMpc {
 public:
  /// Throws std::invalid_argument for no drones, invalid options, an unknown QP backend or a
  /// planner that cannot be built.
  CorridorMpc(const VehicleParams& vehicle, const WorldSpec& world, int num_agents,
              const CorridorMpcOptions& options);

  const CorridorMpcOptions& options() const;
  /// General rows per stage of every drone's QP: K neighbour rows, the static obstacle rows,
  /// then the moving obstacle rows.
  int rows_per_stage() const;
  /// The QP drone `agent` solved last (tests, benchmarks).
  const OcpQp& last_qp(int agent) const;
  /// The largest violation [m] of a corridor row in drone `agent`'s last solution (0: inside).
  double last_violation(int agent) const;

 private:
  const CorridorQpProblem& corridor_problem() const;
};

/// The `corridor-mpc` swarm controller. Throws std::invalid_argument for invalid options.
std::unique_ptr<SwarmController> MakeCorridorMpcController(const ControllerSetup& setup,
                                                           const CorridorMpcOptions& options);
/// Drone `agent`'s `corridor-mpc` controller for the distributed mode (one thread).
std::unique_ptr<DroneController> MakeCorridorMpcDroneController(const ControllerSetup& setup,
                                                                const CorridorMpcOptions& options,
                                                                int agent);

}  // namespace swarmpc
