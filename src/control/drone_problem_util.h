// Small pieces the per-drone problems of the decentralised MPC share (orca_qp_problem.cc,
// corridor_qp_problem.cc, risk_obca_drone_problem.cc).
#pragma once

#include <algorithm>
#include <limits>
#include <vector>

#include "swarmpc/common/types.h"
#include "swarmpc/qp/ocp_qp.h"
#include "swarmpc/qp/qp_solver.h"
#include "swarmpc/risk/prediction_errors.h"
#include "swarmpc/risk/risk_measures.h"

namespace swarmpc::internal {

/// The tracking cost (2.9) of stage `st` toward hover at `target`: q = −Q x_ref with only the
/// positions of x_ref non-zero.
inline void TrackTarget(const Vec3& target, OcpQpStage* st) {
  st->q.noalias() = -st->Q.leftCols<3>() * target;
}

/// The risk tightening δ = ρ(nᵀw) [m] of one row (docs/risk.md): w are the watched thing's
/// prediction errors at look-ahead `l` (`errors` null: none, δ = 0), n the row's unit normal
/// pointing from the thing to the drone. Raises `*max_margin` to δ.
inline double RiskTightening(const RiskSpec& risk, const PredictionErrorTracker* errors, int l,
                             const Vec3& n, double* max_margin) {
  if (errors == nullptr) return 0.0;
  const double delta = RiskMargin(risk, errors->Samples(l), n);
  *max_margin = std::max(*max_margin, delta);
  return delta;
}

/// General row `r` of `st` constrains nothing.
inline void FreeRow(OcpQpStage* st, int r) {
  st->C.row(r).setZero();
  st->d_lo[r] = -std::numeric_limits<double>::infinity();
}

/// Solves `qp` into `solution`, warm-started from the shifted previous solution when `*have_warm`
/// (a failed warm-started solve is retried cold: a stale warm start can stall an interior point).
/// Sets `*have_warm` to whether the result is a plan of `horizon` steps with a finite first input,
/// and returns that.
inline bool SolveWarmThenCold(const QpSolverOptions& options, int horizon, const OcpQp& qp,
                              QpSolver* solver, OcpQpSolution* solution, bool* have_warm) {
  const size_t nh = static_cast<size_t>(horizon);
  QpSolverOptions qo = options;
  qo.warm_start = *have_warm;
  if (*have_warm) ShiftOcpQpSolution(qp.x0, solution);
  QpSummary summary = solver->Solve(qp, qo, solution);
  if (!summary.ok() && qo.warm_start) {
    qo.warm_start = false;
    summary = solver->Solve(qp, qo, solution);
  }
  *have_warm = summary.ok() && solution->u.size() == nh && solution->x.size() == nh + 1 &&
               solution->u[0].allFinite();
  return *have_warm;
}

}  // namespace swarmpc::internal
