// Small pieces the per-drone problems of the decentralised MPC share (orca_qp_problem.cc,
// risk_obca_drone_problem.cc).
#pragma once

#include <algorithm>

#include "swarmpc/common/types.h"
#include "swarmpc/qp/ocp_qp.h"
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

}  // namespace swarmpc::internal
