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

#include "parser_test_util.h"
#include "swarmpc/scenario/builtin_scenarios.h"
#include "swarmpc/scenario/controller_options.h"

namespace swarmpc {
namespace {

using namespace swarmpc::testing;  // NOLINT: shared test helpers

// The format's example (docs/scenario-format.md), with a polytope and a hull away from the path.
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
  // No `type`: the decentralised safe-corridor MPC, one worker thread, the OrcaSpec defaults.
  EXPECT_EQ(s.controller.type, "corridor-mpc");
  EXPECT_TRUE(SharesPlans(s)) << "corridor-mpc always flies on shared plans";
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
  const Scenario s = ParseScenario(OneAgent(R"(vehicle:
  preset: crazyflie
  name: cf-heavy
  mass: 0.03
  body_radius: 0.1
  rotors:
    - {position: [0.03, -0.03, 0], direction: 1}
    - {position: [-0.03, -0.03, 0], direction: -1}
    - {position: [-0.03, 0.03, 0], direction: 1}
    - {position: [0.03, 0.03, 0], direction: -1}
)"),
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
  ExpectErrors({
      {"version: 1\nname: t\nagents: [a, b\nfoo: 1\n", 4, "", "YAML syntax error"},
      {"version: 1\nname: t: u\n", 2, "", "YAML syntax error"},
      {"version: 1\n---\nname: t\n", 3, "", "one YAML document"},
  });
}

TEST(ScenarioParserTest, MissingRequiredKeys) {
  ExpectErrors({
      {"name: t\nagents: []\n", 1, "version", "missing required key"},
      {"version: 1\nagents: []\n", 1, "name", "missing required key"},
      {"version: 1\nname: t\n", 1, "agents", "missing required key"},
  });
  ExpectError(AgentList("  - {name: a, goal: [1, 1, 1]}\n"), 4, "agents[0].start",
              "missing required key");
  ExpectErrors({
      {WithAgents("world:\n  obstacles:\n    - box: {center: [5, 5, 5]}\n", ""), 5,
       "world.obstacles[0].box.size", "missing required key"},
      {"", 0, "", "document is empty"},
      {"- 1\n- 2\n", 1, "", "expected a mapping"},
  });
}

TEST(ScenarioParserTest, VersionMustBeOne) {
  ExpectErrors({
      {"version: 2\nname: t\nnew_key: 1\n", 1, "version", "unsupported format version 2"},
      {"version: one\nname: t\n", 1, "version", "expected an integer"},
  });
}

TEST(ScenarioParserTest, UnknownKeysAnywhere) {
  ExpectHeaderErrors({
      {"durration: 5\n", 3, "durration", "did you mean 'duration'"},
      {"controller: {type: tracking, gain: 3}\n", 3, "controller.gain", "unknown key"},
      {"world:\n  obstacles:\n    - box: {center: [5, 5, 5], size: [1, 1, 1],"
       " colour: red}\n",
       5, "world.obstacles[0].box.colour", "unknown key"},
      {"simulation:\n  wind: {mean: [0, 0, 0], speed: 3}\n", 4, "simulation.wind.speed",
       "unknown key"},
  });
  ExpectError(AgentList("  - {name: a, start: [0, 0, 1], goal: [1, 1, 1], speed: 1}\n"), 4,
              "agents[0].speed", "unknown key");
  ExpectHeaderErrors({
      {"world:\n  obstacles:\n    - sphere: {center: [1, 1, 1]}\n", 5, "world.obstacles[0].sphere",
       "unknown key"},
      {"vehicle: {preset: firefly, colour: red}\n", 3, "vehicle.colour", "unknown key"},
  });
}

TEST(ScenarioParserTest, DuplicateKeysAreRejected) {
  ExpectError("version: 1\nname: t\nname: u\n", 3, "name", "duplicate key");
}

TEST(ScenarioParserTest, WrongTypes) {
  ExpectHeaderErrors({
      {"duration: \"30\"\n", 3, "duration", "write numbers without quotes"},
      {"duration: long\n", 3, "duration", "expected a number"},
  });
  ExpectAgentListErrors({
      {"  - {name: a, start: 5, goal: [1, 1, 1]}\n", 4, "agents[0].start",
       "expected a list of 3 numbers"},
      {"  - {name: a, start: [0, 0, x], goal: [1, 1, 1]}\n", 4, "agents[0].start[2]",
       "expected a number"},
  });
  ExpectHeaderErrors({
      {"controller:\n  weights: {Q: [1, 2, 3]}\n", 4, "controller.weights.Q",
       "expected a list of 12 numbers, got 3 items"},
      {"controller:\n  horizon: 20.5\n", 4, "controller.horizon", "expected an integer"},
      {"simulation:\n  rotor_dynamics: yes\n", 4, "simulation.rotor_dynamics",
       "expected true or false"},
      {"simulation:\n  seed: -1\n", 4, "simulation.seed", "non-negative integer"},
  });
  ExpectError("version: 1\nname: t\nagents: {a: 1}\n", 3, "agents", "expected a list");
  ExpectError(OneAgent("world: [1, 2]\n"), 3, "world", "expected a mapping");
  ExpectError(AgentList("  - {name: [a], start: [0, 0, 1], goal: [1, 1, 1]}\n"), 4,
              "agents[0].name", "expected a string");
  ExpectError(OneAgent("controller: {discretization: rk4}\n"), 3, "controller.discretization",
              "unknown discretization");
}

TEST(ScenarioParserTest, NonFiniteNumbers) {
  ExpectError(OneAgent("duration: .inf\n"), 3, "duration", "must be a finite number");
  ExpectError(AgentList("  - {name: a, start: [0, 0, 1], goal: [1, .nan, 1]}\n"), 4,
              "agents[0].goal[1]", "must be a finite number");
  ExpectHeaderErrors({
      {"simulation: {wind: {mean: [-.inf, 0, 0]}}\n", 3, "simulation.wind.mean[0]",
       "must be a finite number"},
      {"goal_tolerance: 1e999\n", 3, "goal_tolerance", "must be a finite number"},
  });
}

TEST(ScenarioParserTest, RangeChecks) {
  ExpectHeaderErrors({
      {"duration: 0\n", 3, "duration", "must be > 0"},
      {"goal_tolerance: -0.1\n", 3, "goal_tolerance", "must be > 0"},
      {"controller: {dt: 0}\n", 3, "controller.dt", "must be > 0"},
      {"controller: {horizon: 0}\n", 3, "controller.horizon", "must be an integer >= 1"},
      {"controller: {weights: {R: [1, 1, 0, 1]}}\n", 3, "controller.weights.R[2]", "must be > 0"},
      {"controller: {limits: {angle: -1}}\n", 3, "controller.limits.angle", "must be > 0"},
      {"simulation: {rate: 50}\n", 3, "simulation.rate", "must be >= 100 Hz"},
      {"simulation: {wind: {gust_sigma: -1}}\n", 3, "simulation.wind.gust_sigma", "must be >= 0"},
      {"simulation: {wind: {gust_time_constant: 0}}\n", 3, "simulation.wind.gust_time_constant",
       "must be > 0"},
      {"simulation: {noise: {position: -0.1}}\n", 3, "simulation.noise.position", "must be >= 0"},
      {"world:\n  obstacles:\n    - box: {center: [5, 5, 5], size: [4, 0, 4]}\n", 5,
       "world.obstacles[0].box.size[1]", "must be > 0"},
      {"vehicle: {preset: firefly, body_radius: 0}\n", 3, "vehicle.body_radius", "must be > 0"},
  });
  ExpectAgentListErrors({
      {"  - {formation: circle, count: 4, radius: 0, center: [0, 0, 2]}\n", 4, "agents[0].radius",
       "must be > 0"},
      {"  - {formation: circle, count: 0, radius: 2, center: [0, 0, 2]}\n", 4, "agents[0].count",
       "must be between 1 and"},
  });
}

TEST(ScenarioParserTest, ControlPeriodMustBeAMultipleOfThePhysicsStep) {
  ExpectHeaderErrors({
      {"controller:\n  dt: 0.1005\n", 4, "controller.dt",
       "not an integer multiple of the physics step"},
      {"simulation:\n  rate: 125\n", 4, "simulation.rate", "not an integer multiple"},
      {"controller: {dt: 0.0005}\n", 3, "controller.dt", "not an integer multiple"},
  });
  // 1/3 s at 300 Hz and 0.02 s at 1000 Hz are fine.
  EXPECT_NO_THROW(
      ParseScenario(OneAgent("controller: {dt: 0.0333333333333}\nsimulation: {rate: 300}\n"), "t"));
  EXPECT_NO_THROW(ParseScenario(OneAgent("controller: {dt: 0.02}\n"), "t"));
}

TEST(ScenarioParserTest, BoundsMinMustBeBelowMax) {
  ExpectError(WithAgents("world:\n  bounds: {min: [0, 0, 0], max: [10, 0, 10]}\n",
                         "  - {name: a, start: [1, 0, 1], goal: [2, 0, 1]}\n"),
              4, "world.bounds", "min must be < max");
}

TEST(ScenarioParserTest, StartsAndGoalsMustClearObstacles) {
  const std::string world =
      "world:\n  obstacles:\n    - box: {center: [5, 5, 5], size: [4, 4, 4]}\n";
  const auto in_world = [&](const std::string& agents) { return WithAgents(world, agents); };
  const std::vector<ErrorCase> errors = {
      {"  - {name: a, start: [5, 5, 5], goal: [1, 1, 1]}\n", 7, "agents[0].start",
       "start is within body radius of obstacle 0"},
      // 0.2 m outside the +x face: outside the box but within the 0.32 m body radius.
      {"  - {name: a, start: [1, 1, 1], goal: [7.2, 5, 5]}\n", 7, "agents[0].goal",
       "goal is within body radius of obstacle 0"},
  };
  ExpectErrors(in_world, errors);
  EXPECT_NO_THROW(
      ParseScenario(in_world("  - {name: a, start: [1, 1, 1], goal: [7.4, 5, 5]}\n"), "t.yaml"));
}

TEST(ScenarioParserTest, StartsAndGoalsMustBeInsideTheBounds) {
  const std::string world = "world:\n  bounds: {min: [-5, -5, 0], max: [5, 5, 5]}\n";
  const auto in_world = [&](const std::string& agents) { return WithAgents(world, agents); };
  const std::vector<ErrorCase> errors = {
      {"  - {name: a, start: [6, 0, 1], goal: [1, 1, 1]}\n", 6, "agents[0].start",
       "outside the world bounds"},
      {"  - {name: a, start: [0, 0, 1], goal: [1, 1, -0.1]}\n", 6, "agents[0].goal",
       "outside the world bounds"},
  };
  ExpectErrors(in_world, errors);
  // On the boundary is inside (the ground start of single-hover).
  EXPECT_NO_THROW(
      ParseScenario(in_world("  - {name: a, start: [0, 0, 0], goal: [5, 5, 5]}\n"), "t.yaml"));
}

TEST(ScenarioParserTest, OverlappingStartsAndGoalsNameBothAgents) {
  ExpectAgentListErrors({
      {"  - {name: a, start: [0, 0, 1], goal: [1, 1, 1]}\n"
       "  - {name: b, start: [0.5, 0, 1], goal: [3, 3, 1]}\n",
       5, "agents[1].start", "overlapping starts: a and b"},
      {"  - {name: a, start: [0, 0, 1], goal: [1, 1, 1]}\n"
       "  - {name: b, start: [3, 0, 1], goal: [1, 1.5, 1]}\n",
       5, "agents[1].goal", "overlapping goals: a and b"},
  });
}

TEST(ScenarioParserTest, DuplicateAndInvalidAgentNames) {
  ExpectAgentListErrors({
      {"  - {name: a, start: [0, 0, 1], goal: [1, 1, 1]}\n"
       "  - {name: a, start: [3, 0, 1], goal: [3, 3, 1]}\n",
       5, "agents[1].name", "duplicate agent name 'a'"},
      {"  - {name: 'a b', start: [0, 0, 1], goal: [1, 1, 1]}\n", 4, "agents[0].name",
       "invalid name"},
  });
}

TEST(ScenarioParserTest, EmptyAgentList) {
  ExpectError("version: 1\nname: t\nagents: []\n", 3, "agents", "no agents");
}

TEST(ScenarioParserTest, InvalidPolytopesAndHulls) {
  // x <= 1 and x >= 2: empty.
  ExpectHeaderErrors({
      {"world:\n  obstacles:\n"
       "    - polytope: {A: [[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0],"
       " [0, 0, 1], [0, 0, -1]], b: [1, -2, 1, 1, 1, 1]}\n",
       5, "world.obstacles[0].polytope", "invalid polytope"},
      // Three half-spaces: unbounded.
      {"world:\n  obstacles:\n"
       "    - polytope: {A: [[1, 0, 0], [0, 1, 0], [0, 0, 1]], b: [1, 1, 1]}\n",
       5, "world.obstacles[0].polytope", "invalid polytope"},
      {"world:\n  obstacles:\n"
       "    - polytope:\n        A: [[1, 0, 0], [0, 1, 0], [0, 0, 1]]\n"
       "        b: [1, 1]\n",
       7, "world.obstacles[0].polytope.b", "has 2 entries but A has 3 rows"},
      {"world:\n  obstacles:\n"
       "    - polytope: {A: [[1, 0]], b: [1]}\n",
       5, "world.obstacles[0].polytope.A[0]", "expected a list of 3 numbers"},
      // Four coplanar points.
      {"world:\n  obstacles:\n"
       "    - hull: {vertices: [[0, 5, 0], [1, 5, 0], [0, 6, 0], [1, 6, 0]]}\n",
       5, "world.obstacles[0].hull.vertices", "degenerate hull"},
      {"world:\n  obstacles:\n"
       "    - hull: {vertices: [[0, 5, 0], [1, 5, 0], [0, 6, 0]]}\n",
       5, "world.obstacles[0].hull.vertices", "needs at least 4 points"},
      {"world:\n  obstacles:\n"
       "    - {box: {center: [5, 5, 5], size: [1, 1, 1]},"
       " hull: {vertices: []}}\n",
       5, "world.obstacles[0]", "exactly one of box, polytope, hull"},
  });
}

TEST(ScenarioParserTest, VehicleErrors) {
  ExpectHeaderErrors({
      {"vehicle: bumblebee\n", 3, "vehicle",
       "unknown vehicle preset 'bumblebee'; known: firefly, crazyflie"},
      {"vehicle:\n  preset: bumblebee\n", 4, "vehicle.preset", "unknown vehicle preset"},
      {"vehicle: {preset: firefly, min_rotor_speed: 900}\n", 3, "vehicle", "invalid vehicle"},
      {"vehicle:\n  rotors:\n    - {position: [0.2, 0, 0], direction: 2}\n", 5,
       "vehicle.rotors[0].direction", "must be 1"},
  });
}

TEST(ScenarioParserTest, ControllerTypes) {
  const std::vector<std::string> known = KnownControllerTypes();
  for (const char* name : {"tracking", "orca-mpc", "orca", "centralized", "centralized-joint"}) {
    EXPECT_NE(std::find(known.begin(), known.end(), name), known.end()) << name;
    const Scenario s =
        ParseScenario(OneAgent(std::string("controller: {type: ") + name + "}\n"), "t.yaml");
    EXPECT_EQ(s.controller.type, name);
  }
  ExpectError(OneAgent("controller:\n  type: pid\n"), 4, "controller.type",
              "unknown controller type 'pid'; known: tracking, orca-mpc");
}

TEST(ScenarioParserTest, OrcaKeysParseIntoOrcaSpec) {
  for (const char* type : {"orca-mpc", "orca"}) {
    SCOPED_TRACE(type);
    const Scenario s = ParseScenario(OneAgent(std::string("controller:\n  type: ") + type +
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
)"),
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
      OneAgent("controller: {type: orca-mpc, orca: {tau: 0.5, tau_min: 0.5, z_scale: 1,"
               " max_neighbors: 1, right_hand_bias: 0, penalty: {l1: 0}}}\n"),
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
  EXPECT_DOUBLE_EQ(ParseScenario(kMinimal, "t.yaml",
                                 {ParseOverride("controller.type=orca-mpc"),
                                  ParseOverride("controller.orca.tau=4")})
                       .controller.orca.tau,
                   4.0);
}

TEST(ScenarioParserTest, OrcaRangeErrorsNameFileLineAndKey) {
  // Line 3 `controller:`, 4 `type:`, 5 `orca:`, 6 the orca entry.
  const auto orca = [&](const std::string& entry) {
    return OneAgent("controller:\n  type: orca-mpc\n  orca:\n    " + entry + "\n");
  };
  const std::vector<ErrorCase> orca_errors = {
      {"tau: 0", 6, "controller.orca.tau", "must be > 0, got 0"},
      {"tau: -1", 6, "controller.orca.tau", "must be > 0, got -1"},
      {"tau_min: 0", 6, "controller.orca.tau_min", "must be > 0"},
      {"z_scale: 0.99", 6, "controller.orca.z_scale", "must be in [1, 10], got 0.99"},
      {"z_scale: 10.5", 6, "controller.orca.z_scale", "must be in [1, 10]"},
      {"z_scale: .inf", 6, "controller.orca.z_scale", "must be a finite number"},
      {"max_neighbors: 0", 6, "controller.orca.max_neighbors",
       "must be an integer in 1..64, got 0"},
      {"max_neighbors: 65", 6, "controller.orca.max_neighbors",
       "must be an integer in 1..64, got 65"},
      {"max_neighbors: 2.5", 6, "controller.orca.max_neighbors", "expected an integer"},
      {"max_obstacles: -1", 6, "controller.orca.max_obstacles",
       "must be an integer in 0..64, got -1"},
      {"max_obstacles: 65", 6, "controller.orca.max_obstacles", "0..64"},
      {"right_hand_bias: 0.5", 6, "controller.orca.right_hand_bias",
       "must be in [0, 0.5) rad, got 0.5"},
      {"right_hand_bias: -0.1", 6, "controller.orca.right_hand_bias",
       "must be in [0, 0.5) rad, got -0.1"},
      {"agent_margin: -0.1", 6, "controller.orca.agent_margin", "must be >= 0"},
      {"obstacle_margin: -0.1", 6, "controller.orca.obstacle_margin", "must be >= 0"},
      {"sensing_radius: 0", 6, "controller.orca.sensing_radius", "must be > 0"},
      {"planner_resolution: 0", 6, "controller.orca.planner_resolution", "must be > 0"},
      {"share_plans: yes", 6, "controller.orca.share_plans", "expected true or false"},
      {"penalty: {l2: 0, l1: 0}", 6, "controller.orca.penalty", "l2 and l1 must not both be 0"},
      {"penalty: {l2: -1}", 6, "controller.orca.penalty.l2", "must be >= 0"},
      {"penalty: {l3: 1}", 6, "controller.orca.penalty.l3", "unknown key"},
      {"penalty: 5", 6, "controller.orca.penalty", "expected a mapping"},
      {"tua: 1", 6, "controller.orca.tua", "unknown key (did you mean 'tau'?)"},
      {"max_neighbours: 4", 6, "controller.orca.max_neighbours", "did you mean 'max_neighbors'"},
      // tau_min > tau is reported at tau_min when it was written, else at tau (the default
      // tau_min, 0.5 s, exceeds it).
      {"tau: 1\n    tau_min: 1.5", 7, "controller.orca.tau_min",
       "tau_min (1.5) must be <= tau (1)"},
      {"tau: 0.3", 6, "controller.orca.tau",
       "tau_min (0.5) must be <= tau (0.3); lower tau_min too"},
  };
  ExpectErrors(orca, orca_errors);
  ExpectError(OneAgent("controller: {type: orca-mpc, orca: 3}\n"), 3, "controller.orca",
              "expected a mapping");
  // Not for the default type, corridor-mpc (its settings are under `corridor`).
  ExpectError(OneAgent("controller: {orca: {tau: 2}}\n"), 3, "controller.orca",
              "(for controller type corridor-mpc)");
  // orca belongs to the ORCA types only.
  for (const char* type : {"tracking", "centralized", "centralized-joint"}) {
    SCOPED_TRACE(type);
    ExpectError(OneAgent(std::string("controller:\n  type: ") + type + "\n  orca: {tau: 2}\n"), 5,
                "controller.orca", std::string("unknown key; allowed here: type, dt"));
    const ErrorInfo e =
        ParseError(OneAgent(std::string("controller:\n  type: ") + type + "\n  orca: {tau: 2}\n"));
    EXPECT_NE(e.what.find(std::string("(for controller type ") + type + ")"), std::string::npos)
        << e.what;
  }
  // ... and the centralised keys to the centralised types: not to the default corridor-mpc.
  ExpectHeaderErrors({
      {"controller:\n  agent_margin: 0.3\n", 4, "controller.agent_margin",
       "(for controller type corridor-mpc)"},
      {"controller:\n  type: orca\n  method: sqp\n", 5, "controller.method", "unknown key"},
  });
  ExpectError(
      kMinimal, 0, "controller.orca.max_neighbors", "(from --set controller.orca.max_neighbors=0)",
      {ParseOverride("controller.type=orca-mpc"), ParseOverride("controller.orca.max_neighbors=0")},
      "--set");
}

TEST(ScenarioParserTest, ATypeOverrideDropsTheOldTypesKeysAndKeepsTheOthersIntact) {
  // crossing-noisy's controller: orca settings, then a risk mapping. --controller corridor-mpc
  // drops `orca` (not used by corridor-mpc); the risk mapping and the other override keep
  // their values (dropping once overwrote `risk` with the threads override's "1").
  const std::string doc = OneAgent(
      "controller:\n  type: orca-mpc\n  orca: {agent_margin: 0.0, share_plans: true}\n"
      "  risk: {type: cvar, alpha: 0.05, theta: 0.001, samples: 12}\n");
  const Scenario s = ParseScenario(
      doc, "t.yaml",
      {ParseOverride("controller.threads=1"), ParseOverride("controller.type=corridor-mpc")});
  EXPECT_EQ(s.controller.type, "corridor-mpc");
  EXPECT_EQ(s.controller.threads, 1);
  EXPECT_EQ(s.controller.risk.type, RiskType::kCvar);
  EXPECT_EQ(s.controller.risk.samples, 12);
}

TEST(ScenarioParserTest, ControllerThreads) {
  for (const int n : {0, 1, 8, 1024}) {
    const Scenario s =
        ParseScenario(OneAgent("controller:\n  threads: " + std::to_string(n) + "\n"), "t.yaml");
    EXPECT_EQ(s.controller.threads, n);
  }
  // Every controller type accepts it.
  for (const std::string& type : KnownControllerTypes()) {
    const Scenario s =
        ParseScenario(OneAgent("controller: {type: " + type + ", threads: 4}\n"), "t.yaml");
    EXPECT_EQ(s.controller.threads, 4) << type;
  }
  ExpectHeaderErrors({
      {"controller:\n  threads: -1\n", 4, "controller.threads",
       "must be an integer in 0..1024 (0: one per core), got -1"},
      {"controller:\n  threads: 2000\n", 4, "controller.threads",
       "must be an integer in 0..1024 (0: one per core), got 2000"},
      {"controller:\n  threads: 1.5\n", 4, "controller.threads", "expected an integer"},
      {"controller:\n  threads: all\n", 4, "controller.threads", "expected an integer"},
  });
  ExpectError(kMinimal, 0, "controller.threads", "got 2000 (from --set controller.threads=2000)",
              {ParseOverride("controller.threads=2000")}, "--set");
  EXPECT_EQ(
      ParseScenario(kMinimal, "t.yaml", {ParseOverride("controller.threads=0")}).controller.threads,
      0);
}

TEST(ScenarioParserTest, NoisePresets) {
  const SensorNoiseSpec realistic = SensorNoiseSpec::Realistic();
  EXPECT_DOUBLE_EQ(realistic.position, 0.02);
  EXPECT_DOUBLE_EQ(realistic.velocity, 0.05);
  EXPECT_DOUBLE_EQ(realistic.attitude, 0.005);
  EXPECT_DOUBLE_EQ(realistic.rate, 0.01);
  for (const char* spelling : {"realistic", "\"realistic\""}) {
    SCOPED_TRACE(spelling);
    const Scenario s =
        ParseScenario(OneAgent(std::string("simulation:\n  noise: ") + spelling + "\n"), "t.yaml");
    EXPECT_DOUBLE_EQ(s.simulation.noise.position, realistic.position);
    EXPECT_DOUBLE_EQ(s.simulation.noise.velocity, realistic.velocity);
    EXPECT_DOUBLE_EQ(s.simulation.noise.attitude, realistic.attitude);
    EXPECT_DOUBLE_EQ(s.simulation.noise.rate, realistic.rate);
  }
  // The other simulation keys still apply whatever their order relative to the preset.
  const Scenario mixed =
      ParseScenario(OneAgent("simulation: {noise: realistic, rate: 500, seed: 9, drag: true,"
                             " wind: {mean: [1, 0, 0]}}\n"),
                    "t.yaml");
  EXPECT_DOUBLE_EQ(mixed.simulation.noise.position, 0.02);
  EXPECT_DOUBLE_EQ(mixed.simulation.rate, 500.0);
  EXPECT_EQ(mixed.simulation.seed, 9u);
  EXPECT_TRUE(mixed.simulation.drag);
  EXPECT_EQ(mixed.simulation.wind.mean, Vec3(1, 0, 0));

  const Scenario none = ParseScenario(OneAgent("simulation:\n  noise: none\n"), "t.yaml");
  EXPECT_DOUBLE_EQ(none.simulation.noise.position, 0.0);
  EXPECT_DOUBLE_EQ(none.simulation.noise.velocity, 0.0);
  EXPECT_DOUBLE_EQ(none.simulation.noise.attitude, 0.0);
  EXPECT_DOUBLE_EQ(none.simulation.noise.rate, 0.0);
  // --set replaces a written noise map by the preset.
  const Scenario set =
      ParseScenario(kExample, "example.yaml", {ParseOverride("simulation.noise=realistic")});
  EXPECT_DOUBLE_EQ(set.simulation.noise.velocity, 0.05);

  ExpectHeaderErrors({
      {"simulation:\n  noise: loud\n", 4, "simulation.noise",
       "unknown noise preset 'loud'; known: realistic, none"},
      {"simulation:\n  noise: Realistic\n", 4, "simulation.noise",
       "unknown noise preset 'Realistic'"},
      {"simulation:\n  noise: [0.1, 0.1]\n", 4, "simulation.noise", "expected a mapping"},
  });
  ExpectError(kMinimal, 0, "simulation.noise", "unknown noise preset 'loud'",
              {ParseOverride("simulation.noise=loud")}, "--set");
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
  const Scenario u =
      ParseScenario(OneAgent("controller: {dt: -1}\n"), "t.yaml",
                    {ParseOverride("controller.dt=0.5"), ParseOverride("controller.dt=0.05")});
  EXPECT_DOUBLE_EQ(u.controller.dt, 0.05);
}

TEST(ScenarioOverrideTest, BadOverridesNameSet) {
  const std::vector<SetErrorCase> errors = {
      {"agents.5.goal=[1, 1, 1]", "agents[5]", "past the end of the list"},
      {"controller.dt=-1", "controller.dt", "must be > 0, got -1 (from --set controller.dt=-1)"},
      {"controller.bogus=1", "controller.bogus", "unknown key"},
      {"agents.0.goal=[1, 2", "agents[0].goal", "not valid YAML"},
      {"agents.0.goal=[1, 2]", "agents[0].goal", "expected a list of 3 numbers, got 2 items"},
      {"agents.0.goal=[1, x, 3]", "agents[0].goal[1]", "expected a number"},
      {"name.x=1", "name", "cannot set 'x'"},
      {"agents.first.goal=[1, 1, 1]", "agents.first", "not a list index"},
      // 2^64 + 1: wrapped, it would hit drone 1 (from_chars saturating: drone 0).
      {"agents.18446744073709551617.goal=[1, 1, 1]", "agents[18446744073709551617]",
       "index 18446744073709551617 is past the end of the list (1 items)"},
  };
  ExpectSetErrors(kMinimal, errors);
  // An error about a node that contains an overridden key keeps the file and line.
  ExpectError(AgentList("  - {formation: circle, count: 6, radius: 4, center: [0, 0, 2]}\n"), 4,
              "agents[0]",
              "overlapping starts: d1 and d2 are 0.627673 m apart, less than 2 x "
              "body radius = 0.64 m (after --set agents.0.count=40)",
              {ParseOverride("agents.0.count=40")});
  // Errors outside the overridden keys still name the file and line.
  ExpectError(OneAgent("duration: -1\n"), 3, "duration", "must be > 0",
              {ParseOverride("controller.dt=0.2")});
}

}  // namespace
}  // namespace swarmpc
