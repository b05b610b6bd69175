// The structured OCP-QP backend: a primal-dual interior-point method (Mehrotra
// predictor-corrector) whose Newton step is a Riccati recursion over the stages.
#pragma once

#include <memory>
#include <string>

#include "swarmpc/qp/qp_solver.h"

namespace swarmpc {

/// Settings of `RiccatiQpSolver` beyond the shared `QpSolverOptions`.
struct RiccatiQpSolverSettings {
  /// Fraction-to-the-boundary factor of the step length (τ in (0, 1)).
  double fraction_to_boundary = 0.995;
  /// Warm start: slacks and multipliers taken from the previous solution are pushed to at
  /// least this far from zero, scaled by max(1, |bound|) for slacks, so the iteration starts
  /// near the central path instead of on the boundary.
  double warm_push = 1e-2;
  /// Warm start: complementarity the multipliers are centred at (z = max(z_prev, μ0/t)).
  /// 3e-2 takes 4 % fewer iterations than 1e-2 over the nine warm benchmark sequences (7 %
  /// on N = 20 with 4 soft rows; the unconstrained ones take 0.1–0.5 more).
  double warm_mu = 3e-2;
  /// Cold start: initial slacks and multipliers.
  double cold_init = 1.0;
  /// Diagonal regularisation added to the input block of every Riccati stage (keeps R̃ PD
  /// when R is only semidefinite after rounding).
  double regularization = 1e-12;
  /// Use the AVX2 + FMA kernels (the same arithmetic on wider vectors) when the CPU has them;
  /// false forces the baseline x86-64 (SSE2) kernels, e.g. to test both. Results agree to
  /// rounding.
  bool use_avx2 = true;
};

/// Solves an `OcpQp` by a primal-dual interior-point method with Mehrotra's predictor-corrector.
///
/// Every finite bound of a row (state bounds of stages ≥ 1, input bounds, general rows) gets a
/// slack t ≥ 0 and multiplier z ≥ 0; a soft row gets one more slack s ≥ 0 shared by both sides
/// (cost ½ w_l2 s² + w_l1 s) with its own multiplier. All slack and multiplier blocks are
/// eliminated row by row, so the Newton system is an equality-constrained LQ problem with the
/// stage Hessians augmented by the rows' barrier terms, solved by one backward Riccati
/// factorisation (O(Σ_k (nx+nu)² nx_{k+1} + nu³), no dense KKT matrix) and one forward sweep; the
/// corrector reuses the factorisation (a second backward/forward vector sweep, O(Σ (nx+nu)²)).
/// The start is infeasible (dynamics residuals allowed), x_0 = qp.x0 is fixed.
///
/// Allocation: all workspace is sized at the first `Solve` for a given structure (stage sizes,
/// which bounds are finite, which rows are soft); later solves with the same structure (only
/// numbers change, as in MPC) do not allocate, including the solution vectors when `solution`
/// already has the right sizes.
///
/// Warm start (`options.warm_start` and a `solution` of matching sizes): x, u and, when present,
/// the multipliers and soft slacks; slacks are recomputed from the primal and pushed inside by
/// `warm_push`. Otherwise a cold start at x = u = 0 (or the rollout of x0 for x).
///
/// Termination: `kSolved` when the dynamics and row residuals are ≤ tolerance·max(1, primal
/// scale), stationarity ≤ tolerance·max(1, dual scale) and every complementarity product
/// ≤ tolerance·max(1, primal scale)·max(1, dual scale) (the `OcpQpKkt::MaxRelative` measure);
/// `kInfeasible` when the hard constraints are inconsistent (detected when the primal residual
/// stalls while the multipliers diverge, or directly for rows without decision variables);
/// `kMaxIterations`, `kTimeBudgetExceeded` (checked every iteration, steady clock) and
/// `kNumericalError` (non-finite numbers, a failed factorisation, an invalid problem) return
/// the last iterate. Multipliers follow the `OcpQpSolution` sign convention.
class RiccatiQpSolver final : public QpSolver {
 public:
  explicit RiccatiQpSolver(const RiccatiQpSolverSettings& settings = {});
  ~RiccatiQpSolver() override;
  RiccatiQpSolver(const RiccatiQpSolver&) = delete;
  RiccatiQpSolver& operator=(const RiccatiQpSolver&) = delete;

  std::string name() const override { return "riccati"; }
  QpSummary Solve(const OcpQp& qp, const QpSolverOptions& options,
                  OcpQpSolution* solution) override;

  struct Workspace;  ///< opaque: sized per problem structure, reused across solves

 private:
  RiccatiQpSolverSettings settings_;
  std::unique_ptr<Workspace> ws_;
};

/// Floating-point operations of one interior-point iteration of `RiccatiQpSolver` on `qp`
/// (one Riccati factorisation, two back-solves and the row updates, counted from the sizes:
/// a multiply-add is 2 flops). Used by the benchmarks to put measured time per iteration next
/// to the work it does.
double RiccatiFlopsPerIteration(const OcpQp& qp);

}  // namespace swarmpc
