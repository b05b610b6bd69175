#include "swarmpc/nlp/ipopt_qp_solver.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include "../qp/dense_reference_test_util.h"
#include "../qp/qp_test_problems_test_util.h"
#include "../qp/random_ocp_qp_test_util.h"

namespace swarmpc {
namespace {

using namespace swarmpc::testing;  // NOLINT: shared test helpers

TEST(IpoptQpSolverTest, RandomInequalityProblemsSatisfyKktAndBeatPerturbations) {
  std::mt19937 rng(2);
  std::mt19937 perturb_rng(3);
  IpoptQpSolver solver;
  int feasible_perturbations = 0;
  int instances = 0;
  for (int trial = 0; trial < 240; ++trial) {
    const testing::RandomOcpQpOptions o{.horizon = trial % 9,
                                        .nx = 1 + (trial / 9) % 6,
                                        .nu = 1 + trial % 3,
                                        .ng = trial % 4,
                                        .vary_sizes = trial % 5 == 4,
                                        .soft_probability = trial % 3 == 0 ? 0.3 : 0.0,
                                        .equality_probability = trial % 7 == 0 ? 0.3 : 0.0,
                                        .fixed_input_probability = trial % 11 == 0 ? 0.3 : 0.0};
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
    const testing::DenseReference reference = testing::EnumerationReference(qp);
    ASSERT_TRUE(reference.ok()) << "trial " << trial;
    const OcpQpSolution& ref = reference.solution;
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
    const testing::RandomOcpQpOptions o{
        .horizon = 1 + trial % 8,
        .nx = 1 + (trial / 8) % 6,
        .nu = 1 + trial % 3,
        .ng = trial % 3,
        .vary_sizes = trial % 4 == 3,
        .soft_probability = trial % 3 == 0 ? 0.3 : 0.0,
        .equality_probability = trial % 5 == 0 ? 0.3 : 0.0,
        .fixed_input_probability = trial % 7 == 0 ? 0.3 : 0.0,
        .l1_only_probability = 0.0,  // the active-set reference needs w_l2 > 0
    };
    OcpQpSolution start;
    const OcpQp qp = testing::RandomOcpQp(o, rng, &start);
    const testing::DenseReference reference =
        testing::SolveDense(qp, [&](const testing::DenseQp& dense) {
          return testing::SolvePrimalActiveSet(dense,
                                               testing::DensePoint(qp, dense, start.x, start.u));
        });
    ASSERT_TRUE(reference.ok()) << "trial " << trial;
    const OcpQpSolution& ref = reference.solution;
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
    const testing::RandomOcpQpOptions o{.horizon = 2 + trial % 7,
                                        .nx = 1 + trial % 6,
                                        .nu = 1 + trial % 3,
                                        .ng = trial % 3,
                                        .soft_probability = trial % 2 == 0 ? 0.3 : 0.0};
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

TEST(IpoptQpSolverTest, WarmStartNeedsNoMoreIterationsOnPerturbedProblem) {
  IpoptQpSolver solver;
  const WarmStartTotals totals = RunWarmStartTrials(solver, 1e-6, /*warm_never_slower=*/true);
  EXPECT_LT(totals.warm * 2, totals.cold);  // measured: about 4 vs 15 per solve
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
    const testing::RandomOcpQpOptions o{.horizon = 6, .nx = 3, .nu = 2, .ng = 1};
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
  const testing::RandomOcpQpOptions o{.horizon = 20, .nx = 12, .nu = 4, .ng = 0, .margin = 2.0};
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
    PerturbX0(1e-3, normal, rng, &next);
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
