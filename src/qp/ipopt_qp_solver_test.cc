#include "swarmpc/qp/ipopt_qp_solver.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include "dense_reference_test_util.h"
#include "qp_test_problems_test_util.h"
#include "random_ocp_qp_test_util.h"

namespace swarmpc {
namespace {

using namespace swarmpc::testing;  // NOLINT: shared test helpers

TEST(IpoptQpSolverTest, EqualityOnlyProblemsMatchDenseKkt) {
  std::mt19937 rng(1);
  IpoptQpSolver solver;
  for (int trial = 0; trial < 60; ++trial) {
    testing::RandomOcpQpOptions o;
    o.horizon = trial % 9;
    o.nx = 1 + trial % 6;
    o.nu = 1 + trial % 3;
    o.ng = 0;
    o.vary_sizes = trial % 4 == 3;
    o.state_bounds = o.input_bounds = false;
    const OcpQp qp = testing::RandomOcpQp(o, rng);
    const testing::DenseQp dense = testing::BuildDenseQp(qp);
    const testing::DenseSolution ref_dense = testing::SolveEqualityConstrained(dense);
    ASSERT_TRUE(ref_dense.ok);
    const OcpQpSolution ref = testing::ToOcpQpSolution(qp, dense, ref_dense);

    OcpQpSolution sol;
    const QpSummary summary = solver.Solve(qp, Cold(), &sol);
    ASSERT_TRUE(summary.ok()) << "trial " << trial << ": " << summary.BriefReport();
    const double tol = 1e-9;
    EXPECT_LE(MaxAbsDiff(sol.x, ref.x), tol * Scale(ref.x)) << "trial " << trial;
    EXPECT_LE(MaxAbsDiff(sol.u, ref.u), tol * Scale(ref.u)) << "trial " << trial;
    EXPECT_LE(MaxAbsDiff(sol.pi, ref.pi), tol * Scale(ref.pi)) << "trial " << trial;
    EXPECT_NEAR(sol.objective, ref.objective, 1e-10 * (1.0 + std::abs(ref.objective)));
    EXPECT_DOUBLE_EQ(summary.objective, sol.objective);
    EXPECT_EQ(sol.x.size(), static_cast<size_t>(qp.horizon()) + 1);
    EXPECT_EQ(sol.x[0], qp.x0);
    EXPECT_LT(ComputeKktResiduals(qp, sol).MaxRelative(), 1e-10) << "trial " << trial;
    EXPECT_LE(summary.iterations, 2);  // one Newton step
  }
}

TEST(IpoptQpSolverTest, RandomInequalityProblemsSatisfyKktAndBeatPerturbations) {
  std::mt19937 rng(2);
  std::mt19937 perturb_rng(3);
  IpoptQpSolver solver;
  int feasible_perturbations = 0;
  int instances = 0;
  for (int trial = 0; trial < 240; ++trial) {
    testing::RandomOcpQpOptions o;
    o.horizon = trial % 9;
    o.nx = 1 + (trial / 9) % 6;
    o.nu = 1 + trial % 3;
    o.ng = trial % 4;
    o.vary_sizes = trial % 5 == 4;
    o.soft_probability = trial % 3 == 0 ? 0.3 : 0.0;
    o.equality_probability = trial % 7 == 0 ? 0.3 : 0.0;
    o.fixed_input_probability = trial % 11 == 0 ? 0.3 : 0.0;
    const OcpQp qp = testing::RandomOcpQp(o, rng);
    OcpQpSolution sol;
    const QpSummary summary = solver.Solve(qp, Cold(), &sol);
    ASSERT_TRUE(summary.ok()) << "trial " << trial << ": " << summary.BriefReport();
    ++instances;
    const OcpQpKkt kkt = ComputeKktResiduals(qp, sol);
    EXPECT_TRUE(kkt.sizes_ok);
    EXPECT_LT(kkt.MaxRelative(), 1e-8)
        << "trial " << trial << ": primal " << kkt.primal_residual << " dual " << kkt.dual_residual
        << " compl " << kkt.complementarity << " sign " << kkt.sign_violation;
    EXPECT_NEAR(summary.primal_residual, kkt.primal_residual, 1e-15);
    EXPECT_NEAR(summary.dual_residual, kkt.dual_residual, 1e-15);
    EXPECT_NEAR(summary.duality_gap, kkt.complementarity, 1e-15);
    EXPECT_DOUBLE_EQ(summary.objective, qp.Objective(sol.x, sol.u));
    EXPECT_EQ(summary.iterations > 0, qp.horizon() > 0);
    EXPECT_GT(summary.solve_time_s, 0.0);
    feasible_perturbations += CheckAgainstPerturbations(qp, sol, perturb_rng);
  }
  EXPECT_EQ(instances, 240);
  EXPECT_GT(feasible_perturbations, 500);
}

TEST(IpoptQpSolverTest, TinyProblemsMatchActiveSetEnumeration) {
  std::mt19937 rng(4);
  IpoptQpSolver solver;
  for (int trial = 0; trial < 60; ++trial) {
    testing::RandomOcpQpOptions o;
    o.horizon = 1 + trial % 3;
    o.nx = 1 + trial % 2;
    o.nu = o.horizon < 3 ? 1 + (trial / 3) % 2 : 1;
    o.ng = trial % 2;
    o.soft_probability = trial % 3 == 0 ? 0.4 : 0.0;  // including l1-only rows
    o.equality_probability = trial % 5 == 0 ? 0.5 : 0.0;
    const OcpQp qp = testing::RandomOcpQp(o, rng);
    const testing::DenseQp dense = testing::BuildDenseQp(qp);
    const testing::DenseSolution ref_dense = testing::SolveByEnumeration(dense);
    ASSERT_TRUE(ref_dense.ok) << "trial " << trial;
    const OcpQpSolution ref = testing::ToOcpQpSolution(qp, dense, ref_dense);
    ASSERT_LT(ComputeKktResiduals(qp, ref).MaxRelative(), 1e-11);

    OcpQpSolution sol;
    const QpSummary summary = solver.Solve(qp, Tight(), &sol);
    ASSERT_TRUE(summary.ok()) << "trial " << trial << ": " << summary.BriefReport();
    EXPECT_LE(MaxAbsDiff(sol.u, ref.u), 1e-6 * Scale(ref.u)) << "trial " << trial;
    EXPECT_LE(MaxAbsDiff(sol.x, ref.x), 1e-6 * Scale(ref.x)) << "trial " << trial;
    EXPECT_LE(MaxAbsDiff(sol.lam_u, ref.lam_u), 1e-5 * Scale(ref.lam_u)) << "trial " << trial;
    EXPECT_LE(MaxAbsDiff(sol.lam_g, ref.lam_g), 1e-5 * Scale(ref.lam_g)) << "trial " << trial;
    EXPECT_GE(sol.objective, ref.objective - 1e-12 * (1.0 + std::abs(ref.objective)));
    EXPECT_NEAR(sol.objective, ref.objective, 1e-7 * (1.0 + std::abs(ref.objective)));
  }
}

TEST(IpoptQpSolverTest, MediumProblemsMatchPrimalActiveSet) {
  std::mt19937 rng(14);
  IpoptQpSolver solver;
  int iterations = 0;
  for (int trial = 0; trial < 60; ++trial) {
    testing::RandomOcpQpOptions o;
    o.horizon = 1 + trial % 8;
    o.nx = 1 + (trial / 8) % 6;
    o.nu = 1 + trial % 3;
    o.ng = trial % 3;
    o.vary_sizes = trial % 4 == 3;
    o.soft_probability = trial % 3 == 0 ? 0.3 : 0.0;
    o.l1_only_probability = 0.0;  // the active-set reference needs w_l2 > 0
    o.equality_probability = trial % 5 == 0 ? 0.3 : 0.0;
    o.fixed_input_probability = trial % 7 == 0 ? 0.3 : 0.0;
    OcpQpSolution start;
    const OcpQp qp = testing::RandomOcpQp(o, rng, &start);
    const testing::DenseQp dense = testing::BuildDenseQp(qp);
    const testing::DenseSolution ref_dense =
        testing::SolvePrimalActiveSet(dense, testing::DensePoint(qp, dense, start.x, start.u));
    ASSERT_TRUE(ref_dense.ok) << "trial " << trial;
    const OcpQpSolution ref = testing::ToOcpQpSolution(qp, dense, ref_dense);
    ASSERT_LT(ComputeKktResiduals(qp, ref).MaxRelative(), 1e-10) << "trial " << trial;

    OcpQpSolution sol;
    const QpSummary summary = solver.Solve(qp, Tight(), &sol);
    ASSERT_TRUE(summary.ok()) << "trial " << trial << ": " << summary.BriefReport();
    iterations += summary.iterations;
    EXPECT_LE(MaxAbsDiff(sol.u, ref.u), 1e-6 * Scale(ref.u)) << "trial " << trial;
    EXPECT_LE(MaxAbsDiff(sol.x, ref.x), 1e-6 * Scale(ref.x)) << "trial " << trial;
    EXPECT_LE(MaxAbsDiff(sol.pi, ref.pi), 1e-5 * Scale(ref.pi)) << "trial " << trial;
    EXPECT_LE(MaxAbsDiff(sol.lam_x, ref.lam_x), 1e-5 * Scale(ref.lam_x)) << "trial " << trial;
    EXPECT_GE(sol.objective, ref.objective - 1e-12 * (1.0 + std::abs(ref.objective)));
    EXPECT_NEAR(sol.objective, ref.objective, 1e-9 * (1.0 + std::abs(ref.objective)));
  }
  RecordProperty("mean_iterations_tol_1e-11", std::to_string(iterations / 60.0));
}

TEST(IpoptQpSolverTest, MehrotraAgreesWithPlainInteriorPoint) {
  std::mt19937 rng(5);
  IpoptQpSolver plain;
  IpoptQpSolver mehrotra(IpoptQpSolverSettings{.mehrotra_algorithm = true});
  for (int trial = 0; trial < 60; ++trial) {
    testing::RandomOcpQpOptions o;
    o.horizon = 2 + trial % 7;
    o.nx = 1 + trial % 6;
    o.nu = 1 + trial % 3;
    o.ng = trial % 3;
    o.soft_probability = trial % 2 == 0 ? 0.3 : 0.0;
    const OcpQp qp = testing::RandomOcpQp(o, rng);
    OcpQpSolution a, b;
    const QpSummary sa = plain.Solve(qp, Tight(), &a);
    const QpSummary sb = mehrotra.Solve(qp, Tight(), &b);
    ASSERT_TRUE(sa.ok()) << sa.BriefReport();
    ASSERT_TRUE(sb.ok()) << sb.BriefReport();
    EXPECT_LT(ComputeKktResiduals(qp, b).MaxRelative(), 1e-8) << "trial " << trial;
    EXPECT_LE(MaxAbsDiff(a.u, b.u), 1e-6 * Scale(a.u)) << "trial " << trial;
    EXPECT_NEAR(a.objective, b.objective, 1e-7 * (1.0 + std::abs(a.objective)));
  }
}

TEST(IpoptQpSolverTest, HardInfeasibleIsReportedAndSoftVersionPaysSlack) {
  IpoptQpSolver solver;
  OcpQpSolution sol;
  const QpSummary hard = solver.Solve(UnreachableTarget(false), Cold(), &sol);
  EXPECT_EQ(hard.status, QpStatus::kInfeasible) << hard.BriefReport();
  EXPECT_GT(hard.primal_residual, 1.0);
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

TEST(IpoptQpSolverTest, HorizonZeroIsAConstant) {
  IpoptQpSolver solver;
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

TEST(IpoptQpSolverTest, AutonomousFirstStageWithConstantRows) {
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
  IpoptQpSolver solver;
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

TEST(IpoptQpSolverTest, WarmStartNeedsNoMoreIterationsOnPerturbedProblem) {
  std::mt19937 rng(6);
  std::normal_distribution<double> normal(0.0, 1.0);
  IpoptQpSolver solver;
  int cold_total = 0;
  int warm_total = 0;
  for (int trial = 0; trial < 30; ++trial) {
    testing::RandomOcpQpOptions o;
    o.horizon = 2 + trial % 10;
    o.nx = 1 + trial % 6;
    o.nu = 1 + trial % 3;
    o.ng = trial % 2;
    o.soft_probability = trial % 3 == 0 ? 0.3 : 0.0;
    const OcpQp qp = testing::RandomOcpQp(o, rng);
    OcpQpSolution previous;
    ASSERT_TRUE(solver.Solve(qp, Cold(), &previous).ok());
    OcpQp perturbed = qp;
    for (int i = 0; i < perturbed.x0.size(); ++i) perturbed.x0[i] += 1e-3 * normal(rng);

    OcpQpSolution cold;
    const QpSummary sc = solver.Solve(perturbed, Cold(), &cold);
    OcpQpSolution warm = previous;
    const QpSummary sw = solver.Solve(perturbed, QpSolverOptions{}, &warm);
    ASSERT_TRUE(sc.ok()) << sc.BriefReport();
    ASSERT_TRUE(sw.ok()) << sw.BriefReport();
    EXPECT_LE(sw.iterations, sc.iterations) << "trial " << trial;
    cold_total += sc.iterations;
    warm_total += sw.iterations;
    EXPECT_LT(ComputeKktResiduals(perturbed, warm).MaxRelative(), 1e-8);
    EXPECT_LE(MaxAbsDiff(warm.u, cold.u), 1e-6 * Scale(cold.u)) << "trial " << trial;
  }
  EXPECT_LT(warm_total * 2, cold_total);  // measured: about 4 vs 15 per solve
}

TEST(IpoptQpSolverTest, WarmStartFallsBackToThePreviousSolution) {
  std::mt19937 rng(7);
  testing::RandomOcpQpOptions o;
  o.horizon = 10;
  o.nx = 4;
  o.nu = 2;
  const OcpQp qp = testing::RandomOcpQp(o, rng);
  IpoptQpSolver solver;
  OcpQpSolution first;
  const QpSummary cold = solver.Solve(qp, Cold(), &first);
  ASSERT_TRUE(cold.ok());
  OcpQpSolution fresh;  // empty: the solver's own previous solution seeds the solve
  const QpSummary warm = solver.Solve(qp, QpSolverOptions{}, &fresh);
  ASSERT_TRUE(warm.ok());
  EXPECT_LT(warm.iterations, cold.iterations);
  EXPECT_LE(MaxAbsDiff(fresh.u, first.u), 1e-6 * Scale(first.u));
}

TEST(IpoptQpSolverTest, DoubleIntegratorTrackingSaturatesInputs) {
  const OcpQp qp = DoubleIntegratorTracking();
  IpoptQpSolver solver;
  OcpQpSolution sol;
  const QpSummary s = solver.Solve(qp, Cold(), &sol);
  ASSERT_TRUE(s.ok()) << s.BriefReport();
  EXPECT_LT(ComputeKktResiduals(qp, sol).MaxRelative(), 1e-8);

  // Independent reference: primal active set from rest (u = 0 is feasible).
  const testing::DenseQp dense = testing::BuildDenseQp(qp);
  const testing::DenseSolution ref_dense =
      testing::SolvePrimalActiveSet(dense, Eigen::VectorXd::Zero(dense.n()));
  ASSERT_TRUE(ref_dense.ok);
  const OcpQpSolution ref = testing::ToOcpQpSolution(qp, dense, ref_dense);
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

TEST(IpoptQpSolverTest, IterationLimitAndTimeBudgetAreResults) {
  const OcpQp qp = DoubleIntegratorTracking();
  IpoptQpSolver solver;
  OcpQpSolution sol;
  QpSolverOptions o = Cold();
  o.max_iterations = 2;
  QpSummary s = solver.Solve(qp, o, &sol);
  EXPECT_EQ(s.status, QpStatus::kMaxIterations) << s.BriefReport();
  EXPECT_EQ(s.iterations, 2);
  EXPECT_EQ(sol.u.size(), 30u);

  o = Cold();
  o.time_budget_s = 1e-9;
  s = solver.Solve(qp, o, &sol);
  EXPECT_EQ(s.status, QpStatus::kTimeBudgetExceeded) << s.BriefReport();
  EXPECT_EQ(s.iterations, 0);

  o.time_budget_s = 10.0;  // generous: no effect
  EXPECT_TRUE(solver.Solve(qp, o, &sol).ok());
}

TEST(IpoptQpSolverTest, BadInputIsAResultNotAnException) {
  IpoptQpSolver solver;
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

TEST(IpoptQpSolverTest, OneSolverHandlesChangingSizesAndPatterns) {
  std::mt19937 rng(8);
  IpoptQpSolver shared;
  for (int trial = 0; trial < 30; ++trial) {
    testing::RandomOcpQpOptions o;
    o.horizon = trial % 4 == 0 ? 3 : 1 + trial % 7;
    o.nx = trial % 4 == 0 ? 2 : 1 + trial % 5;
    o.nu = 1 + trial % 2;
    o.ng = trial % 3;
    o.soft_probability = trial % 2 ? 0.4 : 0.0;
    const OcpQp qp = testing::RandomOcpQp(o, rng);
    OcpQpSolution a, b;
    const QpSummary sa = shared.Solve(qp, QpSolverOptions{}, &a);  // may warm start
    IpoptQpSolver fresh;
    const QpSummary sb = fresh.Solve(qp, Cold(), &b);
    ASSERT_TRUE(sa.ok()) << sa.BriefReport();
    ASSERT_TRUE(sb.ok()) << sb.BriefReport();
    EXPECT_LE(MaxAbsDiff(a.u, b.u), 1e-6 * Scale(b.u)) << "trial " << trial;
    EXPECT_LT(ComputeKktResiduals(qp, a).MaxRelative(), 1e-8);
  }
}

TEST(IpoptQpSolverTest, NeverPrints) {
  ::testing::internal::CaptureStdout();
  ::testing::internal::CaptureStderr();
  {
    IpoptQpSolver solver;
    OcpQpSolution sol;
    solver.Solve(DoubleIntegratorTracking(), QpSolverOptions{}, &sol);
    solver.Solve(UnreachableTarget(false), Cold(), &sol);
    QpSolverOptions few = Cold();
    few.max_iterations = 1;
    solver.Solve(DoubleIntegratorTracking(), few, &sol);
    IpoptQpSolver mehrotra(IpoptQpSolverSettings{.mehrotra_algorithm = true});
    mehrotra.Solve(DoubleIntegratorTracking(), QpSolverOptions{}, &sol);
  }
  EXPECT_EQ(::testing::internal::GetCapturedStdout(), "");
  EXPECT_EQ(::testing::internal::GetCapturedStderr(), "");
}

TEST(IpoptQpSolverTest, ParallelInstancesAgreeWithSequentialSolves) {
  std::mt19937 rng(9);
  std::vector<OcpQp> problems;
  for (int i = 0; i < 8; ++i) {
    testing::RandomOcpQpOptions o;
    o.horizon = 6;
    o.nx = 3;
    o.nu = 2;
    o.ng = 1;
    problems.push_back(testing::RandomOcpQp(o, rng));
  }
  std::vector<OcpQpSolution> sequential(problems.size()), parallel(problems.size());
  IpoptQpSolver solver;
  for (size_t i = 0; i < problems.size(); ++i) {
    ASSERT_TRUE(solver.Solve(problems[i], Cold(), &sequential[i]).ok());
  }
  std::vector<std::thread> threads;
  std::vector<int> ok(problems.size(), 0);
  for (int t = 0; t < 4; ++t) {
    threads.emplace_back([&, t] {
      IpoptQpSolver own;
      for (size_t i = static_cast<size_t>(t); i < problems.size(); i += 4) {
        ok[i] = own.Solve(problems[i], Cold(), &parallel[i]).ok() ? 1 : 0;
      }
    });
  }
  for (auto& th : threads) th.join();
  for (size_t i = 0; i < problems.size(); ++i) {
    EXPECT_EQ(ok[i], 1);
    EXPECT_EQ(MaxAbsDiff(parallel[i].u, sequential[i].u), 0.0);  // deterministic
  }
}

TEST(IpoptQpSolverTest, FireflyLikeQpWithBoxes) {
  // nx 12, nu 4, N 20, state and input boxes: the size of one drone's linear MPC.
  std::mt19937 rng(10);
  std::normal_distribution<double> normal(0.0, 1.0);
  testing::RandomOcpQpOptions o;
  o.horizon = 20;
  o.nx = 12;
  o.nu = 4;
  o.ng = 0;
  o.margin = 2.0;
  IpoptQpSolver solver;
  double cold_time = 0.0, warm_time = 0.0;
  int cold_iterations = 0, warm_iterations = 0;
  const int instances = 5;
  for (int i = 0; i < instances; ++i) {
    const OcpQp qp = testing::RandomOcpQp(o, rng);
    OcpQpSolution sol;
    const QpSummary cold = solver.Solve(qp, Cold(), &sol);
    ASSERT_TRUE(cold.ok()) << cold.BriefReport();
    EXPECT_LT(ComputeKktResiduals(qp, sol).MaxRelative(), 1e-8);
    OcpQp next = qp;
    for (int j = 0; j < next.x0.size(); ++j) next.x0[j] += 1e-3 * normal(rng);
    const QpSummary warm = solver.Solve(next, QpSolverOptions{}, &sol);
    ASSERT_TRUE(warm.ok()) << warm.BriefReport();
    EXPECT_LT(ComputeKktResiduals(next, sol).MaxRelative(), 1e-8);
    cold_time += cold.solve_time_s;
    warm_time += warm.solve_time_s;
    cold_iterations += cold.iterations;
    warm_iterations += warm.iterations;
  }
  RecordProperty("cold_ms", std::to_string(1e3 * cold_time / instances));
  RecordProperty("warm_ms", std::to_string(1e3 * warm_time / instances));
  RecordProperty("cold_iterations", std::to_string(cold_iterations / instances));
  RecordProperty("warm_iterations", std::to_string(warm_iterations / instances));
  EXPECT_LT(warm_iterations, cold_iterations);
}

}  // namespace
}  // namespace swarmpc
