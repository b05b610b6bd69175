// What both OBCA NLPs share (ObcaNlpEvaluator / ObcaIpoptSolver, RiskObcaEvaluator /
// RiskObcaIpoptSolver): the block layout and bounds of the evaluators, and the solver: check the
// arguments, build the evaluator, start from the stored primal-dual point or the packed guess, run
// IpoptNlpSolver, unpack, and keep the point for the next (shifted) warm start.
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <exception>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "swarmpc/common/check.h"
#include "swarmpc/common/log.h"
#include "swarmpc/nlp/ipopt_nlp_solver.h"
#include "swarmpc/qp/ocp_qp.h"

namespace swarmpc {

/// The primal-dual point of the last successful solve and the evaluator of its layout.
template <typename Evaluator>
struct ObcaWarmStart {
  std::unique_ptr<Evaluator> eval;
  IpoptNlpStart point;
  bool valid = false;

  /// Moves the point one stage forward (the shifted previous solution of the next MPC step).
  void Shift() {
    if (!valid || !eval) return;
    eval->ShiftVariables(&point.z);
    eval->ShiftVariables(&point.z_lo_mult);
    eval->ShiftVariables(&point.z_hi_mult);
    eval->ShiftRows(&point.y);
  }
  bool Finite() const { return point.z.allFinite() && point.y.allFinite(); }
};

/// `SparseNlp::EvalBounds` of an evaluator whose `Bounds` fills Eigen vectors.
template <typename Evaluator>
void CopyEvaluatorBounds(const Evaluator& eval, double* z_lo, double* z_hi, double* g_lo,
                         double* g_hi) {
  Eigen::VectorXd zl, zu, gl, gu;
  eval.Bounds(&zl, &zu, &gl, &gu);
  Eigen::Map<Eigen::VectorXd>(z_lo, zl.size()) = zl;
  Eigen::Map<Eigen::VectorXd>(z_hi, zu.size()) = zu;
  Eigen::Map<Eigen::VectorXd>(g_lo, gl.size()) = gl;
  Eigen::Map<Eigen::VectorXd>(g_hi, gu.size()) = gu;
}

/// The variables of one stage's block from index `*n` on: the states (`x`, nx), the inputs
/// (`u`, nu) and a slack per soft state bounded on at least one side (`sx_state`, `sx_var`).
template <class Block>
void AddStageVariables(const OcpQpStage& st, int nx, int nu, Block* b, int* n) {
  constexpr double kInf = std::numeric_limits<double>::infinity();
  b->var = *n;
  b->x = *n;
  *n += nx;
  b->u = *n;
  *n += nu;
  for (int s = 0; s < nx; ++s) {
    if (!st.StateBoundSoft(s) || !(st.x_lo[s] > -kInf || st.x_hi[s] < kInf)) continue;
    b->sx_state.push_back(s);
    b->sx_var.push_back((*n)++);
  }
}

/// The rows of one stage's block from row `*m` on: the dynamics (nx), then per soft state slack
/// its upper and lower row (`sx_up`, `sx_lo`; −1 for an infinite side).
template <class Block>
void AddStageRows(const OcpQpStage& st, int nx, Block* b, int* m) {
  constexpr double kInf = std::numeric_limits<double>::infinity();
  b->row = *m;
  *m += nx;
  for (int s : b->sx_state) {
    b->sx_up.push_back(st.x_hi[s] < kInf ? (*m)++ : -1);
    b->sx_lo.push_back(st.x_lo[s] > -kInf ? (*m)++ : -1);
  }
}

/// The Jacobian entries of one stage's dynamics rows (A x_{l−1} + B u_{l−1} + c − x_l; `xp`:
/// the first variable of x_{l−1}, −1 at l = 1 where x_0 is data) and of its soft state rows
/// (x ∓ slack), to put(row, col, value).
template <class Block, class Put>
void VisitStageJacobian(const OcpQpStage& prev, const Block& b, int xp, int nx, int nu, Put& put) {
  for (int r = 0; r < nx; ++r) {
    const int row = b.row + r;
    if (xp >= 0) {
      for (int j = 0; j < nx; ++j) {
        if (prev.A(r, j) != 0.0) put(row, xp + j, prev.A(r, j));
      }
    }
    for (int j = 0; j < nu; ++j) {
      if (prev.B(r, j) != 0.0) put(row, b.u + j, prev.B(r, j));
    }
    put(row, b.x + r, -1.0);
  }
  for (size_t s = 0; s < b.sx_state.size(); ++s) {
    if (b.sx_up[s] >= 0) {
      put(b.sx_up[s], b.x + b.sx_state[s], 1.0);
      put(b.sx_up[s], b.sx_var[s], -1.0);
    }
    if (b.sx_lo[s] >= 0) {
      put(b.sx_lo[s], b.x + b.sx_state[s], 1.0);
      put(b.sx_lo[s], b.sx_var[s], 1.0);
    }
  }
}

/// A `put(row, col, value)` of a Jacobian visitor that records the sparsity: (row, col) into
/// `rows`, `cols`.
inline auto RecordSparsity(std::vector<int>* rows, std::vector<int>* cols) {
  return [rows, cols](int r, int c, double) {
    rows->push_back(r);
    cols->push_back(c);
  };
}

/// The same for a Hessian visitor: the entry's place in the lower triangle (row ≥ col).
inline auto RecordLowerSparsity(std::vector<int>* rows, std::vector<int>* cols) {
  return [rows, cols](int r, int c, double) {
    rows->push_back(std::max(r, c));
    cols->push_back(std::min(r, c));
  };
}

/// A `put(row, col, value)` that writes the values one after the other from `values` on.
inline auto WriteValues(double* values) {
  return [values](int, int, double v) mutable { *values++ = v; };
}

/// Bounds of `n` variables and `m` rows, all unbounded (−inf, +inf).
inline void SetUnbounded(int n, int m, Eigen::VectorXd* z_lo, Eigen::VectorXd* z_hi,
                         Eigen::VectorXd* g_lo, Eigen::VectorXd* g_hi) {
  constexpr double kInf = std::numeric_limits<double>::infinity();
  z_lo->setConstant(n, -kInf);
  z_hi->setConstant(n, kInf);
  g_lo->setConstant(m, -kInf);
  g_hi->setConstant(m, kInf);
}

/// IPOPT options of an OBCA solve from the solver's options (`tolerance`, `max_iterations`,
/// `time_budget_s` from `start`, `warm_mu_init`, `derivative_test`, `output_file`,
/// `file_print_level`, and `bound_relax_factor` when the options have one): acceptable at
/// 100 × tolerance.
template <typename Options>
IpoptNlpOptions ObcaIpoptNlpOptions(const Options& options,
                                    std::chrono::steady_clock::time_point start) {
  IpoptNlpOptions io;
  io.tolerance = options.tolerance;
  io.acceptable_tolerance = 100 * options.tolerance;
  io.max_iterations = options.max_iterations;
  io.time_budget_s = options.time_budget_s;
  io.budget_start = start;
  io.warm_mu_init = options.warm_mu_init;
  if constexpr (requires { options.bound_relax_factor; }) {
    io.bound_relax_factor = options.bound_relax_factor;
  }
  io.derivative_test = options.derivative_test;
  io.output_file = options.output_file;
  io.file_print_level = options.file_print_level;
  return io;
}

/// `BriefReport` of an OBCA summary: `label`, status, iterations (with "(warm)" when the summary
/// has `warm_started` and it is set), objective, violation, time [ms], sizes and the message.
template <typename Summary>
std::string ObcaBriefReport(const char* label, const Summary& s) {
  const char* warm = "";
  if constexpr (requires { s.warm_started; }) warm = s.warm_started ? " (warm)" : "";
  char buffer[320];
  std::snprintf(buffer, sizeof(buffer),
                "%s %s: %d iterations%s, objective %.9e, violation %.2e, %.3f ms, %d variables, "
                "%d constraints, %d + %d nonzeros",
                label, ToString(s.status), s.iterations, warm, s.objective, s.constraint_violation,
                s.solve_time_s * 1e3, s.num_variables, s.num_constraints, s.jacobian_nonzeros,
                s.hessian_nonzeros);
  std::string report(buffer);
  if (!s.message.empty()) report += std::string(" (") + s.message + ")";
  return report;
}

/// The state of an OBCA NLP solver (the pimpl of ObcaIpoptSolver and RiskObcaIpoptSolver): the
/// IPOPT driver and the warm start, and the solve both run.
template <typename Evaluator>
struct ObcaIpoptDriver {
  IpoptNlpSolver ipopt;
  ObcaWarmStart<Evaluator> warm;

  /// One solve of an OBCA NLP (the problem, options, solution and summary types of `Evaluator`)
  /// by `who` (the name in the debug log). Rejects a null `solution`, an invalid problem and
  /// options for which `check_options(&message)` is false (the summary's message); else builds
  /// the evaluator and runs IPOPT from the stored point when `fits(eval, warm)`, else from the
  /// packed guess. `violation(eval, z)`: the summary's constraint violation. Writes `solution`
  /// when IPOPT returned a finite point; keeps the point when solved, else forgets it.
  template <typename Summary, typename Problem, typename Options, typename Solution,
            typename CheckOptions, typename Fits, typename Violation>
  Summary Solve(const char* who, const Problem& problem, const Options& options,
                CheckOptions&& check_options, Fits&& fits, Violation&& violation,
                Solution* solution) {
    const std::chrono::steady_clock::time_point start = std::chrono::steady_clock::now();
    Summary summary;
    if (solution == nullptr) {
      summary.message = "solution is null";
      return summary;
    }
    if (FailsValidation(problem, "invalid problem: ", &summary.message) ||
        !check_options(&summary.message)) {
      return summary;
    }
    try {
      Run(problem, options, start, fits, violation, solution, &summary);
    } catch (const std::exception& e) {
      summary.status = NlpStatus::kNumericalError;
      summary.message = std::string("exception: ") + e.what();
      warm.valid = false;
    }
    summary.solve_time_s =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    if (!summary.ok() && LogEnabled(LogLevel::kDebug)) {
      Log(LogLevel::kDebug, std::string(who) + ": " + summary.BriefReport());
    }
    return summary;
  }

 private:
  template <typename Problem, typename Options, typename Solution, typename Summary, typename Fits,
            typename Violation>
  void Run(const Problem& problem, const Options& options,
           std::chrono::steady_clock::time_point start, Fits& fits, Violation& violation,
           Solution* solution, Summary* summary) {
    auto eval = std::make_unique<Evaluator>(problem);
    summary->num_variables = eval->num_variables();
    summary->num_constraints = eval->num_constraints();
    summary->jacobian_nonzeros = eval->jacobian_nonzeros();
    summary->hessian_nonzeros = eval->hessian_nonzeros();
    const bool use_warm = options.warm_start && warm.valid && fits(*eval, warm) && warm.Finite();
    if constexpr (requires { summary->warm_started; }) summary->warm_started = use_warm;
    IpoptNlpStart cold;
    if (!use_warm) cold.z = eval->Pack(*solution);
    const IpoptNlpResult result =
        ipopt.Solve(*eval, use_warm ? warm.point : cold, ObcaIpoptNlpOptions(options, start));
    summary->iterations = result.iterations;
    summary->status = result.status;
    summary->message = result.message;
    if (result.has_point && result.z.allFinite()) {
      eval->Unpack(result.z, solution);
      summary->objective = solution->objective;
      summary->constraint_violation = violation(*eval, result.z);
      warm.valid = summary->ok();
      if (warm.valid) {
        warm.point.z = result.z;
        warm.point.z_lo_mult = result.z_lo_mult;
        warm.point.z_hi_mult = result.z_hi_mult;
        warm.point.y = result.y;
        warm.eval = std::move(eval);
      }
    } else {
      if (summary->ok()) summary->status = NlpStatus::kNumericalError;
      warm.valid = false;
    }
  }
};

}  // namespace swarmpc
