// The optimal-control QP: the problem class of every linear MPC in swarmpc.
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

namespace swarmpc {

/// One stage k of an `OcpQp`. Stage k has nx states and nu inputs (nu = 0 on the last stage);
/// sizes may change from stage to stage. Bounds use ±infinity for "none".
///
/// Cost:  ½ xᵀQx + xᵀSᵀu + ½ uᵀRu + qᵀx + rᵀu           (Q PSD, R PD on stages with inputs)
/// Dynamics (k < N):  x_{k+1} = A x_k + B u_k + c
/// Bounds:  x_lo ≤ x_k ≤ x_hi,  u_lo ≤ u_k ≤ u_hi
/// General: d_lo ≤ C x_k + D u_k ≤ d_hi
/// Soft constraints: row i of the general constraints (or state bound i) is soft when its
/// penalty weights are non-zero: the constraint may be violated by a slack s ≥ 0 that costs
/// ½ w_l2 s² + w_l1 s (both bounds of a row share the weights). Input bounds are always hard.
struct OcpQpStage {
  Eigen::MatrixXd A, B;        ///< nx_{k+1} × nx, nx_{k+1} × nu (empty on the last stage)
  Eigen::VectorXd c;           ///< nx_{k+1}
  Eigen::MatrixXd Q, S, R;     ///< nx × nx, nu × nx, nu × nu
  Eigen::VectorXd q, r;        ///< nx, nu
  Eigen::VectorXd x_lo, x_hi;  ///< nx each; ±inf where unbounded. Ignored on stage 0 (x0 fixed).
  Eigen::VectorXd u_lo, u_hi;  ///< nu each
  Eigen::MatrixXd C, D;        ///< ng × nx, ng × nu
  Eigen::VectorXd d_lo, d_hi;  ///< ng each
  Eigen::VectorXd x_soft_l2, x_soft_l1;  ///< nx each (or empty: all state bounds hard)
  Eigen::VectorXd d_soft_l2, d_soft_l1;  ///< ng each (or empty: all general rows hard)

  int nx() const { return static_cast<int>(Q.rows()); }
  int nu() const { return static_cast<int>(R.rows()); }
  int ng() const { return static_cast<int>(C.rows()); }
  bool StateBoundSoft(int i) const {
    return x_soft_l2.size() > 0 && (x_soft_l2[i] > 0 || x_soft_l1[i] > 0);
  }
  bool GeneralSoft(int i) const {
    return d_soft_l2.size() > 0 && (d_soft_l2[i] > 0 || d_soft_l1[i] > 0);
  }
};

/// A finite-horizon optimal-control QP with stages 0..N and a fixed initial state x0.
/// Stage 0's state is x0 (its state bounds are ignored); its cost term in x0 is a constant.
struct OcpQp {
  Eigen::VectorXd x0;
  std::vector<OcpQpStage> stages;  ///< N + 1 stages; stages.back() has nu = 0

  int horizon() const { return static_cast<int>(stages.size()) - 1; }
  /// Resizes to `horizon` + 1 stages of nx states, nu inputs and ng general constraints each
  /// (none on the last stage's inputs), zero cost, zero dynamics, no bounds, hard constraints.
  /// x0 becomes zero of size nx. Negative arguments are treated as 0.
  void Resize(int horizon, int nx, int nu, int ng);
  /// Checks dimensions and finiteness; on failure returns false and says why in `error`
  /// (may be nullptr). Requires: N + 1 ≥ 1 stages; x0 of size nx_0; on stage k: Q nx×nx and R
  /// nu×nu symmetric (to 1e-10 relative), S nu×nx, q nx, r nu, u_lo/u_hi nu, C ng×nx, D ng×nu,
  /// d_lo/d_hi ng, soft weights both empty or both of size nx (ng), finite and ≥ 0; for k < N
  /// A nx_{k+1}×nx, B nx_{k+1}×nu, c nx_{k+1}; on the last stage nu = 0 and A, B, c empty;
  /// x_lo/x_hi of size nx (stage 0: nx or empty, values ignored). All data finite except bounds,
  /// which may be ±inf but not NaN, with lo ≤ hi, lo < +inf, hi > −inf. Convexity (Q PSD, R PD)
  /// is not checked.
  bool IsValid(std::string* error) const;
  /// Objective value of a candidate (includes the slack penalty of violated soft constraints).
  /// Σ_k ½ x_kᵀQ_k x_k + u_kᵀS_k x_k + ½ u_kᵀR_k u_k + q_kᵀx_k + r_kᵀu_k over k = 0..N, including
  /// the constant stage-0 terms in x[0] (x[0] is used as given; pass x0), plus ½ w_l2 s² + w_l1 s
  /// with s = max(0, lo − v, v − hi) for every soft row (state bounds of stages ≥ 1, general
  /// rows of all stages). Hard constraints are not checked. Returns NaN when `x` (N + 1 states)
  /// or `u` (N inputs) does not match the stage sizes.
  double Objective(const std::vector<Eigen::VectorXd>& x,
                   const std::vector<Eigen::VectorXd>& u) const;
};

/// A primal-dual solution, also usable as a warm start.
struct OcpQpSolution {
  std::vector<Eigen::VectorXd> x;  ///< N + 1 states (x[0] = x0)
  std::vector<Eigen::VectorXd> u;  ///< N inputs
  /// Multipliers of the dynamics rows x_{k+1} = A x_k + B u_k + c (N vectors of nx_{k+1}),
  /// in the Lagrangian f + Σ π_kᵀ(A x_k + B u_k + c − x_{k+1}); may be empty.
  std::vector<Eigen::VectorXd> pi;
  /// Multipliers of the general constraints per stage, positive when the upper bound is active,
  /// negative when the lower is; may be empty.
  std::vector<Eigen::VectorXd> lam_g;
  /// Multipliers of the state and input bounds per stage, same sign convention (may be empty).
  std::vector<Eigen::VectorXd> lam_x, lam_u;
  /// Slack of each soft general constraint per stage (zero where satisfied); may be empty.
  /// An interior-point solver reports its own slack, which exceeds the violation by about the
  /// solver tolerance; entries of hard rows are ignored.
  std::vector<Eigen::VectorXd> slack_g;
  /// Slack of each soft state bound per stage, as `slack_g` (entry 0 is ignored because stage
  /// 0's bounds are); may be empty.
  std::vector<Eigen::VectorXd> slack_x;
  double objective = 0.0;
};

/// The MPC warm start: shifts every per-stage list of `solution` one stage earlier where the
/// sizes of stages k and k+1 agree (x, u, pi, lam_x, lam_u, lam_g, slack_x, slack_g; the last
/// entry is kept), then sets x[0] = x0. Entries whose neighbour differs in size (stage 0's empty
/// general rows, the last stage's empty inputs) stay as they were.
void ShiftOcpQpSolution(const Eigen::VectorXd& x0, OcpQpSolution* solution);

/// KKT residuals of a primal-dual candidate, computed by `ComputeKktResiduals`: the common
/// referee of every OCP-QP backend. All residuals are absolute ∞-norms (≥ 0); `MaxRelative`
/// divides each by the size of the terms it is made of.
///
/// Every bound is a row with value v, bounds lo ≤ v ≤ hi (±inf allowed) and multiplier λ,
/// positive when the upper bound is active and negative when the lower is:
///   state bounds of stages 1..N (v = x_k,i, λ = lam_x[k][i]; stage 0 is ignored),
///   input bounds (v = u_k,i, λ = lam_u[k][i]; always hard),
///   general rows (v = (C_k x_k + D_k u_k)_i, λ = lam_g[k][i]).
/// λ⁺ = max(λ, 0), λ⁻ = max(−λ, 0). Hard rows have slack s = 0. A soft row has the slack s
/// the solution reports (slack_x[k][i] / slack_g[k][i]) or, when that stage's entry is empty,
/// the optimal slack for the given x, u: s = max(0, lo − v, v − hi). Its slack form is
///   v − s ≤ hi (multiplier λ⁺),  v + s ≥ lo (λ⁻),  s ≥ 0 (μ),  cost ½ w_l2 s² + w_l1 s,
/// and stationarity in s defines μ = w_l2 s + w_l1 − |λ|, which must be ≥ 0 with μ s = 0.
/// These are exactly the KKT conditions of the QP (with slacks) in the OcpQpSolution sign
/// convention; the Lagrangian is f + Σ π_kᵀ(A x_k + B u_k + c − x_{k+1}) + Σ λᵀ v (+ slack terms).
struct OcpQpKkt {
  /// max of ‖x[0] − x0‖, ‖A_k x_k + B_k u_k + c_k − x_{k+1}‖ (k < N), the violation
  /// max(0, lo − s − v, v − hi − s) of every row and max(0, −s) of every soft row.
  double primal_residual = 0.0;
  /// max over k of ‖∇_{x_k} L‖ (k = 1..N) and ‖∇_{u_k} L‖ (k = 0..N−1), where
  ///   ∇_{x_k} L = Q x + Sᵀu + q + A_kᵀ π_k (k < N) − π_{k−1} + λ_x + Cᵀ λ_g,
  ///   ∇_{u_k} L = R u + S x + r + B_kᵀ π_k + λ_u + Dᵀ λ_g   (all of stage k).
  double dual_residual = 0.0;
  /// max over rows of λ⁺ |hi + s − v| (finite hi), λ⁻ |v − lo + s| (finite lo), and |μ s| on
  /// soft rows.
  double complementarity = 0.0;
  /// Dual infeasibility: max over rows of λ⁺ where hi = +inf, λ⁻ where lo = −inf, and
  /// max(0, −μ) = max(0, |λ| − w_l2 s − w_l1) on soft rows.
  double sign_violation = 0.0;
  /// The soft rows' part of the above: max of max(0, −μ) and |μ s| (already included in
  /// `sign_violation` and `complementarity`; reported separately for diagnosis).
  double slack_optimality = 0.0;
  /// Largest ∞-norm of the terms summed in the primal residuals: x_k, u_k, A_k x_k, B_k u_k,
  /// c_k, C_k x_k, D_k u_k, s.
  double primal_scale = 0.0;
  /// Largest ∞-norm of the terms summed in the stationarity residuals (Q x, Sᵀu, q, A_kᵀπ_k,
  /// π_{k−1}, λ_x, Cᵀλ_g, R u, S x, r, B_kᵀπ_k, λ_u, Dᵀλ_g) and of w_l2 s + w_l1.
  double dual_scale = 0.0;
  /// False when the solution's sizes do not match the problem or the problem is invalid (then
  /// every residual is +inf). Empty multiplier lists or entries count as zeros.
  bool sizes_ok = true;

  /// max of primal, dual, complementarity and sign residuals.
  double MaxAbsolute() const;
  /// max of primal/max(1, primal_scale), dual/max(1, dual_scale),
  /// complementarity/(max(1, primal_scale)·max(1, dual_scale)) and sign/max(1, dual_scale).
  /// A solution is KKT-optimal to tolerance ε when this is ≤ ε.
  double MaxRelative() const;
};

/// KKT residuals of `solution` (x, u, pi, lam_g, lam_x, lam_u and, if reported, slack_g and
/// slack_x) for `qp`, as defined on `OcpQpKkt`. For an invalid `qp` (see `IsValid`) every
/// residual is +inf. Exact up to rounding; allocates a few small vectors.
OcpQpKkt ComputeKktResiduals(const OcpQp& qp, const OcpQpSolution& solution);

}  // namespace swarmpc
