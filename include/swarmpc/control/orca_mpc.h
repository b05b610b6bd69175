// Decentralised MPC with ORCA constraints (thesis ch. 4, problem (4.1), Algorithm 2): every
// drone solves its own linear MPC, all in parallel.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "swarmpc/common/types.h"
#include "swarmpc/control/controller.h"
#include "swarmpc/control/perception.h"
#include "swarmpc/control/plans.h"
#include "swarmpc/control/tracking_mpc.h"
#include "swarmpc/orca/orca.h"
#include "swarmpc/planning/path_planner.h"
#include "swarmpc/qp/qp_solver.h"
#include "swarmpc/control/orca_settings.h"
#include "swarmpc/geometry/world.h"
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
struct OrcaMpcResult {
  std::vector<Input> wrenches;               ///< absolute commands, always finite
  std::vector<char> fallback;                ///< per drone: the fallback flew
  std::vector<std::vector<Vec3>> predicted;  ///< per drone: x_1..x_N positions
  std::vector<double> solve_times_s;         ///< per drone: its whole step (problem + solve)
  std::vector<int> neighbors;                ///< per drone: neighbours in its problem
  int failures = 0;                          ///< drones on a fallback this step
};

/// What one drone knows about another at a control step: its broadcast state estimate (what a
/// real drone is told over the radio or senses) and, with plan sharing, its last plan.
struct NeighborPrediction {
  /// Positions and velocities at steps l = 0..N of the current problem [m, m/s].
  std::vector<Vec3> position, velocity;
};

/// The decentralised ORCA-MPC of thesis ch. 4 for a swarm of identical drones. Each control
/// step, for every drone i independently and in parallel (Algorithm 2):
///  1. neighbours: the at most K nearest drones within the sensing radius (k-d tree);
///  2. predictions for l = 1..N: drone i's own positions and velocities from its previous
///     solution shifted by one step (constant velocity from the measurement on the first step),
///     each neighbour's by constant velocity from its broadcast state, or from its broadcast
///     plan when `share_plans` is on;
///  3. for every neighbour and step l, the ORCA half-space of the pair at the predicted relative
///     position and velocities with time horizon max(τ − l·dt, τ_min) (`ComputeOrcaPlane`,
///     reciprocal ½u), turned by the right-hand bias, becomes the soft constraint
///     n·v_l ≥ n·point on the predicted velocity v_l (slack cost ½ w₂ s² + w₁ s);
///  4. for every polytope within reach, at every step l, the separating plane at the closest
///     point c of the polytope to the predicted position p̄_l: n·p_l ≥ n·c + d_min (soft),
///     n = (p̄_l − c)/‖p̄_l − c‖ — an inner approximation of dist ≥ d_min, so the problem
///     stays a QP;
///  5. the tracking cost (2.9) toward the drone's target (`PathFollower`: the goal, or a
///     waypoint of a coarse path around obstacles), the input and state limits of (2.10);
///  6. one structured QP (`MakeQpSolver`), warm-started from the shifted previous solution; the
///     first input is applied.
/// Fallback (a failed solve): the previous plan shifted by one step, for at most N − 1
/// consecutive steps, then the LQR brake to hover at the measured position. Counted in
/// `failures`; never throws in `Step`, never returns a non-finite wrench.
class OrcaMpc {
 public:
  /// Throws std::invalid_argument for invalid options, an unknown QP backend or a planner that
  /// cannot be built.
  OrcaMpc(const VehicleParams& vehicle, const WorldSpec& world, int num_agents,
          const OrcaMpcOptions& options);
  ~OrcaMpc();

  /// One control step. `measured[i]` is drone i's own state estimate (broadcast to the
  /// others); `time` [s] the control time. `perception` gives how each drone perceives the
  /// others and the moving obstacles and whether plan messages arrive; nullptr (or one for
  /// another swarm size): every drone sees the broadcast states exactly, every message
  /// arrives, no moving obstacles.
  OrcaMpcResult Step(const std::vector<State>& measured, const std::vector<Vec3>& goals,
                     double time, const Perception* perception = nullptr);

  /// Distributed mode (`swarmpc agent`): one control step of drone `agent` alone at control
  /// tick `tick` (0, 1, ... in step with the simulator), with the others' broadcast plans taken
  /// from `plans` (each reaches this drone as `perception->Delivered` says). `measured` holds
  /// every drone's state as this drone knows it — its own estimate and the others' broadcasts.
  /// A neighbour the perception marks silent (`Perception::MarkSilent`) is avoided as an
  /// uncooperative obstacle: the drone takes the whole avoidance on itself (responsibility 1
  /// instead of ½) with the collision radius grown by the silent margin. Fills entry `agent` of
  /// the result; `broadcast` receives the plan this drone broadcasts this tick (false: none).
  /// The same arithmetic as `Step`: a lock-step distributed run flies the in-process
  /// trajectory.
  OrcaMpcResult StepDrone(int agent, long tick, const std::vector<State>& measured,
                          const std::vector<Vec3>& goals, double time, const Perception* perception,
                          const PlanSource& plans, PlanView* broadcast, bool* broadcast_ok);

  int num_agents() const { return num_agents_; }
  const OrcaMpcOptions& options() const { return options_; }
  /// General rows per stage of every drone's QP: K ORCA rows, the static obstacle rows, then
  /// the moving obstacle rows.
  int rows_per_stage() const;
  /// The largest risk tightening [m] applied to any row of drone `agent`'s last QP (0 with
  /// `RiskType::kDeterministic` or before any error sample was collected).
  double last_max_margin(int agent) const;
  /// The QP drone `agent` solved last (tests, benchmarks).
  const OcpQp& last_qp(int agent) const;

 private:
  struct Agent;
  struct Shared;
  void StepAgent(int i, long tick, const std::vector<State>& measured,
                 const std::vector<Vec3>& goals, double time, const Perception* perception,
                 const PlanSource& plans, OrcaMpcResult* result);
  OrcaMpcResult EmptyResult() const;
  /// Drone i's brake after an exception (allocation failure): drops its plan and warm start.
  void Brake(int i, const State& measured, OrcaMpcResult* result);
  int static_obstacle_rows() const;
  int moving_obstacle_rows() const;

  int num_agents_ = 0;
  OrcaMpcOptions options_;
  std::unique_ptr<Shared> shared_;
  std::vector<std::unique_ptr<Agent>> agents_;
  long tick_ = 0;  // control steps so far (the plan messages' time stamps)
};

/// The `orca-mpc` swarm controller. Throws std::invalid_argument for invalid options.
std::unique_ptr<SwarmController> MakeOrcaMpcController(const ControllerSetup& setup,
                                                       const OrcaMpcOptions& options);
/// Drone `agent`'s `orca-mpc` controller for the distributed mode (`OrcaMpc::StepDrone` on one
/// thread, whatever `options.threads` says).
std::unique_ptr<DroneController> MakeOrcaMpcDroneController(const ControllerSetup& setup,
                                                            const OrcaMpcOptions& options,
                                                            int agent);

}  // namespace swarmpc
