// The risk-aware OBCA NLP (nlp/) on the firefly tracking MPC's QP: a control-level test because
// it builds its problems with control/TrackingMpc.
#include "swarmpc/nlp/risk_obca_nlp.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <functional>
#include <limits>
#include <random>
#include <set>

#include "../nlp/obca_nlp_test_util.h"
#include "swarmpc/common/finite_difference.h"
#include "swarmpc/control/tracking_mpc.h"
#include "swarmpc/dynamics/vehicle.h"
#include "swarmpc/nlp/obca_nlp.h"
#include "swarmpc/risk/risk_measures.h"

namespace swarmpc {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr RiskType kAllTypes[] = {RiskType::kDeterministic, RiskType::kChance, RiskType::kCvar,
                                  RiskType::kDrCvar};

std::string Name(RiskType type) { return std::string(RiskTypeName(type)); }

/// N = 3, a box (soft) and an octagonal prism (L1 slack only) with random predicted positions
/// and S = 4 random samples per stage; the prism has no samples at stage 2 (deterministic row
/// there whatever the type).
RiskObcaProblem SmallProblem(RiskType type) {
  std::srand(5);
  RiskObcaProblem problem;
  problem.qp = testing::RandomWellScaledQp(3);
  problem.risk.type = type;
  problem.risk.alpha = 0.3;
  problem.risk.theta = 0.05;
  std::mt19937 rng(3);
  std::normal_distribution<double> g(0, 1);
  auto box = std::make_shared<const Polytope>(Polytope::Box(Vec3::Zero(), Vec3(1, 1.5, 1)));
  auto prism = std::make_shared<const Polytope>(Polytope::Prism(8, 0.5, 1.0, Vec3::Zero()));
  for (int j = 0; j < 2; ++j) {
    RiskKeepOut k;
    k.shape = j == 0 ? box : prism;
    k.d_min = j == 0 ? 0.5 : 0.25;
    if (j == 1) {
      k.slack_l2 = 0;
      k.slack_l1 = 50;
    }
    k.samples.resize(3);
    for (int l = 0; l < 3; ++l) {
      k.centers.push_back(Vec3(g(rng), g(rng), g(rng)));
      if (j == 1 && l == 1) continue;
      for (int n = 0; n < 4; ++n) k.samples[l].push_back(0.2 * Vec3(g(rng), g(rng), g(rng)));
    }
    problem.keep_outs.push_back(k);
  }
  return problem;
}

TEST(RiskObcaEvaluatorTest, DerivativesOfEveryRiskTypeMatchFiniteDifferences) {
  for (RiskType type : kAllTypes) {
    SCOPED_TRACE(Name(type));
    const RiskObcaProblem problem = SmallProblem(type);
    std::string error;
    ASSERT_TRUE(problem.IsValid(&error)) << error;
    const RiskObcaEvaluator eval(problem);
    ASSERT_GT(eval.num_variables(), 90);
    const testing::NumericalDerivatives fd = testing::NumericalDerivativesAtRandomPoint(eval, 0.7);
    const Eigen::VectorXd& z = fd.z;
    EXPECT_LT(MaxAbsDiff(eval.Gradient(z).transpose(), fd.gradient), 1e-5);

    const Eigen::MatrixXd J = eval.DenseJacobian(z);
    EXPECT_LT(MaxAbsDiff(J, fd.jacobian), 1e-6);
    // The structure covers every nonzero, without duplicates.
    EXPECT_EQ((J.array() != 0).count(), (fd.jacobian.array().abs() > 1e-9).count());
    std::set<std::pair<int, int>> jac_seen;
    for (int e = 0; e < eval.jacobian_nonzeros(); ++e) {
      EXPECT_TRUE(jac_seen.insert({eval.jacobian_rows()[e], eval.jacobian_cols()[e]}).second);
    }

    const Eigen::MatrixXd& hess_fd = fd.hessian;
    const Eigen::MatrixXd H = eval.DenseHessian(z, 0.7, fd.y);
    // Relative to the entry: the slack curvature σ_f w₂ = 7000 carries ~1e-6 of round-off.
    EXPECT_LT(((H - hess_fd).array().abs() / hess_fd.array().abs().max(1.0)).maxCoeff(), 1e-7);
    EXPECT_LT((hess_fd - hess_fd.transpose()).cwiseAbs().maxCoeff(), 1e-6);
    std::set<std::pair<int, int>> seen;
    for (int e = 0; e < eval.hessian_nonzeros(); ++e) {
      EXPECT_GE(eval.hessian_rows()[e], eval.hessian_cols()[e]);
      EXPECT_TRUE(seen.insert({eval.hessian_rows()[e], eval.hessian_cols()[e]}).second);
    }
    EXPECT_EQ((H.array() != 0).count(), (hess_fd.array().abs() > 1e-7).count());
  }
}

/// The Firefly tracking MPC's OCP (12 states, soft state bounds, hard inputs) of horizon n_h
/// from hover at `start` toward hover at `goal`.
OcpQp FireflyQp(int n_h, const Vec3& start, const Vec3& goal) {
  TrackingMpcOptions options;
  options.horizon = n_h;
  const TrackingMpc mpc(FireflyParams(), options);
  OcpQp qp = mpc.qp();
  qp.x0 = Eigen::VectorXd::Zero(kNx);
  qp.x0.head<3>() = start;
  Eigen::VectorXd x_ref = Eigen::VectorXd::Zero(kNx);
  x_ref.head<3>() = goal;
  for (int k = 1; k <= n_h; ++k) {
    OcpQpStage& st = qp.stages[static_cast<size_t>(k)];
    st.q = -st.Q * x_ref;
  }
  return qp;
}

TEST(RiskObcaEvaluatorTest, PackedHoverIsFeasibleAndPackUnpackShiftKeepTheLayout) {
  for (RiskType type : kAllTypes) {
    SCOPED_TRACE(Name(type));
    RiskObcaProblem problem = SmallProblem(type);
    problem.qp = FireflyQp(3, Vec3(0, 0, 0), Vec3(3, 0, 0));
    const RiskObcaEvaluator eval(problem);
    RiskObcaSolution guess = eval.HoldGuess();
    const Eigen::VectorXd z = eval.Pack(guess);
    // Hover is an equilibrium and Pack picks feasible duals, t, s and slacks: the packed point
    // satisfies every row except the hard prism rows.
    RiskObcaSolution back;
    eval.Unpack(z, &back);
    EXPECT_TRUE(back.x[3].isApprox(problem.qp.x0));
    ASSERT_EQ(back.groups.size(), 2u);
    ASSERT_EQ(back.groups[1].size(), 3u);
    EXPECT_EQ(back.groups[1][1].type, RiskType::kDeterministic);  // no samples at stage 2
    EXPECT_EQ(back.groups[0][0].type, type);
    EXPECT_EQ(back.groups[0][0].num_samples, type == RiskType::kDeterministic ? 0 : 4);
    RiskObcaProblem soft = problem;
    soft.keep_outs[1].slack_l2 = 1;
    const RiskObcaEvaluator soft_eval(soft);
    EXPECT_LT(soft_eval.ConstraintViolation(soft_eval.Pack(guess)), 1e-9);
    // The exact dual: ‖Gᵀλ‖ = 1 for every λ; for the CVaR types t = −VaR of the losses.
    const Polytope& box = *problem.keep_outs[0].shape;
    for (const Eigen::VectorXd& lam : back.groups[0][0].lambda) {
      EXPECT_NEAR((box.A().transpose() * lam).norm(), 1.0, 1e-9);
    }
    if (type == RiskType::kDrCvar) {
      EXPECT_DOUBLE_EQ(back.groups[0][0].lambda_theta, 1.0);
    }
    // Pack(Unpack(z)) = z.
    EXPECT_LT(MaxAbsDiff(eval.Pack(back), z), 1e-12);
    // Shift: stage 2 moves to stage 1, the last stage is kept.
    Eigen::VectorXd zr = z;
    for (int i = 0; i < zr.size(); ++i) zr[i] += 0.01 * i;
    RiskObcaSolution before;
    eval.Unpack(zr, &before);
    Eigen::VectorXd shifted = zr;
    eval.ShiftVariables(&shifted);
    RiskObcaSolution after;
    eval.Unpack(shifted, &after);
    EXPECT_TRUE(after.x[1].isApprox(before.x[2]));
    EXPECT_TRUE(after.u[1].isApprox(before.u[2]));
    EXPECT_TRUE(after.x[3].isApprox(before.x[3]));
    EXPECT_TRUE(after.groups[0][0].lambda.back().isApprox(before.groups[0][1].lambda.back()));
    EXPECT_DOUBLE_EQ(after.groups[0][1].slack, before.groups[0][2].slack);
    // Stage 1 of the prism (samples) cannot take stage 2's deterministic group: kept.
    if (type != RiskType::kDeterministic) {
      EXPECT_TRUE(after.groups[1][0].lambda[0].isApprox(before.groups[1][0].lambda[0]));
    }
    Eigen::VectorXd rows = Eigen::VectorXd::LinSpaced(eval.num_constraints(), 0, 1);
    eval.ShiftRows(&rows);
    EXPECT_EQ(rows.size(), eval.num_constraints());
  }
}

/// One drone flying from hover at (0, 0, 1) toward (4, 0.3, 1) past a static box at (2, 0, 1)
/// and a neighbour's prism moving across its path, with S = 4 zero samples per stage.
RiskObcaProblem ZeroSampleProblem(RiskType type) {
  const int n_h = 10;
  RiskObcaProblem problem;
  problem.qp = FireflyQp(n_h, Vec3(0, 0, 1), Vec3(4, 0.3, 1));
  problem.risk.type = type;
  problem.risk.theta = 1e-9;
  problem.chance_epsilon = 1e-9;
  RiskKeepOut box;
  box.shape = std::make_shared<const Polytope>(Polytope::Box(Vec3::Zero(), Vec3(1, 1, 1)));
  box.d_min = 0.52;
  RiskKeepOut prism;
  prism.shape = std::make_shared<const Polytope>(Polytope::Prism(8, 0.5, 1.0, Vec3::Zero()));
  prism.d_min = 0.25;
  for (int l = 1; l <= n_h; ++l) {
    box.centers.push_back(Vec3(1.6, -0.1, 1));
    prism.centers.push_back(Vec3(0.5, -1.8 + 0.15 * l, 1.2));
    box.samples.emplace_back(4, Vec3::Zero());
    prism.samples.emplace_back(4, Vec3::Zero());
  }
  problem.keep_outs = {box, prism};
  return problem;
}

TEST(RiskObcaIpoptSolverTest, ZeroSamplesGiveTheDeterministicAndTheCentralizedSolution) {
  RiskObcaIpoptOptions options;
  options.tolerance = 1e-10;
  options.max_iterations = 500;
  std::vector<RiskObcaSolution> solutions;
  for (RiskType type : kAllTypes) {
    SCOPED_TRACE(Name(type));
    const RiskObcaProblem problem = ZeroSampleProblem(type);
    RiskObcaIpoptSolver solver;
    RiskObcaSolution solution;
    const RiskObcaSummary summary = solver.Solve(problem, options, &solution);
    ASSERT_TRUE(summary.ok()) << summary.BriefReport();
    EXPECT_LT(summary.constraint_violation, 1e-6);
    std::printf("%-13s %s\n", Name(type).c_str(), summary.BriefReport().c_str());
    solutions.push_back(solution);
  }
  // The keep-outs are active somewhere (else the check would be empty).
  double min_box = kInf;
  const RiskObcaProblem det = ZeroSampleProblem(RiskType::kDeterministic);
  for (int l = 1; l <= 10; ++l) {
    const Vec3 p = solutions[0].x[l].head<3>();
    min_box = std::min(min_box,
                       det.keep_outs[0].shape->SignedDistance(p - det.keep_outs[0].centers[l - 1]));
  }
  EXPECT_NEAR(min_box, 0.52, 1e-6);
  for (size_t t = 1; t < solutions.size(); ++t) {
    SCOPED_TRACE(Name(kAllTypes[t]));
    for (int l = 1; l <= 10; ++l) {
      EXPECT_LT(MaxAbsDiff(solutions[t].x[l], solutions[0].x[l]), 1e-5) << "stage " << l;
      EXPECT_LT(MaxAbsDiff(solutions[t].u[l - 1], solutions[0].u[l - 1]), 1e-5);
    }
    EXPECT_NEAR(solutions[t].objective, solutions[0].objective,
                1e-6 * std::max(1.0, std::abs(solutions[0].objective)));
  }
  // The centralised NLP (3.6) with one drone and the same keep-outs at fixed offsets.
  ObcaNlpProblem central;
  ObcaNlpAgent agent;
  agent.qp = det.qp;
  for (const RiskKeepOut& k : det.keep_outs) {
    agent.avoid.push_back({.shape = k.shape,
                           .offsets = k.centers,
                           .d_min = k.d_min,
                           .slack_l2 = k.slack_l2,
                           .slack_l1 = k.slack_l1});
  }
  central.agents.push_back(agent);
  ObcaIpoptSolver obca;
  ObcaIpoptOptions obca_options;
  obca_options.tolerance = 1e-10;
  obca_options.max_iterations = 500;
  ObcaNlpSolution reference;
  const ObcaNlpSummary summary = obca.Solve(central, obca_options, &reference);
  ASSERT_TRUE(summary.ok()) << summary.BriefReport();
  for (int l = 1; l <= 10; ++l) {
    EXPECT_LT(MaxAbsDiff(reference.x[0][l], solutions[0].x[l]), 1e-5) << "stage " << l;
  }
  EXPECT_NEAR(reference.objective, solutions[0].objective,
              1e-6 * std::max(1.0, std::abs(reference.objective)));
}

/// Sample-average CVaR_α and VaR_α of equally weighted values (fractional tail weights):
/// the tail of mass αS is the largest values, the last one counted fractionally.
void TailStatistics(std::vector<double> v, double alpha, double* cvar, double* var) {
  std::sort(v.begin(), v.end(), std::greater<>());
  const double mass = alpha * static_cast<double>(v.size());
  double left = mass, sum = 0.0;
  for (size_t i = 0; i < v.size() && left > 0; ++i) {
    const double w = std::min(1.0, left);
    sum += w * v[i];
    left -= w;
    *var = v[i];
  }
  *cvar = sum / mass;
}

TEST(RiskObcaIpoptSolverTest, HalfSpaceObstacleMatchesTheClosedFormTightening) {
  // A wall x ≤ 0 (the +x face of a 100 m box: a half-space near the drone, n = +x), the drone
  // pulled into it from x = 0.9, flying at −0.5 m/s toward x = −3; hard keep-out, d_min = 0.2.
  const int n_h = 25, S = 10;
  const double d_min = 0.2;
  std::mt19937 rng(17);
  std::normal_distribution<double> g(0, 0.1);
  // The same samples at every stage, so that the drone rests on a flat offset wall.
  std::vector<Vec3> errors;
  for (int n = 0; n < S; ++n) errors.push_back(Vec3(0.05 + g(rng), g(rng), g(rng)));
  const std::vector<std::vector<Vec3>> samples(n_h, errors);
  for (RiskType type : {RiskType::kCvar, RiskType::kDrCvar, RiskType::kChance}) {
    for (double alpha : {0.05, 0.25}) {
      SCOPED_TRACE(Name(type) + " alpha " + std::to_string(alpha));
      RiskObcaProblem problem;
      problem.qp = FireflyQp(n_h, Vec3(0.9, 0, 0), Vec3(-3, 0, 0));
      problem.qp.x0[kVx] = -0.5;
      problem.risk.type = type;
      problem.risk.alpha = alpha;
      problem.risk.theta = 0.005;
      problem.risk.max_margin = kInf;
      RiskKeepOut wall;
      wall.shape =
          std::make_shared<const Polytope>(Polytope::Box(Vec3(-50, 0, 0), Vec3(100, 100, 100)));
      wall.centers.assign(n_h, Vec3::Zero());
      wall.samples = samples;
      wall.d_min = d_min;
      wall.slack_l2 = wall.slack_l1 = 0;  // hard
      problem.keep_outs = {wall};
      RiskObcaIpoptSolver solver;
      RiskObcaIpoptOptions options;
      options.tolerance = 1e-10;
      options.bound_relax_factor = 0;  // exact bounds: the wall's far faces have |r_k| ~ 100 m
      RiskObcaSolution solution;
      const RiskObcaSummary summary = solver.Solve(problem, options, &solution);
      ASSERT_TRUE(summary.ok()) << summary.BriefReport();
      EXPECT_LT(summary.constraint_violation, 1e-8);
      const double kappa = NormalQuantile(1 - alpha);
      int active = 0;
      for (int l = 1; l <= n_h; ++l) {
        std::vector<double> e;
        Eigen::Vector3d mean = Eigen::Vector3d::Zero();
        for (const Vec3& w : samples[l - 1]) {
          e.push_back(w.x());
          mean += w;
        }
        mean /= S;
        double var_xx = 0.0;
        for (const Vec3& w : samples[l - 1]) var_xx += (w.x() - mean.x()) * (w.x() - mean.x());
        var_xx /= S - 1;
        double cvar = 0.0, var = 0.0;
        TailStatistics(e, alpha, &cvar, &var);
        double delta = 0.0;
        if (type == RiskType::kCvar) delta = cvar;
        if (type == RiskType::kDrCvar) delta = cvar + problem.risk.theta / alpha;
        if (type == RiskType::kChance) {
          delta = mean.x() + kappa * std::sqrt(var_xx + std::pow(problem.chance_epsilon, 2));
        }
        const double gap = solution.x[l][0] - (d_min + delta);
        EXPECT_GE(gap, -1e-7) << "stage " << l;
        if (std::abs(gap) > 1e-6) continue;
        ++active;
        const RiskObcaGroup& grp = solution.groups[0][l - 1];
        EXPECT_NEAR(grp.risk, 0.0, 1e-6);
        if (type != RiskType::kChance) {
          // L_n = d_min − (x − e_n) = e_n − δ at the wall: t = −VaR(L) = δ − VaR(e).
          EXPECT_NEAR(grp.t, delta - var, 1e-6) << "stage " << l;
        }
        if (type == RiskType::kDrCvar) {
          EXPECT_NEAR(grp.lambda_theta, 1.0, 1e-6);
        }
      }
      EXPECT_GE(active, 3);  // it touches the wall, bounces off (attitude dynamics), returns
      std::printf("%-8s alpha %.2f: %d of %d stages at the closed-form wall offset, %s\n",
                  Name(type).c_str(), alpha, active, n_h, summary.BriefReport().c_str());
    }
  }
}

TEST(RiskObcaIpoptSolverTest, NoisyBoxClearanceGrowsWithTheRiskAversion) {
  // The drone flies from hover at (0, 1, 1) toward (6, 0, 1) along a long, tall box (x ∈ [1, 5],
  // |y| ≤ 0.5, z ∈ [−2, 4]) whose predicted position has errors ~N(0, 0.15² I) (the same 10
  // samples at every stage): it presses against the +y face, the clearance is d_min + the
  // tightening of the errors' y components.
  const int n_h = 20, S = 10;
  std::mt19937 rng(23);
  std::normal_distribution<double> g(0, 0.15);
  std::vector<Vec3> errors;
  for (int n = 0; n < S; ++n) errors.push_back(Vec3(g(rng), g(rng), g(rng)));
  RiskKeepOut box;
  box.shape = std::make_shared<const Polytope>(Polytope::Box(Vec3::Zero(), Vec3(4, 1, 6)));
  box.d_min = 0.42;
  box.centers.assign(n_h, Vec3(3, 0, 1));
  box.samples.assign(n_h, errors);
  auto clearance = [&](RiskType type, double theta, double* max_loss) {
    RiskObcaProblem problem;
    problem.qp = FireflyQp(n_h, Vec3(0, 1, 1), Vec3(6, 0, 1));
    problem.risk.type = type;
    problem.risk.theta = theta;
    problem.keep_outs = {box};
    RiskObcaIpoptSolver solver;
    RiskObcaSolution solution;
    const RiskObcaSummary summary = solver.Solve(problem, {}, &solution);
    EXPECT_TRUE(summary.ok()) << summary.BriefReport();
    double c = kInf;
    *max_loss = -kInf;
    for (int l = 1; l <= n_h; ++l) {
      c = std::min(c, box.shape->SignedDistance(solution.x[l].head<3>() - box.centers[l - 1]));
      *max_loss = std::max(*max_loss, solution.groups[0][l - 1].max_sample_loss);
      EXPECT_LT(solution.groups[0][l - 1].slack, 1e-6);
    }
    std::printf("%-13s theta %.4f: clearance %.4f m, max sample loss %+.4f m, %s\n",
                Name(type).c_str(), theta, c, *max_loss, summary.BriefReport().c_str());
    return c;
  };
  double loss = 0.0;
  const double det = clearance(RiskType::kDeterministic, 0.0, &loss);
  EXPECT_NEAR(det, box.d_min, 1e-5);  // the constraint is active
  EXPECT_GT(loss, 0.05);              // and some samples of the box come closer than d_min
  const double chance = clearance(RiskType::kChance, 0.0, &loss);
  EXPECT_GT(chance, det + 0.05);
  const double cvar = clearance(RiskType::kCvar, 0.0, &loss);
  EXPECT_GT(cvar, det + 0.05);
  EXPECT_LT(loss, 1e-6);  // α = 0.05 < 1/S: CVaR is the worst sample
  double previous = cvar - 1e-6;
  for (double theta : {1e-4, 2e-3, 5e-3, 1e-2}) {
    const double dr = clearance(RiskType::kDrCvar, theta, &loss);
    EXPECT_GT(dr, previous) << "theta " << theta;
    previous = dr;
  }
}

TEST(RiskObcaIpoptSolverTest, WarmStartedShiftedResolveConvergesQuickly) {
  RiskObcaProblem problem = ZeroSampleProblem(RiskType::kDrCvar);
  std::mt19937 rng(29);
  std::normal_distribution<double> g(0, 0.05);
  for (auto& k : problem.keep_outs) {
    for (auto& stage : k.samples) {
      for (Vec3& w : stage) w = Vec3(g(rng), g(rng), g(rng));
    }
  }
  problem.risk.theta = 0.001;
  RiskObcaIpoptSolver solver;
  RiskObcaSolution solution;
  const RiskObcaSummary cold = solver.Solve(problem, {}, &solution);
  ASSERT_TRUE(cold.ok()) << cold.BriefReport();
  EXPECT_FALSE(cold.warm_started);
  const RiskObcaSummary again = solver.Solve(problem, {}, &solution);
  ASSERT_TRUE(again.ok()) << again.BriefReport();
  EXPECT_TRUE(again.warm_started);
  EXPECT_LE(again.iterations, 10);
  EXPECT_NEAR(again.objective, cold.objective, 1e-5 * std::max(1.0, std::abs(cold.objective)));
  // One closed-loop step: x0 ← x_1, neighbours move on, shift and re-solve.
  problem.qp.x0 = solution.x[1];
  for (auto& c : problem.keep_outs[1].centers) c += Vec3(0, 0.15, 0);
  solver.ShiftWarmStart();
  const RiskObcaSummary next = solver.Solve(problem, {}, &solution);
  ASSERT_TRUE(next.ok()) << next.BriefReport();
  EXPECT_TRUE(next.warm_started);
  EXPECT_LT(next.iterations, cold.iterations);
  std::printf("cold %s\nwarm %s\nnext %s\n", cold.BriefReport().c_str(),
              again.BriefReport().c_str(), next.BriefReport().c_str());
}

TEST(RiskObcaIpoptSolverTest, InvalidProblemIsAResultNotAnException) {
  RiskObcaProblem problem = SmallProblem(RiskType::kCvar);
  problem.keep_outs[1].centers.pop_back();
  RiskObcaIpoptSolver solver;
  RiskObcaSolution solution;
  RiskObcaSummary summary = solver.Solve(problem, {}, &solution);
  EXPECT_FALSE(summary.ok());
  EXPECT_NE(summary.message.find("center"), std::string::npos) << summary.message;
  problem = SmallProblem(RiskType::kCvar);
  problem.risk.alpha = 1.0;
  summary = solver.Solve(problem, {}, &solution);
  EXPECT_NE(summary.message.find("alpha"), std::string::npos) << summary.message;
  const RiskObcaEvaluator eval(problem);
  EXPECT_EQ(eval.num_variables(), 0);
}

}  // namespace
}  // namespace swarmpc
