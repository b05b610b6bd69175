// The interface every OCP-QP backend implements (IPOPT reference, structured interior point, ...).
#pragma once

#include <string>

#include "swarmpc/qp/ocp_qp.h"

namespace swarmpc {

/// Options shared by all backends. Defaults are chosen for 10 Hz MPC.
struct QpSolverOptions {
  /// Convergence tolerance on the scaled KKT residuals; must be positive.
  double tolerance = 1e-8;
  /// Iteration limit; must be positive.
  int max_iterations = 200;
  /// Wall-time budget for one solve [s]; ≤ 0 means none.
  double time_budget_s = 0.0;
  /// Use the previous solution (or the one passed to `Solve`) as the starting point.
  bool warm_start = true;

  bool IsValid(std::string* error) const;
};

enum class QpStatus {
  kSolved,              ///< converged to `tolerance`
  kMaxIterations,       ///< iteration limit reached; the iterate is returned
  kInfeasible,          ///< primal infeasibility detected (hard constraints inconsistent)
  kTimeBudgetExceeded,  ///< `time_budget_s` elapsed; the iterate is returned
  kNumericalError,      ///< factorisation failure, non-finite numbers, or an invalid problem
};

const char* ToString(QpStatus status);

/// How a solve ended. A failed solve is a result, not an exception.
struct QpSummary {
  QpStatus status = QpStatus::kNumericalError;
  int iterations = 0;
  double primal_residual = 0.0;  ///< max violation of dynamics and hard constraints
  double dual_residual = 0.0;    ///< max-norm of the Lagrangian gradient
  double duality_gap = 0.0;      ///< complementarity measure
  double objective = 0.0;
  double solve_time_s = 0.0;
  std::string message;

  bool ok() const { return status == QpStatus::kSolved; }
  std::string BriefReport() const;
};

/// A solver for `OcpQp`. One instance per concurrent user (it keeps a workspace and the
/// previous solution for warm starts); instances are independent and may run in parallel.
class QpSolver {
 public:
  virtual ~QpSolver() = default;
  virtual std::string name() const = 0;
  /// Solves `qp`; on return `solution` holds the best iterate (meaningful when ok()).
  /// When `options.warm_start` and `solution` already holds a compatible solution, it is the
  /// starting point. Never throws for numerical trouble: reports it in the summary.
  virtual QpSummary Solve(const OcpQp& qp, const QpSolverOptions& options,
                          OcpQpSolution* solution) = 0;
};

}  // namespace swarmpc
