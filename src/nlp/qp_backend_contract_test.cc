// The contract every OCP-QP backend keeps, run against each one registered in MakeQpSolver:
// results instead of exceptions, limits, warm starts, infeasibility, degenerate sizes, and
// small problems with known answers.
#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "../qp/dense_reference_test_util.h"
#include "../qp/qp_test_problems_test_util.h"
#include "../qp/random_ocp_qp_test_util.h"
#include "swarmpc/nlp/qp_solvers.h"

namespace swarmpc {
namespace {

using namespace swarmpc::testing;  // NOLINT: shared test helpers

class QpBackendContractTest : public ::testing::TestWithParam<std::string> {
 protected:
  void SetUp() override {
    backend_ = Make();
    ASSERT_NE(backend_, nullptr);
  }
  std::unique_ptr<QpSolver> Make() const {
    std::unique_ptr<QpSolver> solver = MakeQpSolver(GetParam());
    EXPECT_NE(solver, nullptr) << GetParam();
    return solver;
  }
  std::unique_ptr<QpSolver> backend_;  ///< a fresh solver of the backend under test
};

TEST_P(QpBackendContractTest, EqualityOnlyProblemsMatchDenseKkt) {
  // One Newton step solves these exactly: the Riccati backend takes it (≤ 1 iteration) and
  // matches the dense solve to 1e-8; IPOPT takes ≤ 2 and matches to 1e-9 (its KKT system is
  // solved by MUMPS with iterative refinement).
  const bool riccati = GetParam() == "riccati";
  const double tol = riccati ? 1e-8 : 1e-9;
  const int max_iterations = riccati ? 1 : 2;
  std::mt19937 rng(1);
  QpSolver& solver = *backend_;
  for (int trial = 0; trial < 60; ++trial) {
    const OcpQp qp = testing::RandomOcpQp(testing::EqualityOnlyOptions(trial, trial % 4 == 3), rng);
    const testing::DenseReference reference = testing::EqualityConstrainedReference(qp);
    ASSERT_TRUE(reference.ok());
    const OcpQpSolution& ref = reference.solution;

    OcpQpSolution sol;
    const QpSummary summary = solver.Solve(qp, Cold(), &sol);
    ASSERT_TRUE(summary.ok()) << "trial " << trial << ": " << summary.BriefReport();
    EXPECT_LE(MaxAbsDiff(sol.x, ref.x), tol * Scale(ref.x)) << "trial " << trial;
    EXPECT_LE(MaxAbsDiff(sol.u, ref.u), tol * Scale(ref.u)) << "trial " << trial;
    EXPECT_LE(MaxAbsDiff(sol.pi, ref.pi), tol * Scale(ref.pi)) << "trial " << trial;
    EXPECT_NEAR(sol.objective, ref.objective, 1e-10 * (1.0 + std::abs(ref.objective)));
    EXPECT_DOUBLE_EQ(summary.objective, sol.objective);
    EXPECT_EQ(sol.x.size(), static_cast<size_t>(qp.horizon()) + 1);
    EXPECT_EQ(sol.x[0], qp.x0);
    EXPECT_LT(ComputeKktResiduals(qp, sol).MaxRelative(), 1e-10) << "trial " << trial;
    EXPECT_LE(summary.iterations, max_iterations) << "trial " << trial;
  }
}

TEST_P(QpBackendContractTest, HardInfeasibleIsReportedAndSoftVersionPaysSlack) {
  QpSolver& solver = *backend_;
  OcpQpSolution sol;
  const QpSummary hard = solver.Solve(UnreachableTarget(false), Cold(), &sol);
  EXPECT_EQ(hard.status, QpStatus::kInfeasible) << hard.BriefReport();
  EXPECT_GT(hard.primal_residual, 1.0);
  EXPECT_LT(hard.iterations, 60);
  EXPECT_EQ(sol.x.size(), 6u);  // the last iterate is still returned

  const OcpQp soft_qp = UnreachableTarget(true);
  const QpSummary soft = solver.Solve(soft_qp, Cold(), &sol);
  ASSERT_TRUE(soft.ok()) << soft.BriefReport();
  // Full throttle until stage 3: p3 = Σ reachable = 0.045, so s = 10 − 0.045.
  for (int k = 0; k < 3; ++k) EXPECT_NEAR(sol.u[static_cast<size_t>(k)][0], 1.0, 1e-7);
  EXPECT_NEAR(sol.x[3][0], 0.045, 1e-7);
  EXPECT_NEAR(sol.slack_x[3][0], 10.0 - 0.045, 1e-7);
  EXPECT_NEAR(sol.lam_x[3][0], -(10.0 * sol.slack_x[3][0] + 1.0), 1e-5);  // lower side
  for (int k = 0; k < 3; ++k) EXPECT_GT(sol.lam_u[static_cast<size_t>(k)][0], 0.0);
  EXPECT_LT(ComputeKktResiduals(soft_qp, sol).MaxRelative(), 1e-8);
}

TEST_P(QpBackendContractTest, HorizonZeroIsAConstant) {
  QpSolver& solver = *backend_;
  OcpQp qp;
  qp.Resize(0, 3, 0, 1);
  qp.x0 << 1.0, -2.0, 0.5;
  qp.stages[0].Q = Eigen::Vector3d(1.0, 2.0, 3.0).asDiagonal();
  qp.stages[0].q << 1.0, 1.0, 1.0;
  qp.stages[0].C << 1.0, 1.0, 1.0;  // C x0 = −0.5
  const double constant = 0.5 * (1.0 + 8.0 + 0.75) - 0.5;
  OcpQpSolution sol;
  QpSummary s = solver.Solve(qp, QpSolverOptions{}, &sol);
  ASSERT_TRUE(s.ok()) << s.BriefReport();
  ASSERT_EQ(sol.x.size(), 1u);
  EXPECT_EQ(sol.x[0], qp.x0);
  EXPECT_TRUE(sol.u.empty());
  EXPECT_EQ(s.iterations, 0);
  EXPECT_NEAR(s.objective, constant, 1e-15);
  EXPECT_EQ(ComputeKktResiduals(qp, sol).MaxAbsolute(), 0.0);

  qp.stages[0].d_hi << -1.0;  // hard and violated by 0.5
  s = solver.Solve(qp, QpSolverOptions{}, &sol);
  EXPECT_EQ(s.status, QpStatus::kInfeasible) << s.BriefReport();
  EXPECT_NEAR(s.primal_residual, 0.5, 1e-15);

  qp.stages[0].d_soft_l2 = Eigen::VectorXd::Constant(1, 4.0);
  qp.stages[0].d_soft_l1 = Eigen::VectorXd::Constant(1, 1.0);
  s = solver.Solve(qp, QpSolverOptions{}, &sol);
  ASSERT_TRUE(s.ok()) << s.BriefReport();
  EXPECT_NEAR(sol.slack_g[0][0], 0.5, 1e-15);
  EXPECT_NEAR(sol.lam_g[0][0], 4.0 * 0.5 + 1.0, 1e-15);
  EXPECT_NEAR(s.objective, constant + 0.5 * 4.0 * 0.25 + 0.5, 1e-15);
  EXPECT_EQ(ComputeKktResiduals(qp, sol).MaxAbsolute(), 0.0);
}

TEST_P(QpBackendContractTest, AutonomousFirstStageWithConstantRows) {
  // Stage 0 has no input: its general row depends on x0 only and is checked up front.
  OcpQp qp;
  qp.stages.resize(3);
  qp.x0 = Eigen::Vector2d(1.0, 0.0);
  OcpQpStage& s0 = qp.stages[0];
  s0.A = Eigen::Matrix2d::Identity();
  s0.B.resize(2, 0);
  s0.c = Eigen::Vector2d(0.1, 0.0);
  s0.Q = Eigen::Matrix2d::Identity();
  s0.S.resize(0, 2);
  s0.R.resize(0, 0);
  s0.q = Eigen::Vector2d::Zero();
  s0.r.resize(0);
  s0.x_lo.resize(0);
  s0.x_hi.resize(0);
  s0.u_lo.resize(0);
  s0.u_hi.resize(0);
  s0.C = Eigen::RowVector2d(1.0, 0.0);
  s0.D.resize(1, 0);
  s0.d_lo = Eigen::VectorXd::Constant(1, 0.0);
  s0.d_hi = Eigen::VectorXd::Constant(1, 2.0);
  OcpQpStage& s1 = qp.stages[1];
  s1.A = Eigen::Matrix2d::Identity();
  s1.B = Eigen::Vector2d(0.0, 1.0);
  s1.c = Eigen::Vector2d::Zero();
  s1.Q = Eigen::Matrix2d::Identity();
  s1.S = Eigen::RowVector2d::Zero();
  s1.R = Eigen::MatrixXd::Identity(1, 1);
  s1.q = Eigen::Vector2d::Zero();
  s1.r = Eigen::VectorXd::Constant(1, -3.0);
  s1.x_lo = Eigen::Vector2d::Constant(-kInf);
  s1.x_hi = Eigen::Vector2d::Constant(kInf);
  s1.u_lo = Eigen::VectorXd::Constant(1, -1.0);
  s1.u_hi = Eigen::VectorXd::Constant(1, 1.0);
  s1.C.resize(0, 2);
  s1.D.resize(0, 1);
  s1.d_lo.resize(0);
  s1.d_hi.resize(0);
  OcpQpStage& s2 = qp.stages[2];
  s2.A.resize(0, 2);
  s2.B.resize(0, 0);
  s2.c.resize(0);
  s2.Q = Eigen::Matrix2d::Identity();
  s2.S.resize(0, 2);
  s2.R.resize(0, 0);
  s2.q = Eigen::Vector2d::Zero();
  s2.r.resize(0);
  s2.x_lo = Eigen::Vector2d::Constant(-kInf);
  s2.x_hi = Eigen::Vector2d::Constant(kInf);
  s2.u_lo.resize(0);
  s2.u_hi.resize(0);
  s2.C.resize(0, 2);
  s2.D.resize(0, 0);
  s2.d_lo.resize(0);
  s2.d_hi.resize(0);
  std::string error;
  ASSERT_TRUE(qp.IsValid(&error)) << error;
  QpSolver& solver = *backend_;
  OcpQpSolution sol;
  const QpSummary s = solver.Solve(qp, Cold(), &sol);
  ASSERT_TRUE(s.ok()) << s.BriefReport();
  EXPECT_LT(ComputeKktResiduals(qp, sol).MaxRelative(), 1e-8);
  EXPECT_NEAR(sol.x[1][0], 1.1, 1e-12);
  // min ½u² − 3u + ½(u)² (x2 velocity = u): u = 1.5 → clipped to the bound 1.
  EXPECT_NEAR(sol.u[1][0], 1.0, 1e-7);

  qp.stages[0].d_hi[0] = 0.5;  // 1.0 > 0.5: infeasible before any iteration
  const QpSummary bad = solver.Solve(qp, Cold(), &sol);
  EXPECT_EQ(bad.status, QpStatus::kInfeasible) << bad.BriefReport();
  EXPECT_EQ(bad.iterations, 0);
}

TEST_P(QpBackendContractTest, WarmStartFallsBackToThePreviousSolution) {
  std::mt19937 rng(7);
  const testing::RandomOcpQpOptions o{.horizon = 10, .nx = 4, .nu = 2};
  const OcpQp qp = testing::RandomOcpQp(o, rng);
  QpSolver& solver = *backend_;
  OcpQpSolution first;
  const QpSummary cold = solver.Solve(qp, Cold(), &first);
  ASSERT_TRUE(cold.ok());
  OcpQpSolution fresh;  // empty: the solver's own previous solution seeds the solve
  const QpSummary warm = solver.Solve(qp, QpSolverOptions{}, &fresh);
  ASSERT_TRUE(warm.ok());
  EXPECT_LT(warm.iterations, cold.iterations);
  EXPECT_LE(MaxAbsDiff(fresh.u, first.u), 1e-6 * Scale(first.u));
}

TEST_P(QpBackendContractTest, DoubleIntegratorTrackingSaturatesInputs) {
  const OcpQp qp = DoubleIntegratorTracking();
  QpSolver& solver = *backend_;
  OcpQpSolution sol;
  const QpSummary s = solver.Solve(qp, Cold(), &sol);
  ASSERT_TRUE(s.ok()) << s.BriefReport();
  EXPECT_LT(ComputeKktResiduals(qp, sol).MaxRelative(), 1e-8);

  // Independent reference: primal active set from rest (u = 0 is feasible).
  const testing::DenseReference reference =
      testing::SolveDense(qp, [](const testing::DenseQp& dense) {
        return testing::SolvePrimalActiveSet(dense, Eigen::VectorXd::Zero(dense.n()));
      });
  ASSERT_TRUE(reference.ok());
  const OcpQpSolution& ref = reference.solution;
  ASSERT_LT(ComputeKktResiduals(qp, ref).MaxRelative(), 1e-11);
  EXPECT_LE(MaxAbsDiff(sol.u, ref.u), 1e-6 * Scale(ref.u));
  EXPECT_LE(MaxAbsDiff(sol.x, ref.x), 1e-6 * Scale(ref.x));
  EXPECT_NEAR(sol.objective, ref.objective, 1e-8 * std::abs(ref.objective));

  // Full acceleration first (upper input bound active), the velocity limit is reached, and
  // the vehicle brakes at the lower input bound before arriving.
  EXPECT_NEAR(sol.u[0][0], 2.0, 1e-7);
  EXPECT_GT(sol.lam_u[0][0], 0.0);
  int at_upper = 0, at_lower = 0, at_vmax = 0;
  for (int k = 0; k < qp.horizon(); ++k) {
    if (sol.u[static_cast<size_t>(k)][0] > 2.0 - 1e-6) ++at_upper;
    if (sol.u[static_cast<size_t>(k)][0] < -2.0 + 1e-6) ++at_lower;
    if (sol.x[static_cast<size_t>(k) + 1][1] > 1.5 - 1e-6) ++at_vmax;
  }
  EXPECT_GE(at_upper, 3);
  EXPECT_GE(at_lower, 1);
  EXPECT_GE(at_vmax, 1);
}

TEST_P(QpBackendContractTest, IterationLimitAndTimeBudgetAreResults) {
  const OcpQp qp = DoubleIntegratorTracking();
  QpSolver& solver = *backend_;
  OcpQpSolution sol;
  QpSolverOptions o = Cold();
  o.max_iterations = 2;
  QpSummary s = solver.Solve(qp, o, &sol);
  EXPECT_EQ(s.status, QpStatus::kMaxIterations) << s.BriefReport();
  EXPECT_EQ(s.iterations, 2);
  EXPECT_EQ(sol.u.size(), 30u);
  for (const auto& u : sol.u) EXPECT_TRUE(u.allFinite());

  o = Cold();
  o.time_budget_s = 1e-9;
  s = solver.Solve(qp, o, &sol);
  EXPECT_EQ(s.status, QpStatus::kTimeBudgetExceeded) << s.BriefReport();
  EXPECT_EQ(s.iterations, 0);

  o.time_budget_s = 10.0;  // generous: no effect
  EXPECT_TRUE(solver.Solve(qp, o, &sol).ok());
}

TEST_P(QpBackendContractTest, BadInputIsAResultNotAnException) {
  QpSolver& solver = *backend_;
  OcpQp qp = DoubleIntegratorTracking();
  qp.stages[3].B.resize(3, 1);
  OcpQpSolution sol;
  QpSummary s = solver.Solve(qp, QpSolverOptions{}, &sol);
  EXPECT_EQ(s.status, QpStatus::kNumericalError);
  EXPECT_NE(s.message.find("invalid problem: stage 3: B"), std::string::npos) << s.message;

  QpSolverOptions bad;
  bad.tolerance = -1.0;
  s = solver.Solve(DoubleIntegratorTracking(), bad, &sol);
  EXPECT_EQ(s.status, QpStatus::kNumericalError);
  EXPECT_NE(s.message.find("tolerance"), std::string::npos) << s.message;

  s = solver.Solve(DoubleIntegratorTracking(), QpSolverOptions{}, nullptr);
  EXPECT_EQ(s.status, QpStatus::kNumericalError);

  // A mismatched warm start is ignored, not an error.
  OcpQpSolution junk;
  junk.x = {Eigen::VectorXd::Ones(7)};
  s = solver.Solve(DoubleIntegratorTracking(), QpSolverOptions{}, &junk);
  EXPECT_TRUE(s.ok()) << s.BriefReport();
}

TEST_P(QpBackendContractTest, OneSolverHandlesChangingSizesAndPatterns) {
  std::mt19937 rng(8);
  QpSolver& shared = *backend_;
  for (int trial = 0; trial < 30; ++trial) {
    const testing::RandomOcpQpOptions o{.horizon = trial % 4 == 0 ? 3 : 1 + trial % 7,
                                        .nx = trial % 4 == 0 ? 2 : 1 + trial % 5,
                                        .nu = 1 + trial % 2,
                                        .ng = trial % 3,
                                        .soft_probability = trial % 2 ? 0.4 : 0.0};
    const OcpQp qp = testing::RandomOcpQp(o, rng);
    OcpQpSolution a, b;
    const QpSummary sa = shared.Solve(qp, QpSolverOptions{}, &a);  // may warm start
    const std::unique_ptr<QpSolver> fresh = Make();
    const QpSummary sb = fresh->Solve(qp, Cold(), &b);
    ASSERT_TRUE(sa.ok()) << sa.BriefReport();
    ASSERT_TRUE(sb.ok()) << sb.BriefReport();
    EXPECT_LE(MaxAbsDiff(a.u, b.u), 1e-6 * Scale(b.u)) << "trial " << trial;
    EXPECT_LT(ComputeKktResiduals(qp, a).MaxRelative(), 1e-8);
  }
}

INSTANTIATE_TEST_SUITE_P(Backends, QpBackendContractTest, ::testing::Values("riccati", "ipopt"),
                         [](const ::testing::TestParamInfo<std::string>& info) {
                           return info.param;
                         });

}  // namespace
}  // namespace swarmpc
