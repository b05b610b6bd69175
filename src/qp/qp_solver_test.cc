#include "swarmpc/qp/qp_solver.h"

#include <gtest/gtest.h>

#include <cmath>
#include <string>

namespace swarmpc {
namespace {

TEST(QpSolverOptionsTest, DefaultsAreValid) {
  std::string error = "unchanged";
  EXPECT_TRUE(QpSolverOptions{}.IsValid(&error));
  EXPECT_TRUE(error.empty());
  EXPECT_TRUE(QpSolverOptions{}.IsValid(nullptr));
}

TEST(QpSolverOptionsTest, RejectsBadValuesWithTheirName) {
  std::string error;
  QpSolverOptions o;
  o.tolerance = 0.0;
  EXPECT_FALSE(o.IsValid(&error));
  EXPECT_NE(error.find("tolerance"), std::string::npos);
  o.tolerance = std::nan("");
  EXPECT_FALSE(o.IsValid(&error));
  o = QpSolverOptions{};
  o.max_iterations = 0;
  EXPECT_FALSE(o.IsValid(&error));
  EXPECT_NE(error.find("max_iterations"), std::string::npos);
  o = QpSolverOptions{};
  o.time_budget_s = std::nan("");
  EXPECT_FALSE(o.IsValid(&error));
  EXPECT_NE(error.find("time_budget_s"), std::string::npos);
  o.time_budget_s = -1.0;  // ≤ 0 means no budget
  EXPECT_TRUE(o.IsValid(&error));
}

TEST(QpStatusTest, ToStringNamesEveryStatus) {
  EXPECT_STREQ(ToString(QpStatus::kSolved), "solved");
  EXPECT_STREQ(ToString(QpStatus::kMaxIterations), "max_iterations");
  EXPECT_STREQ(ToString(QpStatus::kInfeasible), "infeasible");
  EXPECT_STREQ(ToString(QpStatus::kTimeBudgetExceeded), "time_budget_exceeded");
  EXPECT_STREQ(ToString(QpStatus::kNumericalError), "numerical_error");
}

TEST(QpSummaryTest, BriefReportHasStatusNumbersAndMessage) {
  QpSummary s;
  s.status = QpStatus::kSolved;
  s.iterations = 12;
  s.objective = 1.5;
  s.primal_residual = 1e-10;
  s.solve_time_s = 0.0042;
  s.message = "IPOPT Solve_Succeeded";
  const std::string r = s.BriefReport();
  EXPECT_NE(r.find("solved"), std::string::npos) << r;
  EXPECT_NE(r.find("12 iterations"), std::string::npos) << r;
  EXPECT_NE(r.find("1.500000000e+00"), std::string::npos) << r;
  EXPECT_NE(r.find("4.200 ms"), std::string::npos) << r;
  EXPECT_NE(r.find("(IPOPT Solve_Succeeded)"), std::string::npos) << r;
  EXPECT_TRUE(s.ok());
}

}  // namespace
}  // namespace swarmpc
