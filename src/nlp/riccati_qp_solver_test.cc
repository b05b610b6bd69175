// The Riccati solver's tests. They live with the nlp/ layer because IPOPT (nlp/ipopt_qp_solver.h)
// is their referee on random and firefly QPs; the solver itself is in qp/.
#include "swarmpc/qp/riccati_qp_solver.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include "../qp/dense_reference_test_util.h"
#include "../qp/qp_test_problems_test_util.h"
#include "../qp/random_ocp_qp_test_util.h"
#include "swarmpc/common/types.h"
#include "swarmpc/dynamics/multirotor_model.h"
#include "swarmpc/dynamics/vehicle.h"
#include "swarmpc/nlp/ipopt_qp_solver.h"
#include "swarmpc/qp/ocp_qp_dump.h"

// Counting malloc calls (this test binary only).
#include "../common/malloc_counter_test_util.h"

namespace swarmpc {
namespace {

using namespace swarmpc::testing;  // NOLINT: shared test helpers

/// Random instances of varied sizes and kinds: the test set of the comparison with IPOPT.
testing::RandomOcpQpOptions VariedOptions(int trial) {
  const testing::RandomOcpQpOptions o{
      .horizon = 1 + trial % 12,
      .nx = 1 + trial % 7,
      .nu = 1 + trial % 4,
      .ng = trial % 4,
      .vary_sizes = trial % 3 == 1,
      .state_bounds = trial % 5 != 4,
      .input_bounds = trial % 7 != 6,
      .soft_probability = trial % 4 == 0 ? 0.0 : 0.15 * (trial % 4),
      .equality_probability = trial % 6 == 2 ? 0.3 : 0.0,
      .fixed_input_probability = trial % 8 == 5 ? 0.3 : 0.0,
      .margin = trial % 2 == 0 ? 0.5 : 0.05,  // small margins: many active bounds
  };
  return o;
}

/// Degenerate instances: the reference trajectory on (almost) all of its bounds, two general
/// rows per stage and large linear terms.
testing::RandomOcpQpOptions DegenerateOptions(int trial) {
  return {
      .horizon = 2 + trial % 8,
      .nx = 2 + trial % 4,
      .nu = 1 + trial % 3,
      .ng = 2,
      .bound_probability = 1.0,
      .margin = 1e-3,  // the reference trajectory sits (almost) on its bounds
      .linear_cost_scale = 10.0,
  };
}

/// The firefly tracking QP as the tracking MPC builds it, from the dynamics layer: ZOH hover
/// model at dt 0.1 s, horizon `horizon`, the default diagonal weights (doubled: the QP has no
/// ½), soft bounds on velocity (1.5, 1.5, 0.5 m/s), angles (0.3 rad) and rates (0.5 rad/s)
/// and position (±1e6 m) with slack weights 1e4 / 1e3, hard input bounds (2 N, 1 N m), the LQR
/// cost-to-go as terminal weight, reference hover at `goal`, x_0 = `x0`.
OcpQp FireflyTrackingQp(int horizon, const State& x0, const Vec3& goal) {
  const DiscreteLinearModel model = HoverModel(FireflyParams(), 0.1);
  const MatA Q = (Eigen::Matrix<double, kNx, 1>() << 3, 3, 3, 1.4, 1.4, 1, 0.1, 0.1, 0.1, 1, 1, 0.1)
                     .finished()
                     .asDiagonal();
  const Eigen::Matrix<double, kNu, kNu> R = Input(5, 6.5, 6.5, 6.5).asDiagonal();
  MatA P = Q;  // the discrete Riccati difference equation to its fixed point
  for (int iter = 0; iter < 100000; ++iter) {
    const Eigen::Matrix<double, kNu, kNu> M = R + model.B.transpose() * P * model.B;
    const Eigen::Matrix<double, kNu, kNx> K = M.ldlt().solve(model.B.transpose() * P * model.A);
    const MatA next = Q + model.A.transpose() * P * (model.A - model.B * K);
    const double change = (next - P).cwiseAbs().maxCoeff();
    P = 0.5 * (next + next.transpose());
    if (change <= 1e-10 * (1.0 + P.cwiseAbs().maxCoeff())) break;
  }
  State x_hi = State::Constant(1e6);  // positions: the default flight volume, ±1e6 m
  x_hi.segment<3>(kVx) = Vec3(1.5, 1.5, 0.5);
  x_hi.segment<3>(kRoll).setConstant(0.3);
  x_hi.segment<3>(kP).setConstant(0.5);
  State x_ref = State::Zero();
  x_ref.segment<3>(kX) = goal;
  OcpQp qp;
  qp.Resize(horizon, kNx, kNu, 0);
  for (int k = 0; k <= horizon; ++k) {
    OcpQpStage& st = qp.stages[static_cast<size_t>(k)];
    const MatA weight = k == horizon ? P : Q;
    st.Q = k == 0 ? MatA::Zero() : MatA(2.0 * weight);
    st.q = k == 0 ? Eigen::VectorXd::Zero(kNx) : Eigen::VectorXd(-2.0 * weight * x_ref);
    if (k < horizon) {  // c, r and S keep the zeros of Resize
      st.A = model.A;
      st.B = model.B;
      st.R = 2.0 * R;
      st.u_hi = Input(2.0, 1.0, 1.0, 1.0);
      st.u_lo = -st.u_hi;
    }
    if (k > 0) {
      st.x_hi = x_hi;
      st.x_lo = -x_hi;
      st.x_soft_l2 = Eigen::VectorXd::Constant(kNx, 1e4);
      st.x_soft_l1 = Eigen::VectorXd::Constant(kNx, 1e3);
    }
  }
  qp.x0 = x0;
  return qp;
}

TEST(RiccatiQpSolverTest, RandomProblemsMatchIpopt) {
  std::mt19937 rng(11);
  RiccatiQpSolver riccati;
  IpoptQpSolver ipopt;
  int iterations = 0, active = 0;
#ifdef __SANITIZE_ADDRESS__
  const int trials = 100;  // the memory checks; the release build compares all 300
#else
  const int trials = 300;
#endif
  for (int trial = 0; trial < trials; ++trial) {
    const OcpQp qp = testing::RandomOcpQp(VariedOptions(trial), rng);
    OcpQpSolution ours, ref;
    const QpSummary so = riccati.Solve(qp, Cold(), &ours);
    const QpSummary sr = ipopt.Solve(qp, Tight(), &ref);
    ASSERT_TRUE(sr.ok()) << "trial " << trial << ": " << sr.BriefReport();
    ASSERT_TRUE(so.ok()) << "trial " << trial << ": " << so.BriefReport();
    const OcpQpKkt kkt = ComputeKktResiduals(qp, ours);
    EXPECT_LT(kkt.MaxRelative(), 1e-8)
        << "trial " << trial << ": primal " << kkt.primal_residual << "/" << kkt.primal_scale
        << " dual " << kkt.dual_residual << "/" << kkt.dual_scale << " comp " << kkt.complementarity
        << " sign " << kkt.sign_violation << "; " << so.BriefReport();
    EXPECT_NEAR(ours.objective, ref.objective, 1e-6 * std::max(1.0, std::abs(ref.objective)))
        << "trial " << trial;
    EXPECT_NEAR(so.objective, qp.Objective(ours.x, ours.u), 1e-12 * (1 + std::abs(so.objective)))
        << "trial " << trial;
    EXPECT_EQ(ours.x[0], qp.x0);
    iterations += so.iterations;
    for (const auto& l : ref.lam_u) active += (l.array().abs() > 1e-6).count();
  }
  EXPECT_GT(active, trials);  // the set exercises active bounds
  RecordProperty("mean_iterations", std::to_string(static_cast<double>(iterations) / trials));
}

TEST(RiccatiQpSolverTest, TinyProblemsMatchActiveSetEnumeration) {
  std::mt19937 rng(3);
  RiccatiQpSolver solver;
  for (int trial = 0; trial < 80; ++trial) {
    const testing::RandomOcpQpOptions o{
        .horizon = 1 + trial % 3, .nx = 1 + trial % 2, .nu = 1, .ng = trial % 2, .margin = 0.1};
    const OcpQp qp = testing::RandomOcpQp(o, rng);
    const testing::DenseReference reference = testing::EnumerationReference(qp);
    ASSERT_TRUE(reference.ok()) << "trial " << trial;
    const OcpQpSolution& ref = reference.solution;
    OcpQpSolution sol;
    const QpSummary s = solver.Solve(qp, Tight(), &sol);
    ASSERT_TRUE(s.ok()) << "trial " << trial << ": " << s.BriefReport();
    EXPECT_LE(MaxAbsDiff(sol.u, ref.u), 1e-6 * Scale(ref.u)) << "trial " << trial;
    EXPECT_NEAR(sol.objective, ref.objective, 1e-8 * (1.0 + std::abs(ref.objective)));
  }
}

TEST(RiccatiQpSolverTest, OptimaBeatFeasiblePerturbations) {
  std::mt19937 rng(4);
  RiccatiQpSolver solver;
  int feasible = 0;
  for (int trial = 0; trial < 40; ++trial) {
    testing::RandomOcpQpOptions o = VariedOptions(trial);
    o.equality_probability = 0.0;
    o.fixed_input_probability = 0.0;
    const OcpQp qp = testing::RandomOcpQp(o, rng);
    OcpQpSolution sol;
    const QpSummary summary = solver.Solve(qp, Tight(), &sol);
    ASSERT_TRUE(summary.ok()) << "trial " << trial << ": " << summary.BriefReport();
    feasible += CheckAgainstPerturbations(qp, sol, rng);
  }
  EXPECT_GT(feasible, 100);
}

TEST(RiccatiQpSolverTest, DegenerateProblems) {
  std::mt19937 rng(5);
  RiccatiQpSolver riccati;
  IpoptQpSolver ipopt;
  for (int trial = 0; trial < 40; ++trial) {
    OcpQp qp = testing::RandomOcpQp(DegenerateOptions(trial), rng);
    // Redundant rows: duplicate each stage's first general row (same bounds) and add a row
    // implied by the input box.
    for (int k = 0; k < qp.horizon(); ++k) {
      OcpQpStage& st = qp.stages[static_cast<size_t>(k)];
      const int ng = st.ng();
      auto grow = [](Eigen::MatrixXd& m, const Eigen::RowVectorXd& row) {
        m.conservativeResize(m.rows() + 1, Eigen::NoChange);
        m.row(m.rows() - 1) = row;
      };
      auto grow_v = [](Eigen::VectorXd& v, double value) {
        v.conservativeResize(v.size() + 1);
        v[v.size() - 1] = value;
      };
      grow(st.C, st.C.row(0));
      grow(st.D, st.D.row(0));
      grow_v(st.d_lo, st.d_lo[0]);
      grow_v(st.d_hi, st.d_hi[0]);
      Eigen::RowVectorXd e = Eigen::RowVectorXd::Zero(st.nu());
      e[0] = 1.0;
      grow(st.C, Eigen::RowVectorXd::Zero(st.nx()));
      grow(st.D, e);
      grow_v(st.d_lo, st.u_lo[0] - 1.0);
      grow_v(st.d_hi, st.u_hi[0] + 1.0);
      ASSERT_EQ(st.ng(), ng + 2);
    }
    std::string error;
    ASSERT_TRUE(qp.IsValid(&error)) << error;
    OcpQpSolution ours, ref;
    const QpSummary sr = ipopt.Solve(qp, Tight(), &ref);
    const QpSummary so = riccati.Solve(qp, Cold(), &ours);
    ASSERT_TRUE(sr.ok()) << "trial " << trial << ": " << sr.BriefReport();
    ASSERT_TRUE(so.ok()) << "trial " << trial << ": " << so.BriefReport();
    EXPECT_LT(ComputeKktResiduals(qp, ours).MaxRelative(), 1e-8) << "trial " << trial;
    EXPECT_NEAR(ours.objective, ref.objective, 1e-6 * std::max(1.0, std::abs(ref.objective)));
  }
}

TEST(RiccatiQpSolverTest, RandomInfeasibleProblemsAreDetected) {
  // Contradictory hard rows (a general row forcing an input beyond its box) in random
  // problems: every one must end as kInfeasible, never as "solved".
  std::mt19937 rng(12);
  RiccatiQpSolver solver;
  IpoptQpSolver ipopt;
  for (int trial = 0; trial < 30; ++trial) {
    const testing::RandomOcpQpOptions o{
        .horizon = 2 + trial % 6, .nx = 1 + trial % 4, .nu = 1 + trial % 2, .ng = 1};
    OcpQp qp = testing::RandomOcpQp(o, rng);
    OcpQpStage& st = qp.stages[static_cast<size_t>(trial % qp.horizon())];
    st.u_lo[0] = -1.0;
    st.u_hi[0] = 1.0;
    st.C.row(0).setZero();
    st.D.row(0).setZero();
    st.D(0, 0) = 1.0;
    st.d_lo[0] = 2.0 + trial % 3;
    st.d_hi[0] = std::numeric_limits<double>::infinity();
    if (st.d_soft_l2.size() > 0) st.d_soft_l2[0] = st.d_soft_l1[0] = 0.0;
    OcpQpSolution sol;
    const QpSummary s = solver.Solve(qp, Cold(), &sol);
    EXPECT_EQ(s.status, QpStatus::kInfeasible) << "trial " << trial << ": " << s.BriefReport();
    OcpQpSolution ref;
    EXPECT_EQ(ipopt.Solve(qp, Cold(), &ref).status, QpStatus::kInfeasible) << "trial " << trial;
  }
}

TEST(RiccatiQpSolverTest, WarmStartCutsIterationsOnPerturbedProblems) {
  RiccatiQpSolver solver;
  const WarmStartTotals totals = RunWarmStartTrials(solver, 1e-5, /*warm_never_slower=*/false);
  EXPECT_LT(totals.warm, totals.cold);
  RecordProperty("cold_iterations", std::to_string(totals.cold / 30.0));
  RecordProperty("warm_iterations", std::to_string(totals.warm / 30.0));
}

TEST(RiccatiQpSolverTest, NonConvexInputBlockIsReportedNotACrash) {
  RiccatiQpSolver solver;
  OcpQp indefinite = DoubleIntegratorTracking();
  for (auto& st : indefinite.stages) {
    if (st.nu() > 0) st.R << -10.0;
    st.u_lo.setConstant(-std::numeric_limits<double>::infinity());
    st.u_hi.setConstant(std::numeric_limits<double>::infinity());
  }
  OcpQpSolution sol;
  const QpSummary s = solver.Solve(indefinite, Cold(), &sol);
  EXPECT_EQ(s.status, QpStatus::kNumericalError) << s.BriefReport();
}

TEST(RiccatiQpSolverTest, ParallelInstancesAreDeterministic) {
  std::mt19937 rng(9);
  std::vector<OcpQp> problems;
  for (int i = 0; i < 8; ++i) problems.push_back(testing::RandomOcpQp(VariedOptions(i), rng));
  std::vector<OcpQpSolution> sequential(problems.size()), parallel(problems.size());
  for (size_t i = 0; i < problems.size(); ++i) {
    RiccatiQpSolver solver;
    ASSERT_TRUE(solver.Solve(problems[i], Cold(), &sequential[i]).ok());
  }
  std::vector<std::thread> threads;
  for (size_t i = 0; i < problems.size(); ++i) {
    threads.emplace_back([&, i] {
      RiccatiQpSolver solver;
      solver.Solve(problems[i], Cold(), &parallel[i]);
    });
  }
  for (auto& t : threads) t.join();
  for (size_t i = 0; i < problems.size(); ++i) {
    EXPECT_EQ(MaxAbsDiff(parallel[i].u, sequential[i].u), 0.0);
  }
}

TEST(RiccatiQpSolverTest, FireflyTrackingQpMatchesIpopt) {
  // The QP the tracking MPC solves (nx 12, nu 4, N 20, soft state bounds), far from the goal
  // so that input and velocity limits are active.
  const OcpQp qp = FireflyTrackingQp(20, State::Zero(), Vec3(8.0, -5.0, 3.0));
  RiccatiQpSolver riccati;
  IpoptQpSolver ipopt;
  OcpQpSolution ours, ref;
  const QpSummary so = riccati.Solve(qp, Tight(), &ours);
  const QpSummary sr = ipopt.Solve(qp, QpSolverOptions{}, &ref);
  ASSERT_TRUE(sr.ok()) << sr.BriefReport();
  ASSERT_TRUE(so.ok()) << so.BriefReport();
  EXPECT_LT(ComputeKktResiduals(qp, ours).MaxRelative(), 1e-10);
  EXPECT_NEAR(ours.objective, ref.objective, 1e-7 * std::abs(ref.objective));
  // Inputs agree to the accuracy of IPOPT's solution (its KKT residual is ~1e-8 relative).
  EXPECT_LE(MaxAbsDiff(ours.u, ref.u), 1e-4 * Scale(ref.u));
  int active = 0;  // the velocity limits bind on the way
  for (const auto& l : ours.lam_x) active += (l.array().abs() > 1e-6).count();
  EXPECT_GT(active, 0);
}

TEST(RiccatiQpSolverTest, SolvesOfTheSameStructureDoNotAllocate) {
#ifndef SWARMPC_COUNT_MALLOC
  GTEST_SKIP() << "malloc is not countable under AddressSanitizer";
#else
  // A closed-loop-like sequence: the firefly QP with 4 soft general rows per stage whose
  // numbers (x0, bounds, C) change every solve; sizes and patterns stay.
  OcpQp qp = FireflyTrackingQp(20, State::Zero(), Vec3(5.0, 1.0, 2.0));
  for (int k = 1; k <= qp.horizon(); ++k) {
    OcpQpStage& st = qp.stages[static_cast<size_t>(k)];
    st.C = Eigen::MatrixXd::Zero(4, st.nx());
    st.D = Eigen::MatrixXd::Zero(4, st.nu());
    st.d_lo = Eigen::VectorXd::Constant(4, -std::numeric_limits<double>::infinity());
    st.d_hi = Eigen::VectorXd::Constant(4, 3.0);
    st.d_soft_l2 = Eigen::VectorXd::Constant(4, 1e4);
    st.d_soft_l1 = Eigen::VectorXd::Constant(4, 1e3);
    for (int i = 0; i < 4; ++i) st.C(i, i % 3) = 1.0;
  }
  RiccatiQpSolver solver;
  OcpQpSolution sol;
  g_mallocs = 0;
  g_count_mallocs = true;
  const bool first_ok = solver.Solve(qp, QpSolverOptions{}, &sol).ok();  // sizes the workspace
  g_count_mallocs = false;
  ASSERT_TRUE(first_ok);
  EXPECT_GT(g_mallocs, 100);  // the counter sees the setup's allocations
  long mallocs = 0;
  for (int step = 0; step < 10; ++step) {
    qp.x0[0] += 0.05;
    for (int k = 1; k <= qp.horizon(); ++k) {
      qp.stages[static_cast<size_t>(k)].d_hi[0] = 1.0 + 0.1 * step;
      qp.stages[static_cast<size_t>(k)].C(3, 1) = 0.1 * step;
    }
    g_mallocs = 0;
    g_count_mallocs = true;
    const QpSummary s = solver.Solve(qp, QpSolverOptions{}, &sol);
    g_count_mallocs = false;
    mallocs += g_mallocs;
    ASSERT_TRUE(s.ok()) << s.BriefReport();
  }
  EXPECT_EQ(mallocs, 0);
#endif
}

// The fixed-size kernels (12 states / 4 inputs, 6 / 3) exist for the baseline x86-64 target and
// for AVX2 + FMA; on a CPU with AVX2 both run here and must agree to rounding (without AVX2 both
// solves take the baseline path).
TEST(RiccatiQpSolverTest, BaselineAndAvx2KernelsAgree) {
  std::mt19937 rng(29);
  RiccatiQpSolverSettings baseline_settings;
  baseline_settings.use_avx2 = false;
  int compared = 0;
  for (const auto& [nx, nu] : {std::pair{12, 4}, std::pair{6, 3}}) {
    for (int trial = 0; trial < 12; ++trial) {
      const testing::RandomOcpQpOptions o{.horizon = 5 + trial,
                                          .nx = nx,
                                          .nu = nu,
                                          .ng = trial % 3,
                                          .soft_probability = trial % 2 == 0 ? 0.3 : 0.0,
                                          .margin = trial % 2 == 0 ? 0.5 : 0.05};
      const OcpQp qp = testing::RandomOcpQp(o, rng);
      RiccatiQpSolver wide, baseline(baseline_settings);
      OcpQpSolution a, b;
      const QpSummary sa = wide.Solve(qp, Tight(), &a);
      const QpSummary sb = baseline.Solve(qp, Tight(), &b);
      ASSERT_TRUE(sa.ok()) << sa.BriefReport();
      ASSERT_TRUE(sb.ok()) << sb.BriefReport();
      const double scale = std::max(1.0, std::max(Scale(a.x), Scale(a.u)));
      EXPECT_LT(MaxAbsDiff(a.x, b.x), 1e-6 * scale) << nx << "x" << nu << " trial " << trial;
      EXPECT_LT(MaxAbsDiff(a.u, b.u), 1e-6 * scale) << nx << "x" << nu << " trial " << trial;
      EXPECT_NEAR(a.objective, b.objective, 1e-8 * std::max(1.0, std::abs(b.objective)));
      EXPECT_LT(ComputeKktResiduals(qp, b).MaxRelative(), 1e-8);
      ++compared;
    }
  }
  EXPECT_EQ(compared, 24);
}

// A QP of the centralised controller's SQP (rectangle-swap, drone 1; 5 soft half-space rows per
// stage, most of them one-sided) on which Mehrotra's corrector made the iteration cycle: the
// row's own slack and its soft slack traded places every other iteration, primal and dual
// residuals stayed at rounding level and the complementarity never fell (200 iterations,
// kMaxIterations, cold and warm). The corrector's safeguard falls back to the centred step.
TEST(RiccatiQpSolverTest, SoftRowsAtTheirBoundDoNotMakeTheIterationCycle) {
  std::ifstream in(std::string(SWARMPC_SOURCE_DIR) + "/src/qp/testdata/centralized_sqp_stall.txt");
  ASSERT_TRUE(in.good());
  OcpQp qp;
  std::string error;
  ASSERT_TRUE(ReadOcpQpDump(in, &qp, &error)) << error;
  ASSERT_TRUE(qp.IsValid(&error)) << error;
  RiccatiQpSolver riccati;
  OcpQpSolution ours;
  const QpSummary so = riccati.Solve(qp, Cold(), &ours);
  ASSERT_TRUE(so.ok()) << so.BriefReport();
  EXPECT_LT(so.iterations, 40);
  EXPECT_LT(ComputeKktResiduals(qp, ours).MaxRelative(), 1e-8);
  IpoptQpSolver ipopt;
  OcpQpSolution ref;
  const QpSummary sr = ipopt.Solve(qp, Cold(), &ref);
  ASSERT_TRUE(sr.ok()) << sr.BriefReport();
  EXPECT_NEAR(ours.objective, ref.objective, 1e-6 * std::max(1.0, std::abs(ref.objective)));
}

TEST(RiccatiQpSolverTest, FlopCountGrowsLinearlyInTheHorizon) {
  OcpQp a, b;
  a.Resize(10, 12, 4, 4);
  b.Resize(20, 12, 4, 4);
  const double fa = RiccatiFlopsPerIteration(a), fb = RiccatiFlopsPerIteration(b);
  EXPECT_GT(fa, 50e3);
  EXPECT_NEAR(fb / fa, 2.0, 0.1);
}

}  // namespace
}  // namespace swarmpc
