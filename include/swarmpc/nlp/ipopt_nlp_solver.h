// The one IPOPT driver of swarmpc: a sparse NLP interface and the IPOPT 3.11 (MUMPS) solve of it.
// The IPOPT QP backend and both OBCA NLP solvers are implementations of `SparseNlp` on it.
#pragma once

#include <Eigen/Core>
#include <chrono>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "swarmpc/qp/qp_solver.h"

namespace swarmpc {

/// How an NLP solve ended: the same outcomes as a QP solve (solved, iteration limit,
/// infeasible, time budget, numerical error), with the same `ToString`.
using NlpStatus = QpStatus;

/// A smooth NLP  min f(z)  s.t.  z_lo ≤ z ≤ z_hi,  g_lo ≤ g(z) ≤ g_hi  with sparse derivatives,
/// in the form IPOPT reads it. Sizes and sparsity are fixed while a solve runs. Every array
/// argument has the size its name implies (n variables, m constraints, the nonzero counts).
/// The evaluations return false when they cannot evaluate at z (IPOPT then shortens its step or
/// stops); an exception they throw ends the solve as a numerical error carrying its message.
class SparseNlp {
 public:
  virtual ~SparseNlp() = default;
  virtual int num_variables() const = 0;
  virtual int num_constraints() const = 0;
  /// Sparsity (row, col) of the constraint Jacobian; `EvalJacobian` writes values in this order.
  virtual const std::vector<int>& jacobian_rows() const = 0;
  virtual const std::vector<int>& jacobian_cols() const = 0;
  /// Lower triangle (row ≥ col) of the Lagrangian Hessian; `EvalHessian` writes in this order.
  virtual const std::vector<int>& hessian_rows() const = 0;
  virtual const std::vector<int>& hessian_cols() const = 0;
  /// Variable and row bounds, ±inf where there is none.
  virtual void EvalBounds(double* z_lo, double* z_hi, double* g_lo, double* g_hi) const = 0;
  virtual bool EvalObjective(const double* z, double* f) const = 0;
  virtual bool EvalGradient(const double* z, double* grad) const = 0;
  virtual bool EvalConstraints(const double* z, double* g) const = 0;
  virtual bool EvalJacobian(const double* z, double* values) const = 0;
  /// ∇²(sigma f + Σ_r y_r g_r) at z, the entries of `hessian_rows`/`hessian_cols`.
  virtual bool EvalHessian(const double* z, double sigma, const double* y,
                           double* values) const = 0;

  /// The constraint Jacobian at z as a dense m × n matrix (tests; allocates).
  Eigen::MatrixXd DenseJacobian(const Eigen::VectorXd& z) const;
  /// The full symmetric Lagrangian Hessian at (z, sigma, y), dense n × n (tests; allocates).
  Eigen::MatrixXd DenseHessian(const Eigen::VectorXd& z, double sigma,
                               const Eigen::VectorXd& y) const;
};

/// IPOPT settings fixed for the lifetime of an `IpoptNlpSolver` (all off: IPOPT's defaults).
struct IpoptNlpSettings {
  /// The Jacobian and the Hessian do not depend on z (`jac_c_constant`, `jac_d_constant`,
  /// `hessian_constant`): IPOPT evaluates them once per solve (QPs).
  bool constant_derivatives = false;
  /// Fixed variables (z_lo = z_hi) become equality rows (`fixed_variable_treatment
  /// make_constraint`) so that their bound multipliers are returned.
  bool fixed_variables_as_constraints = false;
  /// Mehrotra's predictor-corrector (`mehrotra_algorithm yes`): discards any warm start.
  bool mehrotra_algorithm = false;
};

/// The start of one solve: z (n values; empty: z = 0) and optionally the multipliers of the
/// variable bounds and rows (all three or none; with them IPOPT starts from this primal-dual
/// point, `warm_start_init_point yes`).
struct IpoptNlpStart {
  Eigen::VectorXd z;
  Eigen::VectorXd z_lo_mult, z_hi_mult, y;
  bool has_duals() const { return y.size() > 0 || z_lo_mult.size() > 0 || z_hi_mult.size() > 0; }
};

/// Options of one solve.
struct IpoptNlpOptions {
  double tolerance = 1e-8;             ///< IPOPT `tol` (scaled KKT error), > 0
  double acceptable_tolerance = 1e-6;  ///< IPOPT `acceptable_tol`
  /// Also bound the unscaled residuals by `tolerance` (`dual_inf_tol`, `constr_viol_tol`,
  /// `compl_inf_tol`); off: IPOPT's defaults.
  bool unscaled_tolerances = false;
  int max_iterations = 3000;  ///< IPOPT `max_iter`, > 0
  /// Wall-time budget [s] from `budget_start` (default: the call to `Solve`), checked once per
  /// IPOPT iteration; ≤ 0 or non-finite: none. IPOPT 3.11's `max_cpu_time` is not used: it
  /// counts the CPU time of the whole process, which parallel threads would exhaust early.
  double time_budget_s = 0.0;
  std::optional<std::chrono::steady_clock::time_point> budget_start;
  /// Barrier parameter `mu_init` of a solve started from given multipliers (IPOPT's
  /// warm-start bound pushes and fractions are then 1e-6); a cold start uses 0.1.
  double warm_mu_init = 1e-6;
  /// IPOPT `bound_relax_factor` (its default 1e-8 relaxes every bound; 0 keeps them exact).
  double bound_relax_factor = 1e-8;
  /// IPOPT's derivative checker: "none", "first-order", "second-order" (tests). When on, it
  /// perturbs by 1e-7 within radius 1 of the start: forward differences of an objective ~1e4
  /// lose ~1e-3 to round-off at IPOPT's default radius 10.
  std::string derivative_test = "none";
  /// When non-empty, IPOPT writes its log there (print level `file_print_level`); the library
  /// never prints to the console.
  std::string output_file;
  int file_print_level = 5;
};

/// How one IPOPT run ended, and the point it returned.
struct IpoptNlpResult {
  /// Solve_Succeeded and Solved_To_Acceptable_Level → kSolved; Maximum_Iterations_Exceeded →
  /// kMaxIterations; Infeasible_Problem_Detected → kInfeasible; the wall-time stop and
  /// Maximum_CpuTime_Exceeded → kTimeBudgetExceeded; anything else (including an exception in
  /// an evaluation) → kNumericalError.
  NlpStatus status = NlpStatus::kNumericalError;
  /// IPOPT stopped short of `tolerance`: Solved_To_Acceptable_Level or
  /// Search_Direction_Becomes_Too_Small (a caller with its own referee may accept these).
  bool acceptable = false;
  int iterations = 0;
  /// "IPOPT <status name>", or why the solve could not run or failed.
  std::string message;
  /// IPOPT returned a point (finalize_solution): z, the bound multipliers, the row multipliers
  /// and f(z). Sizes n, n, n, m.
  bool has_point = false;
  Eigen::VectorXd z, z_lo_mult, z_hi_mult, y;
  double objective = 0.0;
  double solve_time_s = 0.0;  ///< wall time of `Solve` [s]
};

/// Solves `SparseNlp`s with IPOPT 3.11 (MUMPS, exact Hessian). One IPOPT application per
/// instance, set up once: no console journal (`print_level 0`, `sb yes`), options never read
/// from an ipopt.opt file. Never throws and never prints. Solves of all instances are
/// serialised by `IpoptProcessLock`; instances are otherwise independent.
class IpoptNlpSolver {
 public:
  explicit IpoptNlpSolver(const IpoptNlpSettings& settings = {});
  ~IpoptNlpSolver();
  IpoptNlpSolver(const IpoptNlpSolver&) = delete;
  IpoptNlpSolver& operator=(const IpoptNlpSolver&) = delete;

  /// Runs IPOPT on `nlp` from `start`. `nlp` must outlive the call only.
  IpoptNlpResult Solve(const SparseNlp& nlp, const IpoptNlpStart& start,
                       const IpoptNlpOptions& options);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// IPOPT 3.11's MUMPS interface keeps static state (an MPI instance counter): one IPOPT solve at
/// a time per process. `IpoptNlpSolver` holds this lock around every IPOPT run.
std::mutex& IpoptProcessLock();

}  // namespace swarmpc
