#include "swarmpc/nlp/obca_nlp.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <random>
#include <set>
#include <sstream>

#include "obca_nlp_test_util.h"
#include "swarmpc/common/finite_difference.h"

namespace swarmpc {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

/// A small but complete NLP: 2 agents (12 states, 4 inputs), N = 3, soft state bounds, one
/// static box and each agent avoiding the other's prism as a decision variable (joint), so that
/// every derivative term occurs.
ObcaNlpProblem SmallProblem(bool joint, int n_h = 3) {
  std::mt19937 rng(3);
  std::normal_distribution<double> g(0, 1);
  ObcaNlpProblem problem;
  auto box = std::make_shared<const Polytope>(Polytope::Box(Vec3(2, 0, 1), Vec3(1, 1, 1)));
  auto prism = std::make_shared<const Polytope>(Polytope::Prism(8, 0.5, 1.0, Vec3::Zero()));
  for (int i = 0; i < 2; ++i) {
    ObcaNlpAgent agent;
    agent.qp = testing::RandomWellScaledQp(n_h);
    ObcaAvoidance obstacle;
    obstacle.shape = box;
    obstacle.offsets.assign(static_cast<size_t>(n_h), Vec3::Zero());
    obstacle.d_min = 0.5;
    agent.avoid.push_back(obstacle);
    ObcaAvoidance other;
    other.shape = prism;
    other.d_min = 0.25;
    other.slack_l2 = 0;  // L1 only
    other.slack_l1 = 50;
    if (joint) {
      other.other_agent = 1 - i;
    } else {
      for (int l = 0; l < n_h; ++l) other.offsets.push_back(Vec3(g(rng), g(rng), g(rng)));
    }
    agent.avoid.push_back(other);
    problem.agents.push_back(agent);
  }
  return problem;
}

TEST(ObcaNlpEvaluatorTest, DerivativesMatchFiniteDifferences) {
  for (bool joint : {false, true}) {
    SCOPED_TRACE(joint ? "joint" : "fixed prisms");
    const ObcaNlpProblem problem = SmallProblem(joint);
    std::string error;
    ASSERT_TRUE(problem.IsValid(&error)) << error;
    const ObcaNlpEvaluator eval(problem);
    ASSERT_GT(eval.num_variables(), 100);
    const testing::NumericalDerivatives fd = testing::NumericalDerivativesAtRandomPoint(eval, 0.7);
    const Eigen::VectorXd& z = fd.z;
    EXPECT_LT(MaxAbsDiff(eval.Gradient(z).transpose(), fd.gradient), 1e-5);
    EXPECT_LT(MaxAbsDiff(eval.DenseJacobian(z), fd.jacobian), 1e-6);
    // The structure covers every nonzero (entries outside it would be lost silently).
    const Eigen::MatrixXd J = eval.DenseJacobian(z);
    EXPECT_EQ((J.array() != 0).count(), (fd.jacobian.array().abs() > 1e-9).count());
    EXPECT_LT(MaxAbsDiff(eval.DenseHessian(z, 0.7, fd.y), fd.hessian), 1e-6);
    // Lower triangle only, no duplicates.
    std::set<std::pair<int, int>> seen;
    for (size_t e = 0; e < eval.hessian_rows().size(); ++e) {
      EXPECT_GE(eval.hessian_rows()[e], eval.hessian_cols()[e]);
      EXPECT_TRUE(seen.insert({eval.hessian_rows()[e], eval.hessian_cols()[e]}).second);
    }
  }
}

TEST(ObcaNlpEvaluatorTest, PackUnpackAndShiftKeepTheBlockLayout) {
  const ObcaNlpProblem problem = SmallProblem(false);
  const ObcaNlpEvaluator eval(problem);
  ObcaNlpSolution guess = eval.HoldGuess();
  guess.x[1][2][0] = 4.0;
  const Eigen::VectorXd z = eval.Pack(guess);
  ObcaNlpSolution back;
  eval.Unpack(z, &back);
  EXPECT_DOUBLE_EQ(back.x[1][2][0], 4.0);
  EXPECT_TRUE(back.x[0][3].isApprox(problem.agents[0].qp.x0));
  Eigen::VectorXd shifted = z;
  eval.ShiftVariables(&shifted);
  ObcaNlpSolution s;
  eval.Unpack(shifted, &s);
  EXPECT_DOUBLE_EQ(s.x[1][1][0], 4.0);            // stage 2 moved to stage 1
  EXPECT_TRUE(s.x[1][3].isApprox(back.x[1][3]));  // the last stage is kept
  EXPECT_TRUE(s.lambda[0][0][1].isApprox(back.lambda[0][1][1]));
  // λ initialised from the exact dual: ‖Gᵀλ‖ = 1.
  const Polytope& prism = *problem.agents[0].avoid[1].shape;
  EXPECT_NEAR((prism.A().transpose() * back.lambda[0][0][1]).norm(), 1.0, 1e-9);
}

TEST(ObcaIpoptSolverTest, IpoptDerivativeCheckerFindsNoErrors) {
  for (bool joint : {false, true}) {
    // Horizon 1 (90 variables): IPOPT 3.11's checker is superlinear in the size (about 2 min
    // at horizon 3); the full-size derivatives are checked by DerivativesMatchFiniteDifferences.
    const ObcaNlpProblem problem = SmallProblem(joint, 1);
    ObcaIpoptSolver solver;
    ObcaIpoptOptions options;
    options.derivative_test = "second-order";
    options.max_iterations = 1;
    char name[] = "/tmp/swarmpc_obca_derivXXXXXX";
    const int fd = mkstemp(name);
    ASSERT_GE(fd, 0);
    close(fd);
    options.output_file = name;
    ObcaNlpSolution solution;
    solver.Solve(problem, options, &solution);
    std::ifstream in(name);
    std::stringstream text;
    text << in.rdbuf();
    std::remove(name);
    const std::string log = text.str();
    EXPECT_NE(log.find("Starting derivative checker"), std::string::npos) << log.substr(0, 2000);
    const size_t at = log.find("Starting derivative checker");
    EXPECT_NE(log.find("No errors detected by derivative checker"), std::string::npos)
        << log.substr(at == std::string::npos ? 0 : at, 6000);
  }
}

TEST(ObcaIpoptSolverTest, SolvesTheSmallProblemToAKktPointThatKeepsOut) {
  const ObcaNlpProblem problem = SmallProblem(true);
  ObcaIpoptSolver solver;
  ObcaIpoptOptions options;
  options.tolerance = 1e-8;
  ObcaNlpSolution solution;
  const ObcaNlpSummary summary = solver.Solve(problem, options, &solution);
  ASSERT_TRUE(summary.ok()) << summary.BriefReport();
  EXPECT_LT(summary.constraint_violation, 1e-7);
  EXPECT_GT(summary.num_variables, 100);
  // dist ≥ d_min − slack for every keep-out constraint (exact distances).
  for (int i = 0; i < 2; ++i) {
    for (int l = 1; l <= 3; ++l) {
      const Vec3 p = solution.x[i][l].head<3>();
      const ObcaAvoidance& box = problem.agents[i].avoid[0];
      EXPECT_GE(box.shape->SignedDistance(p), box.d_min - solution.slack[i][l - 1][0] - 1e-6);
      const Vec3 q = solution.x[1 - i][l].head<3>();
      const ObcaAvoidance& prism = problem.agents[i].avoid[1];
      EXPECT_GE(prism.shape->SignedDistance(p - q),
                prism.d_min - solution.slack[i][l - 1][1] - 1e-6);
    }
  }
  // A warm-started re-solve of the same problem converges at once.
  const ObcaNlpSummary again = solver.Solve(problem, options, &solution);
  ASSERT_TRUE(again.ok()) << again.BriefReport();
  EXPECT_LE(again.iterations, 10);
  EXPECT_NEAR(again.objective, summary.objective,
              1e-6 * std::max(1.0, std::abs(summary.objective)));
}

TEST(ObcaIpoptSolverTest, InvalidProblemIsAResultNotAnException) {
  ObcaNlpProblem problem = SmallProblem(false);
  problem.agents[0].avoid[1].offsets.pop_back();
  ObcaIpoptSolver solver;
  ObcaNlpSolution solution;
  const ObcaNlpSummary summary = solver.Solve(problem, {}, &solution);
  EXPECT_EQ(summary.status, NlpStatus::kNumericalError);
  EXPECT_NE(summary.message.find("offset"), std::string::npos);
}

}  // namespace
}  // namespace swarmpc
