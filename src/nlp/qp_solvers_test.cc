#include "swarmpc/nlp/qp_solvers.h"

#include <gtest/gtest.h>

#include <string>

namespace swarmpc {
namespace {

TEST(MakeQpSolverTest, KnowsIpoptOnly) {
  const auto ipopt = MakeQpSolver("ipopt");
  ASSERT_NE(ipopt, nullptr);
  EXPECT_EQ(ipopt->name(), "ipopt");
  EXPECT_EQ(MakeQpSolver("osqp"), nullptr);
  EXPECT_EQ(MakeQpSolver(""), nullptr);
}

TEST(MakeQpSolverTest, MakesEveryListedBackendUnderItsName) {
  ASSERT_FALSE(QpSolverNames().empty());
  for (const std::string& name : QpSolverNames()) {
    const auto solver = MakeQpSolver(name);
    ASSERT_NE(solver, nullptr) << name;
    EXPECT_EQ(solver->name(), name);
  }
}

}  // namespace
}  // namespace swarmpc
