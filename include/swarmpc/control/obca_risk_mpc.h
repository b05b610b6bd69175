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
#include "swarmpc/control/decentralized_mpc.h"
#include "swarmpc/control/perception.h"
#include "swarmpc/control/tracking_mpc.h"
#include "swarmpc/geometry/world.h"
#include "swarmpc/nlp/risk_obca_nlp.h"
#include "swarmpc/planning/path_planner.h"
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

/// One control step of the whole swarm, with each drone's NLP size and IPOPT summary.
struct ObcaRiskMpcResult : DecentralizedMpcResult {
  std::vector<int> keep_outs;              ///< per drone: all keep-outs in its NLP
  std::vector<RiskObcaSummary> summaries;  ///< per drone: its last IPOPT solve
};

/// The decentralised polyhedral risk-aware MPC for a swarm of identical drones (Algorithm 2
/// with the keep-outs of ch. 3 and the risk constraints of mission §5): a `DecentralizedMpc`
/// whose drones each solve a `RiskObcaDroneProblem`. Neighbours: of the 3K nearest within the
/// sensing radius, the K that come closest within N·dt, predicted from their broadcast plans
/// (`share_plans`) or by constant velocity; risk samples from each drone's own past prediction
/// errors of each neighbour and moving obstacle (none for `RiskType::kDeterministic`). IPOPT
/// runs one solve per process at a time, so drones solve one after another on the calling
/// thread; each uses the plans broadcast at the previous step, so the result does not depend on
/// the order. Fallback (a failed solve): the previous plan shifted by one step, for at most
/// N − 1 consecutive steps, then the LQR brake to hover at the measured position. Counted in
/// `failures`; never throws in `Step`, never returns a non-finite wrench.
class ObcaRiskMpc {
 public:
  /// Throws std::invalid_argument for no drones, invalid options or a planner that cannot be
  /// built.
  ObcaRiskMpc(const VehicleParams& vehicle, const WorldSpec& world, int num_agents,
              const ObcaRiskMpcOptions& options);
  ~ObcaRiskMpc();
  ObcaRiskMpc(const ObcaRiskMpc&) = delete;
  ObcaRiskMpc& operator=(const ObcaRiskMpc&) = delete;

  /// One control step (`DecentralizedMpc::Step`).
  ObcaRiskMpcResult Step(const std::vector<State>& measured, const std::vector<Vec3>& goals,
                         double time, const Perception* perception = nullptr);
  /// The distributed mode's step of drone `agent` (`DecentralizedMpc::StepDrone`).
  ObcaRiskMpcResult StepDrone(int agent, long tick, const std::vector<State>& measured,
                              const std::vector<Vec3>& goals, double time,
                              const Perception* perception, const PlanSource& plans,
                              PlanView* broadcast, bool* broadcast_ok);

  int num_agents() const { return mpc_->num_agents(); }
  const ObcaRiskMpcOptions& options() const { return options_; }
  /// The NLP drone `agent` solved last (tests).
  const RiskObcaProblem& last_problem(int agent) const;
  DecentralizedMpc& mpc() { return *mpc_; }

 private:
  /// `base` with each drone's keep-outs and summary of its solve at `tick`.
  ObcaRiskMpcResult WithSummaries(DecentralizedMpcResult base, long tick) const;

  ObcaRiskMpcOptions options_;
  std::unique_ptr<DecentralizedMpc> mpc_;
};

/// The `obca-risk` swarm controller. Throws std::invalid_argument for invalid options.
std::unique_ptr<SwarmController> MakeObcaRiskMpcController(const ControllerSetup& setup,
                                                           const ObcaRiskMpcOptions& options);
/// Drone `agent`'s `obca-risk` controller for the distributed mode (`DecentralizedMpc::StepDrone`).
std::unique_ptr<DroneController> MakeObcaRiskMpcDroneController(const ControllerSetup& setup,
                                                                const ObcaRiskMpcOptions& options,
                                                                int agent);

}  // namespace swarmpc
