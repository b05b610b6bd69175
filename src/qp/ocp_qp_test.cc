#include "swarmpc/qp/ocp_qp.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>
#include <string>

#include "dense_reference_test_util.h"
#include "random_ocp_qp_test_util.h"

namespace swarmpc {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

/// N = 1, nx = nu = 1: x1 = x0 + u from `x0`, cost ½u², no bounds.
OcpQp ScalarIntegrator(double x0) {
  OcpQp qp;
  qp.Resize(1, 1, 1, 0);
  qp.x0 << x0;
  qp.stages[0].A << 1.0;
  qp.stages[0].B << 1.0;
  qp.stages[0].R << 1.0;
  return qp;
}

/// N = 1, nx = nu = 1: x1 = x0 + u, cost ½(u − 2)² = ½u² − 2u + 2 (constant dropped), u ≤ 1.
/// Solution u = 1, x1 = x0 + 1, π0 = 0 (no cost on x1), λ_u = 1 (upper bound active).
OcpQp ScalarProblem() {
  OcpQp qp = ScalarIntegrator(0.5);
  qp.stages[0].r << -2.0;
  qp.stages[0].u_hi << 1.0;
  return qp;
}

OcpQpSolution ScalarSolution() {
  OcpQpSolution sol;
  sol.x = {Eigen::VectorXd::Constant(1, 0.5), Eigen::VectorXd::Constant(1, 1.5)};
  sol.u = {Eigen::VectorXd::Constant(1, 1.0)};
  sol.pi = {Eigen::VectorXd::Zero(1)};
  sol.lam_u = {Eigen::VectorXd::Constant(1, 1.0)};
  return sol;
}

TEST(OcpQpTest, ResizeGivesValidZeroProblem) {
  OcpQp qp;
  qp.Resize(4, 3, 2, 1);
  std::string error;
  ASSERT_TRUE(qp.IsValid(&error)) << error;
  EXPECT_EQ(qp.horizon(), 4);
  ASSERT_EQ(qp.stages.size(), 5u);
  EXPECT_EQ(qp.stages[0].A.rows(), 3);
  EXPECT_EQ(qp.stages[0].B.cols(), 2);
  EXPECT_EQ(qp.stages[4].nu(), 0);
  EXPECT_EQ(qp.stages[4].A.size(), 0);
  EXPECT_EQ(qp.stages[4].ng(), 1);
  EXPECT_EQ(qp.stages[4].D.cols(), 0);
  EXPECT_EQ(qp.stages[2].x_hi[1], kInf);
  EXPECT_EQ(qp.stages[2].d_lo[0], -kInf);
  EXPECT_FALSE(qp.stages[1].StateBoundSoft(0));
  EXPECT_FALSE(qp.stages[1].GeneralSoft(0));
  qp.Resize(-3, 2, 1, 0);
  EXPECT_EQ(qp.horizon(), 0);
  EXPECT_TRUE(qp.IsValid(&error)) << error;
}

TEST(OcpQpTest, IsValidNamesTheOffendingField) {
  OcpQp base;
  base.Resize(3, 2, 1, 1);
  std::string error;
  {
    OcpQp qp = base;
    qp.stages[1].A.resize(3, 2);
    EXPECT_FALSE(qp.IsValid(&error));
    EXPECT_NE(error.find("stage 1: A"), std::string::npos) << error;
  }
  {
    OcpQp qp = base;
    qp.stages[2].Q(0, 1) = std::nan("");
    EXPECT_FALSE(qp.IsValid(&error));
    EXPECT_NE(error.find("stage 2: Q"), std::string::npos) << error;
  }
  {
    OcpQp qp = base;
    qp.stages[2].Q(0, 1) = 1.0;  // not symmetric
    EXPECT_FALSE(qp.IsValid(&error));
    EXPECT_NE(error.find("symmetric"), std::string::npos) << error;
  }
  {
    OcpQp qp = base;
    qp.stages[1].x_lo[0] = 1.0;
    qp.stages[1].x_hi[0] = 0.0;
    EXPECT_FALSE(qp.IsValid(&error));
    EXPECT_NE(error.find("stage 1: x bound 0"), std::string::npos) << error;
  }
  {
    OcpQp qp = base;
    qp.stages[1].u_lo[0] = kInf;  // lo = hi = +inf is still empty
    EXPECT_FALSE(qp.IsValid(&error));
  }
  {
    OcpQp qp = base;
    qp.stages[2].d_hi[0] = std::nan("");
    EXPECT_FALSE(qp.IsValid(&error));
    EXPECT_NE(error.find("NaN"), std::string::npos) << error;
  }
  {
    OcpQp qp = base;
    qp.stages[1].d_soft_l2 = Eigen::VectorXd::Ones(1);  // l1 missing
    EXPECT_FALSE(qp.IsValid(&error));
    EXPECT_NE(error.find("soft weights"), std::string::npos) << error;
  }
  {
    OcpQp qp = base;
    qp.stages[1].x_soft_l2 = -Eigen::VectorXd::Ones(2);
    qp.stages[1].x_soft_l1 = Eigen::VectorXd::Ones(2);
    EXPECT_FALSE(qp.IsValid(&error));
  }
  {
    OcpQp qp = base;
    qp.stages[3].R.resize(1, 1);  // last stage must have no input
    qp.stages[3].R << 1.0;
    EXPECT_FALSE(qp.IsValid(&error));
  }
  {
    OcpQp qp = base;
    qp.x0.resize(3);
    EXPECT_FALSE(qp.IsValid(&error));
    EXPECT_NE(error.find("x0"), std::string::npos) << error;
  }
  {
    OcpQp qp = base;  // stage 0's state bounds are ignored, even when empty or inconsistent
    qp.stages[0].x_lo.resize(0);
    qp.stages[0].x_hi = Eigen::VectorXd::Constant(2, -kInf);
    EXPECT_TRUE(qp.IsValid(&error)) << error;
  }
  EXPECT_FALSE(OcpQp{}.IsValid(nullptr));
}

TEST(OcpQpTest, IsValidAcceptsStageVaryingSizes) {
  std::mt19937 rng(7);
  const testing::RandomOcpQpOptions o{
      .horizon = 6, .nx = 5, .nu = 3, .ng = 2, .vary_sizes = true, .soft_probability = 0.3};
  for (int i = 0; i < 20; ++i) {
    const OcpQp qp = testing::RandomOcpQp(o, rng);
    std::string error;
    EXPECT_TRUE(qp.IsValid(&error)) << error;
  }
}

TEST(OcpQpTest, ObjectiveIncludesStageZeroConstantsAndSoftPenalties) {
  OcpQp qp;
  qp.Resize(1, 1, 1, 1);
  qp.x0 << 2.0;
  OcpQpStage& s0 = qp.stages[0];
  s0.Q << 3.0;
  s0.q << 1.0;
  s0.S << 0.5;
  s0.R << 4.0;
  s0.r << -1.0;
  s0.C << 1.0;
  s0.D << 1.0;
  s0.d_hi << 1.0;  // x0 + u ≤ 1, soft
  s0.d_soft_l2 = Eigen::VectorXd::Constant(1, 10.0);
  s0.d_soft_l1 = Eigen::VectorXd::Constant(1, 2.0);
  OcpQpStage& s1 = qp.stages[1];
  s1.Q << 2.0;
  s1.x_lo << 0.0;
  s1.x_hi << 0.5;  // soft, l1 only
  s1.x_soft_l2 = Eigen::VectorXd::Zero(1);
  s1.x_soft_l1 = Eigen::VectorXd::Constant(1, 3.0);
  const std::vector<Eigen::VectorXd> x = {qp.x0, Eigen::VectorXd::Constant(1, 1.5)};
  const std::vector<Eigen::VectorXd> u = {Eigen::VectorXd::Constant(1, 0.5)};
  // Stage 0: ½·3·4 + 1·2 + 0.5·0.5·2 + ½·4·0.25 − 0.5 = 6 + 2 + 0.5 + 0.5 − 0.5 = 8.5.
  // Soft row: v = 2.5, s = 1.5: ½·10·2.25 + 2·1.5 = 11.25 + 3 = 14.25.
  // Stage 1: ½·2·2.25 = 2.25; soft bound s = 1: 3.
  EXPECT_NEAR(qp.Objective(x, u), 8.5 + 14.25 + 2.25 + 3.0, 1e-12);
  EXPECT_TRUE(std::isnan(qp.Objective({qp.x0}, u)));
  EXPECT_TRUE(std::isnan(qp.Objective(x, {Eigen::VectorXd::Zero(2)})));
}

TEST(ComputeKktResidualsTest, ExactSolutionOfScalarProblemHasZeroResiduals) {
  const OcpQp qp = ScalarProblem();
  const OcpQpKkt kkt = ComputeKktResiduals(qp, ScalarSolution());
  ASSERT_TRUE(kkt.sizes_ok);
  EXPECT_EQ(kkt.primal_residual, 0.0);
  EXPECT_EQ(kkt.dual_residual, 0.0);
  EXPECT_EQ(kkt.complementarity, 0.0);
  EXPECT_EQ(kkt.sign_violation, 0.0);
  EXPECT_EQ(kkt.MaxRelative(), 0.0);
}

TEST(ComputeKktResidualsTest, DetectsEachKindOfViolation) {
  const OcpQp qp = ScalarProblem();
  {
    OcpQpSolution sol = ScalarSolution();
    sol.lam_u[0][0] = -1.0;  // wrong sign, and u is at its upper bound
    const OcpQpKkt kkt = ComputeKktResiduals(qp, sol);
    EXPECT_NEAR(kkt.dual_residual, 2.0, 1e-15);
    EXPECT_NEAR(kkt.sign_violation, 1.0, 1e-15);  // u_lo = −inf
  }
  {
    OcpQpSolution sol = ScalarSolution();
    sol.u[0][0] = 1.25;  // infeasible, and the dynamics no longer hold
    sol.lam_u[0][0] = 0.75;
    const OcpQpKkt kkt = ComputeKktResiduals(qp, sol);
    EXPECT_NEAR(kkt.primal_residual, 0.25, 1e-15);
    EXPECT_NEAR(kkt.dual_residual, 0.0, 1e-15);
    EXPECT_NEAR(kkt.complementarity, 0.75 * 0.25, 1e-15);
  }
  {
    OcpQpSolution sol = ScalarSolution();
    sol.u[0][0] = 0.5;  // interior but with a bound multiplier
    sol.x[1][0] = 1.0;
    sol.lam_u[0][0] = 1.5;
    const OcpQpKkt kkt = ComputeKktResiduals(qp, sol);
    EXPECT_NEAR(kkt.primal_residual, 0.0, 1e-15);
    EXPECT_NEAR(kkt.complementarity, 1.5 * 0.5, 1e-15);
  }
  {
    OcpQpSolution sol = ScalarSolution();
    sol.pi.clear();  // empty multipliers are zeros
    sol.lam_u.clear();
    const OcpQpKkt kkt = ComputeKktResiduals(qp, sol);
    EXPECT_TRUE(kkt.sizes_ok);
    EXPECT_NEAR(kkt.dual_residual, 1.0, 1e-15);
  }
  {
    OcpQpSolution sol = ScalarSolution();
    sol.pi[0].resize(2);
    const OcpQpKkt kkt = ComputeKktResiduals(qp, sol);
    EXPECT_FALSE(kkt.sizes_ok);
    EXPECT_EQ(kkt.MaxAbsolute(), kInf);
  }
  {
    OcpQpSolution sol = ScalarSolution();
    sol.x.pop_back();
    EXPECT_FALSE(ComputeKktResiduals(qp, sol).sizes_ok);
  }
}

/// Soft row x1 ≤ 0 with x1 = 1 + u, u ∈ [0, 1], cost ½u², w_l2 = 2, w_l1 = 1:
/// s = 1 + u, f(u) = ½u² + (1 + u)² + (1 + u) is increasing on [0, 1] so u = 0, s = 1,
/// λ_x = w_l2 s + w_l1 = 3; stationarity in x1: −π0 + λ_x = 0 → π0 = 3; in u:
/// u + π0 + λ_u = 0 → λ_u = −3 (lower bound active).
TEST(ComputeKktResidualsTest, SoftStateBoundSlackOptimality) {
  OcpQp qp = ScalarIntegrator(1.0);
  qp.stages[0].u_lo << 0.0;
  qp.stages[0].u_hi << 1.0;
  qp.stages[1].x_hi << 0.0;
  qp.stages[1].x_soft_l2 = Eigen::VectorXd::Constant(1, 2.0);
  qp.stages[1].x_soft_l1 = Eigen::VectorXd::Constant(1, 1.0);
  OcpQpSolution sol;
  sol.x = {qp.x0, Eigen::VectorXd::Constant(1, 1.0)};
  sol.u = {Eigen::VectorXd::Zero(1)};
  sol.pi = {Eigen::VectorXd::Constant(1, 3.0)};
  sol.lam_u = {Eigen::VectorXd::Constant(1, -3.0)};
  sol.lam_x = {Eigen::VectorXd::Zero(1), Eigen::VectorXd::Constant(1, 3.0)};
  OcpQpKkt kkt = ComputeKktResiduals(qp, sol);
  EXPECT_EQ(kkt.MaxAbsolute(), 0.0);
  EXPECT_NEAR(qp.Objective(sol.x, sol.u), 1.0 + 1.0, 1e-15);

  sol.lam_x[1][0] = 3.5;  // |λ| > w_l2 s + w_l1: μ < 0
  sol.pi[0][0] = 3.5;
  sol.lam_u[0][0] = -3.5;
  kkt = ComputeKktResiduals(qp, sol);
  EXPECT_EQ(kkt.dual_residual, 0.0);
  EXPECT_NEAR(kkt.sign_violation, 0.5, 1e-15);
  EXPECT_NEAR(kkt.slack_optimality, 0.5, 1e-15);

  // A reported slack larger than the violation: the row is inactive, μ s ≠ 0.
  sol.lam_x[1][0] = 3.0;
  sol.pi[0][0] = 3.0;
  sol.lam_u[0][0] = -3.0;
  sol.slack_x = {Eigen::VectorXd::Zero(1), Eigen::VectorXd::Constant(1, 1.5)};
  kkt = ComputeKktResiduals(qp, sol);
  EXPECT_NEAR(kkt.complementarity, 3.0 * 0.5, 1e-15);  // λ⁺ (hi + s − v)
  // A reported slack smaller than the violation: primal infeasible.
  sol.slack_x[1][0] = 0.75;
  kkt = ComputeKktResiduals(qp, sol);
  EXPECT_NEAR(kkt.primal_residual, 0.25, 1e-15);
}

TEST(ComputeKktResidualsTest, DenseEqualityReferenceIsExact) {
  std::mt19937 rng(11);
  for (int trial = 0; trial < 40; ++trial) {
    const OcpQp qp = testing::RandomOcpQp(testing::EqualityOnlyOptions(trial, trial % 3 == 0), rng);
    const testing::DenseReference reference = testing::EqualityConstrainedReference(qp);
    ASSERT_TRUE(reference.ok());
    const testing::DenseQp& dense = reference.dense;
    const Eigen::VectorXd& z = reference.dense_solution.z;
    const OcpQpSolution& sol = reference.solution;
    const OcpQpKkt kkt = ComputeKktResiduals(qp, sol);
    EXPECT_LT(kkt.MaxRelative(), 1e-12) << "trial " << trial;
    EXPECT_NEAR(sol.objective, 0.5 * z.dot(dense.H * z) + dense.h.dot(z) + dense.constant,
                1e-10 * (1.0 + std::abs(sol.objective)));
  }
}

TEST(ComputeKktResidualsTest, EnumerationReferenceIsExactWithInequalities) {
  std::mt19937 rng(12);
  int solved = 0;
  for (int trial = 0; trial < 40; ++trial) {
    const testing::RandomOcpQpOptions o{.horizon = 1 + trial % 3,
                                        .nx = 1 + trial % 2,
                                        .nu = 1,
                                        .ng = trial % 2,
                                        .soft_probability = trial % 3 == 0 ? 0.4 : 0.0,
                                        .equality_probability = trial % 5 == 0 ? 0.5 : 0.0};
    const OcpQp qp = testing::RandomOcpQp(o, rng);
    const testing::DenseReference reference = testing::EnumerationReference(qp);
    ASSERT_TRUE(reference.ok()) << "trial " << trial;
    ++solved;
    const OcpQpSolution& sol = reference.solution;
    const OcpQpKkt kkt = ComputeKktResiduals(qp, sol);
    EXPECT_LT(kkt.MaxRelative(), 1e-11) << "trial " << trial;
    // Without reported slacks the referee uses the optimal ones: same result.
    OcpQpSolution no_slacks = sol;
    no_slacks.slack_g.clear();
    no_slacks.slack_x.clear();
    EXPECT_LT(ComputeKktResiduals(qp, no_slacks).MaxRelative(), 1e-11) << "trial " << trial;
  }
  EXPECT_EQ(solved, 40);
}

}  // namespace
}  // namespace swarmpc
