// The reference OCP-QP backend: the QP handed to IPOPT (Debian's 3.11, MUMPS) as a sparse NLP.
#pragma once

#include <memory>
#include <string>

#include "swarmpc/qp/qp_solver.h"

namespace swarmpc {

/// IPOPT-specific settings, fixed for the lifetime of an `IpoptQpSolver`.
struct IpoptQpSolverSettings {
  /// IPOPT's Mehrotra predictor-corrector (`mehrotra_algorithm yes`: adaptive barrier update,
  /// least-squares initial point). About half the cold-start iterations (16 vs 29 on an
  /// nx 12, nu 4, N 20 box-constrained QP) and as accurate on the test set, but the
  /// least-squares start discards any warm start, so `warm_start` has no effect in this mode.
  /// Off by default: warm-started MPC solves take 2-5 iterations with the default algorithm.
  bool mehrotra_algorithm = false;
};

/// Solves an `OcpQp` with IPOPT 3.11 (MUMPS): the reference every faster backend is tested
/// against.
///
/// NLP: variables z = [x_1 .. x_N, u_0 .. u_{N−1}, s] (x_0 = qp.x0 is eliminated, so the
/// stage-0 terms in x0 become constants and linear terms); s holds one slack s ≥ 0 per soft row
/// with a finite bound (soft state bounds of stages ≥ 1, then soft general rows, stage by
/// stage), costing ½ w_l2 s² + w_l1 s. Constraints: the dynamics rows
/// A x_k + B u_k + c − x_{k+1} = 0, the hard general rows d_lo ≤ C x + D u ≤ d_hi, and for each
/// soft row two one-sided rows v − s ≤ hi, v + s ≥ lo; hard state and input bounds are variable
/// bounds. Jacobian and Hessian are constant (`jac_c_constant`, `jac_d_constant`,
/// `hessian_constant`) with a dense-block sparsity that depends only on the sizes and on which
/// bounds are finite or soft; it is rebuilt only when that changes. Rows of a stage without
/// decision variables (stage 0 when nu_0 = 0, e.g. N = 0) are constants, evaluated before IPOPT
/// is called: a violated hard one (by more than `tolerance`·max(1, |v|)) is `kInfeasible`, and a
/// problem without variables is solved without IPOPT (0 iterations).
///
/// Options: `tolerance` → IPOPT `tol` and `acceptable_tol`, and also the unscaled
/// `dual_inf_tol`, `constr_viol_tol`, `compl_inf_tol`; `max_iterations` → `max_iter`;
/// `time_budget_s` is wall time (steady clock from the start of `Solve`), checked once per IPOPT
/// iteration in its intermediate callback. IPOPT 3.11's `max_cpu_time` is not used: it measures
/// the CPU time of the whole process (getrusage), so parallel threads would exhaust it early.
/// `warm_start`: the passed solution, or else this instance's previous one, is the starting
/// point when its sizes match — the primal always, the multipliers too when present
/// (`warm_start_init_point yes`, bound pushes and `mu_init` 1e-6). A mismatched warm start is
/// ignored (cold start at z = 0).
///
/// Result: multipliers in the `OcpQpSolution` sign convention; slacks are IPOPT's own (they
/// exceed the violation by ~`tolerance`); the objective is `OcpQp::Objective` (stage-0
/// constants included); summary residuals come from `ComputeKktResiduals`, whose
/// `MaxRelative()` is ≲ `tolerance`. Status: Solve_Succeeded → kSolved;
/// Solved_To_Acceptable_Level and Search_Direction_Becomes_Too_Small → kSolved only if
/// `MaxRelative()` ≤ `tolerance`, else kNumericalError; Infeasible_Problem_Detected →
/// kInfeasible; Maximum_Iterations_Exceeded → kMaxIterations; the wall-time stop (and
/// Maximum_CpuTime_Exceeded) → kTimeBudgetExceeded; anything else (including
/// Not_Enough_Degrees_Of_Freedom, when hard equality rows and fixed inputs outnumber the free
/// inputs) → kNumericalError, with IPOPT's status name in `message`.
///
/// Fixed variables (u_lo = u_hi) use `fixed_variable_treatment make_constraint` so that their
/// multipliers are returned; `bound_relax_factor` is 0 so hard bounds hold exactly.
///
/// Runs on `IpoptNlpSolver`: never throws and never prints, solves serialised process-wide by
/// `IpoptProcessLock` (IPOPT 3.11's MUMPS interface keeps static state); instances are otherwise
/// independent. Slow by nature and allocating on every solve: a reference, not the control-loop
/// solver.
class IpoptQpSolver final : public QpSolver {
 public:
  explicit IpoptQpSolver(const IpoptQpSolverSettings& settings = {});
  ~IpoptQpSolver() override;
  IpoptQpSolver(const IpoptQpSolver&) = delete;
  IpoptQpSolver& operator=(const IpoptQpSolver&) = delete;

  std::string name() const override { return "ipopt"; }
  QpSummary Solve(const OcpQp& qp, const QpSolverOptions& options,
                  OcpQpSolution* solution) override;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace swarmpc
