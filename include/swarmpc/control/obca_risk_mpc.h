// Decentralised polyhedral risk-aware MPC (controller type `obca-risk`; mission §3 and §5, the
// thesis's risk-aware prototype): every drone solves its own OBCA NLP with IPOPT against its
// neighbours' downwash prisms, the moving obstacles and the static obstacles, with the risk of
// each neighbour and moving-obstacle keep-out measured on the drone's own prediction errors.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "swarmpc/common/types.h"
#include "swarmpc/control/centralized_mpc.h"
#include "swarmpc/control/controller.h"
#include "swarmpc/control/perception.h"
#include "swarmpc/control/tracking_mpc.h"
#include "swarmpc/nlp/risk_obca_nlp.h"
#include "swarmpc/planning/path_planner.h"
#include "swarmpc/geometry/world.h"
#include "swarmpc/risk/risk_spec.h"

namespace swarmpc {

/// Settings of `ObcaRiskMpc`; see docs/risk.md, section "Polyhedral formulation".
struct ObcaRiskMpcOptions {
  /// Model, cost (2.9), limits, flight volume and the LQR brake: the tracking MPC's (its QP
  /// backend `solver` is unused: the problem is solved by IPOPT).
  TrackingMpcOptions tracking;
  /// Risk measure of the neighbour and moving-obstacle keep-outs (`RiskObcaProblem`): type,
  /// α ∈ (0, 1), θ ≥ 0 [m], `samples` ≥ 1 errors kept per look-ahead step, `max_margin` ≥ 0 [m].
  RiskSpec risk;
  /// Neighbours: drones farther than `sensing_radius` [m] > 0 are not seen; of the 3K nearest
  /// seen, the K = `max_neighbors` ≥ 1 that come closest within the horizon N·dt at constant
  /// velocity get a keep-out. Moving obstacles are seen within the same radius (all of them).
  double sensing_radius = 10.0;
  int max_neighbors = 10;
  /// Neighbours are predicted from the plans they broadcast (over the lossy, delayed link of
  /// `Perception`) instead of by constant velocity. On by default (also for scenarios of type
  /// obca-risk): at constant velocity, drones meeting head-on each plan into the gap the other
  /// is predicted to leave.
  bool share_plans = true;
  /// d_min from a drone's centre to static and moving obstacles = body radius +
  /// `obstacle_margin` [m] ≥ 0; to a neighbour's `prism` = `agent_margin` [m] ≥ 0 (the
  /// centralised controller's `CentralizedSpec` values).
  double obstacle_margin = 0.2;
  double agent_margin = 0.25;
  DownwashPrism prism;
  /// Penalty ½ w₂ σ² + w₁ σ on a keep-out's slack σ [m] (both ≥ 0; both 0: hard). Soft so the
  /// NLP stays feasible when noise or plant mismatch puts a drone inside a margin.
  double collision_l2 = 1e4, collision_l1 = 1e3;
  /// ε of the chance row [m] > 0 (`RiskObcaProblem::chance_epsilon`): the chance keep-out is
  /// conservative by at most Φ⁻¹(1 − α)·ε; on exact predictions (Σ = 0) the row has no
  /// curvature at all, so a tiny ε is harmless there.
  double chance_epsilon = 1e-4;
  /// Cell [m] > 0 of the global path planner's grid that guides drones around static
  /// obstacles (as `OrcaSpec::planner_resolution`).
  double planner_resolution = 0.25;
  /// IPOPT settings of every drone's solve; `ipopt.time_budget_s` bounds one drone's solve
  /// (drones solve one after another, so a control step may take up to n times that).
  /// `ipopt.warm_start` is off by default: each solve starts from the previous plan shifted by
  /// one step with λ from the exact duals at its positions and IPOPT's cold barrier (μ₀ =
  /// 0.1). Reusing the shifted primal-dual point (μ₀ = 1e-4) instead took 45 / 230 iterations
  /// (median / p95) against 32 / 61 in the 8-drone crossing, where neighbours and samples move
  /// every step; where little changes (hovering after arrival) it is about twice as fast at
  /// the median (docs/risk.md).
  RiskObcaIpoptOptions ipopt = [] {
    RiskObcaIpoptOptions o;
    o.warm_start = false;
    return o;
  }();

  bool IsValid(std::string* error) const;
  /// d_min from a drone's centre to an obstacle polytope [m].
  double ObstacleDistance() const { return tracking.body_radius + obstacle_margin; }
  /// The global path planner of `world`'s static obstacles (nullptr without any).
  std::shared_ptr<const PathPlanner> MakePathPlanner(const WorldSpec& world) const;
};

/// One control step of the whole swarm.
struct ObcaRiskMpcResult {
  std::vector<Input> wrenches;               ///< absolute commands, always finite
  std::vector<char> fallback;                ///< per drone: the fallback flew
  std::vector<std::vector<Vec3>> predicted;  ///< per drone: x_1..x_N positions
  std::vector<double> solve_times_s;         ///< per drone: its whole step (problem + solves)
  std::vector<int> neighbors;                ///< per drone: neighbour prisms in its NLP
  std::vector<int> keep_outs;                ///< per drone: all keep-outs in its NLP
  std::vector<RiskObcaSummary> summaries;    ///< per drone: its last IPOPT solve
  int failures = 0;                          ///< drones on a fallback this step
};

/// The decentralised polyhedral risk-aware MPC for a swarm of identical drones (Algorithm 2
/// with the keep-outs of ch. 3 and the risk constraints of mission §5). Each control step, for
/// every drone i:
///  1. neighbours: of the 3K nearest drones within the sensing radius (k-d tree), the K that
///     come closest within N·dt at constant velocity as drone i perceives them;
///  2. predictions c_l, l = 1..N: each neighbour by constant velocity from its perceived state,
///     or from its last broadcast plan that arrived (`share_plans`; plans are lost or late as
///     `Perception` says); each sensed moving obstacle by constant velocity;
///  3. risk samples: per neighbour and moving obstacle, a `PredictionErrorTracker` of drone i's
///     own past predictions of it; its `Samples(l)` are stage l's error samples w_{l,n}
///     (none for `RiskType::kDeterministic`);
///  4. keep-outs (`RiskKeepOut`, all soft): the neighbours' `DownwashPrism`s at c_l with
///     d_min = `agent_margin`; the moving obstacles' bodies at c_l with d_min = body radius +
///     `obstacle_margin` — a polytope body as it is, a sphere of radius r as its bounding cube
///     of side 2r (conservative: it sticks out of the sphere by up to (√3 − 1) r at the
///     corners, never less safe); the static obstacles within reach of the horizon as
///     deterministic rows (no samples) with the same d_min;
///  5. the tracking MPC's QP: cost (2.9) toward the drone's target (the goal, or a waypoint of a
///     coarse path around static obstacles, `PathFollower`), limits (2.10), LQR terminal cost,
///     x_0 = the measured state;
///  6. `RiskObcaIpoptSolver`, started from the previous plan shifted by one step (λ from the
///     exact duals at its positions); with `ipopt.warm_start`, from the shifted previous
///     primal-dual solution when the keep-outs are the same things with the same sample counts
///     as last step, and a failed warm-started solve is retried once cold.
/// IPOPT runs one solve per process at a time (`IpoptProcessLock`), so drones solve one after
/// another on the calling thread: threads would not speed anything up. Each drone uses the
/// plans broadcast at the previous step, so the result does not depend on the order.
///
/// Fallback (a failed solve): the previous plan shifted by one step, for at most N − 1
/// consecutive steps, then the LQR brake to hover at the measured position. Counted in
/// `failures`; never throws in `Step`, never returns a non-finite wrench.
class ObcaRiskMpc {
 public:
  /// Throws std::invalid_argument for invalid options or a planner that cannot be built.
  ObcaRiskMpc(const VehicleParams& vehicle, const WorldSpec& world, int num_agents,
              const ObcaRiskMpcOptions& options);
  ~ObcaRiskMpc();
  ObcaRiskMpc(const ObcaRiskMpc&) = delete;
  ObcaRiskMpc& operator=(const ObcaRiskMpc&) = delete;

  /// One control step. `measured[i]` is drone i's own state estimate (broadcast to the others);
  /// `time` [s] the control time. `perception`: how each drone perceives the others and the
  /// moving obstacles and whether plan messages arrive; nullptr (or one for another swarm
  /// size): exact broadcast states, every message arrives, no moving obstacles.
  ObcaRiskMpcResult Step(const std::vector<State>& measured, const std::vector<Vec3>& goals,
                         double time, const Perception* perception = nullptr);

  /// The distributed mode's step (`swarmpc agent`): only drone `agent` at control tick `tick`,
  /// the others' plans from `plans`. The same arithmetic as `Step` for that drone (its results
  /// are those of `Step` at the same tick, inputs and plans). Drone `agent`'s broadcast plan
  /// x_0..x_N goes to `*broadcast` and `*broadcast_ok` (false: it sends none; the view is valid
  /// until the next call). Never throws.
  ObcaRiskMpcResult StepDrone(int agent, long tick, const std::vector<State>& measured,
                              const std::vector<Vec3>& goals, double time,
                              const Perception* perception, const PlanSource& plans,
                              PlanView* broadcast, bool* broadcast_ok);

  int num_agents() const { return num_agents_; }
  const ObcaRiskMpcOptions& options() const { return options_; }
  /// The NLP drone `agent` solved last (tests).
  const RiskObcaProblem& last_problem(int agent) const;

 private:
  struct Agent;
  struct Shared;
  void StepAgent(int i, long tick, const std::vector<State>& measured,
                 const std::vector<Vec3>& goals, double time, const Perception* perception,
                 const PlanSource& plans, ObcaRiskMpcResult* result);
  ObcaRiskMpcResult EmptyResult() const;
  /// Drone i's brake after an exception (allocation failure): drops its plan and warm start.
  void Brake(int i, const State& measured, ObcaRiskMpcResult* result);

  int num_agents_ = 0;
  ObcaRiskMpcOptions options_;
  std::unique_ptr<Shared> shared_;
  std::vector<std::unique_ptr<Agent>> agents_;
  long tick_ = 0;  // control steps so far (the plan messages' time stamps)
};

/// The `obca-risk` swarm controller. Throws std::invalid_argument for invalid options.
std::unique_ptr<SwarmController> MakeObcaRiskMpcController(const ControllerSetup& setup,
                                                           const ObcaRiskMpcOptions& options);
/// Drone `agent`'s `obca-risk` controller for the distributed mode (`ObcaRiskMpc::StepDrone`).
std::unique_ptr<DroneController> MakeObcaRiskMpcDroneController(
    const ControllerSetup& setup, const ObcaRiskMpcOptions& options, int agent);

}  // namespace swarmpc
