// Centralised multi-drone MPC with polyhedral obstacles and downwash prisms (thesis ch. 3):
// OBCA keep-out constraints (3.5), problem (3.6), Algorithm 1.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "swarmpc/common/types.h"
#include "swarmpc/control/centralized_settings.h"
#include "swarmpc/control/controller.h"
#include "swarmpc/control/tracking_mpc.h"
#include "swarmpc/geometry/downwash_prism.h"
#include "swarmpc/geometry/polytope.h"
#include "swarmpc/nlp/obca_nlp.h"
#include "swarmpc/qp/qp_solver.h"

namespace swarmpc {

/// Settings of `CentralizedMpc`; see docs/centralized.md.
struct CentralizedMpcOptions {
  /// Model, cost (2.9), limits and flight volume: the tracking MPC's (its `solver` is unused).
  TrackingMpcOptions tracking;
  CentralizedMethod method = CentralizedMethod::kSqp;
  CentralizedCoupling coupling = CentralizedCoupling::kFixedPrisms;
  /// QP backend of the SQP (`MakeQpSolver`); "auto": "riccati" when built, else "ipopt".
  std::string qp_solver = "auto";
  /// SQP iterations per control step (≥ 1) and the stop test: no predicted position moved
  /// more than `sqp_tolerance` [m] (> 0). Warm-started from the shifted previous plan, 1–3
  /// iterations usually suffice; every iterate is feasible for the NLP (inner approximation).
  int sqp_iterations = 3;
  double sqp_tolerance = 1e-3;
  QpSolverOptions qp_options;  ///< for the SQP's QPs (tolerance, iterations)
  /// d_min to obstacles = body radius + `obstacle_margin` [m]; d_min to a neighbour's prism =
  /// `agent_margin` [m]. Both ≥ 0.
  double obstacle_margin = 0.2;
  double agent_margin = 0.25;
  DownwashPrism prism;
  /// Penalty ½ w₂ s² + w₁ s on a keep-out violation s [m] (both ≥ 0; both 0: hard). Soft so
  /// the problem stays feasible when plant mismatch pushes a drone inside a margin.
  double collision_l2 = 1e4, collision_l1 = 1e3;
  /// Wall-time budget per control step [s]; ≤ 0: none. SQP: no new iteration is started after
  /// it (the last iterate is feasible); IPOPT: a timed-out solve is a failure.
  double time_budget_s = 0.0;
  ObcaIpoptOptions ipopt;

  bool IsValid(std::string* error) const;
  /// `qp_solver` with "auto" resolved.
  std::string ResolvedQpSolver() const;
};

/// One control step of the whole swarm.
struct CentralizedMpcResult {
  std::vector<Input> wrenches;               ///< absolute commands, always finite
  std::vector<char> fallback;                ///< per drone: the fallback flew
  std::vector<std::vector<Vec3>> predicted;  ///< per drone: x_1..x_N positions
  std::vector<double> solve_times_s;         ///< one per optimisation solved
  int failures = 0;                          ///< drones on a fallback this step
  int sqp_iterations = 0;                    ///< max over drones (SQP)
  ObcaNlpSummary nlp_summary;                ///< IPOPT methods
};

/// The centralised MPC of thesis ch. 3 for a swarm of identical drones. Each step (Algorithm 1):
/// neighbours' predictions are the previous solution shifted by one step (hover at the
/// measured position on the first step); each drone's keep-out constraints are every obstacle
/// and every neighbour's `DownwashPrism` at its predicted position for that step; the problem
/// (3.6) is solved by the chosen method; the first input of each plan is applied.
///
/// Fallback (a failed or timed-out solve of a drone): fly the drone's previous plan shifted by
/// one step (what its neighbours predicted) while one remains, for at most N − 1 consecutive
/// steps; without one, the tracking MPC's LQR brake to hover at the measured position. Counted
/// in `failures`; never throws in `Step`, never returns a non-finite wrench.
class CentralizedMpc {
 public:
  /// Throws std::invalid_argument for invalid options or an unknown QP backend.
  CentralizedMpc(const VehicleParams& vehicle, const std::vector<Polytope>& obstacles,
                 int num_agents, const CentralizedMpcOptions& options);

  CentralizedMpcResult Step(const std::vector<State>& measured, const std::vector<Vec3>& goals);

  // --- building blocks (tests, benchmarks) ---
  int num_agents() const { return num_agents_; }
  const CentralizedMpcOptions& options() const { return options_; }
  /// Neighbour predictions for the next step: [agent][l − 1], l = 1..N (Algorithm 1, lines 2–4).
  std::vector<std::vector<Vec3>> Predictions(const std::vector<State>& measured) const;
  /// Problem (3.6) at `measured` with the given predictions (ignored for the joint coupling).
  ObcaNlpProblem BuildProblem(const std::vector<State>& measured, const std::vector<Vec3>& goals,
                              const std::vector<std::vector<Vec3>>& predictions,
                              CentralizedCoupling coupling) const;
  /// Result of the SQP on one drone's NLP.
  struct SqpResult {
    bool ok = false;
    int iterations = 0;
    double last_step = 0.0;  ///< max position change of the last iteration [m]
    OcpQpSolution qp_solution;
    QpSummary last_summary;
    OcpQp qp;  ///< the last QP solved
  };
  /// Runs the SQP on `agent` of `problem` (fixed prisms) from the linearisation points
  /// `initial` (N + 1 states; positions of 1..N used), using drone `solver_index`'s QP solver.
  SqpResult SolveSqp(const ObcaNlpAgent& agent, const std::vector<Eigen::VectorXd>& initial,
                     int max_iterations, double tolerance, int solver_index,
                     double deadline_s = 0.0);
  /// Number of QP rows (keep-out half-spaces) per stage of each drone's SQP.
  int rows_per_stage() const;

 private:
  void StoreSolution(int i, const std::vector<Eigen::VectorXd>& x,
                     const std::vector<Eigen::VectorXd>& u);
  void ApplyFallback(int i, const State& measured, CentralizedMpcResult* result);

  VehicleParams vehicle_;
  std::vector<std::shared_ptr<const Polytope>> obstacles_;
  std::shared_ptr<const Polytope> prism_;
  int num_agents_ = 0;
  CentralizedMpcOptions options_;
  std::vector<TrackingMpc> tracking_;  // per drone: the linear-quadratic part and the brake
  std::vector<std::unique_ptr<QpSolver>> qp_solvers_;
  std::vector<OcpQpSolution> qp_warm_;
  std::vector<char> have_qp_warm_;
  ObcaIpoptSolver nlp_solver_;
  // Per drone: the current plan (x_0..x_N, u_0..u_{N−1}) and whether it is valid.
  std::vector<std::vector<Eigen::VectorXd>> plan_x_, plan_u_;
  std::vector<char> plan_valid_;
  std::vector<int> consecutive_fallbacks_;
};

/// The `centralized` swarm controller (`centralized-joint` with `CentralizedCoupling::kJoint`).
/// Throws std::invalid_argument for invalid options or an unknown QP backend.
std::unique_ptr<SwarmController> MakeCentralizedController(const ControllerSetup& setup,
                                                           const CentralizedMpcOptions& options);

/// Penetration of drone positions into each other's downwash prisms, for checking flights:
/// max over ordered pairs (i, j), i ≠ j, of −SignedDistance of p_i to `prism` at p_j, i.e. > 0
/// when some drone is inside another's prism. `positions[i]` is drone i's position.
double MaxPrismPenetration(const DownwashPrism& prism, const std::vector<Vec3>& positions);

}  // namespace swarmpc
