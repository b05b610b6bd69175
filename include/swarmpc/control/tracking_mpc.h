// The baseline tracking MPC (2.9)–(2.10) for one drone on the discrete hover model (2.8).
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "swarmpc/common/types.h"
#include "swarmpc/control/controller.h"
#include "swarmpc/control/tracking_settings.h"
#include "swarmpc/dynamics/multirotor_model.h"
#include "swarmpc/qp/qp_solver.h"

namespace swarmpc {

/// Settings of the tracking MPC. Defaults: the prototype's centralised values (mission §2).
struct TrackingMpcOptions {
  double dt = 0.1;   ///< control period [s] > 0
  int horizon = 20;  ///< T ≥ 1
  Discretization discretization = Discretization::kZeroOrderHold;
  Eigen::Matrix<double, kNx, 1> q_diag = DefaultStateWeights();  ///< Q ≥ 0 (2.9)
  Input r_diag = DefaultInputWeights();                          ///< R > 0 (2.9)
  MpcLimits limits;
  /// Weight of the last predicted state. kLqr (default): the infinite-horizon LQR cost-to-go P
  /// of the same model and weights (the DARE solution), so that the unconstrained MPC equals
  /// the LQR and a short horizon does not make the closed loop sluggish or overshoot;
  /// kStage: Q, as in the thesis's (2.9).
  TerminalCost terminal_cost = TerminalCost::kLqr;
  /// Flight volume for the predicted positions (soft), shrunk by `body_radius`.
  Vec3 bounds_min = Vec3::Constant(-1e6), bounds_max = Vec3::Constant(1e6);
  double body_radius = 0.0;
  /// Penalty on violating the (soft) state bounds: ½ w s² + w₁ s per unit of violation.
  double state_bound_l2 = 1e4, state_bound_l1 = 1e3;
  std::string solver = "riccati";
  QpSolverOptions solver_options;

  bool IsValid(std::string* error) const;
};

/// Result of one MPC step.
struct TrackingMpcResult {
  Input wrench = Input::Zero();  ///< absolute command (hover input added)
  bool fallback = false;         ///< solver failed: `wrench` is the braking fallback
  QpSummary summary;
  std::vector<Vec3> predicted_positions;  ///< x_1..x_T positions (empty on fallback)
};

/// One drone's tracking MPC: min Σ_{l=1..T} (x_l − x_ref)ᵀQ(x_l − x_ref) + Σ_{l=0..T−1} u_lᵀRu_l
/// s.t. x_{l+1} = A x_l + B u_l (2.8), |u| ≤ u_max (hard), |v|, |angles|, |rates| ≤ limits and the
/// positions inside the flight volume (soft, exact-penalty slacks keep the QP feasible under
/// noise). u is the deviation from hover. The QP is built once; each step updates x0 and the
/// reference. Fallback when the solve fails: the infinite-horizon LQR of the same model and
/// weights regulating to hover at the measured position (a brake), clipped to the input limits.
class TrackingMpc {
 public:
  /// Throws std::invalid_argument for invalid options or an unknown solver.
  TrackingMpc(const VehicleParams& vehicle, const TrackingMpcOptions& options);

  /// One control step from the measured state toward `goal` (reference: hover at goal, yaw 0).
  TrackingMpcResult Step(const State& measured, const Vec3& goal);
  /// The same step into `result` (overwritten): a warm step allocates nothing when `result`
  /// is reused.
  void Step(const State& measured, const Vec3& goal, TrackingMpcResult* result);

  const DiscreteLinearModel& model() const { return model_; }
  const OcpQp& qp() const { return qp_; }
  /// LQR gain of the fallback (u = −K (x − x_hold)).
  const Eigen::Matrix<double, kNu, kNx>& fallback_gain() const { return lqr_gain_; }
  /// The braking fallback command for `measured` (absolute wrench).
  Input FallbackWrench(const State& measured) const;

 private:
  VehicleParams vehicle_;
  TrackingMpcOptions options_;
  DiscreteLinearModel model_;
  OcpQp qp_;
  OcpQpSolution solution_;
  bool have_solution_ = false;
  std::unique_ptr<QpSolver> solver_;
  Eigen::Matrix<double, kNu, kNx> lqr_gain_;
  MatA terminal_weight_;
};

/// The `tracking` controller: every drone flies its own `TrackingMpc` to its goal, ignoring the
/// others (no collision avoidance). Throws std::invalid_argument for invalid options.
std::unique_ptr<SwarmController> MakeTrackingController(const ControllerSetup& setup,
                                                        const TrackingMpcOptions& options);
/// Drone `agent`'s `tracking` controller for the distributed mode.
std::unique_ptr<DroneController> MakeTrackingDroneController(const ControllerSetup& setup,
                                                             const TrackingMpcOptions& options,
                                                             int agent);

}  // namespace swarmpc
