// The decentralised polyhedral risk-aware MPC `obca-risk` (docs/risk.md): the four risk types
// on exact predictions, a noisy closed-loop swap, the fallback, and its scenario keys.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <numbers>
#include <string>
#include <vector>

#include "scenario_keys_test_util.h"
#include "swarmpc/control/obca_risk_mpc.h"
#include "swarmpc/control/perception.h"
#include "swarmpc/dynamics/multirotor_model.h"
#include "swarmpc/risk/risk_measures.h"
#include "swarmpc/scenario/builtin_scenarios.h"
#include "swarmpc/scenario/controller_factory.h"
#include "swarmpc/scenario/controller_options.h"
#include "swarmpc/scenario/scenario_parser.h"
#include "swarmpc/sim/runner.h"

namespace swarmpc {
namespace {

constexpr RiskType kAllTypes[] = {RiskType::kDeterministic, RiskType::kChance, RiskType::kCvar,
                                  RiskType::kDrCvar};
constexpr double kNan = std::numeric_limits<double>::quiet_NaN();

State Moving(const Vec3& p, const Vec3& v) {
  State x = State::Zero();
  x.segment<3>(kX) = p;
  x.segment<3>(kVx) = v;
  return x;
}

/// The decentralised weights and limits of the built-in risk missions, horizon `n_h`.
Scenario Base(int n_h) {
  Scenario s = LoadScenario("uncooperative");
  s.controller.type = "obca-risk";
  s.controller.horizon = n_h;
  s.world.moving_obstacles.clear();
  return s;
}

/// A 0.6 m cube that starts 1 m in front of the drone, a little to its left, and slides across
/// its straight path at a constant 0.5 m/s: the keep-out is active from the first step.
MovingObstacleSpec SlidingBox() {
  MovingObstacleSpec o;
  o.name = "box";
  o.shape = MovingObstacleSpec::Shape::kPolytope;
  o.body = Polytope::Box(Vec3::Zero(), Vec3::Constant(0.6));
  o.path = {Vec3(-0.5, -1.0, 3.0), Vec3(20.0, -1.0, 3.0)};
  o.speed = 0.5;
  o.deviation = MovingObstacleSpec::Deviation::kNone;
  return o;
}

/// One drone from (0, −2, 3) to (0, 2, 3) past `SlidingBox` (or nothing), flown on the linear
/// model (x⁺ = A x + B u, exact) with exact perception: all prediction errors are zero (up to
/// rounding). Returns its commands over `steps` control steps.
std::vector<Input> FlyPastBox(RiskType type, int steps, bool with_box,
                              size_t* max_samples = nullptr, bool warm_start = false) {
  Scenario s = Base(8);
  s.world.bounds_min = Vec3(-5, -5, 0);
  s.world.bounds_max = Vec3(25, 5, 8);
  if (with_box) s.world.moving_obstacles = {SlidingBox()};
  ObcaRiskMpcOptions options = ObcaRiskMpcOptionsFor(s);
  options.risk.type = type;
  options.risk.theta = 0.0;  // DR-CVaR with θ = 0 is the CVaR
  // On exact samples Σ = 0: the chance row is the deterministic one less κε, so make ε tiny
  // (no curvature there); solve tightly and with exact bounds so that only the formulation
  // differs.
  options.chance_epsilon = 1e-10;
  options.ipopt.tolerance = 1e-10;
  options.ipopt.bound_relax_factor = 0.0;
  options.ipopt.warm_start = warm_start;
  ObcaRiskMpc mpc(s.vehicle, s.world, 1, options);
  const double dt = options.tracking.dt;
  const DiscreteLinearModel model = HoverModel(s.vehicle, dt, options.tracking.discretization);
  const MovingObstacleSpec box = SlidingBox();
  const Vec3 box_velocity = box.speed * (box.path[1] - box.path[0]).normalized();
  Perception perception;  // exact sensing
  State x = Moving(Vec3(0, -2, 3), Vec3::Zero());
  std::vector<Input> commands;
  if (max_samples != nullptr) *max_samples = 0;
  for (int k = 0; k < steps; ++k) {
    std::vector<PerceivedMotion> moving;
    if (with_box) moving.push_back({box.path[0] + (k * dt) * box_velocity, box_velocity});
    perception.BeginTick(k, {{Position(x), Velocity(x)}}, moving);
    const ObcaRiskMpcResult r = mpc.Step({x}, {Vec3(0, 2, 3)}, k * dt, &perception);
    EXPECT_EQ(r.failures, 0) << "step " << k << ": " << r.summaries[0].BriefReport();
    EXPECT_EQ(r.keep_outs[0], with_box ? 1 : 0);
    commands.push_back(r.wrenches[0]);
    if (max_samples != nullptr && with_box) {
      for (const auto& stage : mpc.last_problem(0).keep_outs[0].samples) {
        *max_samples = std::max(*max_samples, stage.size());
      }
    }
    x = model.A * x + model.B * (r.wrenches[0] - model.u_eq);
  }
  return commands;
}

TEST(ObcaRiskMpcTest, ExactPredictionsGiveTheDeterministicCommandsForEveryType) {
  const int steps = 12;
  size_t samples = 0;
  const std::vector<Input> want = FlyPastBox(RiskType::kDeterministic, steps, true, &samples);
  EXPECT_EQ(samples, 0u);  // deterministic: no samples
  // The box matters: without it the drone flies otherwise.
  const std::vector<Input> free = FlyPastBox(RiskType::kDeterministic, steps, false);
  double moved = 0.0;
  for (int k = 0; k < steps; ++k) moved = std::max(moved, (free[k] - want[k]).norm());
  EXPECT_GT(moved, 0.1);
  for (RiskType type : kAllTypes) {
    if (type == RiskType::kDeterministic) continue;
    SCOPED_TRACE(std::string(RiskTypeName(type)));
    const std::vector<Input> got = FlyPastBox(type, steps, true, &samples);
    EXPECT_EQ(samples, 10u);  // the buffers fill within the 12 steps (S = 10)
    ASSERT_EQ(got.size(), want.size());
    double worst = 0.0;
    for (int k = 0; k < steps; ++k) {
      worst = std::max(worst, (got[k] - want[k]).norm());
      EXPECT_LT((got[k] - want[k]).norm(), 1e-6) << "step " << k;
    }
    std::printf("%s: max |command − deterministic| = %.2e\n", RiskTypeName(type).data(), worst);
  }
  // Starting IPOPT from the shifted primal-dual solution instead lands on the same optimum.
  const std::vector<Input> warm = FlyPastBox(RiskType::kCvar, steps, true, nullptr, true);
  for (int k = 0; k < steps; ++k) EXPECT_LT((warm[k] - want[k]).norm(), 1e-6) << "step " << k;
}

/// Three drones swapping across a 2 m circle with noisy sensing (realistic estimates, 5 cm /
/// 5 cm/s observation noise), a lossy and late plan link, obca-risk with DR-CVaR.
Scenario NoisySwap() {
  Scenario s = Base(10);
  s.name = "obca-risk-swap";
  s.world.bounds_min = Vec3(-5, -5, 0);
  s.world.bounds_max = Vec3(5, 5, 6);
  s.agents.clear();
  for (int k = 0; k < 3; ++k) {
    const double a = 2.0 * std::numbers::pi * k / 3.0 + 0.3;
    const Vec3 p(2.0 * std::cos(a), 2.0 * std::sin(a), 3.0);
    std::string name = "d";  // not `"d" + …`: GCC 12 warns falsely (-Wrestrict) on that
    name += std::to_string(k + 1);
    s.agents.push_back({name, p, Vec3(-p.x(), -p.y(), 3.0), 0.0});
  }
  s.controller.risk.type = RiskType::kDrCvar;
  s.controller.orca.share_plans = true;
  s.simulation.noise = SensorNoiseSpec::Realistic();
  s.simulation.observation_noise.position = 0.05;
  s.simulation.observation_noise.velocity = 0.05;
  s.simulation.communication.loss = 0.2;
  s.simulation.communication.delay = 0.1;
  s.duration = 9.0;
  return s;
}

TEST(ObcaRiskMpcTest, NoisyDrCvarSwapReachesWithoutCollisions) {
  Scenario s = NoisySwap();
#ifdef __SANITIZE_ADDRESS__
  // Under AddressSanitizer the IPOPT solves are ~6x slower (229 s for the whole flight, 108 s
  // for 4 s): fly the first 2 s, into the crossing, for the memory checks; the release build
  // flies it all.
  constexpr bool kWholeFlight = false;
  s.duration = 2.0;
#else
  constexpr bool kWholeFlight = true;
#endif
  const RunResult run = RunScenario(s);
  const RunMetrics& m = run.metrics;
  std::printf(
      "obca-risk dr-cvar swap: reached %d/%d, makespan %.1f s, collisions %d, min clearance "
      "%.3f m, failures %d, solve p50 %.0f ms p95 %.0f ms max %.0f ms\n",
      m.reached, m.agents, m.makespan_s.value_or(-1), m.collisions,
      m.min_agent_clearance_m.value_or(-1), m.solver_failures, m.solve_time_ms.p50,
      m.solve_time_ms.p95, m.solve_time_ms.max);
  EXPECT_EQ(m.controller, "obca-risk");
  EXPECT_EQ(m.collisions, 0);
  if (kWholeFlight) {
    EXPECT_TRUE(m.all_reached);
  }
  ASSERT_TRUE(m.min_agent_clearance_m.has_value());
  EXPECT_GT(*m.min_agent_clearance_m, 0.0);
  for (const TrajectorySample& t : run.trajectory) ASSERT_TRUE(t.command.allFinite());
}

TEST(ObcaRiskMpcTest, FailedSolvesAreCountedAndBrake) {
  // One IPOPT iteration never converges: every step is a failure, and without a plan to fall
  // back on every command is the LQR brake.
  Scenario s = Base(8);
  s.agents.resize(2);
  ObcaRiskMpcOptions options = ObcaRiskMpcOptionsFor(s);
  options.risk.type = RiskType::kCvar;
  options.ipopt.max_iterations = 1;
  ObcaRiskMpc mpc(s.vehicle, s.world, 2, options);
  const TrackingMpc brake(s.vehicle, options.tracking);
  std::vector<State> x = {Moving(s.agents[0].start, Vec3::Zero()),
                          Moving(s.agents[1].start, Vec3::Zero())};
  const std::vector<Vec3> goals = {s.agents[0].goal, s.agents[1].goal};
  for (int k = 0; k < 3; ++k) {
    const ObcaRiskMpcResult r = mpc.Step(x, goals, 0.1 * k);
    EXPECT_EQ(r.failures, 2);
    for (int i = 0; i < 2; ++i) {
      EXPECT_EQ(r.fallback[i], 1);
      EXPECT_EQ(r.summaries[i].status, NlpStatus::kMaxIterations);
      EXPECT_TRUE(r.wrenches[i].allFinite());
      EXPECT_LT((r.wrenches[i] - brake.FallbackWrench(x[i])).norm(), 1e-12);
      EXPECT_TRUE(r.predicted[i].empty());
    }
  }
  // The same through the closed loop: every solve is a counted failure, nothing non-finite.
  s.controller.solver_time_budget_s = 1e-6;  // a budget no solve can meet: also a failure
  s.duration = 0.5;
  const RunResult run = RunScenario(s);
  EXPECT_EQ(run.metrics.solver_failures, 2 * run.metrics.controller_ticks);
  EXPECT_EQ(run.metrics.collisions, 0);
  for (const TrajectorySample& t : run.trajectory) {
    EXPECT_TRUE(t.fallback);
    ASSERT_TRUE(t.command.allFinite());
  }
}

TEST(ObcaRiskMpcTest, FallbackFliesTheShiftedPlanThenBrakes) {
  // Two drones; after three good steps drone 0 perceives drone 1 as NaN (a broken sensor): it
  // flies its last plan shifted by one step per step for N − 1 steps, then brakes.
  Scenario s = Base(8);
  s.agents.resize(2);
  const int n_h = s.controller.horizon;
  ObcaRiskMpcOptions options = ObcaRiskMpcOptionsFor(s);
  ObcaRiskMpc mpc(s.vehicle, s.world, 2, options);
  const TrackingMpc brake(s.vehicle, options.tracking);
  const DiscreteLinearModel model =
      HoverModel(s.vehicle, options.tracking.dt, options.tracking.discretization);
  std::vector<State> x = {Moving(s.agents[0].start, Vec3::Zero()),
                          Moving(s.agents[1].start, Vec3::Zero())};
  const std::vector<Vec3> goals = {s.agents[0].goal, s.agents[1].goal};
  Perception perception;
  std::vector<Vec3> last_plan;
  for (int k = 0; k < 3 + n_h; ++k) {
    std::vector<PerceivedMotion> broadcast = {{Position(x[0]), Velocity(x[0])},
                                              {Position(x[1]), Velocity(x[1])}};
    if (k >= 3) broadcast[1].position = Vec3::Constant(kNan);
    perception.BeginTick(k, broadcast, {});
    const ObcaRiskMpcResult r = mpc.Step(x, goals, 0.1 * k, &perception);
    ASSERT_TRUE(r.wrenches[0].allFinite());
    if (k < 3) {
      EXPECT_EQ(r.failures, 0) << r.summaries[0].BriefReport();
    } else if (k < 3 + n_h - 1) {
      SCOPED_TRACE("fallback step " + std::to_string(k - 2));
      EXPECT_EQ(r.fallback[0], 1);
      EXPECT_EQ(r.failures, 1);
      ASSERT_EQ(r.predicted[0].size(), static_cast<size_t>(n_h));
      // The plan of the last step, one stage on (its last state held).
      for (int l = 0; l + 1 < n_h; ++l) {
        EXPECT_EQ(r.predicted[0][static_cast<size_t>(l)], last_plan[static_cast<size_t>(l) + 1]);
      }
    } else {
      EXPECT_EQ(r.fallback[0], 1);  // N − 1 shifted steps used up: the brake
      EXPECT_TRUE(r.predicted[0].empty());
      EXPECT_LT((r.wrenches[0] - brake.FallbackWrench(x[0])).norm(), 1e-12);
    }
    EXPECT_EQ(r.fallback[1], 0);  // drone 1 still sees drone 0
    last_plan = r.predicted[0];
    for (int i = 0; i < 2; ++i) x[i] = model.A * x[i] + model.B * (r.wrenches[i] - model.u_eq);
  }
}

// --- scenario keys ---------------------------------------------------------------------------

const char* kHead =
    "version: 1\nname: t\nagents:\n  - {name: a, start: [0, 0, 1], goal: [1, 1, 1]}\n"
    "controller:\n  type: obca-risk\n";

std::string ParseErrorOf(const std::string& yaml) {
  try {
    ParseScenario(yaml, "t.yaml");
  } catch (const ScenarioError& e) {
    return e.what();
  }
  return "";
}

TEST(ObcaRiskScenarioKeysTest, ParsesRiskOrcaSubsetAndCentralizedKeys) {
  const Scenario s = ParseScenario(
      std::string(kHead) +
          "  horizon: 10\n"
          "  time_budget: 0.5\n"
          "  risk: {type: dr-cvar, alpha: 0.1, theta: 0.002, samples: 6, max_margin: 0.5}\n"
          "  orca: {sensing_radius: 4, max_neighbors: 3, share_plans: true}\n"
          "  obstacle_margin: 0.1\n  agent_margin: 0.3\n"
          "  downwash: {sides: 6, radius: 0.4, half_height: 0.8}\n"
          "  collision_penalty: {l2: 100, l1: 10}\n",
      "t.yaml");
  EXPECT_EQ(s.controller.type, "obca-risk");
  const ObcaRiskMpcOptions o = ObcaRiskMpcOptionsFor(s);
  EXPECT_EQ(o.tracking.horizon, 10);
  EXPECT_EQ(o.risk.type, RiskType::kDrCvar);
  EXPECT_DOUBLE_EQ(o.risk.alpha, 0.1);
  EXPECT_DOUBLE_EQ(o.risk.theta, 0.002);
  EXPECT_EQ(o.risk.samples, 6);
  EXPECT_DOUBLE_EQ(o.risk.max_margin, 0.5);
  EXPECT_DOUBLE_EQ(o.sensing_radius, 4.0);
  EXPECT_EQ(o.max_neighbors, 3);
  EXPECT_TRUE(o.share_plans);
  testing::ExpectKeepOutKeys(o, 0.8);
  EXPECT_DOUBLE_EQ(o.ipopt.time_budget_s, 0.5);
  std::string error;
  EXPECT_TRUE(o.IsValid(&error)) << error;
  EXPECT_EQ(MakeController(s)->name(), "obca-risk");
  const std::vector<std::string> types = AvailableControllerTypes();
  EXPECT_NE(std::find(types.begin(), types.end(), "obca-risk"), types.end());
}

TEST(ObcaRiskScenarioKeysTest, SharesPlansUnlessToldNotTo) {
  // obca-risk's neighbour predictions come from their plans by default; an explicit
  // `orca.share_plans: false` still turns that off; the other types keep the ORCA default.
  EXPECT_TRUE(ParseScenario(kHead, "t.yaml").controller.orca.share_plans);
  EXPECT_FALSE(ParseScenario(std::string(kHead) + "  orca: {share_plans: false}\n", "t.yaml")
                   .controller.orca.share_plans);
  const ObcaRiskMpcOptions defaults;
  EXPECT_TRUE(defaults.share_plans);
  const Scenario hexagon = LoadScenario("hexagon-swap");
  EXPECT_FALSE(hexagon.controller.orca.share_plans);  // orca-mpc
  const Scenario retyped =
      LoadScenario("hexagon-swap", {ParseOverride("controller.type=obca-risk")});
  EXPECT_TRUE(retyped.controller.orca.share_plans);
  EXPECT_TRUE(ObcaRiskMpcOptionsFor(retyped).share_plans);
}

TEST(ObcaRiskScenarioKeysTest, RejectsOrcaOnlyAndSqpKeys) {
  // ORCA settings obca-risk does not use are errors at their key, with what it does read.
  for (const char* key : {"tau: 2", "agent_margin: 0.1", "penalty: {l2: 1, l1: 1}"}) {
    SCOPED_TRACE(key);
    const std::string what = ParseErrorOf(std::string(kHead) + "  orca: {" + key + "}\n");
    const std::string name = std::string(key).substr(0, std::string(key).find(':'));
    EXPECT_NE(what.find("t.yaml:7: controller.orca." + name +
                        ": an ORCA setting that controller type obca-risk does not use (it "
                        "reads only orca.sensing_radius, orca.max_neighbors and "
                        "orca.share_plans; its margins are controller.agent_margin and "
                        "controller.obstacle_margin)"),
              std::string::npos)
        << what;
  }
  // A misspelt one is an unknown key with a hint.
  const std::string typo = ParseErrorOf(std::string(kHead) + "  orca: {max_neighbours: 2}\n");
  EXPECT_NE(typo.find("controller.orca.max_neighbours: unknown key (did you mean "
                      "'max_neighbors'?); allowed here: sensing_radius, max_neighbors, "
                      "share_plans (for controller type obca-risk)"),
            std::string::npos)
      << typo;
  // The centralised SQP's keys belong to `centralized` only.
  const std::string sqp = ParseErrorOf(std::string(kHead) + "  method: sqp\n");
  EXPECT_NE(sqp.find("controller.method: unknown key"), std::string::npos) << sqp;
  EXPECT_NE(sqp.find("(for controller type obca-risk)"), std::string::npos) << sqp;
  // And the other types still reject obca-risk's keys where they did.
  const std::string orca_risk =
      ParseErrorOf(std::string(kHead).replace(std::string(kHead).find("obca-risk"), 9, "orca") +
                   "  risk: {type: cvar}\n");
  EXPECT_NE(orca_risk.find("controller.risk: unknown key"), std::string::npos) << orca_risk;
  // When --controller / --set changes the type, the file's settings of its own type that the
  // new type does not use are dropped (with a warning), so `swarmpc run uncooperative
  // --controller obca-risk` flies; the same settings given by an override are still errors.
  const std::string file =
      "version: 1\nname: t\nagents:\n  - {name: a, start: [0, 0, 1], goal: [1, 1, 1]}\n"
      "controller: {type: orca-mpc, threads: 2, orca: {tau: 3, max_neighbors: 4}}\n";
  const Scenario retyped =
      ParseScenario(file, "t.yaml", {ParseOverride("controller.type=obca-risk")});
  EXPECT_EQ(retyped.controller.type, "obca-risk");
  EXPECT_EQ(retyped.controller.orca.max_neighbors, 4);            // used: kept
  EXPECT_DOUBLE_EQ(retyped.controller.orca.tau, OrcaSpec{}.tau);  // dropped
  EXPECT_EQ(retyped.controller.threads, 2);
  const Scenario tracking =
      ParseScenario(file, "t.yaml", {ParseOverride("controller.type=tracking")});
  EXPECT_EQ(tracking.controller.type, "tracking");
  EXPECT_EQ(tracking.controller.orca.max_neighbors, OrcaSpec{}.max_neighbors);
  const std::string set = [&] {
    try {
      ParseScenario(
          file, "t.yaml",
          {ParseOverride("controller.type=obca-risk"), ParseOverride("controller.orca.z_scale=2")});
    } catch (const ScenarioError& e) {
      return std::string(e.what());
    }
    return std::string();
  }();
  EXPECT_NE(set.find("controller.orca.z_scale: an ORCA setting"), std::string::npos) << set;
  EXPECT_NE(set.find("--set controller.orca.z_scale=2"), std::string::npos) << set;
  // Built-ins whose settings are the ORCA-MPC's fly as obca-risk from the command line.
  for (const char* name : {"uncooperative", "crossing-noisy", "hexagon-swap"}) {
    SCOPED_TRACE(name);
    EXPECT_EQ(LoadScenario(name, {ParseOverride("controller.type=obca-risk")}).controller.type,
              "obca-risk");
  }
}

}  // namespace
}  // namespace swarmpc
