#include "swarmpc/scenario/scenario_parser.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>
#include <numbers>
#include <set>
#include <string>
#include <vector>

#include "swarmpc/scenario/builtin_scenarios.h"

namespace swarmpc {
namespace {

// The example of the format issue, with a polytope and a hull added away from the path.
constexpr const char* kExample = R"(version: 1
name: cube-demo
description: one line
duration: 30
goal_tolerance: 0.25
vehicle: {preset: firefly, mass: 1.6, drag: [0.2, 0.2, 0.1]}
world:
  bounds: {min: [-5, -5, 0], max: [15, 15, 15]}
  obstacles:
    - box: {center: [5, 5, 5], size: [4, 4, 4], yaw: 0}
    - polytope: {A: [[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]],
                 b: [11, -9, 1, 1, 1, 1]}
    - hull: {vertices: [[0, 10, 0], [1, 10, 0], [0, 11, 0], [0, 10, 1]]}
agents:
  - {name: d1, start: [0, 0, 0], goal: [10, 10, 10], yaw: 0.5}
controller: {type: tracking, dt: 0.1, horizon: 20, solver: ipopt, discretization: euler,
             time_budget: 0.05,
             weights: {Q: [1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12], R: [5, 6, 7, 8]},
             limits: {velocity: [1, 2, 0.5], angle: 0.25, rate: 0.75, input: [3, 1, 1, 0.5]}}
simulation: {rate: 500, seed: 7, rotor_dynamics: false, drag: true,
             wind: {mean: [1, -2, 0], gust_sigma: 0.5, gust_time_constant: 3},
             noise: {position: 0.01, velocity: 0.02, attitude: 0.003, rate: 0.004}}
)";

// Smallest valid document; agents[0] is on line 4.
constexpr const char* kMinimal = R"(version: 1
name: t
agents:
  - {name: a, start: [0, 0, 1], goal: [1, 1, 1]}
)";

struct ErrorInfo {
  bool thrown = false;
  std::string file, key, what;
  int line = -1;
};

ErrorInfo ParseError(const std::string& yaml, const std::vector<ScenarioOverride>& overrides = {}) {
  ErrorInfo info;
  try {
    ParseScenario(yaml, "t.yaml", overrides);
  } catch (const ScenarioError& e) {
    info = {true, e.file(), e.key(), e.what(), e.line()};
  }
  return info;
}

/// Asserts that `yaml` fails at `line` / `key` with `message` in what().
void ExpectError(const std::string& yaml, int line, const std::string& key,
                 const std::string& message, const std::vector<ScenarioOverride>& overrides = {},
                 const std::string& file = "t.yaml") {
  const ErrorInfo e = ParseError(yaml, overrides);
  ASSERT_TRUE(e.thrown) << "no ScenarioError for:\n" << yaml;
  EXPECT_EQ(e.file, file) << e.what;
  EXPECT_EQ(e.line, line) << e.what;
  EXPECT_EQ(e.key, key) << e.what;
  EXPECT_NE(e.what.find(message), std::string::npos) << "'" << message << "' not in: " << e.what;
}

std::string WithAgents(const std::string& header, const std::string& agents) {
  return "version: 1\nname: t\n" + header + "agents:\n" + agents;
}

TEST(ScenarioParserTest, ParsesTheExampleToTheRightNumbers) {
  const Scenario s = ParseScenario(kExample, "example.yaml");
  EXPECT_EQ(s.version, 1);
  EXPECT_EQ(s.name, "cube-demo");
  EXPECT_EQ(s.description, "one line");
  EXPECT_EQ(s.source, "example.yaml");
  EXPECT_DOUBLE_EQ(s.duration, 30.0);
  EXPECT_DOUBLE_EQ(s.goal_tolerance, 0.25);

  // Vehicle: firefly with two fields overridden.
  const VehicleParams firefly = FireflyParams();
  EXPECT_EQ(s.vehicle.name, "firefly");
  EXPECT_DOUBLE_EQ(s.vehicle.mass, 1.6);
  EXPECT_EQ(s.vehicle.drag, Vec3(0.2, 0.2, 0.1));
  EXPECT_EQ(s.vehicle.inertia, firefly.inertia);
  EXPECT_DOUBLE_EQ(s.vehicle.body_radius, 0.32);
  EXPECT_EQ(s.vehicle.rotors.size(), 6u);

  EXPECT_EQ(s.world.bounds_min, Vec3(-5, -5, 0));
  EXPECT_EQ(s.world.bounds_max, Vec3(15, 15, 15));
  ASSERT_EQ(s.world.obstacles.size(), 3u);
  EXPECT_EQ(s.world.obstacles[0].kind, ObstacleSpec::Kind::kBox);
  EXPECT_EQ(s.world.obstacles[1].kind, ObstacleSpec::Kind::kPolytope);
  EXPECT_EQ(s.world.obstacles[2].kind, ObstacleSpec::Kind::kHull);
  const Polytope& box = s.world.obstacles[0].shape;
  EXPECT_TRUE(box.Contains(Vec3(6.9, 3.1, 5)));
  EXPECT_FALSE(box.Contains(Vec3(7.1, 5, 5)));
  EXPECT_NEAR(box.SignedDistance(Vec3(5, 5, 5)), -2.0, 1e-9);
  EXPECT_NEAR(box.SignedDistance(Vec3(8, 5, 5)), 1.0, 1e-9);
  EXPECT_TRUE(s.world.obstacles[1].shape.Contains(Vec3(10, 0.9, -0.9)));
  EXPECT_FALSE(s.world.obstacles[1].shape.Contains(Vec3(8.9, 0, 0)));
  EXPECT_TRUE(s.world.obstacles[2].shape.Contains(Vec3(0.2, 10.2, 0.2)));
  EXPECT_FALSE(s.world.obstacles[2].shape.Contains(Vec3(0.5, 10.5, 0.5)));

  ASSERT_EQ(s.agents.size(), 1u);
  EXPECT_EQ(s.agents[0].name, "d1");
  EXPECT_EQ(s.agents[0].start, Vec3(0, 0, 0));
  EXPECT_EQ(s.agents[0].goal, Vec3(10, 10, 10));
  EXPECT_DOUBLE_EQ(s.agents[0].start_yaw, 0.5);

  const ControllerSpec& c = s.controller;
  EXPECT_EQ(c.type, "tracking");
  EXPECT_DOUBLE_EQ(c.dt, 0.1);
  EXPECT_EQ(c.horizon, 20);
  EXPECT_EQ(c.solver, "ipopt");
  EXPECT_EQ(c.discretization, Discretization::kForwardEuler);
  EXPECT_DOUBLE_EQ(c.solver_time_budget_s, 0.05);
  for (int i = 0; i < kNx; ++i) EXPECT_DOUBLE_EQ(c.q_diag[i], i + 1.0);
  EXPECT_EQ(c.r_diag, Input(5, 6, 7, 8));
  EXPECT_EQ(c.limits.velocity, Vec3(1, 2, 0.5));
  EXPECT_DOUBLE_EQ(c.limits.angle, 0.25);
  EXPECT_DOUBLE_EQ(c.limits.rate, 0.75);
  EXPECT_EQ(c.limits.input, Input(3, 1, 1, 0.5));

  const SimulationSpec& sim = s.simulation;
  EXPECT_DOUBLE_EQ(sim.rate, 500.0);
  EXPECT_EQ(sim.seed, 7u);
  EXPECT_FALSE(sim.rotor_dynamics);
  EXPECT_TRUE(sim.drag);
  EXPECT_EQ(sim.wind.mean, Vec3(1, -2, 0));
  EXPECT_DOUBLE_EQ(sim.wind.gust_sigma, 0.5);
  EXPECT_DOUBLE_EQ(sim.wind.gust_time_constant, 3.0);
  EXPECT_DOUBLE_EQ(sim.noise.position, 0.01);
  EXPECT_DOUBLE_EQ(sim.noise.velocity, 0.02);
  EXPECT_DOUBLE_EQ(sim.noise.attitude, 0.003);
  EXPECT_DOUBLE_EQ(sim.noise.rate, 0.004);
}

TEST(ScenarioParserTest, MinimalDocumentGetsTheDefaults) {
  const Scenario s = ParseScenario(kMinimal, "t.yaml");
  const Scenario defaults;
  EXPECT_DOUBLE_EQ(s.duration, 30.0);
  EXPECT_DOUBLE_EQ(s.goal_tolerance, 0.25);
  EXPECT_EQ(s.vehicle.name, "firefly");
  EXPECT_EQ(s.vehicle.rotors.size(), 6u);
  EXPECT_EQ(s.world.bounds_min, defaults.world.bounds_min);
  EXPECT_EQ(s.world.bounds_max, defaults.world.bounds_max);
  EXPECT_TRUE(s.world.obstacles.empty());
  // No `type`: the decentralised ORCA-MPC, one worker thread, the OrcaSpec defaults.
  EXPECT_EQ(s.controller.type, "orca-mpc");
  EXPECT_EQ(s.controller.threads, 1);
  EXPECT_DOUBLE_EQ(s.controller.orca.tau, 2.0);
  EXPECT_DOUBLE_EQ(s.controller.orca.tau_min, 0.5);
  EXPECT_DOUBLE_EQ(s.controller.orca.agent_margin, 0.4);
  EXPECT_DOUBLE_EQ(s.controller.orca.z_scale, 1.5);
  EXPECT_DOUBLE_EQ(s.controller.orca.sensing_radius, 10.0);
  EXPECT_EQ(s.controller.orca.max_neighbors, 10);
  EXPECT_FALSE(s.controller.orca.share_plans);
  EXPECT_DOUBLE_EQ(s.controller.orca.slack_l2, 1e4);
  EXPECT_DOUBLE_EQ(s.controller.orca.slack_l1, 1e3);
  EXPECT_DOUBLE_EQ(s.controller.orca.obstacle_margin, 0.2);
  EXPECT_EQ(s.controller.orca.max_obstacles, 6);
  EXPECT_DOUBLE_EQ(s.controller.orca.right_hand_bias, 0.1);
  EXPECT_DOUBLE_EQ(s.controller.orca.planner_resolution, 0.25);
  EXPECT_DOUBLE_EQ(s.controller.dt, defaults.controller.dt);
  EXPECT_EQ(s.controller.horizon, defaults.controller.horizon);
  EXPECT_EQ(s.controller.discretization, Discretization::kZeroOrderHold);
  EXPECT_EQ(s.controller.q_diag, defaults.controller.q_diag);
  EXPECT_EQ(s.controller.r_diag, defaults.controller.r_diag);
  EXPECT_DOUBLE_EQ(s.simulation.rate, 1000.0);
  EXPECT_EQ(s.simulation.seed, 1u);
  EXPECT_TRUE(s.simulation.rotor_dynamics);
  EXPECT_FALSE(s.simulation.drag);
  EXPECT_DOUBLE_EQ(s.simulation.noise.position, 0.0);
  EXPECT_DOUBLE_EQ(s.simulation.noise.rate, 0.0);
  EXPECT_EQ(s.description, "");
}

TEST(ScenarioParserTest, VehicleFieldsAndRotorsCanBeOverridden) {
  const Scenario s = ParseScenario(WithAgents(R"(vehicle:
  preset: crazyflie
  name: cf-heavy
  mass: 0.03
  body_radius: 0.1
  rotors:
    - {position: [0.03, -0.03, 0], direction: 1}
    - {position: [-0.03, -0.03, 0], direction: -1}
    - {position: [-0.03, 0.03, 0], direction: 1}
    - {position: [0.03, 0.03, 0], direction: -1}
)",
                                              "  - {name: a, start: [0, 0, 1], goal: [1, 1, 1]}\n"),
                                   "t.yaml");
  EXPECT_EQ(s.vehicle.name, "cf-heavy");
  EXPECT_DOUBLE_EQ(s.vehicle.mass, 0.03);
  EXPECT_DOUBLE_EQ(s.vehicle.body_radius, 0.1);
  EXPECT_DOUBLE_EQ(s.vehicle.force_constant, CrazyflieParams().force_constant);
  ASSERT_EQ(s.vehicle.rotors.size(), 4u);
  EXPECT_EQ(s.vehicle.rotors[1].position, Vec3(-0.03, -0.03, 0));
  EXPECT_EQ(s.vehicle.rotors[1].direction, -1);
}

TEST(ScenarioParserTest, ErrorMessageHasFileLineKeyFormat) {
  const ErrorInfo e =
      ParseError("version: 1\nname: t\nagents:\n  - {name: a, start: [0, 0, 1], goal: [1, 1]}\n");
  ASSERT_TRUE(e.thrown);
  EXPECT_EQ(e.what, "t.yaml:4: agents[0].goal: expected a list of 3 numbers, got 2 items");
}

TEST(ScenarioParserTest, YamlSyntaxErrorsUseTheParserMark) {
  ExpectError("version: 1\nname: t\nagents: [a, b\nfoo: 1\n", 4, "", "YAML syntax error");
  ExpectError("version: 1\nname: t: u\n", 2, "", "YAML syntax error");
  ExpectError("version: 1\n---\nname: t\n", 3, "", "one YAML document");
}

TEST(ScenarioParserTest, MissingRequiredKeys) {
  ExpectError("name: t\nagents: []\n", 1, "version", "missing required key");
  ExpectError("version: 1\nagents: []\n", 1, "name", "missing required key");
  ExpectError("version: 1\nname: t\n", 1, "agents", "missing required key");
  ExpectError(WithAgents("", "  - {name: a, goal: [1, 1, 1]}\n"), 4, "agents[0].start",
              "missing required key");
  ExpectError(WithAgents("world:\n  obstacles:\n    - box: {center: [5, 5, 5]}\n", ""), 5,
              "world.obstacles[0].box.size", "missing required key");
  ExpectError("", 0, "", "document is empty");
  ExpectError("- 1\n- 2\n", 1, "", "expected a mapping");
}

TEST(ScenarioParserTest, VersionMustBeOne) {
  ExpectError("version: 2\nname: t\nnew_key: 1\n", 1, "version", "unsupported format version 2");
  ExpectError("version: one\nname: t\n", 1, "version", "expected an integer");
}

TEST(ScenarioParserTest, UnknownKeysAnywhere) {
  const std::string agent = "  - {name: a, start: [0, 0, 1], goal: [1, 1, 1]}\n";
  ExpectError(WithAgents("durration: 5\n", agent), 3, "durration", "did you mean 'duration'");
  ExpectError(WithAgents("controller: {type: tracking, gain: 3}\n", agent), 3, "controller.gain",
              "unknown key");
  ExpectError(WithAgents("world:\n  obstacles:\n    - box: {center: [5, 5, 5], size: [1, 1, 1],"
                         " colour: red}\n",
                         agent),
              5, "world.obstacles[0].box.colour", "unknown key");
  ExpectError(WithAgents("simulation:\n  wind: {mean: [0, 0, 0], speed: 3}\n", agent), 4,
              "simulation.wind.speed", "unknown key");
  ExpectError(WithAgents("", "  - {name: a, start: [0, 0, 1], goal: [1, 1, 1], speed: 1}\n"), 4,
              "agents[0].speed", "unknown key");
  ExpectError(WithAgents("world:\n  obstacles:\n    - sphere: {center: [1, 1, 1]}\n", agent), 5,
              "world.obstacles[0].sphere", "unknown key");
  ExpectError(WithAgents("vehicle: {preset: firefly, colour: red}\n", agent), 3, "vehicle.colour",
              "unknown key");
}

TEST(ScenarioParserTest, DuplicateKeysAreRejected) {
  ExpectError("version: 1\nname: t\nname: u\n", 3, "name", "duplicate key");
}

TEST(ScenarioParserTest, WrongTypes) {
  const std::string agent = "  - {name: a, start: [0, 0, 1], goal: [1, 1, 1]}\n";
  ExpectError(WithAgents("duration: \"30\"\n", agent), 3, "duration",
              "write numbers without quotes");
  ExpectError(WithAgents("duration: long\n", agent), 3, "duration", "expected a number");
  ExpectError(WithAgents("", "  - {name: a, start: 5, goal: [1, 1, 1]}\n"), 4, "agents[0].start",
              "expected a list of 3 numbers");
  ExpectError(WithAgents("", "  - {name: a, start: [0, 0, x], goal: [1, 1, 1]}\n"), 4,
              "agents[0].start[2]", "expected a number");
  ExpectError(WithAgents("controller:\n  weights: {Q: [1, 2, 3]}\n", agent), 4,
              "controller.weights.Q", "expected a list of 12 numbers, got 3 items");
  ExpectError(WithAgents("controller:\n  horizon: 20.5\n", agent), 4, "controller.horizon",
              "expected an integer");
  ExpectError(WithAgents("simulation:\n  rotor_dynamics: yes\n", agent), 4,
              "simulation.rotor_dynamics", "expected true or false");
  ExpectError(WithAgents("simulation:\n  seed: -1\n", agent), 4, "simulation.seed",
              "non-negative integer");
  ExpectError("version: 1\nname: t\nagents: {a: 1}\n", 3, "agents", "expected a list");
  ExpectError(WithAgents("world: [1, 2]\n", agent), 3, "world", "expected a mapping");
  ExpectError(WithAgents("", "  - {name: [a], start: [0, 0, 1], goal: [1, 1, 1]}\n"), 4,
              "agents[0].name", "expected a string");
  ExpectError(WithAgents("controller: {discretization: rk4}\n", agent), 3,
              "controller.discretization", "unknown discretization");
}

TEST(ScenarioParserTest, NonFiniteNumbers) {
  const std::string agent = "  - {name: a, start: [0, 0, 1], goal: [1, 1, 1]}\n";
  ExpectError(WithAgents("duration: .inf\n", agent), 3, "duration", "must be a finite number");
  ExpectError(WithAgents("", "  - {name: a, start: [0, 0, 1], goal: [1, .nan, 1]}\n"), 4,
              "agents[0].goal[1]", "must be a finite number");
  ExpectError(WithAgents("simulation: {wind: {mean: [-.inf, 0, 0]}}\n", agent), 3,
              "simulation.wind.mean[0]", "must be a finite number");
  ExpectError(WithAgents("goal_tolerance: 1e999\n", agent), 3, "goal_tolerance",
              "must be a finite number");
}

TEST(ScenarioParserTest, RangeChecks) {
  const std::string agent = "  - {name: a, start: [0, 0, 1], goal: [1, 1, 1]}\n";
  ExpectError(WithAgents("duration: 0\n", agent), 3, "duration", "must be > 0");
  ExpectError(WithAgents("goal_tolerance: -0.1\n", agent), 3, "goal_tolerance", "must be > 0");
  ExpectError(WithAgents("controller: {dt: 0}\n", agent), 3, "controller.dt", "must be > 0");
  ExpectError(WithAgents("controller: {horizon: 0}\n", agent), 3, "controller.horizon",
              "must be an integer >= 1");
  ExpectError(WithAgents("controller: {weights: {R: [1, 1, 0, 1]}}\n", agent), 3,
              "controller.weights.R[2]", "must be > 0");
  ExpectError(WithAgents("controller: {limits: {angle: -1}}\n", agent), 3,
              "controller.limits.angle", "must be > 0");
  ExpectError(WithAgents("simulation: {rate: 50}\n", agent), 3, "simulation.rate",
              "must be >= 100 Hz");
  ExpectError(WithAgents("simulation: {wind: {gust_sigma: -1}}\n", agent), 3,
              "simulation.wind.gust_sigma", "must be >= 0");
  ExpectError(WithAgents("simulation: {wind: {gust_time_constant: 0}}\n", agent), 3,
              "simulation.wind.gust_time_constant", "must be > 0");
  ExpectError(WithAgents("simulation: {noise: {position: -0.1}}\n", agent), 3,
              "simulation.noise.position", "must be >= 0");
  ExpectError(
      WithAgents("world:\n  obstacles:\n    - box: {center: [5, 5, 5], size: [4, 0, 4]}\n", agent),
      5, "world.obstacles[0].box.size[1]", "must be > 0");
  ExpectError(WithAgents("vehicle: {preset: firefly, body_radius: 0}\n", agent), 3,
              "vehicle.body_radius", "must be > 0");
  ExpectError(WithAgents("", "  - {formation: circle, count: 4, radius: 0, center: [0, 0, 2]}\n"),
              4, "agents[0].radius", "must be > 0");
  ExpectError(WithAgents("", "  - {formation: circle, count: 0, radius: 2, center: [0, 0, 2]}\n"),
              4, "agents[0].count", "must be between 1 and");
}

TEST(ScenarioParserTest, ControlPeriodMustBeAMultipleOfThePhysicsStep) {
  const std::string agent = "  - {name: a, start: [0, 0, 1], goal: [1, 1, 1]}\n";
  ExpectError(WithAgents("controller:\n  dt: 0.1005\n", agent), 4, "controller.dt",
              "not an integer multiple of the physics step");
  ExpectError(WithAgents("simulation:\n  rate: 125\n", agent), 4, "simulation.rate",
              "not an integer multiple");
  ExpectError(WithAgents("controller: {dt: 0.0005}\n", agent), 3, "controller.dt",
              "not an integer multiple");
  // 1/3 s at 300 Hz and 0.02 s at 1000 Hz are fine.
  EXPECT_NO_THROW(ParseScenario(
      WithAgents("controller: {dt: 0.0333333333333}\nsimulation: {rate: 300}\n", agent), "t"));
  EXPECT_NO_THROW(ParseScenario(WithAgents("controller: {dt: 0.02}\n", agent), "t"));
}

TEST(ScenarioParserTest, BoundsMinMustBeBelowMax) {
  ExpectError(WithAgents("world:\n  bounds: {min: [0, 0, 0], max: [10, 0, 10]}\n",
                         "  - {name: a, start: [1, 0, 1], goal: [2, 0, 1]}\n"),
              4, "world.bounds", "min must be < max");
}

TEST(ScenarioParserTest, StartsAndGoalsMustClearObstacles) {
  const std::string world =
      "world:\n  obstacles:\n    - box: {center: [5, 5, 5], size: [4, 4, 4]}\n";
  ExpectError(WithAgents(world, "  - {name: a, start: [5, 5, 5], goal: [1, 1, 1]}\n"), 7,
              "agents[0].start", "start is within body radius of obstacle 0");
  // 0.2 m outside the +x face: outside the box but within the 0.32 m body radius.
  ExpectError(WithAgents(world, "  - {name: a, start: [1, 1, 1], goal: [7.2, 5, 5]}\n"), 7,
              "agents[0].goal", "goal is within body radius of obstacle 0");
  EXPECT_NO_THROW(ParseScenario(
      WithAgents(world, "  - {name: a, start: [1, 1, 1], goal: [7.4, 5, 5]}\n"), "t.yaml"));
}

TEST(ScenarioParserTest, StartsAndGoalsMustBeInsideTheBounds) {
  const std::string world = "world:\n  bounds: {min: [-5, -5, 0], max: [5, 5, 5]}\n";
  ExpectError(WithAgents(world, "  - {name: a, start: [6, 0, 1], goal: [1, 1, 1]}\n"), 6,
              "agents[0].start", "outside the world bounds");
  ExpectError(WithAgents(world, "  - {name: a, start: [0, 0, 1], goal: [1, 1, -0.1]}\n"), 6,
              "agents[0].goal", "outside the world bounds");
  // On the boundary is inside (the ground start of single-hover).
  EXPECT_NO_THROW(ParseScenario(
      WithAgents(world, "  - {name: a, start: [0, 0, 0], goal: [5, 5, 5]}\n"), "t.yaml"));
}

TEST(ScenarioParserTest, OverlappingStartsAndGoalsNameBothAgents) {
  ExpectError(WithAgents("",
                         "  - {name: a, start: [0, 0, 1], goal: [1, 1, 1]}\n"
                         "  - {name: b, start: [0.5, 0, 1], goal: [3, 3, 1]}\n"),
              5, "agents[1].start", "overlapping starts: a and b");
  ExpectError(WithAgents("",
                         "  - {name: a, start: [0, 0, 1], goal: [1, 1, 1]}\n"
                         "  - {name: b, start: [3, 0, 1], goal: [1, 1.5, 1]}\n"),
              5, "agents[1].goal", "overlapping goals: a and b");
}

TEST(ScenarioParserTest, DuplicateAndInvalidAgentNames) {
  ExpectError(WithAgents("",
                         "  - {name: a, start: [0, 0, 1], goal: [1, 1, 1]}\n"
                         "  - {name: a, start: [3, 0, 1], goal: [3, 3, 1]}\n"),
              5, "agents[1].name", "duplicate agent name 'a'");
  ExpectError(WithAgents("", "  - {name: 'a b', start: [0, 0, 1], goal: [1, 1, 1]}\n"), 4,
              "agents[0].name", "invalid name");
}

TEST(ScenarioParserTest, EmptyAgentList) {
  ExpectError("version: 1\nname: t\nagents: []\n", 3, "agents", "no agents");
}

TEST(ScenarioParserTest, InvalidPolytopesAndHulls) {
  const std::string agent = "  - {name: a, start: [0, 0, 1], goal: [1, 1, 1]}\n";
  // x <= 1 and x >= 2: empty.
  ExpectError(WithAgents("world:\n  obstacles:\n"
                         "    - polytope: {A: [[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0],"
                         " [0, 0, 1], [0, 0, -1]], b: [1, -2, 1, 1, 1, 1]}\n",
                         agent),
              5, "world.obstacles[0].polytope", "invalid polytope");
  // Three half-spaces: unbounded.
  ExpectError(WithAgents("world:\n  obstacles:\n"
                         "    - polytope: {A: [[1, 0, 0], [0, 1, 0], [0, 0, 1]], b: [1, 1, 1]}\n",
                         agent),
              5, "world.obstacles[0].polytope", "invalid polytope");
  ExpectError(WithAgents("world:\n  obstacles:\n"
                         "    - polytope:\n        A: [[1, 0, 0], [0, 1, 0], [0, 0, 1]]\n"
                         "        b: [1, 1]\n",
                         agent),
              7, "world.obstacles[0].polytope.b", "has 2 entries but A has 3 rows");
  ExpectError(WithAgents("world:\n  obstacles:\n"
                         "    - polytope: {A: [[1, 0]], b: [1]}\n",
                         agent),
              5, "world.obstacles[0].polytope.A[0]", "expected a list of 3 numbers");
  // Four coplanar points.
  ExpectError(WithAgents("world:\n  obstacles:\n"
                         "    - hull: {vertices: [[0, 5, 0], [1, 5, 0], [0, 6, 0], [1, 6, 0]]}\n",
                         agent),
              5, "world.obstacles[0].hull.vertices", "degenerate hull");
  ExpectError(WithAgents("world:\n  obstacles:\n"
                         "    - hull: {vertices: [[0, 5, 0], [1, 5, 0], [0, 6, 0]]}\n",
                         agent),
              5, "world.obstacles[0].hull.vertices", "needs at least 4 points");
  ExpectError(WithAgents("world:\n  obstacles:\n"
                         "    - {box: {center: [5, 5, 5], size: [1, 1, 1]},"
                         " hull: {vertices: []}}\n",
                         agent),
              5, "world.obstacles[0]", "exactly one of box, polytope, hull");
}

TEST(ScenarioParserTest, VehicleErrors) {
  const std::string agent = "  - {name: a, start: [0, 0, 1], goal: [1, 1, 1]}\n";
  ExpectError(WithAgents("vehicle: bumblebee\n", agent), 3, "vehicle",
              "unknown vehicle preset 'bumblebee'; known: firefly, crazyflie");
  ExpectError(WithAgents("vehicle:\n  preset: bumblebee\n", agent), 4, "vehicle.preset",
              "unknown vehicle preset");
  ExpectError(WithAgents("vehicle: {preset: firefly, min_rotor_speed: 900}\n", agent), 3, "vehicle",
              "invalid vehicle");
  ExpectError(
      WithAgents("vehicle:\n  rotors:\n    - {position: [0.2, 0, 0], direction: 2}\n", agent), 5,
      "vehicle.rotors[0].direction", "must be 1");
}

TEST(ScenarioParserTest, ControllerTypes) {
  const std::vector<std::string> known = KnownControllerTypes();
  for (const char* name : {"tracking", "orca-mpc", "orca", "centralized", "centralized-joint"}) {
    EXPECT_NE(std::find(known.begin(), known.end(), name), known.end()) << name;
    const Scenario s =
        ParseScenario(WithAgents(std::string("controller: {type: ") + name + "}\n",
                                 "  - {name: a, start: [0, 0, 1], goal: [1, 1, 1]}\n"),
                      "t.yaml");
    EXPECT_EQ(s.controller.type, name);
  }
  ExpectError(WithAgents("controller:\n  type: pid\n",
                         "  - {name: a, start: [0, 0, 1], goal: [1, 1, 1]}\n"),
              4, "controller.type", "unknown controller type 'pid'; known: tracking, orca-mpc");
}

TEST(ScenarioParserTest, OrcaKeysParseIntoOrcaSpec) {
  for (const char* type : {"orca-mpc", "orca"}) {
    SCOPED_TRACE(type);
    const Scenario s =
        ParseScenario(WithAgents(std::string("controller:\n  type: ") + type +
                                     R"(
  threads: 3
  orca:
    tau: 3.5
    tau_min: 0.75
    agent_margin: 0.3
    z_scale: 2.5
    sensing_radius: 7.5
    max_neighbors: 64
    share_plans: true
    penalty: {l2: 500, l1: 0}
    obstacle_margin: 0.15
    max_obstacles: 0
    right_hand_bias: 0.25
    planner_resolution: 0.5
)",
                                 "  - {name: a, start: [0, 0, 1], goal: [1, 1, 1]}\n"),
                      "t.yaml");
    const OrcaSpec& o = s.controller.orca;
    EXPECT_EQ(s.controller.type, type);
    EXPECT_EQ(s.controller.threads, 3);
    EXPECT_DOUBLE_EQ(o.tau, 3.5);
    EXPECT_DOUBLE_EQ(o.tau_min, 0.75);
    EXPECT_DOUBLE_EQ(o.agent_margin, 0.3);
    EXPECT_DOUBLE_EQ(o.z_scale, 2.5);
    EXPECT_DOUBLE_EQ(o.sensing_radius, 7.5);
    EXPECT_EQ(o.max_neighbors, 64);
    EXPECT_TRUE(o.share_plans);
    EXPECT_DOUBLE_EQ(o.slack_l2, 500.0);
    EXPECT_DOUBLE_EQ(o.slack_l1, 0.0);
    EXPECT_DOUBLE_EQ(o.obstacle_margin, 0.15);
    EXPECT_EQ(o.max_obstacles, 0);
    EXPECT_DOUBLE_EQ(o.right_hand_bias, 0.25);
    EXPECT_DOUBLE_EQ(o.planner_resolution, 0.5);
    // The centralised settings are untouched.
    EXPECT_DOUBLE_EQ(s.controller.centralized.agent_margin, CentralizedSpec().agent_margin);
  }
  // Keys left out keep their defaults; the range ends are accepted.
  const Scenario s = ParseScenario(
      WithAgents("controller: {orca: {tau: 0.5, tau_min: 0.5, z_scale: 1, max_neighbors: 1,"
                 " right_hand_bias: 0, penalty: {l1: 0}}}\n",
                 "  - {name: a, start: [0, 0, 1], goal: [1, 1, 1]}\n"),
      "t.yaml");
  const OrcaSpec& o = s.controller.orca;
  EXPECT_EQ(s.controller.type, "orca-mpc");
  EXPECT_DOUBLE_EQ(o.tau, 0.5);
  EXPECT_DOUBLE_EQ(o.tau_min, 0.5);
  EXPECT_DOUBLE_EQ(o.z_scale, 1.0);
  EXPECT_EQ(o.max_neighbors, 1);
  EXPECT_DOUBLE_EQ(o.right_hand_bias, 0.0);
  EXPECT_DOUBLE_EQ(o.slack_l2, 1e4);
  EXPECT_DOUBLE_EQ(o.slack_l1, 0.0);
  EXPECT_DOUBLE_EQ(o.agent_margin, 0.4);
  EXPECT_DOUBLE_EQ(o.sensing_radius, 10.0);
  EXPECT_EQ(o.max_obstacles, 6);
  EXPECT_DOUBLE_EQ(o.planner_resolution, 0.25);
  // An override reaches the same fields.
  EXPECT_DOUBLE_EQ(ParseScenario(kMinimal, "t.yaml", {ParseOverride("controller.orca.tau=4")})
                       .controller.orca.tau,
                   4.0);
}

TEST(ScenarioParserTest, OrcaRangeErrorsNameFileLineAndKey) {
  const std::string agent = "  - {name: a, start: [0, 0, 1], goal: [1, 1, 1]}\n";
  // Line 3 `controller:`, 4 `type:`, 5 `orca:`, 6 the orca entry.
  const auto orca = [&](const std::string& entry) {
    return WithAgents("controller:\n  type: orca-mpc\n  orca:\n    " + entry + "\n", agent);
  };
  ExpectError(orca("tau: 0"), 6, "controller.orca.tau", "must be > 0, got 0");
  ExpectError(orca("tau: -1"), 6, "controller.orca.tau", "must be > 0, got -1");
  ExpectError(orca("tau_min: 0"), 6, "controller.orca.tau_min", "must be > 0");
  ExpectError(orca("z_scale: 0.99"), 6, "controller.orca.z_scale", "must be in [1, 10], got 0.99");
  ExpectError(orca("z_scale: 10.5"), 6, "controller.orca.z_scale", "must be in [1, 10]");
  ExpectError(orca("z_scale: .inf"), 6, "controller.orca.z_scale", "must be a finite number");
  ExpectError(orca("max_neighbors: 0"), 6, "controller.orca.max_neighbors",
              "must be an integer in 1..64, got 0");
  ExpectError(orca("max_neighbors: 65"), 6, "controller.orca.max_neighbors",
              "must be an integer in 1..64, got 65");
  ExpectError(orca("max_neighbors: 2.5"), 6, "controller.orca.max_neighbors",
              "expected an integer");
  ExpectError(orca("max_obstacles: -1"), 6, "controller.orca.max_obstacles",
              "must be an integer in 0..64, got -1");
  ExpectError(orca("max_obstacles: 65"), 6, "controller.orca.max_obstacles", "0..64");
  ExpectError(orca("right_hand_bias: 0.5"), 6, "controller.orca.right_hand_bias",
              "must be in [0, 0.5) rad, got 0.5");
  ExpectError(orca("right_hand_bias: -0.1"), 6, "controller.orca.right_hand_bias",
              "must be in [0, 0.5) rad, got -0.1");
  ExpectError(orca("agent_margin: -0.1"), 6, "controller.orca.agent_margin", "must be >= 0");
  ExpectError(orca("obstacle_margin: -0.1"), 6, "controller.orca.obstacle_margin", "must be >= 0");
  ExpectError(orca("sensing_radius: 0"), 6, "controller.orca.sensing_radius", "must be > 0");
  ExpectError(orca("planner_resolution: 0"), 6, "controller.orca.planner_resolution",
              "must be > 0");
  ExpectError(orca("share_plans: yes"), 6, "controller.orca.share_plans", "expected true or false");
  ExpectError(orca("penalty: {l2: 0, l1: 0}"), 6, "controller.orca.penalty",
              "l2 and l1 must not both be 0");
  ExpectError(orca("penalty: {l2: -1}"), 6, "controller.orca.penalty.l2", "must be >= 0");
  ExpectError(orca("penalty: {l3: 1}"), 6, "controller.orca.penalty.l3", "unknown key");
  ExpectError(orca("penalty: 5"), 6, "controller.orca.penalty", "expected a mapping");
  ExpectError(orca("tua: 1"), 6, "controller.orca.tua", "unknown key (did you mean 'tau'?)");
  ExpectError(orca("max_neighbours: 4"), 6, "controller.orca.max_neighbours",
              "did you mean 'max_neighbors'");
  ExpectError(WithAgents("controller: {orca: 3}\n", agent), 3, "controller.orca",
              "expected a mapping");
  // tau_min > tau is reported at tau_min when it was written, else at tau (the default
  // tau_min, 0.5 s, exceeds it).
  ExpectError(orca("tau: 1\n    tau_min: 1.5"), 7, "controller.orca.tau_min",
              "tau_min (1.5) must be <= tau (1)");
  ExpectError(orca("tau: 0.3"), 6, "controller.orca.tau",
              "tau_min (0.5) must be <= tau (0.3); lower tau_min too");
  // orca belongs to the ORCA types only.
  for (const char* type : {"tracking", "centralized", "centralized-joint"}) {
    SCOPED_TRACE(type);
    ExpectError(
        WithAgents(std::string("controller:\n  type: ") + type + "\n  orca: {tau: 2}\n", agent), 5,
        "controller.orca", std::string("unknown key; allowed here: type, dt"));
    const ErrorInfo e = ParseError(
        WithAgents(std::string("controller:\n  type: ") + type + "\n  orca: {tau: 2}\n", agent));
    EXPECT_NE(e.what.find(std::string("(for controller type ") + type + ")"), std::string::npos)
        << e.what;
  }
  // ... and the centralised keys to the centralised types: not to the default orca-mpc.
  ExpectError(WithAgents("controller:\n  agent_margin: 0.3\n", agent), 4, "controller.agent_margin",
              "(for controller type orca-mpc)");
  ExpectError(WithAgents("controller:\n  type: orca\n  method: sqp\n", agent), 5,
              "controller.method", "unknown key");
  ExpectError(kMinimal, 0, "controller.orca.max_neighbors",
              "(from --set controller.orca.max_neighbors=0)",
              {ParseOverride("controller.orca.max_neighbors=0")}, "--set");
}

TEST(ScenarioParserTest, ControllerThreads) {
  const std::string agent = "  - {name: a, start: [0, 0, 1], goal: [1, 1, 1]}\n";
  for (const int n : {0, 1, 8, 1024}) {
    const Scenario s = ParseScenario(
        WithAgents("controller:\n  threads: " + std::to_string(n) + "\n", agent), "t.yaml");
    EXPECT_EQ(s.controller.threads, n);
  }
  // Every controller type accepts it.
  for (const std::string& type : KnownControllerTypes()) {
    const Scenario s = ParseScenario(
        WithAgents("controller: {type: " + type + ", threads: 4}\n", agent), "t.yaml");
    EXPECT_EQ(s.controller.threads, 4) << type;
  }
  ExpectError(WithAgents("controller:\n  threads: -1\n", agent), 4, "controller.threads",
              "must be an integer in 0..1024 (0: one per core), got -1");
  ExpectError(WithAgents("controller:\n  threads: 2000\n", agent), 4, "controller.threads",
              "must be an integer in 0..1024 (0: one per core), got 2000");
  ExpectError(WithAgents("controller:\n  threads: 1.5\n", agent), 4, "controller.threads",
              "expected an integer");
  ExpectError(WithAgents("controller:\n  threads: all\n", agent), 4, "controller.threads",
              "expected an integer");
  ExpectError(kMinimal, 0, "controller.threads", "got 2000 (from --set controller.threads=2000)",
              {ParseOverride("controller.threads=2000")}, "--set");
  EXPECT_EQ(
      ParseScenario(kMinimal, "t.yaml", {ParseOverride("controller.threads=0")}).controller.threads,
      0);
}

TEST(ScenarioParserTest, NoisePresets) {
  const std::string agent = "  - {name: a, start: [0, 0, 1], goal: [1, 1, 1]}\n";
  const SensorNoiseSpec realistic = SensorNoiseSpec::Realistic();
  EXPECT_DOUBLE_EQ(realistic.position, 0.02);
  EXPECT_DOUBLE_EQ(realistic.velocity, 0.05);
  EXPECT_DOUBLE_EQ(realistic.attitude, 0.005);
  EXPECT_DOUBLE_EQ(realistic.rate, 0.01);
  for (const char* spelling : {"realistic", "\"realistic\""}) {
    SCOPED_TRACE(spelling);
    const Scenario s = ParseScenario(
        WithAgents(std::string("simulation:\n  noise: ") + spelling + "\n", agent), "t.yaml");
    EXPECT_DOUBLE_EQ(s.simulation.noise.position, realistic.position);
    EXPECT_DOUBLE_EQ(s.simulation.noise.velocity, realistic.velocity);
    EXPECT_DOUBLE_EQ(s.simulation.noise.attitude, realistic.attitude);
    EXPECT_DOUBLE_EQ(s.simulation.noise.rate, realistic.rate);
  }
  // The other simulation keys still apply whatever their order relative to the preset.
  const Scenario mixed =
      ParseScenario(WithAgents("simulation: {noise: realistic, rate: 500, seed: 9, drag: true,"
                               " wind: {mean: [1, 0, 0]}}\n",
                               agent),
                    "t.yaml");
  EXPECT_DOUBLE_EQ(mixed.simulation.noise.position, 0.02);
  EXPECT_DOUBLE_EQ(mixed.simulation.rate, 500.0);
  EXPECT_EQ(mixed.simulation.seed, 9u);
  EXPECT_TRUE(mixed.simulation.drag);
  EXPECT_EQ(mixed.simulation.wind.mean, Vec3(1, 0, 0));

  const Scenario none = ParseScenario(WithAgents("simulation:\n  noise: none\n", agent), "t.yaml");
  EXPECT_DOUBLE_EQ(none.simulation.noise.position, 0.0);
  EXPECT_DOUBLE_EQ(none.simulation.noise.velocity, 0.0);
  EXPECT_DOUBLE_EQ(none.simulation.noise.attitude, 0.0);
  EXPECT_DOUBLE_EQ(none.simulation.noise.rate, 0.0);
  // --set replaces a written noise map by the preset.
  const Scenario set =
      ParseScenario(kExample, "example.yaml", {ParseOverride("simulation.noise=realistic")});
  EXPECT_DOUBLE_EQ(set.simulation.noise.velocity, 0.05);

  ExpectError(WithAgents("simulation:\n  noise: loud\n", agent), 4, "simulation.noise",
              "unknown noise preset 'loud'; known: realistic, none");
  ExpectError(WithAgents("simulation:\n  noise: Realistic\n", agent), 4, "simulation.noise",
              "unknown noise preset 'Realistic'");
  ExpectError(WithAgents("simulation:\n  noise: [0.1, 0.1]\n", agent), 4, "simulation.noise",
              "expected a mapping");
  ExpectError(kMinimal, 0, "simulation.noise", "unknown noise preset 'loud'",
              {ParseOverride("simulation.noise=loud")}, "--set");
}

TEST(ScenarioParserTest, CircleGeneratorMakesAntipodalGoals) {
  const Scenario s =
      ParseScenario(WithAgents("",
                               "  - {formation: circle, count: 16, radius: 4, center: [0, 0, 2],"
                               " swap: antipodal, prefix: d}\n"),
                    "t.yaml");
  ASSERT_EQ(s.agents.size(), 16u);
  const Vec3 center(0, 0, 2);
  for (std::size_t i = 0; i < s.agents.size(); ++i) {
    const AgentSpec& a = s.agents[i];
    EXPECT_EQ(a.name, std::string(1, 'd').append(std::to_string(i + 1)));
    EXPECT_NEAR((a.start - center).norm(), 4.0, 1e-12);
    EXPECT_NEAR(a.start.z(), 2.0, 1e-12);
    EXPECT_LT((a.goal - (2.0 * center - a.start)).norm(), 1e-12);
    for (std::size_t j = 0; j < i; ++j) {
      EXPECT_GE((a.start - s.agents[j].start).norm(), 2.0 * s.vehicle.body_radius);
    }
  }
  // Even count: agent k's goal is agent k+8's start.
  EXPECT_LT((s.agents[0].goal - s.agents[8].start).norm(), 1e-12);
  // Neighbours 2·4·sin(π/16) apart.
  EXPECT_NEAR((s.agents[0].start - s.agents[1].start).norm(), 8.0 * std::sin(std::numbers::pi / 16),
              1e-12);
}

TEST(ScenarioParserTest, SphereGeneratorSpreadsPointsAndSwapsAntipodally) {
  const Scenario s =
      ParseScenario(WithAgents("world:\n  bounds: {min: [-10, -10, 0], max: [10, 10, 10]}\n",
                               "  - {formation: sphere, count: 32, radius: 4, center: [0, 0, 5],"
                               " swap: antipodal}\n"),
                    "t.yaml");
  ASSERT_EQ(s.agents.size(), 32u);
  const Vec3 center(0, 0, 5);
  double min_separation = 1e9;
  Vec3 mean = Vec3::Zero();
  for (std::size_t i = 0; i < s.agents.size(); ++i) {
    const AgentSpec& a = s.agents[i];
    EXPECT_EQ(a.name, std::string(1, 'd').append(std::to_string(i + 1)));
    EXPECT_NEAR((a.start - center).norm(), 4.0, 1e-12);
    EXPECT_LT((a.goal - (2.0 * center - a.start)).norm(), 1e-12);
    mean += a.start / 32.0;
    for (std::size_t j = 0; j < i; ++j) {
      min_separation = std::min(min_separation, (a.start - s.agents[j].start).norm());
    }
  }
  // A Fibonacci lattice of 32 points on r = 4 has neighbours about 4·sqrt(4π/32) ≈ 2.5 m apart.
  EXPECT_GT(min_separation, 1.5);
  EXPECT_LT((mean - center).norm(), 0.2);
}

TEST(ScenarioParserTest, GeneratorsMixWithExplicitAgents) {
  const Scenario s =
      ParseScenario(WithAgents("",
                               "  - {name: lead, start: [8, 8, 1], goal: [-8, -8, 1]}\n"
                               "  - {formation: circle, count: 4, radius: 3, center: [0, 0, 2],"
                               " prefix: ring, phase: 0.5}\n"),
                    "t.yaml");
  ASSERT_EQ(s.agents.size(), 5u);
  EXPECT_EQ(s.agents[0].name, "lead");
  EXPECT_EQ(s.agents[1].name, "ring1");
  EXPECT_EQ(s.agents[4].name, "ring4");
  EXPECT_NEAR(s.agents[1].start.x(), 3 * std::cos(0.5), 1e-12);
  EXPECT_NEAR(s.agents[1].start.y(), 3 * std::sin(0.5), 1e-12);
}

TEST(ScenarioParserTest, GeneratorErrorsPointAtTheGenerator) {
  // 40 Fireflies on a 1 m circle are 0.16 m apart.
  ExpectError(WithAgents("", "  - {formation: circle, count: 40, radius: 1, center: [0, 0, 2]}\n"),
              4, "agents[0]", "generated agent d2: overlapping starts: d1 and d2");
  ExpectError(WithAgents("",
                         "  - {name: d1, start: [9, 9, 1], goal: [8, 8, 1]}\n"
                         "  - {formation: circle, count: 3, radius: 2, center: [0, 0, 2]}\n"),
              5, "agents[1]", "duplicate agent name 'd1' (also agents[0])");
  ExpectError(WithAgents("", "  - {formation: circle, count: 3, radius: 20, center: [0, 0, 2]}\n"),
              4, "agents[0]", "generated agent d1: start [20, 0, 2] is outside the world bounds");
  ExpectError(WithAgents("", "  - {formation: spiral, count: 3, radius: 2, center: [0, 0, 2]}\n"),
              4, "agents[0].formation", "unknown formation");
  ExpectError(WithAgents("",
                         "  - {formation: circle, count: 3, radius: 2, center: [0, 0, 2],"
                         " swap: shift}\n"),
              4, "agents[0].swap", "unknown swap");
  ExpectError(WithAgents("", "  - {formation: circle, count: 3, radius: 2, centre: [0, 0, 2]}\n"),
              4, "agents[0].centre", "did you mean 'center'");
}

TEST(ScenarioOverrideTest, ParseOverrideSplitsAtTheFirstEquals) {
  const ScenarioOverride o = ParseOverride("controller.dt=0.2");
  EXPECT_EQ(o.key, "controller.dt");
  EXPECT_EQ(o.value, "0.2");
  const ScenarioOverride p = ParseOverride("name=a=b");
  EXPECT_EQ(p.key, "name");
  EXPECT_EQ(p.value, "a=b");
  EXPECT_EQ(ParseOverride("agents[0].goal=[1, 2, 3]").key, "agents[0].goal");
  for (const char* bad : {"controller.dt", "=1", "a..b=1", ".a=1", "a.=1", "a b=1", "a[0=1"}) {
    try {
      ParseOverride(bad);
      ADD_FAILURE() << "accepted " << bad;
    } catch (const ScenarioError& e) {
      EXPECT_EQ(e.file(), "--set") << bad;
      EXPECT_EQ(e.line(), 0) << bad;
    }
  }
}

TEST(ScenarioOverrideTest, OverridesReplaceAndCreateValues) {
  const Scenario s = ParseScenario(
      kExample, "example.yaml",
      {ParseOverride("controller.dt=0.2"), ParseOverride("agents.0.goal=[9, 9, 9]"),
       ParseOverride("controller.weights.Q=[12, 11, 10, 9, 8, 7, 6, 5, 4, 3, 2, 1]"),
       ParseOverride("simulation.seed=42"), ParseOverride("world.obstacles[0].box.yaw=0.3"),
       ParseOverride("name=renamed"), ParseOverride("vehicle.mass=2")});
  EXPECT_DOUBLE_EQ(s.controller.dt, 0.2);
  EXPECT_EQ(s.agents[0].goal, Vec3(9, 9, 9));
  EXPECT_DOUBLE_EQ(s.controller.q_diag[0], 12.0);
  EXPECT_DOUBLE_EQ(s.controller.q_diag[11], 1.0);
  EXPECT_EQ(s.simulation.seed, 42u);
  EXPECT_EQ(s.name, "renamed");
  EXPECT_DOUBLE_EQ(s.vehicle.mass, 2.0);
  // The rotated box no longer contains a point just inside an original corner.
  EXPECT_FALSE(s.world.obstacles[0].shape.Contains(Vec3(6.9, 6.9, 5)));

  // Missing mappings are created, then validated like the rest.
  const Scenario t = ParseScenario(
      kMinimal, "t.yaml",
      {ParseOverride("simulation.wind.mean=[1, 0, 0]"), ParseOverride("controller.type=orca-mpc")});
  EXPECT_EQ(t.simulation.wind.mean, Vec3(1, 0, 0));
  EXPECT_EQ(t.controller.type, "orca-mpc");

  // "vehicle: firefly" is expanded to {preset: firefly} so its fields can be set.
  const Scenario cube =
      LoadScenario("cube-demo", {ParseOverride("vehicle.mass=2"), ParseOverride("duration=9")});
  EXPECT_DOUBLE_EQ(cube.vehicle.mass, 2.0);
  EXPECT_DOUBLE_EQ(cube.vehicle.inertia.x(), FireflyParams().inertia.x());
  EXPECT_DOUBLE_EQ(cube.duration, 9.0);
  EXPECT_EQ(ParseScenario(kMinimal, "t.yaml", {ParseOverride("vehicle.body_radius=0.2")})
                .vehicle.body_radius,
            0.2);

  // An override can repair a file before it is validated; the later of two overrides wins.
  const Scenario u = ParseScenario(
      WithAgents("controller: {dt: -1}\n", "  - {name: a, start: [0, 0, 1], goal: [1, 1, 1]}\n"),
      "t.yaml", {ParseOverride("controller.dt=0.5"), ParseOverride("controller.dt=0.05")});
  EXPECT_DOUBLE_EQ(u.controller.dt, 0.05);
}

TEST(ScenarioOverrideTest, BadOverridesNameSet) {
  ExpectError(kMinimal, 0, "agents[5]", "past the end of the list",
              {ParseOverride("agents.5.goal=[1, 1, 1]")}, "--set");
  ExpectError(kMinimal, 0, "controller.dt", "must be > 0, got -1 (from --set controller.dt=-1)",
              {ParseOverride("controller.dt=-1")}, "--set");
  ExpectError(kMinimal, 0, "controller.bogus", "unknown key", {ParseOverride("controller.bogus=1")},
              "--set");
  ExpectError(kMinimal, 0, "agents[0].goal", "not valid YAML",
              {ParseOverride("agents.0.goal=[1, 2")}, "--set");
  ExpectError(kMinimal, 0, "agents[0].goal", "expected a list of 3 numbers, got 2 items",
              {ParseOverride("agents.0.goal=[1, 2]")}, "--set");
  ExpectError(kMinimal, 0, "agents[0].goal[1]", "expected a number",
              {ParseOverride("agents.0.goal=[1, x, 3]")}, "--set");
  ExpectError(kMinimal, 0, "name", "cannot set 'x'", {ParseOverride("name.x=1")}, "--set");
  ExpectError(kMinimal, 0, "agents.first", "not a list index",
              {ParseOverride("agents.first.goal=[1, 1, 1]")}, "--set");
  // An error about a node that contains an overridden key keeps the file and line.
  ExpectError(WithAgents("", "  - {formation: circle, count: 6, radius: 4, center: [0, 0, 2]}\n"),
              4, "agents[0]",
              "overlapping starts: d1 and d2 are 0.627673 m apart, less than 2 x "
              "body radius = 0.64 m (after --set agents.0.count=40)",
              {ParseOverride("agents.0.count=40")});
  // Errors outside the overridden keys still name the file and line.
  ExpectError(WithAgents("duration: -1\n", "  - {name: a, start: [0, 0, 1], goal: [1, 1, 1]}\n"), 3,
              "duration", "must be > 0", {ParseOverride("controller.dt=0.2")});
}

std::string ReadFile(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

TEST(BuiltinScenariosTest, EveryBuiltinParsesAndMatchesItsFile) {
  const std::vector<BuiltinScenarioInfo> builtins = BuiltinScenarios();
  std::set<std::string> names;
  for (const BuiltinScenarioInfo& info : builtins) {
    SCOPED_TRACE(info.name);
    names.insert(info.name);
    EXPECT_FALSE(info.description.empty());
    EXPECT_EQ(info.description.find('\n'), std::string::npos);
    const Scenario s = LoadScenario(info.name);
    EXPECT_EQ(s.name, info.name);
    EXPECT_EQ(s.description, info.description);
    EXPECT_EQ(s.source, "builtin:" + info.name);
    const std::filesystem::path file =
        std::filesystem::path(SWARMPC_SOURCE_DIR) / "scenarios" / (info.name + ".yaml");
    EXPECT_EQ(BuiltinScenarioYaml(info.name).value_or(""), ReadFile(file));
  }
  // Every file in scenarios/ is embedded.
  std::set<std::string> files;
  for (const auto& entry : std::filesystem::directory_iterator(
           std::filesystem::path(SWARMPC_SOURCE_DIR) / "scenarios")) {
    if (entry.path().extension() == ".yaml") files.insert(entry.path().stem().string());
  }
  EXPECT_EQ(names, files);
  for (const char* name :
       {"single-hover", "point-to-point", "hexagon-expand", "cube-demo", "hexagon-swap",
        "rectangle-swap", "head-on", "triangle-teams", "obstacle-field", "circle-swap-16",
        "sphere-swap-32", "forest", "window"}) {
    EXPECT_TRUE(names.count(name)) << name;
  }
  EXPECT_EQ(builtins.front().name, "single-hover");
  EXPECT_FALSE(BuiltinScenarioYaml("no-such-scenario").has_value());
}

TEST(BuiltinScenariosTest, BuiltinsHaveTheStatedGeometry) {
  const Scenario hover = LoadScenario("single-hover");
  ASSERT_EQ(hover.agents.size(), 1u);
  EXPECT_EQ(hover.agents[0].start, Vec3(0, 0, 0));
  EXPECT_EQ(hover.agents[0].goal, Vec3(0, 0, 1.5));
  EXPECT_DOUBLE_EQ(hover.duration, 15.0);

  const Scenario p2p = LoadScenario("point-to-point");
  EXPECT_EQ(p2p.agents[0].start, Vec3(0, 0, 1));
  EXPECT_EQ(p2p.agents[0].goal, Vec3(6, 4, 3));
  EXPECT_DOUBLE_EQ(p2p.duration, 25.0);

  const Scenario cube = LoadScenario("cube-demo");
  EXPECT_EQ(cube.controller.type, "centralized");
  ASSERT_EQ(cube.world.obstacles.size(), 1u);
  EXPECT_TRUE(cube.world.obstacles[0].shape.Contains(Vec3(6.9, 6.9, 6.9)));
  EXPECT_EQ(cube.agents[0].goal, Vec3(10, 10, 10));

  const Scenario head_on = LoadScenario("head-on");
  ASSERT_EQ(head_on.agents.size(), 6u);
  const std::vector<Vec3> goals = {{-3, -5, 3}, {0, -5, 3}, {3, -5, 3},
                                   {3, 5, 3},   {0, 5, 3},  {-3, 5, 3}};
  for (std::size_t i = 0; i < 6; ++i) {
    EXPECT_EQ(head_on.agents[i].goal, goals[i]);
    EXPECT_EQ(head_on.agents[i].start, Vec3(goals[i].x(), -goals[i].y(), goals[i].z()));
  }

  // Swap missions: the goals are a permutation of the starts.
  for (const char* name :
       {"hexagon-swap", "rectangle-swap", "head-on", "triangle-teams", "circle-swap-16"}) {
    SCOPED_TRACE(name);
    const Scenario s = LoadScenario(name);
    EXPECT_EQ(s.controller.type, "orca-mpc");
    EXPECT_GE(s.agents.size(), 4u);
    for (const AgentSpec& a : s.agents) {
      EXPECT_TRUE(std::any_of(s.agents.begin(), s.agents.end(), [&](const AgentSpec& b) {
        return (b.start - a.goal).norm() < 1e-9;
      }));
    }
  }
}

/// The smallest signed distance from the straight segment start → goal to any obstacle, by
/// sampling 2001 points (≤ 9 mm apart on the built-ins); `which` gets that obstacle's index.
double StraightLineClearance(const Scenario& s, const AgentSpec& a, int* which = nullptr) {
  double closest = std::numeric_limits<double>::infinity();
  for (int step = 0; step <= 2000; ++step) {
    const Vec3 p = a.start + (step / 2000.0) * (a.goal - a.start);
    for (std::size_t j = 0; j < s.world.obstacles.size(); ++j) {
      const double d = s.world.obstacles[j].shape.SignedDistance(p);
      if (d < closest) {
        closest = d;
        if (which != nullptr) *which = static_cast<int>(j);
      }
    }
  }
  return closest;
}

TEST(BuiltinScenariosTest, SwapBuiltinsOfTheOrcaChapter) {
  const Scenario circle = LoadScenario("circle-swap-16");
  EXPECT_EQ(circle.controller.type, "orca-mpc");
  ASSERT_EQ(circle.agents.size(), 16u);
  const Vec3 circle_center(0, 0, 3);
  for (std::size_t i = 0; i < 16; ++i) {
    const AgentSpec& a = circle.agents[i];
    EXPECT_EQ(a.name, std::string(1, 'd').append(std::to_string(i + 1)));
    EXPECT_NEAR((a.start - circle_center).norm(), 6.0, 1e-12);
    EXPECT_NEAR(a.start.z(), 3.0, 1e-12);
    EXPECT_LT((a.goal - (2.0 * circle_center - a.start)).norm(), 1e-12);
    // Antipodal on an even circle: d(i) flies to d(i+8)'s start, through the centre.
    EXPECT_LT((a.goal - circle.agents[(i + 8) % 16].start).norm(), 1e-12);
    // Neighbours on the circle are 2·6·sin(π/16) ≈ 2.34 m apart.
    EXPECT_NEAR((a.start - circle.agents[(i + 1) % 16].start).norm(),
                12.0 * std::sin(std::numbers::pi / 16), 1e-12);
  }
  EXPECT_DOUBLE_EQ(circle.duration, 45.0);

  const Scenario sphere = LoadScenario("sphere-swap-32");
  EXPECT_EQ(sphere.controller.type, "orca-mpc");
  ASSERT_EQ(sphere.agents.size(), 32u);
  const Vec3 sphere_center(0, 0, 7.5);
  double lowest = 1e9, highest = -1e9, min_separation = 1e9;
  for (std::size_t i = 0; i < 32; ++i) {
    const AgentSpec& a = sphere.agents[i];
    EXPECT_NEAR((a.start - sphere_center).norm(), 6.0, 1e-12);
    EXPECT_NEAR((a.goal - sphere_center).norm(), 6.0, 1e-12);
    EXPECT_LT((a.start + a.goal - 2.0 * sphere_center).norm(), 1e-12);
    lowest = std::min({lowest, a.start.z(), a.goal.z()});
    highest = std::max({highest, a.start.z(), a.goal.z()});
    for (std::size_t j = 0; j < i; ++j) {
      min_separation = std::min(min_separation, (a.start - sphere.agents[j].start).norm());
    }
  }
  // A Fibonacci lattice is not symmetric under p → −p: unlike the circle, a goal is not
  // another drone's start. Point k sits at z = 7.5 + 6 (1 − (2k + 1)/32).
  for (const AgentSpec& a : sphere.agents) {
    for (const AgentSpec& b : sphere.agents) EXPECT_GT((a.goal - b.start).norm(), 0.1);
  }
  EXPECT_NEAR(highest, 7.5 + 6.0 * (1.0 - 1.0 / 32), 1e-12);
  EXPECT_NEAR(lowest, 7.5 - 6.0 * (1.0 - 1.0 / 32), 1e-12);
  EXPECT_GT(lowest, sphere.world.bounds_min.z());
  EXPECT_LT(highest, sphere.world.bounds_max.z());
  EXPECT_GT(min_separation, 3.0);
}

TEST(BuiltinScenariosTest, ForestBlocksEveryStraightLine) {
  const Scenario s = LoadScenario("forest");
  EXPECT_EQ(s.controller.type, "orca-mpc");
  ASSERT_EQ(s.agents.size(), 8u);
  ASSERT_EQ(s.world.obstacles.size(), 12u);
  const int hulls = static_cast<int>(
      std::count_if(s.world.obstacles.begin(), s.world.obstacles.end(),
                    [](const ObstacleSpec& o) { return o.kind == ObstacleSpec::Kind::kHull; }));
  EXPECT_EQ(hulls, 2);
  // Pillars from the ground to at least 5 m; the drones fly at 2 to 3 m.
  for (const ObstacleSpec& o : s.world.obstacles) {
    double bottom = 1e9, top = -1e9;
    for (const Vec3& v : o.shape.vertices()) {
      bottom = std::min(bottom, v.z());
      top = std::max(top, v.z());
    }
    EXPECT_NEAR(bottom, 0.0, 1e-9);
    EXPECT_GE(top, 5.0 - 1e-9);
  }
  // Two perpendicular streams: 17 m along x or along y at a constant height.
  int along_x = 0, along_y = 0, through = 0, touching = 0;
  const double body = s.vehicle.body_radius;
  for (const AgentSpec& a : s.agents) {
    SCOPED_TRACE(a.name);
    const Vec3 d = a.goal - a.start;
    EXPECT_DOUBLE_EQ(d.z(), 0.0);
    EXPECT_GE(a.start.z(), 2.0);
    EXPECT_LE(a.start.z(), 3.0);
    EXPECT_DOUBLE_EQ(d.head<2>().norm(), 17.0);
    along_x += d.y() == 0.0;
    along_y += d.x() == 0.0;
    // Flying straight breaks the ORCA obstacle margin (body radius + 0.2 m) of some pillar.
    const double clearance = StraightLineClearance(s, a);
    EXPECT_LT(clearance, body + s.controller.orca.obstacle_margin);
    through += clearance < 0.0;
    touching += clearance < body;
  }
  EXPECT_EQ(along_x, 4);
  EXPECT_EQ(along_y, 4);
  // ew1 and ew2 fly through a pillar, five more would touch one (a clearance below the body
  // radius); only we2 would not, passing 0.37 m from a pillar.
  EXPECT_EQ(through, 2);
  EXPECT_EQ(touching, 7);
}

TEST(BuiltinScenariosTest, WindowIsTheOnlyWayThroughTheWall) {
  const Scenario s = LoadScenario("window");
  EXPECT_EQ(s.controller.type, "orca-mpc");
  ASSERT_EQ(s.agents.size(), 6u);
  ASSERT_EQ(s.world.obstacles.size(), 4u);
  // The plane x = 0, sampled on a 0.5 m grid (off the edges), inside the bounds: blocked
  // everywhere except the open window |y| < 1, 2 < z < 4.
  int open = 0;
  for (double y = s.world.bounds_min.y() + 0.25; y < s.world.bounds_max.y(); y += 0.5) {
    for (double z = s.world.bounds_min.z() + 0.25; z < s.world.bounds_max.z(); z += 0.5) {
      const Vec3 p(0, y, z);
      const bool blocked = std::any_of(s.world.obstacles.begin(), s.world.obstacles.end(),
                                       [&](const ObstacleSpec& o) { return o.shape.Contains(p); });
      const bool in_window = std::abs(y) < 1.0 && z > 2.0 && z < 4.0;
      EXPECT_EQ(blocked, !in_window) << p.transpose();
      open += !blocked;
    }
  }
  EXPECT_EQ(open, 16);  // 4 x 4 grid points in the 2 m x 2 m window
  // The wall is 0.3 m thick.
  EXPECT_TRUE(s.world.obstacles[0].shape.Contains(Vec3(0.14, -4, 3)));
  EXPECT_FALSE(s.world.obstacles[0].shape.Contains(Vec3(0.16, -4, 3)));
  int west = 0;
  for (const AgentSpec& a : s.agents) {
    SCOPED_TRACE(a.name);
    // Each drone changes sides: |x| = 5 at start and goal, opposite signs.
    EXPECT_DOUBLE_EQ(std::abs(a.start.x()), 5.0);
    EXPECT_DOUBLE_EQ(a.goal.x(), -a.start.x());
    west += a.start.x() < 0;
    // Every straight line runs into the wall (beside, above or below the window): flying
    // straight does not get through.
    const double t = a.start.x() / (a.start.x() - a.goal.x());  // where the line meets x = 0
    const Vec3 cross = a.start + t * (a.goal - a.start);
    EXPECT_FALSE(std::abs(cross.y()) < 1.0 && cross.z() > 2.0 && cross.z() < 4.0)
        << cross.transpose();
    EXPECT_LT(StraightLineClearance(s, a), 0.0);
  }
  EXPECT_EQ(west, 3);
}

TEST(BuiltinScenariosTest, HexagonExpandPathsStayApartWithoutAvoidance) {
  // Every drone flying its straight line at a common normalised pace s ∈ [0, 1] keeps more
  // than two body radii from every other: a controller without collision avoidance is safe.
  const Scenario s = LoadScenario("hexagon-expand");
  ASSERT_EQ(s.agents.size(), 6u);
  EXPECT_EQ(s.controller.type, "tracking");
  double closest = 1e9;
  for (int step = 0; step <= 1000; ++step) {
    const double t = step / 1000.0;
    for (std::size_t i = 0; i < 6; ++i) {
      for (std::size_t j = 0; j < i; ++j) {
        const Vec3 pi = s.agents[i].start + t * (s.agents[i].goal - s.agents[i].start);
        const Vec3 pj = s.agents[j].start + t * (s.agents[j].goal - s.agents[j].start);
        closest = std::min(closest, (pi - pj).norm());
      }
    }
  }
  EXPECT_NEAR(closest, 1.5, 1e-5);
  EXPECT_GT(closest, 2.0 * s.vehicle.body_radius);
  for (const AgentSpec& a : s.agents) {
    EXPECT_NEAR(a.start.head<2>().norm(), 1.5, 1e-5);
    EXPECT_NEAR(a.goal.head<2>().norm(), 5.0, 1e-5);
    EXPECT_DOUBLE_EQ(a.start.z(), 2.0);
    EXPECT_DOUBLE_EQ(a.goal.z(), 3.0);
    // Radial: start and goal on the same ray from the z axis.
    EXPECT_NEAR(a.start.x() * a.goal.y() - a.start.y() * a.goal.x(), 0.0, 1e-5);
  }
}

TEST(BuiltinScenariosTest, LoadScenarioFallsBackToAPath) {
  const std::filesystem::path path =
      std::filesystem::temp_directory_path() / "swarmpc_scenario_parser_test.yaml";
  {
    std::ofstream out(path);
    out << kMinimal;
  }
  const Scenario s = LoadScenario(path.string(), {ParseOverride("duration=12")});
  EXPECT_EQ(s.source, path.string());
  EXPECT_DOUBLE_EQ(s.duration, 12.0);
  std::filesystem::remove(path);

  try {
    LoadScenario("no-such-scenario");
    ADD_FAILURE() << "no error";
  } catch (const ScenarioError& e) {
    EXPECT_NE(std::string(e.what()).find("neither a built-in scenario nor a file"),
              std::string::npos);
    EXPECT_NE(std::string(e.what()).find("cube-demo"), std::string::npos);
  }
  try {
    LoadScenario("/nonexistent/dir/x.yaml");
    ADD_FAILURE() << "no error";
  } catch (const ScenarioError& e) {
    EXPECT_EQ(e.file(), "/nonexistent/dir/x.yaml");
    EXPECT_EQ(e.line(), 0);
    EXPECT_NE(std::string(e.what()).find("no such file"), std::string::npos);
  }
  // Errors in a built-in name it.
  try {
    LoadScenario("cube-demo", {ParseOverride("duration=0")});
    ADD_FAILURE() << "no error";
  } catch (const ScenarioError& e) {
    EXPECT_EQ(e.file(), "--set");
  }
}

TEST(PeerMissionsTest, AllLscRandomMissionsParse) {
  const std::filesystem::path dir =
      std::filesystem::path(SWARMPC_SOURCE_DIR) / "bench" / "missions" / "lsc-random";
  ASSERT_TRUE(std::filesystem::is_directory(dir)) << dir;
  int files = 0;
  for (const auto& entry : std::filesystem::directory_iterator(dir)) {
    if (entry.path().extension() != ".yaml") continue;
    SCOPED_TRACE(entry.path().string());
    ++files;
    const Scenario s = LoadScenarioFile(entry.path().string());
    // lsc-random-<agents>-<k>
    const std::string stem = entry.path().stem().string();
    const std::size_t first = stem.find('-', std::string("lsc-random-").size());
    const int expected_agents = std::stoi(stem.substr(11, first - 11));
    EXPECT_EQ(s.name, stem);
    EXPECT_EQ(static_cast<int>(s.agents.size()), expected_agents);
    EXPECT_EQ(s.vehicle.name, "crazyflie");
    EXPECT_EQ(s.controller.type, "orca-mpc");
    EXPECT_DOUBLE_EQ(s.goal_tolerance, 0.1);
    EXPECT_EQ(s.world.bounds_min, Vec3(-1.5, -1.5, 0.2));
    EXPECT_EQ(s.world.bounds_max, Vec3(1.5, 1.5, 2.2));
  }
  EXPECT_EQ(files, 30);
}

}  // namespace
}  // namespace swarmpc
