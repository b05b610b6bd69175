#include "swarmpc/qp/qp_solver.h"

#include <cmath>
#include <cstdio>
#include <string>

#include "../common/enum_names.h"
#include "swarmpc/common/check.h"

namespace swarmpc {

bool QpSolverOptions::IsValid(std::string* error) const {
  if (!(tolerance > 0.0) || !std::isfinite(tolerance)) {
    return Invalid(error, "QpSolverOptions.tolerance must be positive and finite, got " +
                              std::to_string(tolerance));
  }
  if (max_iterations <= 0) {
    return Invalid(error, "QpSolverOptions.max_iterations must be positive, got " +
                              std::to_string(max_iterations));
  }
  if (std::isnan(time_budget_s)) return Invalid(error, "QpSolverOptions.time_budget_s is NaN");
  if (error != nullptr) error->clear();
  return true;
}

namespace {

constexpr EnumName<QpStatus> kQpStatusNames[] = {
    {QpStatus::kSolved, "solved"},
    {QpStatus::kMaxIterations, "max_iterations"},
    {QpStatus::kInfeasible, "infeasible"},
    {QpStatus::kTimeBudgetExceeded, "time_budget_exceeded"},
    {QpStatus::kNumericalError, "numerical_error"},
};

}  // namespace

const char* ToString(QpStatus status) { return NameIn(kQpStatusNames, status, "unknown"); }

std::string QpSummary::BriefReport() const {
  char buffer[256];
  std::snprintf(buffer, sizeof(buffer),
                "QP %s: %d iterations, objective %.9e, primal %.2e, dual %.2e, gap %.2e, "
                "%.3f ms",
                ToString(status), iterations, objective, primal_residual, dual_residual,
                duality_gap, solve_time_s * 1e3);
  std::string report(buffer);
  if (!message.empty()) report += " (" + message + ")";
  return report;
}

}  // namespace swarmpc
