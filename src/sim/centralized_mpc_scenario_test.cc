#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "scenario_keys_test_util.h"
#include "swarmpc/control/centralized_mpc.h"
#include "swarmpc/dynamics/vehicle.h"
#include "swarmpc/scenario/controller_factory.h"
#include "swarmpc/scenario/controller_options.h"
#include "swarmpc/scenario/scenario_parser.h"

namespace swarmpc {
namespace {

CentralizedMpcOptions SmallOptions(int horizon) {
  CentralizedMpcOptions o;
  o.tracking.horizon = horizon;
  o.tracking.bounds_min = Vec3(-20, -20, 0);
  o.tracking.bounds_max = Vec3(20, 20, 20);
  o.tracking.body_radius = FireflyParams().body_radius;
  o.qp_solver = "ipopt";  // the reference backend (the test is about the method, not speed)
  o.qp_options.tolerance = 1e-10;
  o.ipopt.tolerance = 1e-10;
  return o;
}

State At(const Vec3& p) {
  State x = State::Zero();
  x.head<3>() = p;
  return x;
}

/// Solves `problem` with a fresh IPOPT solver to 1e-10 from a cold start.
ObcaNlpSummary SolveTight(const ObcaNlpProblem& problem, ObcaNlpSolution* solution) {
  ObcaIpoptOptions options;
  options.tolerance = 1e-10;
  options.warm_start = false;
  ObcaIpoptSolver solver;
  return solver.Solve(problem, options, solution);
}

double MaxStateDiff(const std::vector<Eigen::VectorXd>& a, const std::vector<Eigen::VectorXd>& b) {
  double d = 0;
  for (size_t k = 0; k < a.size(); ++k) d = std::max(d, (a[k] - b[k]).cwiseAbs().maxCoeff());
  return d;
}

TEST(DownwashPrismTest, DefaultAllowsSideBySideAtPointEightButNotFlyingBelow) {
  const CentralizedMpcOptions o;
  const Polytope prism = o.prism.At(Vec3::Zero());
  EXPECT_EQ(prism.num_halfspaces(), 10);  // 8 sides + top + bottom
  for (int k = 0; k < 72; ++k) {
    const double a = k * M_PI / 36;
    // Side by side at 0.8 m centre distance, any bearing: outside the prism by the margin.
    EXPECT_GE(prism.SignedDistance(Vec3(0.8 * std::cos(a), 0.8 * std::sin(a), 0)),
              o.agent_margin - 1e-12);
  }
  // Directly below (or above) within 1 m: inside the prism.
  EXPECT_LT(prism.SignedDistance(Vec3(0, 0, -1.0 + 1e-3)), 0.0);
  EXPECT_LT(prism.SignedDistance(Vec3(0.2, 0.1, -0.7)), 0.0);
  // 1.2 m below is outside the prism but within the margin: still forbidden.
  EXPECT_LT(prism.SignedDistance(Vec3(0, 0, -1.2)), o.agent_margin);
  // Any allowed point keeps the two Firefly bodies (radius 0.32 m) apart.
  for (int k = 0; k < 72; ++k) {
    const double a = k * M_PI / 36;
    for (double r = 0.3; r < 1.0; r += 0.01) {
      const Vec3 p(r * std::cos(a), r * std::sin(a), 0);
      if (prism.SignedDistance(p) >= o.agent_margin) {
        EXPECT_GT(p.norm(), 0.70);
      }
    }
  }
  // The helper used by the closed-loop tests.
  EXPECT_GT(MaxPrismPenetration(o.prism, {Vec3(0, 0, 3), Vec3(0.1, 0, 2.5)}), 0.0);
  EXPECT_LT(MaxPrismPenetration(o.prism, {Vec3(0, 0, 3), Vec3(0.8, 0, 3)}), -0.29);
}

/// Two drones flying at each other past a box, with fixed (straight-line) predictions.
struct TwoDroneCase {
  std::vector<Polytope> obstacles = {Polytope::Box(Vec3(1.2, 0.5, 3), Vec3(0.6, 0.6, 2))};
  std::vector<State> x0 = {At(Vec3(0, 0, 3)), At(Vec3(3.0, 0.1, 3))};
  std::vector<Vec3> goals = {Vec3(4, 0, 3), Vec3(-1, 0.1, 3)};
};

TEST(CentralizedMpcTest, SeparatedNlpsEqualTheCentralizedNlpWithFixedPrisms) {
  const TwoDroneCase c;
  CentralizedMpcOptions o = SmallOptions(8);
  o.method = CentralizedMethod::kIpopt;
  CentralizedMpc mpc(FireflyParams(), c.obstacles, 2, o);
  const auto pred = mpc.Predictions(c.x0);  // hover at the measured positions
  const ObcaNlpProblem all =
      mpc.BuildProblem(c.x0, c.goals, pred, CentralizedCoupling::kFixedPrisms);
  ObcaNlpSolution joint_solution;
  const ObcaNlpSummary s_all = SolveTight(all, &joint_solution);
  ASSERT_TRUE(s_all.ok()) << s_all.BriefReport();
  double objective_sum = 0;
  for (int i = 0; i < 2; ++i) {
    ObcaNlpProblem one;
    one.agents = {all.agents[static_cast<size_t>(i)]};
    ObcaNlpSolution sol;
    const ObcaNlpSummary s = SolveTight(one, &sol);
    ASSERT_TRUE(s.ok()) << s.BriefReport();
    objective_sum += s.objective;
    EXPECT_LT(MaxStateDiff(sol.x[0], joint_solution.x[static_cast<size_t>(i)]), 1e-6) << i;
    EXPECT_LT(MaxStateDiff(sol.u[0], joint_solution.u[static_cast<size_t>(i)]), 1e-6) << i;
  }
  EXPECT_NEAR(objective_sum, s_all.objective, 1e-6 * std::abs(s_all.objective));
}

TEST(CentralizedMpcTest, SqpReachesTheIpoptNlpSolution) {
  // The reference QP backend and the fast structured one.
  for (const char* backend : {"ipopt", "riccati"}) {
    SCOPED_TRACE(backend);
    const TwoDroneCase c;
    CentralizedMpcOptions o = SmallOptions(10);
    o.qp_solver = backend;
    o.qp_options.tolerance = 1e-9;
    o.method = CentralizedMethod::kSqp;
    CentralizedMpc mpc(FireflyParams(), c.obstacles, 2, o);
    // Drone 0 flies at 1 m/s past the box (its straight path is 0.2 m from a face, d_min 0.52 m);
    // drone 1 comes the other way and each is predicted to fly straight at 1 m/s.
    std::vector<State> x0 = {At(Vec3(0.5, 0, 3)), At(Vec3(2.4, 0.1, 3))};
    x0[0][kVx] = 1.0;
    x0[1][kVx] = -1.0;
    std::vector<std::vector<Vec3>> pred(2);
    for (int l = 1; l <= 10; ++l) {
      pred[0].push_back(Vec3(0.5 + 0.1 * l, 0, 3));
      pred[1].push_back(Vec3(2.4 - 0.1 * l, 0.1, 3));
    }
    const ObcaNlpProblem problem =
        mpc.BuildProblem(x0, c.goals, pred, CentralizedCoupling::kFixedPrisms);
    ObcaNlpSolution reference;
    const ObcaNlpSummary summary = SolveTight(problem, &reference);
    ASSERT_TRUE(summary.ok()) << summary.BriefReport();
    int active = 0;
    for (int i = 0; i < 2; ++i) {
      std::vector<Eigen::VectorXd> hold(11, x0[static_cast<size_t>(i)]);
      const CentralizedMpc::SqpResult r =
          mpc.SolveSqp(problem.agents[static_cast<size_t>(i)], hold, 200, 1e-9, i);
      ASSERT_TRUE(r.ok) << r.last_summary.BriefReport();
      EXPECT_LT(r.last_step, 1e-8);
      EXPECT_LT(MaxStateDiff(r.qp_solution.x, reference.x[static_cast<size_t>(i)]), 1e-5) << i;
      EXPECT_LT(MaxStateDiff(r.qp_solution.u, reference.u[static_cast<size_t>(i)]), 1e-4) << i;
      // The instance is not trivial: keep-out constraints are active at the solution.
      for (const auto& lam_stage : r.qp_solution.lam_g) {
        for (int a = 0; a < lam_stage.size(); ++a) active += std::abs(lam_stage[a]) > 1e-6;
      }
    }
    EXPECT_GT(active, 2);
  }
}

TEST(CentralizedMpcTest, JointVariantKeepsBothDronesOutOfEachOthersPrism) {
  CentralizedMpcOptions o = SmallOptions(8);
  o.method = CentralizedMethod::kIpopt;
  o.coupling = CentralizedCoupling::kJoint;
  std::vector<State> x0 = {At(Vec3(0, 0, 3)), At(Vec3(1.3, 0.05, 3))};
  x0[0][kVx] = 0.5;
  x0[1][kVx] = -0.5;
  const std::vector<Vec3> goals = {Vec3(3, 0, 3), Vec3(-1.6, 0.05, 3)};
  CentralizedMpc mpc(FireflyParams(), {}, 2, o);
  const CentralizedMpcResult r = mpc.Step(x0, goals);
  ASSERT_EQ(r.failures, 0) << r.nlp_summary.BriefReport();
  for (int l = 0; l < 8; ++l) {
    const Vec3 d = r.predicted[0][static_cast<size_t>(l)] - r.predicted[1][static_cast<size_t>(l)];
    EXPECT_GE(o.prism.At(Vec3::Zero()).SignedDistance(d), o.agent_margin - 1e-5);
  }
  // The instance is not trivial: the prism constraint is active at some stage.
  double closest = 1e9;
  for (int l = 0; l < 8; ++l) {
    const Vec3 d = r.predicted[0][static_cast<size_t>(l)] - r.predicted[1][static_cast<size_t>(l)];
    closest = std::min(closest, o.prism.At(Vec3::Zero()).SignedDistance(d));
  }
  EXPECT_LT(closest, o.agent_margin + 1e-4);
}

TEST(CentralizedMpcTest, FailedSolveFliesTheShiftedPlanThenBrakesAndNeverReturnsNaN) {
  for (CentralizedMethod method : {CentralizedMethod::kSqp, CentralizedMethod::kIpopt}) {
    CentralizedMpcOptions o = SmallOptions(5);
    o.method = method;
    o.qp_options.tolerance = 1e-8;
    CentralizedMpc mpc(FireflyParams(), {}, 1, o);
    const std::vector<Vec3> goal = {Vec3(2, 0, 3)};
    const CentralizedMpcResult ok = mpc.Step({At(Vec3(0, 0, 3))}, goal);
    ASSERT_EQ(ok.failures, 0);
    State bad = At(Vec3(0, 0, 3));
    bad[kVx] = std::numeric_limits<double>::quiet_NaN();
    for (int step = 0; step < 6; ++step) {
      const CentralizedMpcResult r = mpc.Step({bad}, goal);
      EXPECT_EQ(r.failures, 1);
      EXPECT_TRUE(r.fallback[0]);
      EXPECT_TRUE(r.wrenches[0].allFinite());
      if (step < 4) {
        EXPECT_EQ(r.predicted[0].size(), 5u);  // the shifted plan
      }
    }
  }
}

TEST(CentralizedMpcTest, ControllerFactoryBuildsBothTypesAndRejectsBadSolvers) {
  Scenario s;
  s.vehicle = FireflyParams();
  s.agents = {{"a", Vec3(0, 0, 1), Vec3(1, 0, 1), 0.0}, {"b", Vec3(2, 0, 1), Vec3(0, 0, 1), 0.0}};
  s.controller.solver = "ipopt";
  for (const char* type : {"centralized", "centralized-joint"}) {
    s.controller.type = type;
    EXPECT_EQ(MakeController(s)->name(), type);
  }
  s.controller.type = "centralized";
  s.controller.solver = "no-such-qp";
  EXPECT_THROW(MakeController(s), std::invalid_argument);
  const std::vector<std::string> types = AvailableControllerTypes();
  EXPECT_NE(std::find(types.begin(), types.end(), "centralized"), types.end());
}

}  // namespace
}  // namespace swarmpc

namespace swarmpc {
namespace {

TEST(CentralizedScenarioKeysTest, ParsesTheCentralizedKeysAndRejectsBadOnes) {
  const std::string head =
      "version: 1\nname: t\nagents:\n  - {name: a, start: [0, 0, 1], goal: [1, 1, 1]}\n";
  const Scenario s = ParseScenario(
      head +
          "controller: {type: centralized, method: ipopt, sqp: {iterations: 5, tolerance: 0.01},\n"
          "  obstacle_margin: 0.1, agent_margin: 0.3,\n"
          "  downwash: {sides: 6, radius: 0.4, half_height: 2},\n"
          "  collision_penalty: {l2: 100, l1: 10}}\n",
      "t.yaml");
  const CentralizedSpec& c = s.controller.centralized;
  EXPECT_EQ(c.method, CentralizedMethod::kIpopt);
  EXPECT_EQ(c.sqp_iterations, 5);
  EXPECT_DOUBLE_EQ(c.sqp_tolerance, 0.01);
  testing::ExpectKeepOutKeys(c, 2.0);
  const CentralizedMpcOptions o = CentralizedMpcOptionsFor(s);
  EXPECT_EQ(o.method, CentralizedMethod::kIpopt);
  EXPECT_EQ(o.prism.sides, 6);
  EXPECT_THROW(ParseScenario(head + "controller: {type: centralized, method: newton}\n", "t.yaml"),
               ScenarioError);
  EXPECT_THROW(ParseScenario(head + "controller: {type: tracking, agent_margin: 0.3}\n", "t.yaml"),
               ScenarioError);
  EXPECT_THROW(
      ParseScenario(head + "controller: {type: centralized-joint, method: sqp}\n", "t.yaml"),
      ScenarioError);
  EXPECT_THROW(
      ParseScenario(head + "controller: {type: centralized, downwash: {sides: 2}}\n", "t.yaml"),
      ScenarioError);
}

}  // namespace
}  // namespace swarmpc
