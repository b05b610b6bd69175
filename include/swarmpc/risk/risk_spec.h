// How risk-aware collision constraints treat uncertainty: the risk measure and its parameters
// (docs/risk.md).
#pragma once

#include <string>

#include "swarmpc/common/check.h"

namespace swarmpc {

/// How collision constraints treat the uncertainty of the others' motion (docs/risk.md).
enum class RiskType {
  kDeterministic,  ///< predictions are taken as exact (the thesis's controllers)
  kChance,         ///< Gaussian chance constraint: P(violation) ≤ alpha
  kCvar,           ///< sample-average CVaR_alpha of the constraint violation ≤ 0
  kDrCvar,         ///< worst CVaR_alpha over a Wasserstein ball of radius theta ≤ 0
};

/// Risk-aware collision constraints learnt online: every drone keeps, per neighbour and moving
/// obstacle, the last `samples` errors of its own predictions of it per look-ahead step.
struct RiskSpec {
  RiskType type = RiskType::kDeterministic;
  double alpha = 0.05;      ///< CVaR tail fraction, chance violation probability; (0, 1)
  double theta = 0.001;     ///< Wasserstein radius [m] ≥ 0 (`dr-cvar`)
  int samples = 10;         ///< N ≥ 1 error samples per look-ahead step
  double max_margin = 1.0;  ///< [m] ≥ 0, cap on the tightening of one constraint

  /// Checks the ranges above; on failure says why in `error` (may be null).
  bool IsValid(std::string* error) const {
    if (!(alpha > 0 && alpha < 1)) return Invalid(error, "risk alpha must be in (0, 1)");
    if (!(theta >= 0) || !(max_margin >= 0)) {
      return Invalid(error, "risk theta and max_margin must be >= 0");
    }
    if (samples < 1) return Invalid(error, "risk samples must be >= 1");
    return true;
  }
};

}  // namespace swarmpc
