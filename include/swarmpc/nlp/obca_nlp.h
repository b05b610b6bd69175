// The multi-drone OBCA nonlinear program (thesis (3.5)–(3.6)) and its IPOPT solver.
#pragma once

#include <Eigen/Core>
#include <Eigen/SparseCore>
#include <memory>
#include <string>
#include <vector>

#include "swarmpc/common/types.h"
#include "swarmpc/geometry/polytope.h"
#include "swarmpc/geometry/polytope_dual.h"
#include "swarmpc/nlp/ipopt_nlp_solver.h"
#include "swarmpc/qp/ocp_qp.h"

namespace swarmpc {

/// One keep-out constraint of one drone, imposed at every stage l = 1..N of its horizon:
///   dist(p_l, P_l) ≥ d_min  through (3.5):  λ_l ≥ 0,  (G (p_l − c_l) − h)ᵀ λ_l + s_l ≥ d_min,
///   ‖Gᵀ λ_l‖² ≤ 1,  s_l ≥ 0 costing ½ w₂ s² + w₁ s (s absent when both weights are 0: hard),
/// where P_l = {q : G (q − c_l) ≤ h} is `shape` moved by c_l. c_l is `offsets[l − 1]` for a
/// static obstacle or a neighbour's prism at its predicted position (Algorithm 1), or the
/// decision variable p_l of drone `other_agent` (the fully coupled variant).
struct ObcaAvoidance {
  std::shared_ptr<const Polytope> shape;  ///< (G, h) = (shape->A(), shape->b()), unit rows
  int other_agent = -1;                   ///< ≥ 0: c_l is that agent's position variable
  std::vector<Vec3> offsets;              ///< N translations [m] (used when other_agent < 0)
  double d_min = 0.0;                     ///< required distance [m] ≥ 0
  double slack_l2 = 1e4, slack_l1 = 1e3;  ///< penalty on s (both 0: hard constraint)
  bool soft() const { return slack_l2 > 0 || slack_l1 > 0; }
};

/// One drone of the NLP: its linear-quadratic OCP (12 states, 4 inputs, no general rows, S = 0;
/// soft state bounds are kept soft with slacks as in `IpoptQpSolver`) and its keep-out
/// constraints.
struct ObcaNlpAgent {
  OcpQp qp;
  std::vector<ObcaAvoidance> avoid;
};

/// Problem (3.6): Σ_i cost_i subject to each drone's dynamics, bounds and keep-out constraints.
/// Drones are coupled only through `ObcaAvoidance::other_agent`; with fixed prisms the problem
/// is separable and solving it at once or drone by drone gives the same solution.
struct ObcaNlpProblem {
  std::vector<ObcaNlpAgent> agents;
  /// Same horizon for all agents, x0 sizes, no general rows, S = 0, valid QPs, valid
  /// avoidances (shape set, N offsets when static, other_agent a different agent).
  bool IsValid(std::string* error) const;
};

/// Primal solution of an `ObcaNlpProblem`, per agent.
struct ObcaNlpSolution {
  std::vector<std::vector<Eigen::VectorXd>> x;  ///< [agent][0..N] states (x[.][0] = x0)
  std::vector<std::vector<Eigen::VectorXd>> u;  ///< [agent][0..N−1] inputs
  /// [agent][l − 1][avoidance]: λ_l and s_l of each keep-out constraint.
  std::vector<std::vector<std::vector<Eigen::VectorXd>>> lambda;
  std::vector<std::vector<std::vector<double>>> slack;
  double objective = 0.0;
};

/// The NLP in IPOPT's form, z = variables: per agent and stage l = 1..N a block
/// [x_l (12), u_{l−1} (4), one slack per soft state bound of stage l, then per avoidance λ_l
/// (rows of G) and s_l (if soft)]; rows per block: dynamics A x_{l−1} + B u_{l−1} + c − x_l = 0,
/// the two slack rows x − s ≤ hi, x + s ≥ lo of each soft state bound, then per avoidance the
/// distance row (≥ d_min) and the norm row (≤ 1). Hard state and input bounds, λ ≥ 0 and s ≥ 0
/// are variable bounds. Exact sparse first and second derivatives (the only nonlinear terms are
/// the bilinear (G p − G c − h)ᵀλ and the quadratic λᵀGGᵀλ). Immutable after construction;
/// the `SparseNlp` that `ObcaIpoptSolver` hands to IPOPT, and used by the derivative tests.
class ObcaNlpEvaluator final : public SparseNlp {
 public:
  explicit ObcaNlpEvaluator(const ObcaNlpProblem& problem);
  int num_variables() const override { return n_; }
  int num_constraints() const override { return m_; }
  int jacobian_nonzeros() const { return static_cast<int>(jac_row_.size()); }
  int hessian_nonzeros() const { return static_cast<int>(hess_row_.size()); }

  double Objective(const Eigen::VectorXd& z) const;
  Eigen::VectorXd Gradient(const Eigen::VectorXd& z) const;
  Eigen::VectorXd Constraints(const Eigen::VectorXd& z) const;
  /// Sparsity (row, col) of the constraint Jacobian, and its values at z in the same order.
  const std::vector<int>& jacobian_rows() const override { return jac_row_; }
  const std::vector<int>& jacobian_cols() const override { return jac_col_; }
  void JacobianValues(const Eigen::VectorXd& z, double* values) const;
  /// Lower triangle (row ≥ col) of ∇²(σ f + Σ y_r g_r), structure and values.
  const std::vector<int>& hessian_rows() const override { return hess_row_; }
  const std::vector<int>& hessian_cols() const override { return hess_col_; }
  void HessianValues(const Eigen::VectorXd& z, double sigma, const Eigen::VectorXd& y,
                     double* values) const;

  void Bounds(Eigen::VectorXd* z_lo, Eigen::VectorXd* z_hi, Eigen::VectorXd* g_lo,
              Eigen::VectorXd* g_hi) const;

  /// `SparseNlp`: the functions above on IPOPT's arrays (f must be finite).
  void EvalBounds(double* z_lo, double* z_hi, double* g_lo, double* g_hi) const override;
  bool EvalObjective(const double* z, double* f) const override;
  bool EvalGradient(const double* z, double* grad) const override;
  bool EvalConstraints(const double* z, double* g) const override;
  bool EvalJacobian(const double* z, double* values) const override;
  bool EvalHessian(const double* z, double sigma, const double* y, double* values) const override;

  /// The primal point of `guess` (states, inputs; λ and s when their sizes match, else λ from
  /// `ComputePolytopeDual` at the guessed positions and the smallest feasible slack).
  Eigen::VectorXd Pack(const ObcaNlpSolution& guess) const;
  /// The `ObcaNlpSolution` of z.
  void Unpack(const Eigen::VectorXd& z, ObcaNlpSolution* solution) const;
  /// A guess holding every drone at x0 with zero inputs (hover).
  ObcaNlpSolution HoldGuess() const;
  /// Shifts a primal (size n) or row-dual (size m) vector by one stage in place: block l takes
  /// block l + 1, the last block is kept. For warm starts of the next MPC step.
  void ShiftVariables(Eigen::VectorXd* z) const;
  void ShiftRows(Eigen::VectorXd* y) const;

  const ObcaNlpProblem& problem() const { return problem_; }

 private:
  struct Block {
    int var = 0, row = 0;                   // first variable / row of the block
    int x = 0, u = 0;                       // variable offsets
    std::vector<int> sx_state;              // state index of each soft slack
    std::vector<int> sx_var, sx_up, sx_lo;  // slack variable, rows (−1 when absent)
    std::vector<int> lam, slack;  // per avoidance: first λ, slack variable (−1 if hard)
    std::vector<int> dist_row, norm_row;
    int nvar = 0, nrow = 0;
  };
  const Block& block(int agent, int stage) const { return blocks_[agent][stage - 1]; }
  void BuildStructure();
  // Calls fn(agent index, l, agent, block, stage l − 1, stage l) for every agent and l = 1..N.
  template <typename Fn>
  void ForEachStage(Fn&& fn) const;
  // The centre of `av` at stage l: the other agent's position in z, else the stage's offset.
  Vec3 Center(const ObcaAvoidance& av, int l, const Eigen::VectorXd& z) const;
  // One pass over the Jacobian / Hessian entries, put(row, col, value): the same code builds
  // the structure (at z = 0, y = 0) and the values.
  template <typename Put>
  void VisitJacobian(const Eigen::VectorXd& z, Put&& put) const;
  template <typename Put>
  void VisitHessian(double sigma, const Eigen::VectorXd& y, Put&& put) const;

  ObcaNlpProblem problem_;
  int horizon_ = 0;
  std::vector<std::vector<Block>> blocks_;  // [agent][l − 1]
  int n_ = 0, m_ = 0;
  bool uniform_ = true;  // equal block sizes along each agent's horizon (shift possible)
  std::vector<int> jac_row_, jac_col_, hess_row_, hess_col_;
};

/// IPOPT settings of `ObcaIpoptSolver`.
struct ObcaIpoptOptions {
  double tolerance = 1e-6;   ///< IPOPT `tol` (and acceptable_tol ×100), > 0
  int max_iterations = 300;  ///< > 0
  double time_budget_s = 0;  ///< wall-time budget per solve [s]; ≤ 0: none
  /// Start from the stored (and possibly shifted) previous primal-dual solution when its size
  /// matches; otherwise from the guess passed in `solution` (or hover at x0).
  bool warm_start = true;
  /// Barrier parameter of a warm-started solve: small enough to keep the good start, large
  /// enough that IPOPT does not stall on the nonconvex constraints.
  double warm_mu_init = 1e-4;
  /// IPOPT's derivative checker: "none", "first-order", "second-order" (tests).
  std::string derivative_test = "none";
  /// When non-empty, IPOPT writes its log there (print level `file_print_level`).
  std::string output_file;
  int file_print_level = 5;
};

struct ObcaNlpSummary {
  NlpStatus status = NlpStatus::kNumericalError;
  int iterations = 0;
  double objective = 0.0;
  double constraint_violation = 0.0;
  double solve_time_s = 0.0;
  int num_variables = 0, num_constraints = 0, jacobian_nonzeros = 0, hessian_nonzeros = 0;
  std::string message;
  bool ok() const { return status == NlpStatus::kSolved; }
  std::string BriefReport() const;
};

/// Solves an `ObcaNlpProblem` with IPOPT 3.11 (MUMPS, exact Hessian) on `IpoptNlpSolver`. Never
/// throws and never prints; serialised process-wide with every other IPOPT solve
/// (`IpoptProcessLock`: MUMPS keeps static state).
/// Keeps the last primal-dual solution for warm starts; `ShiftWarmStart` moves it one stage
/// forward (Algorithm 1's shifted previous solution).
class ObcaIpoptSolver {
 public:
  ObcaIpoptSolver();
  ~ObcaIpoptSolver();
  ObcaIpoptSolver(const ObcaIpoptSolver&) = delete;
  ObcaIpoptSolver& operator=(const ObcaIpoptSolver&) = delete;

  /// Solves; `solution` is both the fallback initial guess (when there is no stored warm start)
  /// and the output.
  ObcaNlpSummary Solve(const ObcaNlpProblem& problem, const ObcaIpoptOptions& options,
                       ObcaNlpSolution* solution);
  /// Shifts the stored primal-dual solution by one stage (no-op without one).
  void ShiftWarmStart();
  void ResetWarmStart();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace swarmpc
