// Decentralised MPC with ORCA constraints (thesis ch. 4, problem (4.1), Algorithm 2): every
// drone solves its own linear MPC, all in parallel.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "swarmpc/common/types.h"
#include "swarmpc/control/controller.h"
#include "swarmpc/control/decentralized_mpc.h"
#include "swarmpc/control/orca_settings.h"
#include "swarmpc/control/perception.h"
#include "swarmpc/control/plans.h"
#include "swarmpc/control/tracking_mpc.h"
#include "swarmpc/geometry/world.h"
#include "swarmpc/orca/orca.h"
#include "swarmpc/planning/path_planner.h"
#include "swarmpc/qp/qp_solver.h"
#include "swarmpc/risk/risk_spec.h"

namespace swarmpc {

/// Settings of `OrcaMpc`; see docs/orca.md.
struct OrcaMpcOptions {
  /// Model, cost (2.9), limits, flight volume and QP backend: the tracking MPC's.
  TrackingMpcOptions tracking;
  OrcaSpec orca;
  RiskSpec risk;    ///< risk-aware tightening of the neighbour and moving-obstacle rows
  int threads = 1;  ///< ≥ 0 worker threads (0: one per core)

  bool IsValid(std::string* error) const;
  /// The pair's collision set for ORCA (2 body radius + margin, the downwash z scale).
  OrcaPairShape PairShape() const;
  /// d_min from a drone's centre to a polytope.
  double ObstacleDistance() const { return tracking.body_radius + orca.obstacle_margin; }
  /// The clearance a line of sight to a waypoint needs: body radius + half the margin (a drone
  /// pressed slightly inside its soft d_min still sees the path ahead).
  double SightClearance() const { return tracking.body_radius + 0.5 * orca.obstacle_margin; }
  /// The global path planner of `world`'s obstacles (nullptr without obstacles). Its paths keep
  /// d_min + 0.05 m: a window must be wider than about 2 (d_min + 0.05) + 2 cells to be found.
  std::shared_ptr<const PathPlanner> MakePathPlanner(const WorldSpec& world) const;
};

/// One control step of the whole swarm.
using OrcaMpcResult = DecentralizedMpcResult;

/// What one drone knows about another at a control step: its broadcast state estimate (what a
/// real drone is told over the radio or senses) and, with plan sharing, its last plan.
struct NeighborPrediction {
  /// Positions and velocities at steps l = 0..N of the current problem [m, m/s].
  std::vector<Vec3> position, velocity;
};

class OrcaQpProblem;

/// The decentralised ORCA-MPC of thesis ch. 4 for a swarm of identical drones (Algorithm 2): a
/// `DecentralizedMpc` whose drones each solve an `OrcaQpProblem` — at most K nearest
/// neighbours within the sensing radius (ranked at closest approach within τ), their ORCA
/// half-spaces on the predicted velocities, the separating planes of the obstacles in reach,
/// the tracking cost toward the target; one structured QP per drone, all in parallel on
/// `OrcaMpcOptions::threads`. Fallback (a failed solve): the previous plan shifted by one step,
/// for at most N − 1 consecutive steps, then the LQR brake to hover at the measured position.
/// Counted in `failures`; never throws in `Step`, never returns a non-finite wrench.
class OrcaMpc : public DecentralizedMpc {
 public:
  /// Throws std::invalid_argument for no drones, invalid options, an unknown QP backend or a
  /// planner that cannot be built.
  OrcaMpc(const VehicleParams& vehicle, const WorldSpec& world, int num_agents,
          const OrcaMpcOptions& options);

  const OrcaMpcOptions& options() const;
  /// General rows per stage of every drone's QP: K ORCA rows, the static obstacle rows, then
  /// the moving obstacle rows.
  int rows_per_stage() const;
  /// The largest risk tightening [m] applied to any row of drone `agent`'s last QP (0 with
  /// `RiskType::kDeterministic` or before any error sample was collected).
  double last_max_margin(int agent) const;
  /// The QP drone `agent` solved last (tests, benchmarks).
  const OcpQp& last_qp(int agent) const;

 private:
  const OrcaQpProblem& orca_problem() const;
};

/// The `orca-mpc` swarm controller. Throws std::invalid_argument for invalid options.
std::unique_ptr<SwarmController> MakeOrcaMpcController(const ControllerSetup& setup,
                                                       const OrcaMpcOptions& options);
/// Drone `agent`'s `orca-mpc` controller for the distributed mode (`DecentralizedMpc::StepDrone` on
/// one thread, whatever `options.threads` says).
std::unique_ptr<DroneController> MakeOrcaMpcDroneController(const ControllerSetup& setup,
                                                            const OrcaMpcOptions& options,
                                                            int agent);

}  // namespace swarmpc
