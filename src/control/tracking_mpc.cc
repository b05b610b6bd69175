#include "swarmpc/control/tracking_mpc.h"

#include <Eigen/Cholesky>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "swarmpc/common/check.h"
#include "swarmpc/nlp/qp_solvers.h"

namespace swarmpc {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

struct Lqr {
  Eigen::Matrix<double, kNu, kNx> K;  // u = −K x
  MatA P;                             // cost-to-go xᵀ P x
};

/// Discrete-time LQR by iterating the Riccati difference equation to its fixed point (the
/// DARE). O(iterations · nx³); runs once at setup.
Lqr DiscreteLqr(const MatA& A, const MatB& B, const MatA& Q,
                const Eigen::Matrix<double, kNu, kNu>& R) {
  MatA P = Q;
  Eigen::Matrix<double, kNu, kNx> K = Eigen::Matrix<double, kNu, kNx>::Zero();
  for (int iter = 0; iter < 100000; ++iter) {
    const Eigen::Matrix<double, kNu, kNu> S = R + B.transpose() * P * B;
    K = S.ldlt().solve(B.transpose() * P * A);
    const MatA next = Q + A.transpose() * P * (A - B * K);
    const double change = (next - P).cwiseAbs().maxCoeff();
    P = 0.5 * (next + next.transpose());
    if (change <= 1e-10 * (1.0 + P.cwiseAbs().maxCoeff())) break;
  }
  return {K, P};
}

}  // namespace

bool TrackingMpcOptions::IsValid(std::string* error) const {
  if (!(dt > 0) || !std::isfinite(dt)) return Invalid(error, "dt must be positive");
  if (horizon < 1) return Invalid(error, "horizon must be at least 1");
  if (!q_diag.allFinite() || (q_diag.array() < 0).any()) return Invalid(error, "Q must be >= 0");
  if (!r_diag.allFinite() || (r_diag.array() <= 0).any()) return Invalid(error, "R must be > 0");
  if ((limits.velocity.array() <= 0).any() || !(limits.angle > 0) || !(limits.rate > 0) ||
      (limits.input.array() <= 0).any()) {
    return Invalid(error, "limits must be positive");
  }
  if (!(state_bound_l2 >= 0) || !(state_bound_l1 >= 0) || state_bound_l2 + state_bound_l1 <= 0) {
    return Invalid(error, "state-bound penalties must be >= 0 and not both zero");
  }
  return solver_options.IsValid(error);
}

TrackingMpc::TrackingMpc(const VehicleParams& vehicle, const TrackingMpcOptions& options)
    : vehicle_(vehicle), options_(options) {
  RequireValid(options, "tracking MPC");
  solver_ = MakeQpSolver(options.solver);
  if (!solver_)
    throw std::invalid_argument("tracking MPC: unknown QP solver '" + options.solver + "'");
  model_ = HoverModel(vehicle, options.dt, options.discretization);

  const int N = options.horizon;
  qp_.Resize(N, kNx, kNu, 0);
  const MatA Q = options.q_diag.asDiagonal();
  const Eigen::Matrix<double, kNu, kNu> R = options.r_diag.asDiagonal();
  const Lqr lqr = DiscreteLqr(model_.A, model_.B, Q, R);
  lqr_gain_ = lqr.K;
  terminal_weight_ = options.terminal_cost == TerminalCost::kLqr ? lqr.P : Q;

  // Symmetric state limits: position inside the flight volume (shrunk by the body radius),
  // velocity, Euler angles and body rates (mission §2). All soft; inputs hard.
  State x_hi = State::Zero();
  x_hi.segment<3>(kVx) = options.limits.velocity;
  x_hi.segment<3>(kRoll).setConstant(options.limits.angle);
  x_hi.segment<3>(kP).setConstant(options.limits.rate);
  State x_lo = -x_hi;
  x_lo.segment<3>(kX) = options.bounds_min.array() + options.body_radius;
  x_hi.segment<3>(kX) = options.bounds_max.array() - options.body_radius;

  for (int k = 0; k <= N; ++k) {
    OcpQpStage& st = qp_.stages[k];
    // (2.9) without the ½ of the QP form: weights doubled. Stage 0's state term is constant;
    // the last stage carries the terminal weight.
    st.Q = (k == 0 ? MatA::Zero() : k == N ? MatA(2.0 * terminal_weight_) : MatA(2.0 * Q));
    st.q = Eigen::VectorXd::Zero(kNx);
    if (k < N) {
      st.A = model_.A;
      st.B = model_.B;
      st.c = Eigen::VectorXd::Zero(kNx);
      st.R = 2.0 * R;
      st.r = Eigen::VectorXd::Zero(kNu);
      st.S = Eigen::MatrixXd::Zero(kNu, kNx);
      st.u_lo = -options.limits.input;
      st.u_hi = options.limits.input;
    }
    if (k > 0) {
      st.x_lo = x_lo;
      st.x_hi = x_hi;
      st.x_soft_l2 = Eigen::VectorXd::Constant(kNx, options.state_bound_l2);
      st.x_soft_l1 = Eigen::VectorXd::Constant(kNx, options.state_bound_l1);
    }
  }
  qp_.x0 = Eigen::VectorXd::Zero(kNx);
}

Input TrackingMpc::FallbackWrench(const State& measured) const {
  State error = measured;
  error.segment<3>(kX).setZero();  // hold the current position: brake to hover
  Input u = -lqr_gain_ * error;
  u = u.cwiseMax(-options_.limits.input).cwiseMin(options_.limits.input);
  return model_.u_eq + u;
}

TrackingMpcResult TrackingMpc::Step(const State& measured, const Vec3& goal) {
  TrackingMpcResult result;
  Step(measured, goal, &result);
  return result;
}

void TrackingMpc::Step(const State& measured, const Vec3& goal, TrackingMpcResult* result) {
  result->fallback = false;
  result->predicted_positions.clear();
  const int N = options_.horizon;
  qp_.x0 = measured;
  State x_ref = State::Zero();
  x_ref.segment<3>(kX) = goal;
  const MatA Q = options_.q_diag.asDiagonal();
  for (int k = 1; k < N; ++k) qp_.stages[k].q = -2.0 * Q * x_ref;
  qp_.stages[N].q = -2.0 * terminal_weight_ * x_ref;

  // Warm start: the previous solution shifted by one step.
  if (have_solution_) {
    for (int k = 0; k < N; ++k) {
      solution_.x[k] = solution_.x[k + 1];
      if (k + 1 < N) solution_.u[k] = solution_.u[k + 1];
    }
    solution_.x[0] = measured;
  }
  QpSolverOptions solver_options = options_.solver_options;
  solver_options.warm_start = have_solution_;
  result->summary = solver_->Solve(qp_, solver_options, &solution_);

  const bool ok = result->summary.ok() && solution_.u.size() == static_cast<size_t>(N) &&
                  solution_.u[0].allFinite();
  if (!ok) {
    have_solution_ = false;
    result->fallback = true;
    result->wrench = FallbackWrench(measured);
    return;
  }
  have_solution_ = true;
  result->wrench = model_.u_eq + Input(solution_.u[0]);
  result->predicted_positions.reserve(N);
  for (int k = 1; k <= N; ++k) result->predicted_positions.push_back(solution_.x[k].head<3>());
}

}  // namespace swarmpc
